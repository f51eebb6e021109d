// The second smallest value over a sliding window of keyed samples: the lower envelope of a
// delay that is never negative but often larger (arrivals after exposures, a device clock seen
// through a network). The second, not the first: one sample that is wrong on the early side
// cannot move the result. FrameClock and ExposureClock use it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <utility>

namespace sg {

class WindowedSecondMin {
 public:
  void Clear() { window_.clear(); }
  // Adds (key, value); keys must not decrease.
  void Push(int64_t key, int64_t value) { window_.emplace_back(key, value); }
  // Forgets the samples with a key below `first_key`.
  void DropBefore(int64_t first_key) {
    while (!window_.empty() && window_.front().first < first_key) window_.pop_front();
  }
  size_t size() const { return window_.size(); }
  bool empty() const { return window_.empty(); }
  // The second smallest value (the smallest while there is one sample); 0 when empty.
  int64_t Value() const;

 private:
  std::deque<std::pair<int64_t, int64_t>> window_;  // (key, value)
};

}  // namespace sg
