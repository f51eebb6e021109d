// sg-run: runs a pipelines/*.pipeline file (a gst-launch description with ${NAME} variables) the
// way a cell needs it: Ctrl-C ends with EOS (recordings finalised, CSVs flushed), one status line
// a second, a clear message and a non-zero exit on any element error, and a recording branch that
// may fail (disk full) without stopping tracking or the robot answers. The parts are in this
// folder (pipeline_file, run_options, status_board, probes, branch, preview_branch,
// in_process_rig); this file is the main loop that ties them to the bus.
#include <glib-unix.h>
#include <gst/gst.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "branch.h"
#include "gst_walk.h"
#include "pipeline_file.h"
#include "preview_branch.h"
#include "probes.h"
#include "run_options.h"
#include "status_board.h"
#ifdef SG_HAVE_ARAVIS
#include "in_process_rig.h"
#endif

namespace {

struct Run {
  sg::RunOptions opt;
  GstElement* pipeline = nullptr;
  GMainLoop* loop = nullptr;
  int exit_code = 0;
  bool eos_sent = false;
  bool finished = false;
  bool playing = false;
  gint64 start_us = 0, last_status_us = 0;
  guint eos_timer = 0;

  sg::StatusBoard board;  // the counters, the elements' latest messages, the status line
  sg::LatencyRecorder latency;
  sg::EosWatch eos_watch;
  sg::DetachableBranch recording{"rec"};
  sg::DetachableBranch preview{sg::kPreviewPrefix};
  sg::PreviewBranch snapshots;
  std::vector<std::string> failed_cameras;  // camera sources that failed during the run
#ifdef SG_HAVE_ARAVIS
  sg::InProcessRig rig;
#endif
};

double Elapsed(Run* r) { return (g_get_monotonic_time() - r->start_us) / 1e6; }

// The status line (StatusBoard) with the recording queues' current level.
std::string StatusLine(Run* r, double dt, std::map<std::string, std::string>* stats) {
  return r->board.Line(Elapsed(r), dt, r->recording.Status(), stats);
}

void Quit(Run* r, int code) {
  if (r->finished) return;
  r->finished = true;
  r->exit_code = code;
  g_main_loop_quit(r->loop);
}

gboolean OnEosTimeout(gpointer data) {
  auto* r = static_cast<Run*>(data);
  std::fprintf(stderr,
               "sg-run: EOS did not arrive within %.0f s (a source that does not stop, or a "
               "blocked branch); stopping anyway: recordings may be incomplete\n",
               r->opt.eos_timeout_s);
  const std::string waiting = r->eos_watch.Waiting();
  if (!waiting.empty())
    std::fprintf(stderr, "sg-run:   still waiting for EOS: %s\n", waiting.c_str());
  r->eos_timer = 0;
  Quit(r, 3);
  return G_SOURCE_REMOVE;
}

void SendEos(Run* r, const char* why) {
  if (r->eos_sent) return;
  r->eos_sent = true;
  std::fprintf(stderr, "sg-run: %s: sending EOS (Ctrl-C again to abort)\n", why);
  gst_element_send_event(r->pipeline, gst_event_new_eos());
  r->eos_timer = g_timeout_add(static_cast<guint>(r->opt.eos_timeout_s * 1000), OnEosTimeout, r);
}

gboolean OnSignal(gpointer data) {
  auto* r = static_cast<Run*>(data);
  if (r->eos_sent) {
    std::fprintf(stderr, "sg-run: aborted; recordings may be unreadable\n");
    Quit(r, 130);
  } else {
    SendEos(r, "interrupted");
  }
  return G_SOURCE_CONTINUE;
}

gboolean OnTick(gpointer data) {
  auto* r = static_cast<Run*>(data);
  const gint64 now = g_get_monotonic_time();
  const double dt = (now - r->last_status_us) / 1e6;
  r->last_status_us = now;
  const std::string line = StatusLine(r, dt, nullptr);
  // A stereopreview in the pipeline (the --preview branch too) shows the status line.
  for (GstElement* e : sg::AllElements(GST_BIN(r->pipeline))) {
    if (sg::FactoryName(e) == "stereopreview") g_object_set(e, "status", line.c_str(), nullptr);
    gst_object_unref(e);
  }
  if (!r->opt.quiet) {
    std::printf("%s\n", line.c_str());
    std::fflush(stdout);
  }
  // A camera that stops while the others go on: say so once (tracking halts and rsisink holds
  // the robot by itself; this names the cause).
  for (const std::string& m : r->board.WatchCameras(now, r->eos_sent))
    std::fprintf(stderr, "sg-run: %s\n", m.c_str());
  if (r->opt.duration_s > 0 && Elapsed(r) >= r->opt.duration_s) SendEos(r, "duration reached");
  return G_SOURCE_CONTINUE;
}

// The failing element's streaming thread: cut the branch off before the error flows upstream.
GstBusSyncReply SyncHandler(GstBus*, GstMessage* m, gpointer data) {
  auto* r = static_cast<Run*>(data);
  if (!r->recording.OnSyncMessage(m)) r->preview.OnSyncMessage(m);
  return GST_BUS_PASS;
}

bool IsCamera(GstObject* o) { return GST_IS_ELEMENT(o) && sg::IsCameraSource(GST_ELEMENT(o)); }

std::string Hint(GstMessage* m, const GError* e) {
  if (IsCamera(GST_MESSAGE_SRC(m)))
    return "check camera-name (for the virtual cell: is fake-rig running, and does this run in "
           "its client namespace, `ip netns exec sgcell-client ...`?)";
  if (e && e->domain == GST_RESOURCE_ERROR && e->code == GST_RESOURCE_ERROR_NO_SPACE_LEFT)
    return "the disk is full";
  return "";
}

void PrintError(GstMessage* m, const char* prefix) {
  GError* err = nullptr;
  gchar* dbg = nullptr;
  gst_message_parse_error(m, &err, &dbg);
  gchar* path = gst_object_get_path_string(GST_MESSAGE_SRC(m));
  std::fprintf(stderr, "sg-run: %s %s: %s\n", prefix, path, err ? err->message : "?");
  if (dbg && *dbg) std::fprintf(stderr, "sg-run:   details: %s\n", dbg);
  const std::string hint = Hint(m, err);
  if (!hint.empty()) std::fprintf(stderr, "sg-run:   hint: %s\n", hint.c_str());
  g_free(path);
  g_free(dbg);
  if (err) g_error_free(err);
}

gboolean OnBus(GstBus*, GstMessage* m, gpointer data) {
  auto* r = static_cast<Run*>(data);
  switch (GST_MESSAGE_TYPE(m)) {
    case GST_MESSAGE_ERROR:
      if (r->recording.Contains(GST_MESSAGE_SRC(m))) {
        PrintError(m, "recording stopped, tracking goes on: error from");
        r->recording.Remove(GST_BIN(r->pipeline));
        break;
      }
      if (r->preview.Contains(GST_MESSAGE_SRC(m))) {
        PrintError(m, "preview stopped, tracking goes on: error from");
        r->preview.Remove(GST_BIN(r->pipeline));
        break;
      }
      if (r->playing && IsCamera(GST_MESSAGE_SRC(m))) {
        // A camera lost during the run: its branch ends (basesrc sends EOS downstream), the
        // tracker sees one view, rsisink halts the robot smoothly and holds it while answering
        // every telegram. Stopping the pipeline instead would stop RSI (RSITimeout).
        GError* err = nullptr;
        gst_message_parse_error(m, &err, nullptr);
        std::fprintf(stderr,
                     "sg-run: camera %s failed during the run: %s\n"
                     "sg-run:   tracking halts and the robot holds (rsisink keeps answering); "
                     "check the camera, its cable and network, then restart (Ctrl-C ends)\n",
                     GST_OBJECT_NAME(GST_MESSAGE_SRC(m)), err ? err->message : "?");
        if (err) g_error_free(err);
        r->failed_cameras.push_back(GST_OBJECT_NAME(GST_MESSAGE_SRC(m)));
        break;
      }
      PrintError(m, "error from");
      Quit(r, 1);
      break;
    case GST_MESSAGE_WARNING: {
      GError* err = nullptr;
      gchar* dbg = nullptr;
      gst_message_parse_warning(m, &err, &dbg);
      gchar* path = gst_object_get_path_string(GST_MESSAGE_SRC(m));
      std::fprintf(stderr, "sg-run: warning from %s: %s\n", path, err ? err->message : "?");
      if (r->opt.verbose && dbg) std::fprintf(stderr, "sg-run:   details: %s\n", dbg);
      // gigecamsrc says a camera went silent with a warning (its stream goes on, and resumes
      // with the camera): the run's status is still that of a failed camera.
      const std::string name = GST_OBJECT_NAME(GST_MESSAGE_SRC(m));
      if (r->playing && IsCamera(GST_MESSAGE_SRC(m)) &&
          g_error_matches(err, GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_READ) &&
          std::find(r->failed_cameras.begin(), r->failed_cameras.end(), name) ==
              r->failed_cameras.end()) {
        std::fprintf(stderr,
                     "sg-run:   tracking halts and the robot holds (rsisink keeps answering) "
                     "until camera %s sends again\n",
                     name.c_str());
        r->failed_cameras.push_back(name);
      }
      g_free(path);
      g_free(dbg);
      if (err) g_error_free(err);
      break;
    }
    case GST_MESSAGE_EOS:
      Quit(r, !r->failed_cameras.empty() ? 5 : r->recording.failed() ? 4 : 0);
      break;
    case GST_MESSAGE_ELEMENT: {
      const GstStructure* s = gst_message_get_structure(m);
      if (!s) break;
      if (r->opt.verbose) {
        gchar* str = gst_structure_to_string(s);
        std::fprintf(stderr, "sg-run: message from %s: %s\n", GST_OBJECT_NAME(GST_MESSAGE_SRC(m)),
                     str);
        g_free(str);
      }
      r->board.TakeMessage(GST_OBJECT_NAME(GST_MESSAGE_SRC(m)), s);
      break;
    }
    case GST_MESSAGE_STATE_CHANGED:
      if (GST_MESSAGE_SRC(m) == GST_OBJECT(r->pipeline)) {
        GstState news;
        gst_message_parse_state_changed(m, nullptr, &news, nullptr);
        if (news == GST_STATE_PLAYING) r->playing = true;
        if (news == GST_STATE_PLAYING &&
            r->opt.realtime_clock)  // the base time is chosen on the way to PLAYING
          std::printf("sg-run: realtime clock, base-time %llu ns\n",
                      static_cast<unsigned long long>(gst_element_get_base_time(r->pipeline)));
      }
      break;
    default:
      break;
  }
  return G_SOURCE_CONTINUE;
}

void WriteLatency(Run* r) {
  std::string error;
  if (!r->opt.latency_path.empty() && !r->latency.Write(r->opt.latency_path, &error))
    std::fprintf(stderr, "sg-run: %s\n", error.c_str());
}

void WriteStats(Run* r) {
  if (r->opt.stats_path.empty()) return;
  std::map<std::string, std::string> stats;
  StatusLine(r, -1, &stats);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3f", Elapsed(r));
  stats["seconds"] = buf;
  stats["exit_code"] = std::to_string(r->exit_code);
  // PTS + base time = the pipeline clock (CLOCK_MONOTONIC, or CLOCK_REALTIME with
  // --realtime-clock) at that instant.
  stats["base_time_ns"] = std::to_string(gst_element_get_base_time(r->pipeline));
  stats["clock"] = r->opt.realtime_clock ? "realtime" : "monotonic";
  {
    // Every field of each element's latest message ("rsisink-stats.late-host=0"): all counters.
    r->board.ForEachMessage([&stats](const GstStructure* m) {
      for (int i = 0; i < gst_structure_n_fields(m); ++i) {
        const gchar* field = gst_structure_nth_field_name(m, i);
        gchar* value = gst_value_serialize(gst_structure_get_value(m, field));
        if (value) stats[std::string(gst_structure_get_name(m)) + "." + field] = value;
        g_free(value);
      }
    });
  }
  if (FILE* f = std::fopen(r->opt.stats_path.c_str(), "w")) {
    for (auto& kv : stats) std::fprintf(f, "%s=%s\n", kv.first.c_str(), kv.second.c_str());
    std::fclose(f);
  } else {
    std::fprintf(stderr, "sg-run: cannot write --stats file '%s'\n", r->opt.stats_path.c_str());
  }
}

}  // namespace

int main(int argc, char** argv) {
  Run r;
  {
    std::string error;
    const int rc = sg::ParseRunOptions(argc, argv, &r.opt, &error);
    if (rc == 1) {
      std::fputs(sg::RunUsage(), stdout);
      return 0;
    }
    if (rc) {
      std::fprintf(stderr, "sg-run: %s\n", error.c_str());
      return rc;
    }
  }

  std::string desc;
  try {
    sg::PipelineTemplate t = sg::LoadPipelineTemplate(r.opt.file);
    if (r.opt.list_vars) {
      for (auto& v : t.variables)
        std::printf("%s%s%s\n", v.name.c_str(), v.has_default ? "=" : " (required)",
                    v.has_default ? v.default_value.c_str() : "");
      return 0;
    }
    desc = sg::Substitute(t, r.opt.vars);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sg-run: %s\n", e.what());
    return 2;
  }
  if (r.opt.print) {
    std::fputs(desc.c_str(), stdout);
    return 0;
  }

  gst_init(nullptr, nullptr);
#ifdef SG_HAVE_ARAVIS
  if (r.opt.fake_rig) sg::InProcessRig::EnableFakeInterface();
#endif
  GError* err = nullptr;
  GstElement* top = gst_parse_launch_full(desc.c_str(), nullptr, GST_PARSE_FLAG_FATAL_ERRORS, &err);
  if (!top) {
    std::fprintf(stderr, "sg-run: %s: invalid pipeline: %s\n", r.opt.file.c_str(),
                 err ? err->message : "?");
    if (err) g_error_free(err);
    return 2;
  }
  if (!GST_IS_PIPELINE(top)) {  // a single element
    r.pipeline = gst_pipeline_new(nullptr);
    gst_bin_add(GST_BIN(r.pipeline), top);
  } else {
    r.pipeline = top;
  }
  if (r.opt.realtime_clock) {
    GstClock* clock = GST_CLOCK(
        g_object_new(GST_TYPE_SYSTEM_CLOCK, "clock-type", GST_CLOCK_TYPE_REALTIME, nullptr));
    gst_pipeline_use_clock(GST_PIPELINE(r.pipeline), clock);
    gst_object_unref(clock);
  }
  GstBin* bin = GST_BIN(r.pipeline);
  sg::InstallCounters(bin, &r.board);
  r.recording.Attach(bin, &r.board.rec_in, &r.board.rec_out);
  if (!r.opt.latency_path.empty()) r.latency.Install(bin);
  if (!r.opt.preview_path.empty()) {
    std::string error;
    if (!r.snapshots.Add(bin, {r.opt.preview_path, r.opt.preview_interval_s, r.opt.preview_width},
                         &error)) {
      std::fprintf(stderr, "sg-run: %s\n", error.c_str());
      gst_object_unref(r.pipeline);
      return 2;
    }
    r.preview.Attach(bin);
  }

  r.loop = g_main_loop_new(nullptr, FALSE);
  GstBus* bus = gst_element_get_bus(r.pipeline);
  gst_bus_set_sync_handler(bus, SyncHandler, &r, nullptr);
  gst_bus_add_watch(bus, OnBus, &r);
  g_unix_signal_add(SIGINT, OnSignal, &r);
  g_unix_signal_add(SIGTERM, OnSignal, &r);

  r.start_us = r.last_status_us = g_get_monotonic_time();
  // READY first: bins build their insides on the way (poselinksink's picture path), and the EOS
  // watch sees every sink.
  if (gst_element_set_state(r.pipeline, GST_STATE_READY) != GST_STATE_CHANGE_FAILURE)
    r.eos_watch.Install(bin);
  if (gst_element_set_state(r.pipeline, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE) {
    // The element posted why on the bus.
    bool printed = false;
    while (GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR)) {
      PrintError(m, "error from");
      printed = true;
      gst_message_unref(m);
    }
    if (!printed) std::fprintf(stderr, "sg-run: the pipeline failed to start\n");
    gst_element_set_state(r.pipeline, GST_STATE_NULL);
    return 1;
  }
#ifdef SG_HAVE_ARAVIS
  if (r.opt.fake_rig) {
    sg::RigSceneOptions so;
    so.truth_path = r.opt.rig_truth;
    so.trajectory = r.opt.rig_trajectory;
    so.hidden = r.opt.rig_hidden;
    std::string error;
    if (!r.rig.Attach(bin, so, &error)) {
      std::fprintf(stderr, "sg-run: --fake-rig: %s\n", error.c_str());
      gst_element_set_state(r.pipeline, GST_STATE_NULL);
      return 2;
    }
    std::fprintf(stderr,
                 "sg-run: --fake-rig: in-process Aravis Fake interface (no network namespaces); "
                 "drawing into %d camera(s)\n",
                 r.rig.cameras());
  }
#endif
  g_timeout_add(1000, OnTick, &r);
  g_main_loop_run(r.loop);

  const std::string last = StatusLine(&r, -1, nullptr);
  std::printf("sg-run: end (averages) %s\n", last.c_str());
  WriteStats(&r);
  WriteLatency(&r);
  gst_element_set_state(r.pipeline, GST_STATE_NULL);
  if (r.exit_code == 4) std::fprintf(stderr, "sg-run: finished, but the recording failed\n");
  gst_object_unref(bus);
  gst_object_unref(r.pipeline);
  g_main_loop_unref(r.loop);
  return r.exit_code;
}
