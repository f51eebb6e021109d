// cell-report: the virtual cell demo's summary table and plot from one run's files.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "cell_report.h"

static const char* kUsage =
    "Usage: cell-report --truth FILE [--poses FILE] [--robot FILE] [--stats FILE]\n"
    "                   [--registration FILE] [--latency FILE] [--cycle-log FILE] [--png FILE]\n"
    "                   [--also-lag MS]\n"
    "       cell-report --latency FILE\n"
    "\n"
    "Prints the virtual cell's summary: the robot's following error (krc4-sim's actual pose\n"
    "against the hand, through the registration, each segment's constant offset removed) at\n"
    "zero lag and at the best-fit lag, the cycles in which a limit acted, RSI answers and\n"
    "answer times, the pose error against the fake rig's ground truth (matched by exposure with\n"
    "--latency, else by arrival), tracked %, and the behaviour around hidden-marker windows.\n"
    "--png also draws the paths at true scale, the error over time and the answer-time\n"
    "histogram (matplotlib, Debian's /usr/bin/python3 or $SG_PLOT_PYTHON).\n"
    "  --truth FILE         fake-rig --truth (ground truth with mono_ns)\n"
    "  --poses FILE         posesink log of stereotriangulate's poses\n"
    "  --robot FILE         krc4-sim --csv\n"
    "  --stats FILE         sg-run --stats (frames, pairs, base_time_ns)\n"
    "  --registration FILE  left camera -> base (default data/virtual-cell/registration.yml)\n"
    "  --png FILE           write the plot (its data goes to FILE's name + -series/)\n"
    "  --latency FILE       sg-run --latency: matches each pose to the truth of its exposure;\n"
    "                       with --truth and --stats each camera's frame arrival after\n"
    "                       exposure (aravissrc's PTS; p50, p99); alone (or with --truth)\n"
    "                       also prints exposure -> frames at\n"
    "                       arucostereo -> filtered state -> first RSI answer (median, p99, max)\n"
    "  --also-lag MS        the following error at this lag too (0-400 ms; the remote demo:\n"
    "                       the link's one-way delay)\n"
    "  --cycle-log FILE     rsisink cycle-log (ipoc,mono_ns,state,limits,...): the cycles in\n"
    "                       which a limit acted\n"
    "Exit status: 0 ok, 1 a file is missing or malformed, 2 bad usage.\n";

int main(int argc, char** argv) {
  sg::CellRunFiles f;
  f.registration = "data/virtual-cell/registration.yml";
  std::string png, latency;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "cell-report: %s needs a value (see --help)\n", a.c_str());
      return 2;
    }
    const std::string v = argv[++i];
    if (a == "--truth")
      f.truth = v;
    else if (a == "--poses")
      f.poses = v;
    else if (a == "--robot")
      f.robot = v;
    else if (a == "--stats")
      f.stats = v;
    else if (a == "--registration")
      f.registration = v;
    else if (a == "--png")
      png = v;
    else if (a == "--latency")
      latency = f.latency = v;
    else if (a == "--cycle-log")
      f.cycle_log = v;
    else if (a == "--also-lag") {
      char* end = nullptr;
      f.also_lag_ms = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end || f.also_lag_ms < 0 || f.also_lag_ms > 400) {
        std::fprintf(stderr, "cell-report: --also-lag %s: a lag of 0 to 400 ms\n", v.c_str());
        return 2;
      }
    } else {
      std::fprintf(stderr, "cell-report: unknown option %s (see --help)\n", a.c_str());
      return 2;
    }
  }
  if (f.truth.empty() && latency.empty()) {
    std::fprintf(stderr, "cell-report: --truth is required (see --help)\n");
    return 2;
  }
  try {
    if (!f.truth.empty()) {
      const sg::CellReport r = sg::AnalyseCellRun(f);
      std::fputs(sg::FormatCellReport(r).c_str(), stdout);
      std::string error;
      if (!png.empty() && !sg::PlotCellReport(r, png, &error)) {
        std::fprintf(stderr, "cell-report: cannot draw %s: %s\n", png.c_str(), error.c_str());
        return 1;
      }
    }
    if (!latency.empty())
      std::fputs(sg::FormatLatencyReport(sg::AnalyseLatency(latency)).c_str(), stdout);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cell-report: %s\n", e.what());
    return 1;
  }
  return 0;
}
