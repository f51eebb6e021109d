#include "filter/frame_clock.h"

#include <algorithm>
#include <cmath>

namespace sg {
namespace {

// A frame is delayed over the grid, never early: an arrival from 0.2 periods before a grid
// point to 0.8 after it belongs to that point (at 50 fps: -4 .. +16 ms).
constexpr double kEarlyFraction = 0.2;

}  // namespace

uint64_t FrameClock::Retime(uint64_t arrival_ns) {
  if (period_ns_ <= 0) return arrival_ns;
  const int64_t a = static_cast<int64_t>(arrival_ns);
  if (!started_ || arrival_ns <= last_ns_ ||
      arrival_ns - last_ns_ > static_cast<uint64_t>(kMaxGapFrames * period_ns_)) {
    started_ = true;
    k_ = 0;
    phase_.Clear();
    phase_.Push(0, a);
    last_ns_ = arrival_ns;
    return arrival_ns;
  }
  const int64_t k = std::max<int64_t>(
      k_ + 1, static_cast<int64_t>(
                  std::floor(double(a - phase_.Value()) / double(period_ns_) + kEarlyFraction)));
  k_ = k;
  phase_.Push(k, a - k * period_ns_);
  phase_.DropBefore(k - kWindowFrames);
  last_ns_ = static_cast<uint64_t>(std::min(a, phase_.Value() + k * period_ns_));
  return last_ns_;
}

}  // namespace sg
