#include "link/link_profile.h"

#include "core/error.h"

namespace sg {

const char* LinkProfileNames() { return "off, lan, metro, wan"; }

LinkProfile LinkProfileByName(const std::string& name) {
  LinkProfile p;
  p.name = name;
  if (name == "off") return p;
  p.emulated = true;
  if (name == "lan") return p;
  if (name == "metro") {
    p.min_delay_ms = 4;
    p.max_delay_ms = 6;
    p.drop = 0.001;
    return p;
  }
  if (name == "wan") {
    p.min_delay_ms = 17;
    p.max_delay_ms = 33;
    p.drop = 0.01;
    p.duplicate = 0.005;
    return p;
  }
  throw Error(ErrorCategory::kConfiguration,
              "unknown link profile '" + name + "' (known: " + LinkProfileNames() + ")");
}

}  // namespace sg
