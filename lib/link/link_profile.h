// The WAN emulation profiles of the remote link (tests, the remote demo): what GStreamer's
// `netsim` element is set to on the sending side. netsim delays in whole milliseconds, drops and
// duplicates; with a delay spread, packets overtake each other (reordering).
//
//   profile  one-way delay            loss    duplicates  reordering
//   off      none (no netsim)
//   lan      none added: the host's own (~0.05 ms between network namespaces; netsim cannot
//            add 0.2 ms, its delay is whole milliseconds)
//   metro    5 +- 1 ms (uniform)      0.1 %   -           rare
//   wan      25 +- 8 ms (uniform)     1 %     0.5 %       yes
#pragma once

#include <string>

namespace sg {

struct LinkProfile {
  std::string name;
  bool emulated = false;  // false: no netsim in the link
  int min_delay_ms = 0;   // netsim min-delay
  int max_delay_ms = 0;   // netsim max-delay
  double drop = 0;        // netsim drop-probability
  double duplicate = 0;   // netsim duplicate-probability
  double mean_delay_ms() const { return 0.5 * (min_delay_ms + max_delay_ms); }
};

// The profile called NAME (off, lan, metro, wan). Throws sg::Error (configuration) for another
// name, listing the known ones.
LinkProfile LinkProfileByName(const std::string& name);

// "off, lan, metro, wan": for blurbs and messages.
const char* LinkProfileNames();

}  // namespace sg
