// stereotriangulate in a GstHarness: encoded StereoObservations of exact projections in, decoded
// MarkerPoses out; invalid poses still flow; bad calibration size, missing files and malformed
// payloads end in clear element errors.
#include <gst/check/gstharness.h>

#include <algorithm>
#include <random>

#include "core/wire.h"
#include "geometry/stereo_tracker.h"
#include "geometry/synthetic.h"
#include "geometry_fixtures.h"

static GstBuffer *ObservationBuffer(const sg::StereoObservation &obs) {
  std::vector<uint8_t> bytes = sg::Encode(obs);
  GstBuffer *b = gst_buffer_new_allocate(NULL, bytes.size(), NULL);
  gst_buffer_fill(b, 0, bytes.data(), bytes.size());
  GST_BUFFER_PTS(b) = obs.pts_ns;
  GST_BUFFER_OFFSET(b) = obs.sequence;
  return b;
}

static sg::MarkerPose PullPose(GstHarness *h) {
  GstBuffer *b = gst_harness_pull(h);
  ck_assert(b != NULL);
  GstMapInfo map;
  ck_assert(gst_buffer_map(b, &map, GST_MAP_READ));
  sg::MarkerPose p;
  std::string err;
  ck_assert_msg(sg::Decode(map.data, map.size, &p, &err), "%s", err.c_str());
  gst_buffer_unmap(b, &map);
  ck_assert_int_eq(GST_BUFFER_PTS(b), p.pts_ns);
  ck_assert_int_eq(GST_BUFFER_OFFSET(b), p.sequence);
  gst_buffer_unref(b);
  return p;
}

// The element, configured, with its own bus; the harness plays it.
static GstHarness *MakeHarness(GstElement **element, GstBus **bus, const char *method,
                               const char *first_prop, ...) {
  *element = gst_element_factory_make("stereotriangulate", NULL);
  ck_assert_msg(*element != NULL, "stereotriangulate not found (GST_PLUGIN_PATH)");
  g_object_set(*element, "calibration", SgSourcePath("data/virtual-cell/calibration.yml").c_str(),
               NULL);
  va_list args;
  va_start(args, first_prop);
  if (first_prop) g_object_set_valist(G_OBJECT(*element), first_prop, args);
  va_end(args);
  gst_util_set_object_arg(G_OBJECT(*element), "method", method);
  *bus = gst_bus_new();
  gst_element_set_bus(*element, *bus);
  return gst_harness_new_with_element(*element, "sink", "src");
}

static std::string PopError(GstBus *bus) {
  GstMessage *m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR);
  ck_assert_msg(m != NULL, "no error message on the bus");
  GError *e = NULL;
  gchar *dbg = NULL;
  gst_message_parse_error(m, &e, &dbg);
  std::string out = std::string(e->message) + " | " + (dbg ? dbg : "");
  g_error_free(e);
  g_free(dbg);
  gst_message_unref(m);
  return out;
}

static void Teardown(GstHarness *h, GstElement *element, GstBus *bus) {
  gst_harness_teardown(h);
  gst_element_set_bus(element, NULL);
  gst_object_unref(bus);
  gst_object_unref(element);
}

static double PosErr(const sg::MarkerPose &p, const Eigen::Isometry3d &t) {
  return (sg::PoseIsometry(p).translation() - t.translation()).norm();
}

GST_START_TEST(test_exact_poses) {
  for (const char *method : {"kabsch", "seed"}) {
    GstElement *el;
    GstBus *bus;
    GstHarness *h = MakeHarness(&el, &bus, method, "marker-size", 50.0, "marker-id", 4, NULL);
    gst_harness_set_src_caps_str(h, "application/x-aruco-stereo,width=1920,height=1200");
    sg::StereoCamera cam(VirtualCell());
    sg::Body body = sg::SingleMarkerBody(4, 50);
    for (int i = 0; i < 10; ++i) {
      const Eigen::Isometry3d truth = sg::FigureEightPose(cam, i / 10.0);
      sg::StereoObservation obs = sg::ProjectBody(cam, body, truth);
      obs.pts_ns = 20000000ull * i;
      obs.sequence = 100 + i;
      ck_assert_int_eq(gst_harness_push(h, ObservationBuffer(obs)), GST_FLOW_OK);
      sg::MarkerPose p = PullPose(h);
      ck_assert_msg(p.valid, "flags %u", p.flags);
      ck_assert_int_eq(p.sequence, 100 + i);
      SG_ASSERT_NEAR(PosErr(p, truth), 0, 1e-6);
      ck_assert_int_eq(p.ids.size(), 1);
      ck_assert_int_eq(p.ids[0], 4);
    }
    GstCaps *caps = gst_pad_get_current_caps(h->sinkpad);
    ck_assert(caps &&
              gst_structure_has_name(gst_caps_get_structure(caps, 0), "application/x-marker-pose"));
    gst_caps_unref(caps);
    guint64 poses = 0;
    g_object_get(el, "poses", &poses, NULL);
    ck_assert_int_eq(poses, 10);
    Teardown(h, el, bus);
  }
}
GST_END_TEST;

GST_START_TEST(test_body_and_invalid_poses) {
  GstElement *el;
  GstBus *bus;
  GstHarness *h =
      MakeHarness(&el, &bus, "kabsch", "body", SgSourcePath("data/virtual-cell/body.yml").c_str(),
                  "max-residual", 0.5, NULL);
  gst_harness_set_src_caps_str(h, "application/x-aruco-stereo");
  sg::StereoCamera cam(VirtualCell());
  sg::Body body = sg::LoadBody(SgSourcePath("data/virtual-cell/body.yml"));
  sg::Workspace ws;
  ws.z_toward_rig = false;
  ws.yaw_deg = 45;  // front face and one side face
  const Eigen::Isometry3d truth = sg::FigureEightPose(cam, 0.25, ws);
  sg::StereoObservation obs = sg::ProjectBody(cam, body, truth);
  gst_harness_push(h, ObservationBuffer(obs));
  sg::MarkerPose p = PullPose(h);
  ck_assert(p.valid);
  ck_assert_int_ge(p.ids.size(), 2);
  SG_ASSERT_NEAR(PosErr(p, truth), 0, 1e-6);

  // A view missing: an invalid pose still flows, saying why.
  sg::StereoObservation one = obs;
  one.right.present = false;
  one.right.markers.clear();
  one.sequence = 2;
  ck_assert_int_eq(gst_harness_push(h, ObservationBuffer(one)), GST_FLOW_OK);
  p = PullPose(h);
  ck_assert(!p.valid && (p.flags & sg::kPoseOneViewOnly));
  // One marker's corner corrupted: that marker is left out, the pose still valid.
  sg::StereoObservation bad = obs;
  bad.left.markers[0].corners[1].x += 15;
  ck_assert_int_eq(gst_harness_push(h, ObservationBuffer(bad)), GST_FLOW_OK);
  p = PullPose(h);
  ck_assert(p.valid && p.ids.size() + 1 == obs.left.markers.size());
  SG_ASSERT_NEAR(PosErr(p, truth), 0, 1e-6);
  // Every marker corrupted: rejected on the residual.
  for (auto &m : bad.left.markers) m.corners[1].x += 15;
  ck_assert_int_eq(gst_harness_push(h, ObservationBuffer(bad)), GST_FLOW_OK);
  p = PullPose(h);
  ck_assert(!p.valid && (p.flags & (sg::kPoseResidualTooLarge | sg::kPoseReprojTooLarge)));
  // An empty gap buffer: an invalid pose at its time.
  GstBuffer *gap = gst_buffer_new();
  GST_BUFFER_FLAG_SET(gap, GST_BUFFER_FLAG_GAP);
  GST_BUFFER_PTS(gap) = 5000;
  GST_BUFFER_OFFSET(gap) = 7;
  ck_assert_int_eq(gst_harness_push(h, gap), GST_FLOW_OK);
  p = PullPose(h);
  ck_assert(!p.valid && p.pts_ns == 5000);
  guint64 rejected = 0;
  g_object_get(el, "rejected", &rejected, NULL);
  ck_assert_int_eq(rejected, 3);
  ck_assert(gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR) == NULL);

  // A malformed payload: bad data is an invalid pose and a warning, never an error
  // (tests/reliability feeds every element more kinds of garbage).
  GstBuffer *junk = gst_buffer_new_allocate(NULL, 10, NULL);
  gst_buffer_memset(junk, 0, 0x5a, 10);
  GST_BUFFER_PTS(junk) = 6000;
  GST_BUFFER_OFFSET(junk) = 8;
  ck_assert_int_eq(gst_harness_push(h, junk), GST_FLOW_OK);
  p = PullPose(h);
  ck_assert(!p.valid && p.pts_ns == 6000);
  int warnings = 0;
  while (GstMessage *m = gst_bus_pop(bus)) {
    ck_assert(GST_MESSAGE_TYPE(m) != GST_MESSAGE_ERROR);
    if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_WARNING) {
      GError *e = NULL;
      gst_message_parse_warning(m, &e, NULL);
      ck_assert_msg(strstr(e->message, "Malformed application/x-aruco-stereo") != NULL, "%s",
                    e->message);
      g_error_free(e);
      ++warnings;
    }
    gst_message_unref(m);
  }
  ck_assert_int_eq(warnings, 1);
  guint64 bad_buffers = 0;
  g_object_get(el, "bad-buffers", &bad_buffers, NULL);
  ck_assert_int_eq(bad_buffers, 1);
  Teardown(h, el, bus);
}
GST_END_TEST;

GST_START_TEST(test_wrong_image_size) {
  // In the caps.
  GstElement *el;
  GstBus *bus;
  GstHarness *h = MakeHarness(&el, &bus, "kabsch", NULL);
  gst_harness_set_src_caps_str(h, "application/x-aruco-stereo,width=640,height=480");
  sg::StereoObservation obs =
      sg::ProjectBody(sg::StereoCamera(VirtualCell()), sg::SingleMarkerBody(0, 50),
                      sg::FigureEightPose(sg::StereoCamera(VirtualCell()), 0));
  obs.width = 640;
  obs.height = 480;
  ck_assert(gst_harness_push(h, ObservationBuffer(obs)) != GST_FLOW_OK);
  std::string err = PopError(bus);
  ck_assert_msg(err.find("1920x1200") != std::string::npos &&
                    err.find("640x480") != std::string::npos &&
                    err.find("calibration.yml") != std::string::npos,
                "%s", err.c_str());
  Teardown(h, el, bus);

  // Only in the payload (caps without a size).
  h = MakeHarness(&el, &bus, "kabsch", NULL);
  gst_harness_set_src_caps_str(h, "application/x-aruco-stereo");
  ck_assert_int_eq(gst_harness_push(h, ObservationBuffer(obs)), GST_FLOW_ERROR);
  err = PopError(bus);
  ck_assert_msg(err.find("640x480") != std::string::npos, "%s", err.c_str());
  Teardown(h, el, bus);
}
GST_END_TEST;

// Bad files: the state change fails and the bus says which file and what is wrong.
static std::string StartError(const char *prop, const char *value) {
  GstElement *el = gst_element_factory_make("stereotriangulate", NULL);
  GstBus *bus = gst_bus_new();
  gst_element_set_bus(el, bus);
  g_object_set(el, "calibration", SgSourcePath("data/virtual-cell/calibration.yml").c_str(), prop,
               value, NULL);
  ck_assert_int_eq(gst_element_set_state(el, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  std::string err = PopError(bus);
  gst_element_set_state(el, GST_STATE_NULL);
  gst_element_set_bus(el, NULL);
  gst_object_unref(bus);
  gst_object_unref(el);
  return err;
}

GST_START_TEST(test_bad_files) {
  std::string err = StartError("body", "/nonexistent/tool.yml");
  ck_assert_msg(err.find("/nonexistent/tool.yml") != std::string::npos &&
                    err.find("body") != std::string::npos,
                "%s", err.c_str());
  err = StartError("calibration", "/nonexistent/calib.yml");
  ck_assert_msg(err.find("/nonexistent/calib.yml") != std::string::npos, "%s", err.c_str());
  // A body file that is not a body (the calibration file).
  err = StartError("body", SgSourcePath("data/virtual-cell/calibration.yml").c_str());
  ck_assert_msg(err.find("markers") != std::string::npos, "%s", err.c_str());
}
GST_END_TEST;

// The consistency gate: clean pairs (corner noise corner-sigma) pass; a pair whose right view
// shows the marker one frame (20 ms at 50 fps) later than the left, on the demo's figure-eight
// (8 s period, up to ~170 mm/s), is rejected as "views disagree" and counted.
GST_START_TEST(test_skewed_pairs_are_rejected) {
  sg::StereoCamera cam(VirtualCell());
  const sg::Body body = sg::LoadBody(SgSourcePath("data/virtual-cell/body.yml"));
  sg::Workspace ws;
  ws.z_toward_rig = false;
  const double sigma = 0.05, frame_phase = 0.02 / 8.0;
  const int n = 100;
  std::mt19937_64 rng(11);
  for (const double gate : {1e-6, 0.0}) {
    GstElement *el;
    GstBus *bus;
    GstHarness *h =
        MakeHarness(&el, &bus, "kabsch", "body", SgSourcePath("data/virtual-cell/body.yml").c_str(),
                    "corner-sigma", sigma, "consistency-gate", gate, NULL);
    gst_harness_set_src_caps_str(h, "application/x-aruco-stereo");
    int clean_ok = 0, skewed_rejected = 0, skewed_flagged = 0;
    double clean_max_mm = 0, skewed_pass_max_mm = 0, skewed_err_sum = 0;
    for (int i = 0; i < n; ++i) {
      const double phase = (i + 0.5) / n;
      const Eigen::Isometry3d truth = sg::FigureEightPose(cam, phase, ws);
      sg::StereoObservation clean = sg::ProjectBody(cam, body, truth);
      sg::AddCornerNoise(&clean, sigma, &rng);
      clean.sequence = 2 * i;
      gst_harness_push(h, ObservationBuffer(clean));
      sg::MarkerPose p = PullPose(h);
      if (p.valid) {
        ++clean_ok;
        clean_max_mm = std::max(clean_max_mm, PosErr(p, truth));
      }
      // The right camera's frame of the next instant, paired with this left frame.
      sg::StereoObservation skewed = clean;
      const sg::StereoObservation later =
          sg::ProjectBody(cam, body, sg::FigureEightPose(cam, phase + frame_phase, ws));
      skewed.right = later.right;
      sg::StereoObservation noisy_later;
      noisy_later.right = skewed.right;
      sg::AddCornerNoise(&noisy_later, sigma, &rng);
      skewed.right = noisy_later.right;
      skewed.sequence = 2 * i + 1;
      gst_harness_push(h, ObservationBuffer(skewed));
      p = PullPose(h);
      skewed_err_sum += PosErr(p, truth);
      if (!p.valid) ++skewed_rejected;
      if (p.flags & sg::kPoseViewsDisagree) ++skewed_flagged;
      if (p.valid) skewed_pass_max_mm = std::max(skewed_pass_max_mm, PosErr(p, truth));
    }
    guint64 counted = 0;
    g_object_get(el, "views-disagree", &counted, NULL);
    std::printf(
        "consistency-gate %g: clean pairs valid %d of %d (max error %.3f mm); skewed pairs "
        "rejected %d of %d (views disagree %d, counted %llu); skewed accepted max error %.3f "
        "mm, mean skewed error %.3f mm\n",
        gate, clean_ok, n, clean_max_mm, skewed_rejected, n, skewed_flagged,
        (unsigned long long)counted, skewed_pass_max_mm, skewed_err_sum / n);
    std::fflush(stdout);
    ck_assert_int_eq(clean_ok, n);  // 1e-6 per pair: no clean pair of 100 is rejected
    ck_assert_uint_eq(counted, skewed_flagged);
    if (gate > 0) {
      ck_assert_int_ge(skewed_flagged, n * 9 / 10);
      // What still passes is harmless: within a few times the clean error.
      ck_assert_msg(skewed_pass_max_mm < 0.1, "a skewed pair passed with %.3f mm",
                    skewed_pass_max_mm);
    } else {
      ck_assert_int_eq(skewed_flagged, 0);  // the gate is what rejects them
    }
    Teardown(h, el, bus);
  }
}
GST_END_TEST;

static Suite *stereotriangulate_suite(void) {
  Suite *s = suite_create("stereotriangulate");
  TCase *tc = tcase_create("general");
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_exact_poses);
  tcase_add_test(tc, test_body_and_invalid_poses);
  tcase_add_test(tc, test_wrong_image_size);
  tcase_add_test(tc, test_bad_files);
  tcase_add_test(tc, test_skewed_pairs_are_rejected);
  return s;
}

GST_CHECK_MAIN(stereotriangulate);
