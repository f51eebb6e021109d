// sg-run's command line: the options, their parsing and the --help text. Pure C++ (no
// GStreamer), so each option's parsing is unit-tested (tests/cell/test_sg_run_options.cpp).
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

namespace sg {

struct RunOptions {
  double duration_s = 0;
  double eos_timeout_s = 10;
  bool print = false, list_vars = false, realtime_clock = false, quiet = false, verbose = false;
  bool fake_rig = false;
  std::string rig_truth;
  std::string rig_trajectory = "figure8";
  std::vector<std::pair<double, double>> rig_hidden;
  std::string preview_path;
  double preview_interval_s = 1;
  int preview_width = 1280;
  std::string stats_path;
  std::string latency_path;
  std::string file;
  std::map<std::string, std::string> vars;
};

// The --help text (it names --fake-rig and the rig options only where Aravis is built in).
const char* RunUsage();

// Parses argv into *o. 0: run; 1: --help was given (print RunUsage(), exit 0); 2: bad usage,
// *error says why in one line (without the "sg-run: " prefix).
int ParseRunOptions(int argc, const char* const* argv, RunOptions* o, std::string* error);

}  // namespace sg
