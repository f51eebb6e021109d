#include "camera/exposure_clock.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>

namespace sg {

const char* CameraClockName(CameraClock c) {
  switch (c) {
    case CameraClock::kFitted:
      return "fitted";
    case CameraClock::kRealtime:
      return "realtime";
    case CameraClock::kTai:
      return "tai";
    case CameraClock::kArrival:
      return "arrival";
  }
  return "?";
}

ExposureClock::ExposureClock(CameraClock mode, int64_t leader_delay_ns,
                             int64_t tai_minus_realtime_ns)
    : mode_(mode),
      leader_delay_ns_(leader_delay_ns),
      tai_minus_realtime_ns_(tai_minus_realtime_ns) {}

void ExposureClock::Reset() { offset_.Clear(); }

int64_t ExposureClock::Fitted(const FrameTimes& t) {
  const int64_t offset = t.arrival_ns - t.device_ns;
  // A camera clock that went back or jumped ahead (a restart), or a host clock step: the old
  // samples describe another clock. A frame that arrives earlier than the fit allows is one of
  // these; a late one is usually a frame that waited (a busy host), and only a second's lateness
  // counts as a host clock step.
  const int64_t fit = offset_.Value();
  if (!offset_.empty() && (t.device_ns <= last_device_ns_ || offset < fit - kMaxJumpNs ||
                           offset > fit + kMaxSyncErrorNs)) {
    offset_.Clear();
    ++restarts_;
  }
  last_device_ns_ = t.device_ns;
  offset_.Push(t.device_ns, offset);
  offset_.DropBefore(t.device_ns - kWindowNs);
  return t.device_ns + offset_.Value() - leader_delay_ns_;
}

int64_t ExposureClock::Exposure(const FrameTimes& t) {
  int64_t exposure = 0;
  switch (mode_) {
    case CameraClock::kArrival:
      exposure = t.arrival_ns - leader_delay_ns_;
      break;
    case CameraClock::kRealtime:
    case CameraClock::kTai: {
      const int64_t e =
          mode_ == CameraClock::kTai ? t.device_ns - tai_minus_realtime_ns_ : t.device_ns;
      if (std::llabs(t.arrival_ns - e) <= kMaxSyncErrorNs) {
        exposure = e;
        break;
      }
      char why[200];
      std::snprintf(why, sizeof why,
                    "camera-clock=%s, but the camera's timestamp is %.3f s from the host's "
                    "clock: it is not synchronised; fitting its clock to the arrivals instead",
                    CameraClockName(mode_), (t.arrival_ns - e) / 1e9);
      fallback_reason_ = why;
      mode_ = CameraClock::kFitted;
      exposure = Fitted(t);
      break;
    }
    case CameraClock::kFitted:
      exposure = Fitted(t);
      break;
  }
  return std::min(exposure, t.arrival_ns);
}

}  // namespace sg
