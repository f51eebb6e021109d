// What the controller holds. RSI counts an answer that misses its cycle as late (the telegram's
// <Delay D="n"/> is the count so far) and then holds the previous correction (HOLDON=1, the
// absolute mode) or adds nothing (HOLDON=0, relative). The answer is lost either way: a late
// answer is never applied in a later cycle. Without knowing it, the limiter would step on from
// an answer the robot never got, and the next answer would move the robot two cycles' worth
// (or, relative, the sum would fall behind the output for good).
//
// ControllerHold keeps the output of the last answer and of the last one known to be applied.
// Each telegram's Delay says whether the previous answer was in time: the late cycles since then
// beyond the ones skipped (superseded, never answered) are that answer's. Pure C++.
#pragma once

#include <cstdint>

#include "robot/guidance.h"

namespace sg {

class ControllerHold {
 public:
  // A new RSI session: the controller holds a zero correction, as Guidance's output then is.
  void Reset(const Guidance::Output& initial);

  // Before answering telegram IPOC (ms) with the controller's late count DELAY, at a cycle of
  // CYCLE_MS: the output to restore when the previous answer was late, else null (the pointer
  // stays valid until the next call).
  const Guidance::Output* OnTelegram(uint64_t ipoc, uint64_t delay, uint64_t cycle_ms);
  // After answering telegram IPOC (DELAY as above) with OUT.
  void Answered(uint64_t ipoc, uint64_t delay, const Guidance::Output& out);

 private:
  bool have_last_ = false;
  uint64_t last_ipoc_ = 0, last_delay_ = 0;
  Guidance::Output last_, held_;
};

}  // namespace sg
