// posesink: CSV content for the three input caps (poses, states, stereo observations), flushed
// on EOS, malformed buffers counted, a full disk is an element error, query-interval logs the
// upstream posefilter's predictions on the pipeline clock.
#include <gst/check/gstharness.h>

#include <fstream>
#include <functional>

#include "core/kuka_rotation.h"
#include "core/observation_csv.h"
#include "core/pose_csv.h"
#include "observation_fixtures.h"
#include "sgtest.h"

namespace {

constexpr GstClockTime kMs = GST_MSECOND;

sg::MarkerPose Pose(GstClockTime t, bool valid = true) {
  sg::MarkerPose m;
  m.pts_ns = t;
  m.sequence = t / (20 * kMs);
  m.valid = valid;
  m.position_mm = {1.5 + t * 1e-7, -2.25, 750.0};
  const Eigen::Quaterniond q = sg::QuaternionFromAbc({30, -20, 10});
  m.orientation = {q.w(), q.x(), q.y(), q.z()};
  m.residual_mm = 0.0125;
  m.covariance[0] = m.covariance[7] = m.covariance[14] = 0.0009;
  return m;
}

template <typename T>
GstBuffer *Buffer(const T &v, GstClockTime pts) {
  const std::vector<uint8_t> bytes = sg::Encode(v);
  GstBuffer *b = gst_buffer_new_memdup(bytes.data(), bytes.size());
  GST_BUFFER_PTS(b) = pts;
  return b;
}

GstHarness *NewSink(const std::string &path, const char *caps) {
  GstHarness *h = gst_harness_new_parse(("posesink location=" + path).c_str());
  gst_harness_set_src_caps_str(h, caps);
  return h;
}

}  // namespace

GST_START_TEST(test_marker_pose_csv) {
  const std::string path = SgTempDir() + "/poses.csv";
  GstHarness *h = NewSink(path, "application/x-marker-pose");
  for (int i = 0; i < 10; ++i)
    ck_assert_int_eq(gst_harness_push(h, Buffer(Pose(i * 20 * kMs, i != 5), i * 20 * kMs)),
                     GST_FLOW_OK);
  ck_assert(gst_harness_push_event(h, gst_event_new_eos()));
  // Before teardown: everything is on disk already.
  const std::vector<sg::PoseRow> rows = sg::ReadPoseCsv(path);
  ck_assert_int_eq(rows.size(), 10);
  ck_assert_uint_eq(rows[3].t_ns, 60 * kMs);
  ck_assert(rows[3].valid);
  ck_assert(!rows[5].valid);
  SG_ASSERT_NEAR(rows[3].position_mm.x, 1.5 + 60 * kMs * 1e-7, 1e-6);
  SG_ASSERT_NEAR(rows[3].position_mm.y, -2.25, 1e-6);
  const Eigen::Quaterniond q = sg::QuaternionFromAbc({30, -20, 10});
  SG_ASSERT_NEAR(rows[3].orientation.x, q.x(), 1e-8);
  ck_assert_str_eq(rows[3].extra.at("kind").c_str(), "pose");
  ck_assert_str_eq(rows[3].extra.at("sequence").c_str(), "3");
  ck_assert_str_eq(rows[3].extra.at("residual_mm").c_str(), "0.012500");
  ck_assert_str_eq(rows[3].extra.at("sigma_pos_mm").c_str(), "0.030000");
  ck_assert_str_eq(rows[5].extra.at("status").c_str(), "invalid");
  std::ifstream in(path);
  std::string header;
  std::getline(in, header);
  ck_assert(header.rfind("t_ns,valid,x,y,z,a,b,c,qw,qx,qy,qz,kind,", 0) == 0);
  std::string line;
  std::getline(in, line);
  ck_assert_msg(line.find(",30.000000,-20.000000,10.000000,") != std::string::npos, "%s",
                line.c_str());
  gst_harness_teardown(h);
}
GST_END_TEST;

GST_START_TEST(test_pose_state_csv) {
  const std::string path = SgTempDir() + "/states.csv";
  GstHarness *h = NewSink(path, "application/x-pose-state");
  sg::PoseState s;
  s.t_ns = 40 * kMs;
  s.measurement_ns = 20 * kMs;
  s.sequence = 7;
  s.status = sg::PoseStatus::kPredicted;
  s.flags = sg::kStateOutlierRejected;
  s.position_mm = {1, 2, 3};
  s.velocity_mm_s = {100, 0, -50};
  ck_assert_int_eq(gst_harness_push(h, Buffer(s, s.t_ns)), GST_FLOW_OK);
  s.status = sg::PoseStatus::kStale;
  ck_assert_int_eq(gst_harness_push(h, Buffer(s, s.t_ns)), GST_FLOW_OK);
  // A malformed buffer is skipped with a warning, nothing else lost.
  ck_assert_int_eq(gst_harness_push(h, gst_buffer_new_memdup("junk", 4)), GST_FLOW_OK);
  ck_assert(gst_harness_push_event(h, gst_event_new_eos()));
  const std::vector<sg::PoseRow> rows = sg::ReadPoseCsv(path);
  ck_assert_int_eq(rows.size(), 2);
  ck_assert(rows[0].valid);
  ck_assert(!rows[1].valid);  // stale: not usable
  ck_assert_str_eq(rows[0].extra.at("kind").c_str(), "state");
  ck_assert_str_eq(rows[0].extra.at("status").c_str(), "predicted");
  ck_assert_str_eq(rows[1].extra.at("status").c_str(), "stale");
  ck_assert_str_eq(rows[0].extra.at("flags").c_str(), "1");
  ck_assert_str_eq(rows[0].extra.at("measurement_ns").c_str(), "20000000");
  ck_assert_str_eq(rows[0].extra.at("vz").c_str(), "-50.000000");
  gst_harness_teardown(h);
}
GST_END_TEST;

// Observations: every field of every pair back from the file (absent views and views without
// markers included); buffers that do not decode are counted and skipped, one warning.
GST_START_TEST(test_observation_csv) {
  const std::string path = SgTempDir() + "/observations.csv";
  GstHarness *h = NewSink(path, "application/x-aruco-stereo");
  std::vector<sg::StereoObservation> pairs;
  for (int n = 0; n < 12; ++n) {
    pairs.push_back(SgSamplePair(n));
    ck_assert_int_eq(gst_harness_push(h, Buffer(pairs.back(), pairs.back().pts_ns)), GST_FLOW_OK);
    if (n == 2)
      ck_assert_int_eq(gst_harness_push(h, gst_buffer_new_memdup("junk", 4)), GST_FLOW_OK);
    if (n == 5) {  // cut short
      std::vector<uint8_t> bytes = sg::Encode(pairs.back());
      bytes.resize(bytes.size() - 3);
      ck_assert_int_eq(gst_harness_push(h, gst_buffer_new_memdup(bytes.data(), bytes.size())),
                       GST_FLOW_OK);
    }
    if (n == 8)  // a pose on the observation caps: another magic
      ck_assert_int_eq(gst_harness_push(h, Buffer(Pose(0), 0)), GST_FLOW_OK);
  }
  ck_assert(gst_harness_push_event(h, gst_event_new_eos()));
  // Before teardown: everything is on disk already.
  const std::vector<sg::StereoObservation> back = sg::ReadObservationCsv(path);
  ck_assert_uint_eq(back.size(), pairs.size());
  for (size_t i = 0; i < pairs.size(); ++i) SgAssertSamePair(back[i], pairs[i]);
  // The cases of SgSamplePair are all there: an absent view, a present one without markers.
  ck_assert(!back[1].right.present && back[1].left.present && back[1].left.markers.empty());
  ck_assert(!back[2].left.present && !back[2].right.present);
  ck_assert_uint_eq(back[0].left.markers.size(), 2);
  guint64 bad = 0;
  GstElement *sink = gst_harness_find_element(h, "posesink");
  g_object_get(sink, "bad-buffers", &bad, NULL);
  gst_object_unref(sink);
  ck_assert_uint_eq(bad, 3);
  std::ifstream in(path);
  std::string header;
  std::getline(in, header);
  ck_assert_str_eq(header.c_str(),
                   "t_ns,view,present,id,x0,y0,x1,y1,x2,y2,x3,y3,sharpness,sequence,view_t_ns,"
                   "width,height");
  gst_harness_teardown(h);
}
GST_END_TEST;

GstBuffer *PoseBuffer(int i) { return Buffer(Pose(i * kMs), i * kMs); }
GstBuffer *ObservationBuffer(int i) { return Buffer(SgSamplePair(i), SgSamplePair(i).pts_ns); }

// Runs LAUNCH (an appsrc named src) with BUFFERS buffers made by MAKE; the first error or EOS.
static GstMessage *RunUntilError(const char *launch, const char *caps, int buffers,
                                 const std::function<GstBuffer *(int)> &make = PoseBuffer) {
  GError *err = nullptr;
  GstElement *pipe = gst_parse_launch(launch, &err);
  ck_assert_msg(pipe != nullptr, "%s", err ? err->message : "?");
  GstElement *src = gst_bin_get_by_name(GST_BIN(pipe), "src");
  GstCaps *c = gst_caps_from_string(caps);
  g_object_set(src, "caps", c, "format", GST_FORMAT_TIME, NULL);
  gst_caps_unref(c);
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  // appsrc's action signals: no link against libgstapp needed.
  for (int i = 0; i < buffers; ++i) {
    GstBuffer *b = make(i);
    GstFlowReturn ret;
    g_signal_emit_by_name(src, "push-buffer", b, &ret);
    gst_buffer_unref(b);
  }
  GstFlowReturn ret;
  g_signal_emit_by_name(src, "end-of-stream", &ret);
  GstBus *bus = gst_element_get_bus(pipe);
  GstMessage *msg = gst_bus_timed_pop_filtered(
      bus, 10 * GST_SECOND, static_cast<GstMessageType>(GST_MESSAGE_ERROR | GST_MESSAGE_EOS));
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(bus);
  gst_object_unref(src);
  gst_object_unref(pipe);
  return msg;
}

GST_START_TEST(test_full_disk_is_an_error) {
  GstMessage *msg = RunUntilError("appsrc name=src ! posesink location=/dev/full",
                                  "application/x-marker-pose", 50);
  ck_assert(msg != nullptr);
  ck_assert_int_eq(GST_MESSAGE_TYPE(msg), GST_MESSAGE_ERROR);
  GError *err = nullptr;
  gchar *dbg = nullptr;
  gst_message_parse_error(msg, &err, &dbg);
  ck_assert_msg(g_error_matches(err, GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_NO_SPACE_LEFT), "%s",
                err->message);
  ck_assert(strstr(err->message, "/dev/full") != nullptr);
  g_error_free(err);
  g_free(dbg);
  gst_message_unref(msg);
  // No location, or a folder that does not exist: a clear error too.
  msg = RunUntilError("appsrc name=src ! posesink location=/nonexistent/dir/x.csv",
                      "application/x-marker-pose", 1);
  ck_assert(msg && GST_MESSAGE_TYPE(msg) == GST_MESSAGE_ERROR);
  gst_message_parse_error(msg, &err, &dbg);
  ck_assert(g_error_matches(err, GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_OPEN_WRITE));
  ck_assert(strstr(err->message, "/nonexistent/dir/x.csv") != nullptr);
  g_error_free(err);
  g_free(dbg);
  gst_message_unref(msg);
}
GST_END_TEST;

static void AssertError(GstMessage *msg, GQuark domain, gint code, const char *in_message) {
  ck_assert(msg != nullptr);
  ck_assert_int_eq(GST_MESSAGE_TYPE(msg), GST_MESSAGE_ERROR);
  GError *err = nullptr;
  gchar *dbg = nullptr;
  gst_message_parse_error(msg, &err, &dbg);
  ck_assert_msg(g_error_matches(err, domain, code), "%s", err->message);
  ck_assert_msg(strstr(err->message, in_message) != nullptr, "%s", err->message);
  g_error_free(err);
  g_free(dbg);
  gst_message_unref(msg);
}

GST_START_TEST(test_observation_errors) {
  // A full disk while writing observations: the error names the file, nothing crashes.
  AssertError(RunUntilError("appsrc name=src ! posesink location=/dev/full",
                            "application/x-aruco-stereo", 50, ObservationBuffer),
              GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_NO_SPACE_LEFT, "/dev/full");
  // query-interval logs poses: it cannot share a file with observations.
  const std::string path = SgTempDir() + "/o.csv";
  AssertError(
      RunUntilError(("appsrc name=src ! posesink query-interval=4 location=" + path).c_str(),
                    "application/x-aruco-stereo", 1, ObservationBuffer),
      GST_CORE_ERROR, GST_CORE_ERROR_NEGOTIATION, "x-aruco-stereo into the pose");
  // A location that cannot be created fails the state change, before any caps.
  GstElement *sink = gst_element_factory_make("posesink", NULL);
  g_object_set(sink, "location", "/nonexistent/dir/o.csv", NULL);
  ck_assert_int_eq(gst_element_set_state(sink, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  gst_element_set_state(sink, GST_STATE_NULL);
  gst_object_unref(sink);
}
GST_END_TEST;

// query-interval: posefilter upstream is asked on the 4 ms grid of the (test) clock.
GST_START_TEST(test_query_interval_logs_predictions) {
  const std::string path = SgTempDir() + "/local.csv";
  GstHarness *h = gst_harness_new_parse(
      ("posefilter max-age=100 ! posesink location=" + path + " query-interval=4").c_str());
  gst_harness_use_testclock(h);
  gst_harness_set_src_caps_str(h, "application/x-marker-pose");
  // Measurements every 20 ms for 200 ms, then the marker is lost.
  GstClockTime next_meas = 0;
  int queries = 0;
  while (queries < 100) {
    GstClockTime now = gst_clock_get_time(GST_ELEMENT_CLOCK(h->element));
    if (next_meas <= 200 * kMs && now >= next_meas + 20 * kMs) {
      ck_assert_int_eq(gst_harness_push(h, Buffer(Pose(next_meas), next_meas)), GST_FLOW_OK);
      next_meas += 20 * kMs;
    }
    ck_assert(gst_harness_crank_single_clock_wait(h));
    ++queries;
  }
  gst_harness_play(h);
  ck_assert(gst_harness_push_event(h, gst_event_new_eos()));
  gst_harness_teardown(h);
  const std::vector<sg::PoseRow> rows = sg::ReadPoseCsv(path);
  int n_query = 0, n_state = 0, stale = 0, fresh = 0;
  GstClockTime prev = 0;
  for (const auto &r : rows) {
    const std::string &kind = r.extra.at("kind");
    if (kind == "state") ++n_state;
    if (kind != "query") continue;
    if (n_query > 0) ck_assert_uint_eq(r.t_ns - prev, 4 * kMs);
    prev = r.t_ns;
    ++n_query;
    fresh += r.extra.at("status") == "fresh";
    stale += r.extra.at("status") == "stale";
  }
  ck_assert_int_eq(n_state, 11);
  ck_assert_msg(n_query >= 95, "%d query rows", n_query);
  ck_assert(fresh > 20);
  ck_assert(stale > 20);  // lost after 200 ms, stale 100 ms later, 400 ms of queries
}
GST_END_TEST;

static Suite *posesink_suite(void) {
  Suite *s = suite_create("posesink");
  TCase *tc = tcase_create("general");
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_marker_pose_csv);
  tcase_add_test(tc, test_pose_state_csv);
  tcase_add_test(tc, test_observation_csv);
  tcase_add_test(tc, test_observation_errors);
  tcase_add_test(tc, test_full_disk_is_an_error);
  tcase_add_test(tc, test_query_interval_logs_predictions);
  return s;
}

GST_CHECK_MAIN(posesink);
