// virtualrigsrc: caps, PTS, num-buffers, left/right pairs with identical PTS, frames equal to
// lib/render's, ground truth CSV, occlusion, live pacing and latency, clear errors.
#include <gst/check/gstharness.h>
#include <gst/video/video.h>

#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "core/kuka_rotation.h"
#include "core/pose_csv.h"
#include "render/virtual_rig.h"
#include "sgtest.h"

namespace {

std::string Calibration() { return SgSourcePath("data/virtual-cell/calibration.yml"); }

GstHarness *Source(const std::string &props) {
  const std::string desc = "virtualrigsrc calibration=" + Calibration() + " " + props;
  GstHarness *h = gst_harness_new_parse(desc.c_str());
  gst_harness_play(h);
  return h;
}

// n buffers (pulling blocks until each arrives).
std::vector<GstBuffer *> Pull(GstHarness *h, size_t n) {
  std::vector<GstBuffer *> out;
  for (size_t i = 0; i < n; ++i) {
    GstBuffer *b = gst_harness_pull(h);
    ck_assert_msg(b != nullptr, "buffer %zu missing", i);
    out.push_back(b);
  }
  return out;
}

// EOS comes next, and no buffer after the ones pulled.
void ExpectEos(GstHarness *h) {
  for (;;) {
    GstEvent *e = gst_harness_pull_event(h);
    ck_assert_msg(e != nullptr, "no EOS");
    const bool eos = GST_EVENT_TYPE(e) == GST_EVENT_EOS;
    gst_event_unref(e);
    if (eos) break;
  }
  GstBuffer *extra = gst_harness_try_pull(h);
  ck_assert_msg(extra == nullptr, "a buffer beyond num-buffers");
}

// Runs a pipeline until EOS or error; returns the error text ("" if none).
std::string RunPipeline(const std::string &desc) {
  GError *err = nullptr;
  GstElement *p = gst_parse_launch(desc.c_str(), &err);
  ck_assert_msg(p != nullptr, "parse: %s", err ? err->message : "?");
  gst_element_set_state(p, GST_STATE_PLAYING);
  GstBus *bus = gst_element_get_bus(p);
  GstMessage *m = gst_bus_timed_pop_filtered(
      bus, 60 * GST_SECOND, static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  std::string text;
  ck_assert_msg(m != nullptr, "pipeline neither finished nor failed: %s", desc.c_str());
  if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_ERROR) {
    GError *e = nullptr;
    gchar *dbg = nullptr;
    gst_message_parse_error(m, &e, &dbg);
    text = std::string(e->message) + " | " + (dbg ? dbg : "");
    g_error_free(e);
    g_free(dbg);
  }
  gst_message_unref(m);
  gst_object_unref(bus);
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(p);
  return text;
}

}  // namespace

GST_START_TEST(test_caps_pts_num_buffers) {
  GstHarness *h = Source("num-buffers=5");
  auto bufs = Pull(h, 5);
  GstCaps *caps = gst_pad_get_current_caps(h->sinkpad);
  GstVideoInfo info;
  ck_assert(gst_video_info_from_caps(&info, caps));
  ck_assert_int_eq(GST_VIDEO_INFO_FORMAT(&info), GST_VIDEO_FORMAT_GRAY8);
  ck_assert_int_eq(info.width, 1920);
  ck_assert_int_eq(info.height, 1200);
  ck_assert_int_eq(info.fps_n, 50);
  ck_assert_int_eq(info.fps_d, 1);
  gst_caps_unref(caps);
  for (size_t i = 0; i < bufs.size(); ++i) {
    ck_assert_uint_eq(GST_BUFFER_PTS(bufs[i]), i * 20 * GST_MSECOND);
    ck_assert_uint_eq(GST_BUFFER_DURATION(bufs[i]), 20 * GST_MSECOND);
    ck_assert_uint_eq(GST_BUFFER_OFFSET(bufs[i]), i);
    ck_assert_uint_eq(gst_buffer_get_size(bufs[i]), 1920 * 1200);
    gst_buffer_unref(bufs[i]);
  }
  ExpectEos(h);
  gst_harness_teardown(h);

  // another framerate downstream: PTS follow it exactly (n * 1/30 s)
  h = gst_harness_new_parse(("virtualrigsrc num-buffers=4 calibration=" + Calibration()).c_str());
  gst_harness_set_sink_caps_str(h, "video/x-raw,format=GRAY8,framerate=30/1");
  gst_harness_play(h);
  bufs = Pull(h, 4);
  ck_assert_uint_eq(GST_BUFFER_PTS(bufs[3]), gst_util_uint64_scale(3, GST_SECOND, 30));
  for (auto *b : bufs) gst_buffer_unref(b);
  gst_harness_teardown(h);
}
GST_END_TEST;

// Left and right: same PTS, different views; each frame byte-identical to lib/render's.
GST_START_TEST(test_stereo_pair) {
  const std::string common = "num-buffers=3 random-seed=4 noise=2 trajectory=figure8:period=4 ";
  GstHarness *hl = Source(common + "camera=left");
  GstHarness *hr = Source(common + "camera=right");
  auto l = Pull(hl, 3), r = Pull(hr, 3);
  sg::VirtualRigSettings s;
  s.calibration = Calibration();
  s.trajectory = "figure8:period=4";
  s.render.random_seed = 4;
  s.render.noise_sigma = 2;
  s.camera = sg::CameraSide::kRight;
  sg::VirtualRigCamera ref(s);
  std::vector<uint8_t> img(1920 * 1200);
  for (size_t i = 0; i < 3; ++i) {
    ck_assert_uint_eq(GST_BUFFER_PTS(l[i]), GST_BUFFER_PTS(r[i]));
    GstMapInfo ml, mr;
    ck_assert(gst_buffer_map(l[i], &ml, GST_MAP_READ));
    ck_assert(gst_buffer_map(r[i], &mr, GST_MAP_READ));
    ck_assert(memcmp(ml.data, mr.data, ml.size) != 0);
    ref.Render(i, static_cast<int64_t>(GST_BUFFER_PTS(r[i])), img.data(), 1920);
    ck_assert(memcmp(mr.data, img.data(), img.size()) == 0);
    gst_buffer_unmap(l[i], &ml);
    gst_buffer_unmap(r[i], &mr);
    gst_buffer_unref(l[i]);
    gst_buffer_unref(r[i]);
  }
  gst_harness_teardown(hl);
  gst_harness_teardown(hr);
}
GST_END_TEST;

GST_START_TEST(test_truth_and_occlusion) {
  const std::string dir = SgTempDir();
  const std::string truth = dir + "/truth.csv";
  const std::string body = SgSourcePath("data/virtual-cell/body.yml");
  // hidden from 40 ms to 80 ms: frames 2 and 3
  GstHarness *h = Source("num-buffers=6 noise=0 occlusion=40-80 body=" + body +
                         " trajectory=hand:random-seed=2 truth-location=" + truth);
  auto bufs = Pull(h, 6);
  ExpectEos(h);
  gst_harness_teardown(h);  // stops the element: the file is complete

  const auto rows = sg::ReadPoseCsv(truth);
  ck_assert_int_eq(rows.size(), 6);
  sg::VirtualRigSettings s;
  s.calibration = Calibration();
  s.body = body;
  s.trajectory = "hand:random-seed=2";
  sg::VirtualRigCamera ref(s);
  const std::string expect_visible[6] = {"1", "1", "0", "0", "1", "1"};
  for (size_t i = 0; i < rows.size(); ++i) {
    ck_assert_uint_eq(rows[i].t_ns, GST_BUFFER_PTS(bufs[i]));
    ck_assert(rows[i].valid);
    ck_assert_str_eq(rows[i].extra.at("frame").c_str(), std::to_string(i).c_str());
    ck_assert_str_eq(rows[i].extra.at("visible").c_str(), expect_visible[i].c_str());
    const sg::BodyPose p = ref.At(static_cast<int64_t>(rows[i].t_ns)).pose;
    SG_ASSERT_NEAR(rows[i].position_mm.x, p.position_mm.x(), 1e-5);
    SG_ASSERT_NEAR(rows[i].position_mm.z, p.position_mm.z(), 1e-5);
    const Eigen::Quaterniond q(rows[i].orientation.w, rows[i].orientation.x, rows[i].orientation.y,
                               rows[i].orientation.z);
    SG_ASSERT_NEAR(sg::AngleBetweenDeg(q, p.orientation), 0.0, 1e-5);
  }
  // hidden frames are the plain background: all one grey level (no noise)
  for (size_t i = 0; i < 6; ++i) {
    GstMapInfo m;
    ck_assert(gst_buffer_map(bufs[i], &m, GST_MAP_READ));
    size_t off_background = 0;
    for (size_t k = 0; k < m.size; ++k) off_background += m.data[k] != 70;
    if (expect_visible[i] == "0")
      ck_assert_uint_eq(off_background, 0);
    else
      ck_assert_uint_gt(off_background, 5000);
    gst_buffer_unmap(bufs[i], &m);
    gst_buffer_unref(bufs[i]);
  }
}
GST_END_TEST;

GST_START_TEST(test_live) {
  GstHarness *h = Source("num-buffers=6 is-live=true");
  // the harness's test clock holds a live source at each frame's time until cranked
  for (int i = 0; i < 3; ++i) {
    ck_assert(gst_harness_crank_single_clock_wait(h));
    GstBuffer *b = gst_harness_pull(h);
    ck_assert_uint_eq(GST_BUFFER_PTS(b), i * 20 * GST_MSECOND);
    gst_buffer_unref(b);
  }
  GstQuery *q = gst_query_new_latency();
  ck_assert(gst_pad_peer_query(h->sinkpad, q));
  gboolean live;
  GstClockTime min, max;
  gst_query_parse_latency(q, &live, &min, &max);
  ck_assert(live);
  ck_assert_uint_eq(min, 20 * GST_MSECOND);
  gst_query_unref(q);
  gst_harness_teardown(h);
  // paced by the clock: 10 frames at 100 fps cannot finish before ~90 ms of clock time
  const gint64 t0 = g_get_monotonic_time();
  const std::string err =
      RunPipeline("virtualrigsrc is-live=true num-buffers=10 calibration=" + Calibration() +
                  " ! video/x-raw,framerate=100/1 ! fakesink");
  ck_assert_str_eq(err.c_str(), "");
  ck_assert_int_ge(g_get_monotonic_time() - t0, 85000);
}
GST_END_TEST;

GST_START_TEST(test_errors) {
  const std::string dir = SgTempDir();
  auto expect = [](const std::string &desc, const char *needle) {
    const std::string err = RunPipeline(desc);
    ck_assert_msg(err.find(needle) != std::string::npos, "'%s' gave '%s'", desc.c_str(),
                  err.c_str());
  };
  expect("virtualrigsrc calibration=" + dir + "/missing.yml num-buffers=1 ! fakesink",
         "missing.yml");
  std::ofstream(dir + "/bad.yml") << "%YAML:1.0\n---\nimage_width: 640\n";
  expect("virtualrigsrc calibration=" + dir + "/bad.yml num-buffers=1 ! fakesink", "bad.yml");
  expect("virtualrigsrc calibration=" + Calibration() + " body=" + dir +
             "/nobody.yml num-buffers=1 ! fakesink",
         "nobody.yml");
  expect(
      "virtualrigsrc calibration=" + Calibration() + " trajectory=circle num-buffers=1 ! fakesink",
      "unknown trajectory");
  expect("virtualrigsrc calibration=" + Calibration() + " truth-location=" + dir +
             "/no/such/dir/t.csv num-buffers=1 ! fakesink",
         "t.csv");
  expect("virtualrigsrc calibration=" + Calibration() + " marker-id=77 num-buffers=1 ! fakesink",
         "marker id 77");
  // a size the calibration does not have: not negotiated
  const std::string err = RunPipeline("virtualrigsrc calibration=" + Calibration() +
                                      " num-buffers=1 ! video/x-raw,width=640 ! fakesink");
  ck_assert_msg(!err.empty(), "640 px wide caps accepted");
}
GST_END_TEST;

// A calibration board: the truth is the board frame's pose, where OpenCV finds the corners.
GST_START_TEST(test_board) {
  const std::string truth = SgTempDir() + "/board.csv";
  GstHarness *h = Source(
      "num-buffers=1 noise=0 board=chessboard:9x6:25 "
      "trajectory=static:a=10,b=15,c=-5 truth-location=" +
      truth);
  GstBuffer *b = gst_harness_pull(h);
  gst_harness_teardown(h);
  GstMapInfo m;
  ck_assert(gst_buffer_map(b, &m, GST_MAP_READ));
  const cv::Mat img(1200, 1920, CV_8U, m.data);
  std::vector<cv::Point2f> found;
  ck_assert(cv::findChessboardCorners(img, cv::Size(9, 6), found));
  cv::cornerSubPix(img, found, cv::Size(7, 7), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 50, 1e-4));
  gst_buffer_unmap(b, &m);
  gst_buffer_unref(b);
  const auto rows = sg::ReadPoseCsv(truth);
  ck_assert_int_eq(rows.size(), 1);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::Quaterniond(rows[0].orientation.w, rows[0].orientation.x,
                                     rows[0].orientation.y, rows[0].orientation.z)
                      .toRotationMatrix();
  pose.translation() =
      Eigen::Vector3d(rows[0].position_mm.x, rows[0].position_mm.y, rows[0].position_mm.z);
  const sg::StereoCalibration calib = sg::LoadStereoCalibration(Calibration());
  std::vector<cv::Point3d> pts;
  for (const auto &c : sg::BoardCorners(sg::ParseBoardSpec("chessboard:9x6:25"))) {
    const Eigen::Vector3d q = pose * c;
    pts.emplace_back(q.x(), q.y(), q.z());
  }
  std::vector<cv::Point2d> px;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), calib.M1, calib.D1, px);
  if (cv::norm(cv::Point2d(found[0]) - px[0]) > cv::norm(cv::Point2d(found[0]) - px.back()))
    std::reverse(found.begin(), found.end());
  double worst = 0;
  for (size_t i = 0; i < px.size(); ++i)
    worst = std::max(worst, cv::norm(cv::Point2d(found[i]) - px[i]));
  ck_assert_msg(worst < 0.2, "corner %.3f px from the truth's projection", worst);
  // the board's centre is where the trajectory puts it: the workspace centre
  Eigen::Vector3d centre(100, 62.5, 0);
  SG_ASSERT_NEAR((pose * centre).x(), 0.0, 0.5);
  SG_ASSERT_NEAR((pose * centre).z(), 860.5, 1.0);
  const std::string err = RunPipeline("virtualrigsrc calibration=" + Calibration() +
                                      " board=chessboard:9x6 num-buffers=1 ! fakesink");
  ck_assert_msg(err.find("chessboard:9x6") != std::string::npos, "%s", err.c_str());
}
GST_END_TEST;

GST_START_TEST(test_old_seed_name) {
  // "seed" alone names the seed project's baseline; the random seed is random-seed, and the
  // old property name still sets it, marked deprecated.
  GstElement *src = gst_element_factory_make("virtualrigsrc", nullptr);
  ck_assert(src != nullptr);
  guint64 v = 0;
  g_object_set(src, "seed", G_GUINT64_CONSTANT(17), nullptr);
  g_object_get(src, "random-seed", &v, nullptr);
  ck_assert(v == 17);
  GParamSpec *old = g_object_class_find_property(G_OBJECT_GET_CLASS(src), "seed");
  ck_assert(old && (old->flags & G_PARAM_DEPRECATED));
  gst_object_unref(src);
}
GST_END_TEST;

static Suite *virtualrigsrc_suite(void) {
  Suite *s = suite_create("virtualrigsrc");
  TCase *tc = tcase_create("general");
  tcase_set_timeout(tc, 120);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_caps_pts_num_buffers);
  tcase_add_test(tc, test_stereo_pair);
  tcase_add_test(tc, test_truth_and_occlusion);
  tcase_add_test(tc, test_live);
  tcase_add_test(tc, test_errors);
  tcase_add_test(tc, test_board);
  tcase_add_test(tc, test_old_seed_name);
  return s;
}

GST_CHECK_MAIN(virtualrigsrc);
