#include "run_options.h"

#include <cmath>
#include <cstdlib>
#include <exception>

#include "pipeline_file.h"

namespace sg {

static const char* const kUsage =
    "Usage: sg-run [OPTION]... PIPELINE-FILE [NAME=VALUE]...\n"
    "\n"
    "Runs a pipeline file (pipelines/*.pipeline: a gst-launch-1.0 description; whole lines\n"
    "starting with # are comments) after substituting its ${NAME} placeholders with the\n"
    "NAME=VALUE arguments (${NAME:-default} has a default). A variable without value or default,\n"
    "or a given variable the file does not use, is an error.\n"
    "\n"
    "Ctrl-C (SIGINT) or SIGTERM sends EOS: sources stop, recordings are finalised and CSV files\n"
    "flushed before sg-run exits. A second Ctrl-C aborts at once (recordings may be unreadable).\n"
    "\n"
    "Once a second a status line is printed from what flows through the pipeline and the\n"
    "elements' messages; fields appear only when their element is in the pipeline:\n"
    "  cam      frames/s into arucostereo per camera (sink_left, sink_right) or, without\n"
    "           arucostereo, out of each source\n"
    "  pairs    stereo pairs/s out of arucostereo, and their total\n"
    "  tracked  valid poses out of stereotriangulate, % of its pairs (total)\n"
    "  poses    filtered states/s out of posefilter\n"
    "  robot    rsisink's state, RSI telegrams answered / late, answer time p99.9 (from its\n"
    "           element messages)\n"
    "  rec      frames into the recording queues (elements named rec*), and frames the leaky\n"
    "           queues dropped so tracking never waits for the disk\n"
    "\n"
    "The recording branch is every element whose name starts with 'rec'. An error there (disk\n"
    "full) stops only that branch with a clear message; tracking and the robot answers go on,\n"
    "and sg-run exits with status 4 at the end.\n"
    "\n"
    "Options:\n"
    "  --duration S        send EOS after S seconds (default: run until EOS or Ctrl-C)\n"
    "  --eos-timeout S     after EOS was sent, give up waiting after S seconds (default 10)\n"
    "  --print             print the substituted description and exit\n"
    "  --vars              list the file's variables and defaults and exit\n"
    "  --stats FILE        write the final figures as NAME=VALUE lines to FILE\n"
    "  --preview FILE.png  write a snapshot of what the tracker sees every --preview-interval\n"
    "                      seconds: both views side by side, scaled, marker outlines and ids,\n"
    "                      the search region, the pose axes and the status (needs arucostereo;\n"
    "                      a stereopreview branch behind leaky queues: it never slows\n"
    "                      tracking)\n"
    "  --preview-interval S  running time between snapshots (default 1)\n"
    "  --preview-width PX  width of the snapshot, both views (default 1280)\n"
    "  --latency FILE      write timing events as CSV (CLOCK_REALTIME ns, the fake rig's frame\n"
    "                      stamp clock): frame,CAMERA,PTS,EXPOSURE,ARRIVAL (stamped frames at\n"
    "                      arucostereo's sink pads), state,PTS,PUSHED (posefilter's output)\n"
    "                      and answer,PTS,ANSWERED (the first pose-at answer after each new\n"
    "                      state: the first RSI answer that uses that pair)\n"
    "  --realtime-clock    run the pipeline on CLOCK_REALTIME and print its base time, so\n"
    "                      PTS + base time compares with the fake rig's ground truth\n"
#ifdef SG_HAVE_ARAVIS
    "  --fake-rig          in-process fallback for the fake GigE rig (no network namespaces,\n"
    "                      no root): enables Aravis's Fake interface (aravissrc\n"
    "                      camera-name=Fake_1) and draws the rig's scene into each aravissrc\n"
    "                      (an element named *right* is the right camera, others the left)\n"
    "  --rig-truth FILE    with --fake-rig: the ground-truth CSV\n"
    "  --rig-trajectory SPEC  with --fake-rig: the marker's motion (default figure8)\n"
    "  --rig-hide START:S  with --fake-rig: hide the marker from START for S seconds\n"
#endif
    "  -q, --quiet         no status lines (errors and the summary only)\n"
    "  -v, --verbose       also print every element message and warning\n"
    "  -h, --help          this help\n"
    "\n"
    "Exit status: 0 the pipeline reached EOS (end of input, --duration or Ctrl-C); 1 an element\n"
    "error (camera missing, calibration wrong, port busy, ...); 2 bad usage, pipeline file or\n"
    "variables; 3 EOS did not arrive within --eos-timeout; 4 EOS reached but the recording\n"
    "branch failed; 5 EOS reached but a camera failed during the run; 130 aborted by a\n"
    "second Ctrl-C.\n"
    "\n"
    "A camera (gigecamsrc, aravissrc) that fails after the pipeline started does not stop it:\n"
    "tracking halts, rsisink brings the robot to a smooth halt and keeps answering (holding)\n"
    "until Ctrl-C, and sg-run says which camera failed (status 5). Stopping instead would stop\n"
    "RSI on the controller (RSITimeout).\n"
    "\n"
    "Example (virtual cell; fake-rig runs the cameras):\n"
    "  fake-rig -- sg-run --duration 20 pipelines/virtual-cell.pipeline OUT=/tmp/vc\n";

const char* RunUsage() { return kUsage; }

static bool ParseSeconds(const char* s, double* out) {
  char* end;
  *out = std::strtod(s, &end);
  return end != s && *end == '\0' && std::isfinite(*out) && *out >= 0;
}

int ParseRunOptions(int argc, const char* const* argv, RunOptions* o, std::string* error) {
  int i = 1;
  auto need = [&](const char* opt) -> const char* {
    if (i + 1 >= argc) {
      *error = std::string(opt) + " needs a value (see --help)";
      return nullptr;
    }
    return argv[++i];
  };
  for (; i < argc; ++i) {
    std::string a = argv[i];
    if (a.empty() || a[0] != '-' || a == "-") break;
    if (a == "--") {
      ++i;
      break;
    }
    if (a == "-h" || a == "--help") {
      return 1;
    } else if (a == "--duration" || a == "--eos-timeout") {
      const char* v = need(a.c_str());
      double d;
      if (!v || !ParseSeconds(v, &d) || (a == "--eos-timeout" && d <= 0)) {
        if (v) *error = "invalid " + a + " '" + v + "' (seconds)";
        return 2;
      }
      (a == "--duration" ? o->duration_s : o->eos_timeout_s) = d;
    } else if (a == "--stats" || a == "--latency" || a == "--rig-truth" || a == "--preview" ||
               a == "--rig-trajectory") {
      const char* v = need(a.c_str());
      if (!v) return 2;
      (a == "--stats"       ? o->stats_path
       : a == "--latency"   ? o->latency_path
       : a == "--rig-truth" ? o->rig_truth
       : a == "--preview"   ? o->preview_path
                            : o->rig_trajectory) = v;
    } else if (a == "--preview-interval" || a == "--preview-width") {
      const char* v = need(a.c_str());
      double d;
      if (!v || !ParseSeconds(v, &d) || d <= 0 ||
          (a == "--preview-width" && (d < 64 || d > 8192))) {
        if (v) *error = "invalid " + a + " '" + v + "'";
        return 2;
      }
      if (a == "--preview-interval")
        o->preview_interval_s = d;
      else
        o->preview_width = int(d);
    } else if (a == "--rig-hide") {
      const char* v = need(a.c_str());
      if (!v) return 2;
      const std::string sv = v;
      const size_t colon = sv.find(':');
      double st, len;
      if (colon == std::string::npos || !ParseSeconds(sv.substr(0, colon).c_str(), &st) ||
          !ParseSeconds(sv.substr(colon + 1).c_str(), &len) || len <= 0) {
        *error = "invalid --rig-hide '" + sv + "' (START:SECONDS)";
        return 2;
      }
      o->rig_hidden.push_back({st, st + len});
    } else if (a == "--print") {
      o->print = true;
    } else if (a == "--vars") {
      o->list_vars = true;
    } else if (a == "--realtime-clock") {
      o->realtime_clock = true;
#ifdef SG_HAVE_ARAVIS
    } else if (a == "--fake-rig") {
      o->fake_rig = true;
#endif
    } else if (a == "-q" || a == "--quiet") {
      o->quiet = true;
    } else if (a == "-v" || a == "--verbose") {
      o->verbose = true;
    } else {
      *error = "unknown option '" + a + "' (see --help)";
      return 2;
    }
  }
  if (i >= argc) {
    *error = "no pipeline file given (see --help)";
    return 2;
  }
  o->file = argv[i++];
  for (; i < argc; ++i) {
    try {
      auto kv = ParseAssignment(argv[i]);
      if (o->vars.count(kv.first)) {
        *error = "variable " + kv.first + " given twice";
        return 2;
      }
      o->vars.insert(kv);
    } catch (const std::exception& e) {
      *error = e.what();
      return 2;
    }
  }
  return 0;
}

}  // namespace sg
