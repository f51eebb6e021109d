// The latency log (sg-run --latency; read by cell-report and loop_replay): one CSV row per
// timing event, numbers in ns, CLOCK_REALTIME except the PTS:
//   frame,CAMERA,PTS,EXPOSURE,ARRIVAL  a frame at arucostereo's sink pad (CAMERA 0 = left),
//                                      EXPOSURE from the fake rig's frame stamp
//   state,PTS,PUSHED                   posefilter's state of the pair at PTS leaves it
//   answer,PTS,ANSWERED                the first RSI answer (pose-at) that uses that state
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "core/error.h"

namespace sg {

class LatencyLogError : public Error {
 public:
  explicit LatencyLogError(const std::string& what, ErrorCategory category = ErrorCategory::kData,
                           int os_error = 0)
      : Error(category, what, os_error) {}
};

std::string LatencyFrameRow(int camera, long long pts, long long exposure, long long arrival);
std::string LatencyStateRow(long long pts, long long pushed);
std::string LatencyAnswerRow(long long pts, long long answered);

// Calls FN(kind, numbers) for each row of PATH in order ("frame": CAMERA, PTS, EXPOSURE,
// ARRIVAL; "state" and "answer": PTS, TIME). Throws LatencyLogError naming the file (a
// resource error when it cannot be opened) and the line of a row that is none of these.
void ForEachLatencyRow(
    const std::string& path,
    const std::function<void(const std::string&, const std::vector<long long>&)>& fn);

}  // namespace sg
