// sg-run's GStreamer parts, in process: the status board's counters on the tracker's pads
// (probes.h), the --latency events, a detachable branch cut off and removed when it fails
// (branch.h: the recording fail-over) while the rest of the pipeline runs on, and the --preview
// snapshots (preview_branch.h) teed off the tracker without losing a pair.
// C++ and OpenCV headers before gstcheck.h (its macros clash with <ios>).
#include <opencv2/imgcodecs.hpp>

#include "vision/preview.h"
// clang-format off
#include <gst/check/gstcheck.h>
// clang-format on

#include <map>
#include <string>
#include <vector>

#include "branch.h"
#include "core/latency_log.h"
#include "gst_walk.h"
#include "preview_branch.h"
#include "probes.h"
#include "render/frame_stamp.h"
#include "sgtest.h"
#include "status_board.h"

namespace {

// The tracker on the virtual rig's two cameras, N pairs, non-live (every frame arrives).
std::string Tracker(int n) {
  const std::string calib = SgSourcePath("data/virtual-cell/calibration.yml");
  const std::string body = SgSourcePath("data/virtual-cell/body.yml");
  const std::string rig = " calibration=\"" + calib + "\" body=\"" + body +
                          "\" trajectory=figure8 num-buffers=" + std::to_string(n);
  return "virtualrigsrc name=left camera=left" + rig + " ! queue ! stereo.sink_left " +
         "virtualrigsrc name=right camera=right" + rig + " ! queue ! stereo.sink_right " +
         "arucostereo name=stereo calibration=\"" + calib + "\" ! stereotriangulate name=tri " +
         "calibration=\"" + calib + "\" body=\"" + body +
         "\" ! posefilter ! fakesink name=out sync=false";
}

GstElement* Parse(const std::string& desc) {
  GError* err = nullptr;
  GstElement* p = gst_parse_launch(desc.c_str(), &err);
  ck_assert_msg(p && !err, "parse: %s", err ? err->message : "?");
  return p;
}

// Runs PIPELINE to EOS (at most 60 s). Errors from BRANCH's elements are handled as sg-run
// does (blocked in the sync handler, removed from the main loop) and collected in *branch_errors;
// any other error fails the test.
void RunToEos(GstElement* pipeline, sg::DetachableBranch* branch = nullptr,
              std::vector<std::string>* branch_errors = nullptr) {
  GstBus* bus = gst_element_get_bus(pipeline);
  if (branch)
    gst_bus_set_sync_handler(
        bus,
        [](GstBus*, GstMessage* m, gpointer d) {
          static_cast<sg::DetachableBranch*>(d)->OnSyncMessage(m);
          return GST_BUS_PASS;
        },
        branch, nullptr);
  ck_assert_int_ne(gst_element_set_state(pipeline, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  bool eos = false;
  while (!eos) {
    GstMessage* m = gst_bus_timed_pop_filtered(
        bus, 60 * GST_SECOND, static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
    ck_assert_msg(m != nullptr, "no EOS within 60 s");
    if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_EOS) {
      eos = true;
    } else {
      GError* e = nullptr;
      gst_message_parse_error(m, &e, nullptr);
      const std::string text =
          std::string(GST_OBJECT_NAME(GST_MESSAGE_SRC(m))) + ": " + (e ? e->message : "?");
      if (e) g_error_free(e);
      ck_assert_msg(branch && branch->Contains(GST_MESSAGE_SRC(m)), "error %s", text.c_str());
      branch_errors->push_back(text);
      branch->Remove(GST_BIN(pipeline));
    }
    gst_message_unref(m);
  }
  gst_bus_set_sync_handler(bus, nullptr, nullptr, nullptr);
  gst_object_unref(bus);
  gst_element_set_state(pipeline, GST_STATE_NULL);
}

// Counts the buffers reaching element NAME's sink pad.
void CountAt(GstElement* pipeline, const char* name, sg::Counter* c) {
  GstElement* e = gst_bin_get_by_name(GST_BIN(pipeline), name);
  GstPad* pad = gst_element_get_static_pad(e, "sink");
  sg::CountBuffers(pad, c);
  gst_object_unref(pad);
  gst_object_unref(e);
}

}  // namespace

// The counters sit on arucostereo's camera inputs and output, stereotriangulate's poses (with
// the reasons of the invalid ones) and posefilter's states.
GST_START_TEST(test_tracker_counters) {
  GstElement* p = Parse(Tracker(8));
  sg::StatusBoard board;
  sg::InstallCounters(GST_BIN(p), &board);
  ck_assert(board.have_pairs && board.have_poses && board.have_states);
  ck_assert_uint_eq(board.cams.size(), 2);
  ck_assert_str_eq(board.cams[0]->label.c_str(), "left");
  ck_assert_str_eq(board.cams[1]->label.c_str(), "right");
  RunToEos(p);
  ck_assert_uint_eq(board.cams[0]->n, 8);
  ck_assert_uint_eq(board.cams[1]->n, 8);
  ck_assert_uint_eq(board.pairs.n, 8);
  ck_assert_uint_eq(board.poses_in.n, 8);
  // The figure-eight keeps the body in view: every pose valid, no reason counted.
  ck_assert_uint_eq(board.poses_valid.n, 8);
  uint64_t reasons = 0;
  for (const sg::Counter& c : board.invalid_reason) reasons += c.n;
  ck_assert_uint_eq(reasons, 0);
  ck_assert_uint_eq(board.states.n, 8);
  gst_object_unref(p);
}
GST_END_TEST

// Without a tracker each source is counted under its own name; no tracker parts are claimed.
GST_START_TEST(test_source_counters) {
  GstElement* p = Parse(
      "videotestsrc name=a num-buffers=7 ! fakesink  videotestsrc name=b num-buffers=3 ! "
      "fakesink");
  sg::StatusBoard board;
  sg::InstallCounters(GST_BIN(p), &board);
  ck_assert(!board.have_pairs && !board.have_poses && !board.have_states);
  RunToEos(p);
  std::map<std::string, uint64_t> n;
  for (auto& c : board.cams) n[c->label] = c->n;
  ck_assert_uint_eq(n.size(), 2);
  ck_assert_uint_eq(n["a"], 7);
  ck_assert_uint_eq(n["b"], 3);
  gst_object_unref(p);
}
GST_END_TEST

// --latency: one frame row per stamped camera frame (exposure from the stamp, arrival after
// it), one state row per posefilter output; written in lib/core/latency_log.h's format.
GST_START_TEST(test_latency_events) {
  GstElement* p = Parse(Tracker(6));
  sg::LatencyRecorder log;
  log.Install(GST_BIN(p));
  // Stamp each frame as the fake rig does: exposure = 1 ms before "now".
  for (const char* cam : {"left", "right"}) {
    GstElement* src = gst_bin_get_by_name(GST_BIN(p), cam);
    GstPad* pad = gst_element_get_static_pad(src, "src");
    gst_pad_add_probe(
        pad, GST_PAD_PROBE_TYPE_BUFFER,
        [](GstPad*, GstPadProbeInfo* info, gpointer) {
          GstBuffer* buf = gst_buffer_make_writable(GST_PAD_PROBE_INFO_BUFFER(info));
          GST_PAD_PROBE_INFO_DATA(info) = buf;
          sg::FrameStamp st;
          st.exposure_ns = uint64_t(g_get_real_time()) * 1000 - 1000000;
          uint8_t row[sg::kFrameStampPixels];
          sg::WriteFrameStamp(row, st);
          gst_buffer_fill(buf, 0, row, sizeof row);
          return GST_PAD_PROBE_OK;
        },
        nullptr, nullptr);
    gst_object_unref(pad);
    gst_object_unref(src);
  }
  RunToEos(p);
  const std::string path = SgTempDir() + "/latency.csv";
  std::string error;
  ck_assert_msg(log.Write(path, &error), "%s", error.c_str());
  int frames[2] = {0, 0}, states = 0;
  sg::ForEachLatencyRow(path, [&](const std::string& kind, const std::vector<long long>& v) {
    if (kind == "frame") {
      ck_assert(v[0] == 0 || v[0] == 1);
      ++frames[v[0]];
      ck_assert_msg(v[3] >= v[2] + 1000000, "arrival %lld before exposure %lld + 1 ms", v[3], v[2]);
    } else if (kind == "state") {
      ++states;
    }
  });
  ck_assert_int_eq(frames[0], 6);
  ck_assert_int_eq(frames[1], 6);
  ck_assert_int_eq(states, 6);
  ck_assert(!log.Write(SgTempDir() + "/no/such/dir/latency.csv", &error));
  ck_assert_msg(error.find("--latency") != std::string::npos, "%s", error.c_str());
  gst_object_unref(p);
}
GST_END_TEST

// A recording branch (rec*) whose sink fails at once (a full disk: /dev/full) is cut off and
// removed; the other branch of the tee receives every buffer and the pipeline ends with EOS.
// The EOS watch names the sinks that have not had their EOS: the branch that blocks a run's end.
GST_START_TEST(test_eos_watch_names_the_waiting_sink) {
  GError* err = nullptr;
  GstElement* p = gst_parse_launch(
      "fakesrc is-live=true ! fakesink name=first async=false "
      "fakesrc is-live=true ! fakesink name=second async=false",
      &err);
  ck_assert(p && !err);
  ck_assert_int_ne(gst_element_set_state(p, GST_STATE_READY), GST_STATE_CHANGE_FAILURE);
  sg::EosWatch watch;
  watch.Install(GST_BIN(p));
  const std::string both = watch.Waiting();
  ck_assert_msg(both.find("first") != std::string::npos && both.find("second") != std::string::npos,
                "%s", both.c_str());
  gst_element_set_state(p, GST_STATE_PLAYING);
  gst_element_get_state(p, nullptr, nullptr, 5 * GST_SECOND);
  GstElement* first = gst_bin_get_by_name(GST_BIN(p), "first");
  GstPad* pad = gst_element_get_static_pad(first, "sink");
  gst_pad_send_event(pad, gst_event_new_eos());
  gst_object_unref(pad);
  gst_object_unref(first);
  const std::string left = watch.Waiting();
  ck_assert_msg(left.find("first") == std::string::npos && left.find("second") != std::string::npos,
                "%s", left.c_str());
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(p);
}
GST_END_TEST;

GST_START_TEST(test_failed_branch_detached) {
  GstElement* p = Parse(
      "videotestsrc is-live=true num-buffers=60 ! video/x-raw,width=64,height=48,framerate=100/1 "
      "! tee name=t  t. ! queue ! fakesink name=keep  t. ! queue name=recq ! filesink "
      "name=recfile location=/dev/full buffer-mode=unbuffered");
  sg::DetachableBranch rec("rec");
  sg::Counter in, out, kept;
  rec.Attach(GST_BIN(p), &in, &out);
  CountAt(p, "keep", &kept);
  GstElement* keep = gst_bin_get_by_name(GST_BIN(p), "keep");
  ck_assert(!rec.Contains(GST_OBJECT(keep)));
  ck_assert(rec.Status().present && !rec.Status().failed);
  std::vector<std::string> errors;
  RunToEos(p, &rec, &errors);
  ck_assert_uint_eq(errors.size(), 1);
  ck_assert_msg(errors[0].rfind("recfile: ", 0) == 0, "%s", errors[0].c_str());
  ck_assert(rec.failed() && rec.Status().failed);
  ck_assert_uint_eq(kept.n, 60);
  ck_assert_uint_lt(out.n, 60);
  // Removed: no element of the branch is left in the pipeline.
  for (GstElement* e : sg::AllElements(GST_BIN(p))) {
    ck_assert_msg(!rec.Contains(GST_OBJECT(e)), "%s still there", GST_OBJECT_NAME(e));
    gst_object_unref(e);
  }
  gst_object_unref(keep);
  gst_object_unref(p);
}
GST_END_TEST

// --preview: a stereopreview branch behind tees renders one snapshot per interval of running
// time, written as a PNG of the requested width; the tracker still receives every pair.
GST_START_TEST(test_preview_snapshots) {
  GstElement* p = Parse(Tracker(30));  // 0.58 s at 50 fps: snapshots at 0, 0.2 and 0.4 s
  sg::Counter poses;
  CountAt(p, "out", &poses);
  const std::string dir = SgTempDir();
  sg::PreviewBranch pv;
  std::string error;
  ck_assert_msg(pv.Add(GST_BIN(p), {dir + "/p.png", 0.2, 640}, &error), "%s", error.c_str());
  sg::DetachableBranch branch(sg::kPreviewPrefix);
  branch.Attach(GST_BIN(p));
  std::vector<std::string> errors;
  RunToEos(p, &branch, &errors);
  ck_assert_msg(errors.empty(), "%s", errors.empty() ? "" : errors[0].c_str());
  ck_assert_uint_eq(poses.n, 30);
  // Leaky queues may drop preview input on a busy machine, never more than a snapshot's worth.
  ck_assert_msg(pv.written() >= 2 && pv.written() <= 3, "%llu snapshots",
                static_cast<unsigned long long>(pv.written()));
  const cv::Mat png = cv::imread(dir + "/p.png", cv::IMREAD_UNCHANGED);
  ck_assert_msg(!png.empty(), "no PNG at %s/p.png", dir.c_str());
  int w, h;
  sg::PreviewSize(1920, 1200, 640, &w, &h);
  ck_assert_int_eq(png.cols, w);
  ck_assert_int_eq(png.rows, h);
  ck_assert(!g_file_test((dir + "/p.png.part").c_str(), G_FILE_TEST_EXISTS));
  gst_object_unref(p);
}
GST_END_TEST

// A snapshot that cannot be written is said and skipped; the pipeline runs to its end.
GST_START_TEST(test_preview_unwritable) {
  GstElement* p = Parse(Tracker(12));
  sg::PreviewBranch pv;
  std::string error;
  ck_assert(pv.Add(GST_BIN(p), {SgTempDir() + "/no/such/dir/p.png", 0.1, 320}, &error));
  RunToEos(p);
  ck_assert_uint_eq(pv.written(), 0);
  gst_object_unref(p);
}
GST_END_TEST

// Without an arucostereo there is nothing to preview: a clear refusal, nothing added.
GST_START_TEST(test_preview_needs_tracker) {
  GstElement* p = Parse("videotestsrc num-buffers=1 ! fakesink");
  sg::PreviewBranch pv;
  std::string error;
  ck_assert(!pv.Add(GST_BIN(p), {"/tmp/unused.png", 1, 640}, &error));
  ck_assert_msg(error.find("arucostereo") != std::string::npos, "%s", error.c_str());
  ck_assert_int_eq(GST_BIN(p)->numchildren, 2);
  gst_object_unref(p);
}
GST_END_TEST

static Suite* sg_run_parts_suite() {
  Suite* s = suite_create("sg_run_parts");
  TCase* tc = tcase_create("parts");
  tcase_set_timeout(tc, 120);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_tracker_counters);
  tcase_add_test(tc, test_source_counters);
  tcase_add_test(tc, test_latency_events);
  tcase_add_test(tc, test_eos_watch_names_the_waiting_sink);
  tcase_add_test(tc, test_failed_branch_detached);
  tcase_add_test(tc, test_preview_snapshots);
  tcase_add_test(tc, test_preview_unwritable);
  tcase_add_test(tc, test_preview_needs_tracker);
  return s;
}

GST_CHECK_MAIN(sg_run_parts);
