#include "robot/controller_hold.h"

namespace sg {

void ControllerHold::Reset(const Guidance::Output& initial) {
  have_last_ = false;
  held_ = last_ = initial;
}

const Guidance::Output* ControllerHold::OnTelegram(uint64_t ipoc, uint64_t delay,
                                                   uint64_t cycle_ms) {
  if (!have_last_ || ipoc <= last_ipoc_ || cycle_ms == 0) return nullptr;
  // Cycles after the last answered one that were never answered (superseded): late by
  // themselves. Any late cycle beyond those was the last answer's.
  const uint64_t cycles = (ipoc - last_ipoc_ + cycle_ms / 2) / cycle_ms;
  const uint64_t skipped = cycles > 0 ? cycles - 1 : 0;
  const bool last_late = delay > last_delay_ && delay - last_delay_ > skipped;
  if (!last_late) {
    held_ = last_;
    return nullptr;
  }
  return &held_;
}

void ControllerHold::Answered(uint64_t ipoc, uint64_t delay, const Guidance::Output& out) {
  have_last_ = true;
  last_ipoc_ = ipoc;
  last_delay_ = delay;
  last_ = out;
}

}  // namespace sg
