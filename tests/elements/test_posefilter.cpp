// posefilter in a GstHarness with a test clock: one state per measurement, pose-at queries at
// 4 ms instants answered with predictions, status fresh -> predicted -> stale, the seed model,
// malformed input, queries from another thread while streaming.
#include <gst/check/gstharness.h>

#include <atomic>
#include <thread>

#include "core/kuka_rotation.h"
#include "sgposequery.h"
#include "sgtest.h"

namespace {

constexpr GstClockTime kMs = GST_MSECOND;
const double kV = 200.0;  // mm/s along x

sg::MarkerPose TruePose(GstClockTime t) {
  sg::MarkerPose m;
  m.pts_ns = t;
  m.sequence = t / (20 * kMs);
  m.valid = true;
  m.position_mm = {kV * (t * 1e-9), 5.0, 750.0};
  const Eigen::Quaterniond q = sg::QuaternionFromAbc({10, 20, 30});
  m.orientation = {q.w(), q.x(), q.y(), q.z()};
  return m;
}

GstBuffer *PoseBuffer(const sg::MarkerPose &m) {
  const std::vector<uint8_t> bytes = sg::Encode(m);
  GstBuffer *b = gst_buffer_new_memdup(bytes.data(), bytes.size());
  GST_BUFFER_PTS(b) = m.pts_ns;
  GST_BUFFER_OFFSET(b) = m.sequence;
  return b;
}

sg::PoseState PullState(GstHarness *h) {
  GstBuffer *b = gst_harness_pull(h);
  ck_assert(b != nullptr);
  GstMapInfo map;
  ck_assert(gst_buffer_map(b, &map, GST_MAP_READ));
  sg::PoseState s;
  std::string err;
  ck_assert_msg(sg::Decode(map.data, map.size, &s, &err), "%s", err.c_str());
  gst_buffer_unmap(b, &map);
  gst_buffer_unref(b);
  return s;
}

bool Ask(GstHarness *h, GstClockTime rt, sg::PoseState *s) {
  GstQuery *q = sg_pose_at_query_new(rt);
  const bool ok = gst_pad_peer_query(h->sinkpad, q) && sg_pose_at_query_parse_answer(q, s);
  gst_query_unref(q);
  return ok;
}

GstHarness *NewFilter(const char *props) {
  GstHarness *h = gst_harness_new_parse((std::string("posefilter ") + props).c_str());
  gst_harness_use_testclock(h);
  gst_harness_set_src_caps_str(h, "application/x-marker-pose");
  return h;
}

}  // namespace

GST_START_TEST(test_states_and_predictions) {
  GstHarness *h = NewFilter("max-age=120 fresh-age=60");
  sg::PoseState s;
  // Before any measurement: answered, but invalid.
  ck_assert(Ask(h, 0, &s));
  ck_assert(s.status == sg::PoseStatus::kInvalid);
  GstClockTime t = 0;
  for (int i = 0; i < 50; ++i, t += 20 * kMs) {
    gst_harness_set_time(h, t + 30 * kMs);  // arrives 30 ms after exposure
    ck_assert_int_eq(gst_harness_push(h, PoseBuffer(TruePose(t))), GST_FLOW_OK);
    s = PullState(h);
    ck_assert_uint_eq(s.t_ns, t);
    ck_assert_uint_eq(s.measurement_ns, t);
    ck_assert(s.status == sg::PoseStatus::kFresh);
    SG_ASSERT_NEAR(s.position_mm.x, kV * (t * 1e-9), 0.05);
    // The robot asks every 4 ms between measurements: predictions for those instants.
    if (i > 10)
      for (GstClockTime rt = t + 20 * kMs; rt < t + 40 * kMs; rt += 4 * kMs) {
        ck_assert(Ask(h, rt, &s));
        ck_assert(s.usable());
        ck_assert_uint_eq(s.t_ns, rt);
        SG_ASSERT_NEAR(s.position_mm.x, kV * (rt * 1e-9), 0.05);
        SG_ASSERT_NEAR(s.velocity_mm_s.x, kV, 1.0);
      }
  }
  const GstClockTime last = t - 20 * kMs;
  // The marker is lost: fresh, then predicted (extrapolation damped), then stale.
  sg::PoseStatus prev = sg::PoseStatus::kFresh;
  int transitions = 0;
  double prev_x = 0;
  for (GstClockTime rt = last + 4 * kMs; rt <= last + 300 * kMs; rt += 4 * kMs) {
    ck_assert(Ask(h, rt, &s));
    const GstClockTime age = rt - last;
    const sg::PoseStatus want = age > 120 * kMs  ? sg::PoseStatus::kStale
                                : age > 60 * kMs ? sg::PoseStatus::kPredicted
                                                 : sg::PoseStatus::kFresh;
    ck_assert_msg(s.status == want, "age %llu ms: %s", (unsigned long long)(age / kMs),
                  sg::PoseStatusName(s.status));
    ck_assert(s.usable() == (want != sg::PoseStatus::kStale));
    if (s.status != prev) ++transitions;
    prev = s.status;
    ck_assert(s.position_mm.x >= prev_x);  // never jumps back
    prev_x = s.position_mm.x;
  }
  ck_assert_int_eq(transitions, 2);
  // A measurement again: fresh immediately.
  t = last + 100 * kMs;
  gst_harness_set_time(h, t + 30 * kMs);
  ck_assert_int_eq(gst_harness_push(h, PoseBuffer(TruePose(t))), GST_FLOW_OK);
  s = PullState(h);
  ck_assert(s.status == sg::PoseStatus::kFresh);
  ck_assert(Ask(h, t + 30 * kMs, &s));
  ck_assert(s.status == sg::PoseStatus::kFresh);
  gst_harness_teardown(h);
}
GST_END_TEST;

GST_START_TEST(test_caps_and_invalid_input) {
  GstHarness *h = NewFilter("");
  gst_harness_set_time(h, 30 * kMs);
  ck_assert_int_eq(gst_harness_push(h, PoseBuffer(TruePose(0))), GST_FLOW_OK);
  sg::PoseState s = PullState(h);
  GstCaps *caps = gst_pad_get_current_caps(h->sinkpad);
  ck_assert(caps != nullptr);
  ck_assert(gst_structure_has_name(gst_caps_get_structure(caps, 0), "application/x-pose-state"));
  gst_caps_unref(caps);
  // A pose flagged invalid (marker lost): output flagged, state not refreshed.
  sg::MarkerPose lost;
  lost.pts_ns = 20 * kMs;
  lost.flags = sg::kPoseNoMarker;
  ck_assert_int_eq(gst_harness_push(h, PoseBuffer(lost)), GST_FLOW_OK);
  s = PullState(h);
  ck_assert(s.flags & sg::kStateMeasurementInvalid);
  ck_assert_uint_eq(s.measurement_ns, 0);
  // Garbage bytes: a warning, one output flagged invalid, the stream goes on.
  GstBuffer *junk = gst_buffer_new_memdup("not a pose", 10);
  GST_BUFFER_PTS(junk) = 40 * kMs;
  ck_assert_int_eq(gst_harness_push(h, junk), GST_FLOW_OK);
  s = PullState(h);
  ck_assert(s.flags & sg::kStateMeasurementInvalid);
  ck_assert_int_eq(gst_harness_push(h, PoseBuffer(TruePose(60 * kMs))), GST_FLOW_OK);
  s = PullState(h);
  // Fused, with nothing wrong; the second pose of the track: rates not settled yet.
  ck_assert_uint_eq(s.flags, sg::kStateRatesUnsettled);
  guint64 n = 0;
  GstElement *filter = gst_harness_find_element(h, "posefilter");
  g_object_get(filter, "measurements", &n, NULL);
  gst_object_unref(filter);
  ck_assert_uint_eq(n, 4);
  gst_harness_teardown(h);
}
GST_END_TEST;

// model=seed: answers too, but corrects at arrival (clock time) and lags by the latency.
GST_START_TEST(test_seed_model) {
  GstHarness *h = NewFilter("model=seed");
  sg::PoseState s, e;
  GstClockTime t = 0;
  for (int i = 0; i < 100; ++i, t += 20 * kMs) {
    for (GstClockTime rt = t + 30 * kMs; rt < t + 50 * kMs; rt += 4 * kMs) {
      gst_harness_set_time(h, rt);
      if (rt == t + 30 * kMs) {
        ck_assert_int_eq(gst_harness_push(h, PoseBuffer(TruePose(t))), GST_FLOW_OK);
        PullState(h);
      }
      ck_assert(Ask(h, rt, &s));
    }
  }
  ck_assert(s.usable());
  const double lag = kV * (s.t_ns * 1e-9) - s.position_mm.x;
  ck_assert_msg(lag > 0.5 * kV * 0.030, "seed lag %.2f mm", lag);
  gst_harness_teardown(h);
  // The default model, same input, does not lag.
  h = NewFilter("");
  for (t = 0; t < 100 * 20 * kMs; t += 20 * kMs) {
    gst_harness_set_time(h, t + 30 * kMs);
    gst_harness_push(h, PoseBuffer(TruePose(t)));
    PullState(h);
  }
  ck_assert(Ask(h, s.t_ns, &e));
  SG_ASSERT_NEAR(e.position_mm.x, kV * (s.t_ns * 1e-9), 0.05);
  gst_harness_teardown(h);
}
GST_END_TEST;

// rsisink's thread asks while the streaming thread pushes.
GST_START_TEST(test_queries_from_another_thread) {
  GstHarness *h = NewFilter("");
  std::atomic<bool> stop{false};
  std::atomic<long> answered{0}, bad{0};
  std::atomic<GstClockTime> now{0};
  std::thread robot([&] {
    sg::PoseState s;
    while (!stop.load()) {
      const GstClockTime rt = now.load() + 30 * kMs;
      if (!Ask(h, rt, &s)) {
        ++bad;
        g_printerr("query at %" GST_TIME_FORMAT " not answered\n", GST_TIME_ARGS(rt));
        continue;
      }
      // Once the velocity has converged, and if this thread was not descheduled for so long
      // that the filter moved past the horizon.
      const bool comparable = rt > 300 * kMs && s.usable() && !(s.flags & sg::kStateHorizonCapped);
      if (comparable && std::abs(s.position_mm.x - kV * (rt * 1e-9)) > 1.0) {
        ++bad;
        g_printerr("query at %" GST_TIME_FORMAT
                   ": x %.3f, want %.3f, %s, measurement %" GST_TIME_FORMAT "\n",
                   GST_TIME_ARGS(rt), s.position_mm.x, kV * (rt * 1e-9),
                   sg::PoseStatusName(s.status), GST_TIME_ARGS(s.measurement_ns));
      }
      ++answered;
    }
  });
  for (GstClockTime t = 0; t < 500 * 20 * kMs; t += 20 * kMs) {
    gst_harness_set_time(h, t + 30 * kMs);
    ck_assert_int_eq(gst_harness_push(h, PoseBuffer(TruePose(t))), GST_FLOW_OK);
    gst_buffer_unref(gst_harness_pull(h));
    now = t;
  }
  while (answered.load() < 200) g_usleep(1000);
  stop = true;
  robot.join();
  ck_assert_int_eq(bad.load(), 0);
  gst_harness_teardown(h);
}
GST_END_TEST;

// With a framerate in the caps, poses stamped on arrival are fused on the frame grid (dejitter):
// the states' measurement time is the grid's, not the jittered PTS; without one, the PTS.
GST_START_TEST(test_dejitter_from_caps) {
  for (const bool with_rate : {true, false}) {
    GstHarness *h = gst_harness_new_parse("posefilter");
    gst_harness_use_testclock(h);
    gst_harness_set_src_caps_str(
        h, with_rate ? "application/x-marker-pose, framerate=50/1" : "application/x-marker-pose");
    const GstClockTime jitter[] = {0, 3, 1, 7, 0, 2, 9, 0, 4, 1, 0, 6};  // ms over the grid
    int on_grid = 0;
    for (int k = 0; k < 60; ++k) {
      const GstClockTime exposure = 1000 * kMs + k * 20 * kMs;
      sg::MarkerPose m = TruePose(exposure);
      m.pts_ns = exposure + 12 * kMs + jitter[k % 12] * kMs;  // arrival
      ck_assert_int_eq(gst_harness_push(h, PoseBuffer(m)), GST_FLOW_OK);
      const sg::PoseState st = PullState(h);
      if (k >= 12) on_grid += st.measurement_ns == exposure + 12 * kMs;
    }
    if (with_rate)
      ck_assert_int_eq(on_grid, 48);  // every one after the first period of the pattern
    else
      ck_assert_int_le(on_grid, 48 / 12 * 3);  // only those that arrived without delay
    gst_harness_teardown(h);
  }
}
GST_END_TEST;

GST_START_TEST(test_old_gate_names_are_aliases) {
  // max-speed / max-angular-speed were the gate's names (rsisink's max-speed is the robot's
  // limit): the old names still set the same settings, marked deprecated.
  GstElement *f = gst_element_factory_make("posefilter", nullptr);
  ck_assert(f != nullptr);
  double speed = 0, angular = 0;
  g_object_set(f, "max-speed", 1234.0, "max-angular-speed", 321.0, nullptr);
  g_object_get(f, "reject-speed", &speed, "reject-angular-speed", &angular, nullptr);
  ck_assert(speed == 1234.0 && angular == 321.0);
  g_object_set(f, "reject-speed", 99.0, nullptr);
  g_object_get(f, "max-speed", &speed, nullptr);
  ck_assert(speed == 99.0);
  GParamSpec *old = g_object_class_find_property(G_OBJECT_GET_CLASS(f), "max-speed");
  ck_assert(old && (old->flags & G_PARAM_DEPRECATED));
  gst_object_unref(f);
}
GST_END_TEST;

static Suite *posefilter_suite(void) {
  Suite *s = suite_create("posefilter");
  TCase *tc = tcase_create("general");
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_states_and_predictions);
  tcase_add_test(tc, test_caps_and_invalid_input);
  tcase_add_test(tc, test_seed_model);
  tcase_add_test(tc, test_queries_from_another_thread);
  tcase_add_test(tc, test_dejitter_from_caps);
  tcase_add_test(tc, test_old_gate_names_are_aliases);
  return s;
}

GST_CHECK_MAIN(posefilter);
