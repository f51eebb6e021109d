// Exposure-grid times for measurements stamped on arrival. A camera exposes on a fixed period,
// and a frame reaches the host (aravissrc do-timestamp=true) after its exposure plus a latency
// that is at least the transfer time and often several ms more (scheduling, the other camera,
// a queue draining two frames at once). At hand speeds that jitter is many times the pose noise
// (100 mm/s x 5 ms = 0.5 mm against 0.02 mm), and a filter that trusts the poses reads it as
// acceleration: velocity spikes of several hundred mm/s were measured in the virtual cell.
//
// FrameClock re-times each arrival onto the frame grid at the earliest-arrival envelope: frame
// k's time is phase + k period, where phase is the second smallest (arrival - k period) of the
// last kWindowFrames frames (the least delayed frames set the grid; one misjudged frame cannot).
// k is the grid point the arrival is 0.2 periods before to 0.8 periods after, and always after
// the previous frame's. The result is never after the arrival. Dropped frames keep the grid; a
// gap over kMaxGapFrames or a time that goes back starts over (the first frame after that is
// taken as it arrived).
#pragma once

#include <cstdint>

#include "core/second_min.h"

namespace sg {

class FrameClock {
 public:
  // period_ns <= 0: no re-timing (Retime returns its argument).
  explicit FrameClock(int64_t period_ns = 0) : period_ns_(period_ns) {}
  void Reset() { started_ = false; }
  int64_t period_ns() const { return period_ns_; }
  // The grid time of a measurement that arrived at arrival_ns (running time).
  uint64_t Retime(uint64_t arrival_ns);

  static constexpr int64_t kWindowFrames = 50;
  static constexpr int64_t kMaxGapFrames = 50;

 private:
  int64_t period_ns_;
  bool started_ = false;
  int64_t k_ = 0;            // the previous frame's grid index
  uint64_t last_ns_ = 0;     // the previous frame's time
  WindowedSecondMin phase_;  // (k, arrival - k period)
};

}  // namespace sg
