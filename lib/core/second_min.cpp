#include "core/second_min.h"

#include <climits>

namespace sg {

int64_t WindowedSecondMin::Value() const {
  if (window_.empty()) return 0;
  int64_t lo = INT64_MAX, second = INT64_MAX;
  for (const auto& w : window_) {
    if (w.second < lo) {
      second = lo;
      lo = w.second;
    } else if (w.second < second) {
      second = w.second;
    }
  }
  return window_.size() < 2 ? lo : second;
}

}  // namespace sg
