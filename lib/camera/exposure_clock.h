// A camera frame's exposure instant on the host's clock, from the camera's own timestamp.
//
// A GigE Vision camera latches a timestamp when it exposes a frame and sends it in the frame's
// leader packet. How that timestamp relates to the host's clock depends on the cell:
//
//   fitted    the camera's clock runs free (the default; every camera). Its offset from the
//             host is estimated from the leader packets' arrival: the second smallest
//             (arrival - timestamp) over the last second of frames, the frames that met no
//             queue. The stamp is then late by the camera's shortest exposure-to-leader time
//             (exposure plus read-out), which `leader_delay_ns` takes off when it is known.
//   realtime  the camera's clock is the host's CLOCK_REALTIME (a camera synchronised to the
//             host's NTP/PTP time in UTC; Aravis's fake cameras): the timestamp is used as is.
//   tai       an IEEE 1588 (PTP) camera, GigE Vision 2.0: its clock is the grandmaster's TAI
//             time; the host's system clock follows the same grandmaster (phc2sys), and the
//             kernel's TAI offset (set by ptp4l/phc2sys) maps it to CLOCK_REALTIME.
//   arrival   the leader packet's arrival, minus `leader_delay_ns` (a camera without a usable
//             timestamp).
//
// Everything here is in host CLOCK_REALTIME ns; the element turns an exposure into a PTS by
// its age (now - exposure), so the pipeline may run on any clock.
#pragma once

#include <cstdint>
#include <string>

#include "core/second_min.h"

namespace sg {

enum class CameraClock { kFitted, kRealtime, kTai, kArrival };

const char* CameraClockName(CameraClock c);

struct FrameTimes {
  int64_t device_ns = 0;   // the camera's timestamp (ns of its clock)
  int64_t arrival_ns = 0;  // the leader packet's arrival, host CLOCK_REALTIME
};

class ExposureClock {
 public:
  // tai_minus_realtime_ns: the kernel's TAI offset (tai mode only).
  ExposureClock(CameraClock mode, int64_t leader_delay_ns = 0, int64_t tai_minus_realtime_ns = 0);

  // The frame's exposure instant, host CLOCK_REALTIME ns; never after its arrival.
  int64_t Exposure(const FrameTimes& t);

  // Forgets the fitted offset (a new acquisition: the camera may reset its clock).
  void Reset();

  CameraClock mode() const { return mode_; }
  // A synchronised mode whose timestamps are more than kMaxSyncErrorNs from their arrival is
  // not synchronised: it falls back to fitted for good and says so here (non-empty once).
  const std::string& fallback_reason() const { return fallback_reason_; }
  // Frames whose timestamp went back, or jumped away from the fit: the fit started over.
  uint64_t restarts() const { return restarts_; }

  static constexpr int64_t kWindowNs = 1000000000;        // the fit's window: 1 s of frames
  static constexpr int64_t kMaxSyncErrorNs = 1000000000;  // beyond this, not synchronised
  static constexpr int64_t kMaxJumpNs = 100000000;        // an arrival this much early restarts

 private:
  int64_t Fitted(const FrameTimes& t);

  CameraClock mode_;
  int64_t leader_delay_ns_;
  int64_t tai_minus_realtime_ns_;
  WindowedSecondMin offset_;    // (device_ns, arrival - device_ns)
  int64_t last_device_ns_ = 0;  // the previous frame's timestamp (while offset_ has samples)
  uint64_t restarts_ = 0;
  std::string fallback_reason_;
};

}  // namespace sg
