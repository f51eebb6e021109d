// lib/vision on rendered images with exact ground truth: edge-line corners (RMS and bias bounds),
// OpenCV's refiners for comparison, no false markers on clutter, accepted ids, ROI tracking and
// its fall-back, multi-marker bodies, the two-worker stereo detector, and the pairing rules.
#include <cmath>
#include <cstdlib>
#include <opencv2/aruco.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <stdexcept>
#include <string>

#include "geometry/camera_model.h"
#include "sgtest.h"
#include "vision/marker_detector.h"
#include "vision/stereo_detector.h"
#include "vision/stereo_pairing.h"
#include "vision_fixtures.h"

namespace {

struct Cell {
  sg::StereoCalibration calib = sgtest::VirtualCellCalibration(SgSourcePath(""));
  sg::StereoCamera cam{calib};
};

// Poses spread over the figure-eight (its period is 8 s).
std::vector<sg::BodyPose> Poses(const sg::StereoCalibration &calib, const sg::Body &body, int n) {
  auto traj = sg::MakeTrajectory("figure8", sg::MakeTrajectoryFrame(calib, body));
  std::vector<sg::BodyPose> out;
  for (int i = 0; i < n; ++i) out.push_back(traj->At(static_cast<int64_t>(i) * 8000000000 / n));
  return out;
}

sgtest::CornerStats Measure(const Cell &cell, const sg::Body &body, sg::DetectorConfig cfg,
                            const sg::RenderOptions &opt, int n, int expect_per_frame) {
  sg::CameraRenderer ren(cell.calib, sg::CameraSide::kLeft, body, opt);
  sg::MarkerDetector det(cfg);
  sgtest::CornerStats st;
  int i = 0;
  for (const auto &pose : Poses(cell.calib, body, n)) {
    const cv::Mat img = ren.Render(pose, i++);
    const auto truth = sgtest::TruthCorners(ren, body, pose);
    const auto found = det.Detect(img);
    if (expect_per_frame > 0)
      ck_assert_msg(static_cast<int>(found.size()) == expect_per_frame, "frame %d: %zu markers", i,
                    found.size());
    for (const auto &m : found) {
      ck_assert_msg(truth.count(m.id), "false marker id %d", m.id);
      st.Add(m, truth.at(m.id));
    }
  }
  return st;
}

}  // namespace

GST_START_TEST(test_edge_corners_clean) {
  Cell cell;
  const sg::Body body = sg::SingleMarkerBody(0, 50.0);
  sg::DetectorConfig cfg;
  cfg.lens = cell.cam.left();
  const auto edge = Measure(cell, body, cfg, {}, 12, 1);
  ck_assert_msg(edge.rms() < 0.05, "edge RMS %.4f px", edge.rms());
  ck_assert_msg(std::fabs(edge.bias()) < 0.02, "edge bias %.4f px", edge.bias());
  ck_assert_msg(edge.max_err < 0.1, "edge max %.4f px", edge.max_err);
  // OpenCV's SUBPIX on the same frames: biased towards the centre, several times worse.
  cfg.refinement = sg::CornerRefinement::kSubpix;
  const auto sub = Measure(cell, body, cfg, {}, 12, 1);
  ck_assert_msg(sub.bias() > 0.05, "SUBPIX bias %.4f px (expected inward)", sub.bias());
  ck_assert_msg(sub.rms() > 3 * edge.rms(), "SUBPIX %.4f vs edge %.4f px", sub.rms(), edge.rms());
  // Without the lens model the lines are fitted in raw pixels: still good, a little worse.
  cfg.refinement = sg::CornerRefinement::kEdge;
  cfg.lens.reset();
  const auto raw = Measure(cell, body, cfg, {}, 12, 1);
  ck_assert_msg(raw.rms() < 0.05, "raw-pixel edge RMS %.4f px", raw.rms());
}
GST_END_TEST;

GST_START_TEST(test_edge_corners_blur_noise) {
  Cell cell;
  const sg::Body body = sg::SingleMarkerBody(3, 50.0);
  sg::RenderOptions opt;
  opt.blur_sigma_px = 0.8;
  opt.noise_sigma = 2.0;
  opt.vignetting = 0.3;
  opt.random_seed = 11;
  sg::DetectorConfig cfg;
  cfg.lens = cell.cam.left();
  const auto st = Measure(cell, body, cfg, opt, 12, 1);
  ck_assert_msg(st.rms() < 0.05, "RMS %.4f px", st.rms());
  ck_assert_msg(std::fabs(st.bias()) < 0.02, "bias %.4f px", st.bias());
}
GST_END_TEST;

GST_START_TEST(test_all_refiners_run) {
  Cell cell;
  const sg::Body body = sg::SingleMarkerBody(0, 50.0);
  // Bounds about 2x the RMS measured on this deterministic frame (issue 15): none 0.106 px,
  // contour 0.778 px, apriltag 0.654 px.
  const std::pair<sg::CornerRefinement, double> bounds[] = {{sg::CornerRefinement::kNone, 0.25},
                                                            {sg::CornerRefinement::kContour, 1.5},
                                                            {sg::CornerRefinement::kAprilTag, 1.3}};
  for (const auto &rb : bounds) {
    sg::DetectorConfig cfg;
    cfg.refinement = rb.first;
    const auto st = Measure(cell, body, cfg, {}, 1, 1);
    std::printf("%s: corner RMS %.4f px (bound %.3f)\n", sg::CornerRefinementName(rb.first),
                st.rms(), rb.second);
    ck_assert_msg(st.rms() < rb.second, "%s RMS %.4f px", sg::CornerRefinementName(rb.first),
                  st.rms());
  }
  ck_assert(sg::ParseCornerRefinement("edge") == sg::CornerRefinement::kEdge);
  ck_assert(sg::ParseCornerRefinement("subpix") == sg::CornerRefinement::kSubpix);
  bool threw = false;
  try {
    sg::ParseCornerRefinement("bogus");
  } catch (const std::invalid_argument &e) {
    threw = std::string(e.what()).find("bogus") != std::string::npos;
  }
  ck_assert(threw);
}
GST_END_TEST;

GST_START_TEST(test_no_false_markers_on_clutter) {
  Cell cell;
  const sg::Body body = sg::SingleMarkerBody(0, 50.0);
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    sg::RenderOptions opt;
    opt.clutter = true;
    opt.noise_sigma = 1.5;
    opt.random_seed = seed;
    sg::CameraRenderer ren(cell.calib, sg::CameraSide::kLeft, body, opt);
    cv::Mat img(ren.height(), ren.width(), CV_8UC1);
    ren.Render(nullptr, seed, img.data, img.step);  // background only
    for (auto r : {sg::CornerRefinement::kEdge, sg::CornerRefinement::kNone}) {
      sg::DetectorConfig cfg;
      cfg.refinement = r;
      cfg.min_marker_px = 24;  // more permissive than the default
      sg::MarkerDetector det(cfg);
      const auto found = det.Detect(img);
      ck_assert_msg(found.empty(), "seed %d: %zu false markers (first id %d)", int(seed),
                    found.size(), found.empty() ? -1 : found[0].id);
    }
  }
  // Pure noise at several contrasts: nothing either.
  cv::RNG rng(5);
  for (double sigma : {10.0, 40.0, 90.0}) {
    cv::Mat noise(1200, 1920, CV_8UC1);
    rng.fill(noise, cv::RNG::NORMAL, 128, sigma);
    sg::DetectorConfig cfg;
    cfg.min_marker_px = 24;
    ck_assert_msg(sg::MarkerDetector(cfg).Detect(noise).empty(), "marker in noise %.0f", sigma);
  }
  // With the marker in the clutter: exactly that one.
  sg::RenderOptions opt;
  opt.clutter = true;
  opt.random_seed = 3;
  sg::DetectorConfig cfg;
  cfg.lens = cell.cam.left();
  const auto st = Measure(cell, body, cfg, opt, 6, 1);
  ck_assert_msg(st.rms() < 0.05, "RMS on clutter %.4f px", st.rms());
}
GST_END_TEST;

GST_START_TEST(test_accepted_ids) {
  Cell cell;
  const sg::Body body = sg::SingleMarkerBody(5, 50.0);
  sg::CameraRenderer ren(cell.calib, sg::CameraSide::kLeft, body);
  const cv::Mat img = ren.Render(Poses(cell.calib, body, 1)[0]);
  sg::DetectorConfig cfg;
  cfg.ids = sg::ParseIdList("1, 2,3");
  sg::DetectionStats st;
  ck_assert(sg::MarkerDetector(cfg).Detect(img, &st).empty());
  ck_assert_int_eq(st.rejected_ids, 1);
  cfg.ids = sg::ParseIdList("5");
  auto found = sg::MarkerDetector(cfg).Detect(img);
  ck_assert_uint_eq(found.size(), 1);
  ck_assert_int_eq(found[0].id, 5);
  cfg.ids.clear();
  ck_assert_uint_eq(sg::MarkerDetector(cfg).Detect(img).size(), 1);
  // Too small for min-marker-size: ignored.
  cfg.min_marker_px = 400;
  ck_assert(sg::MarkerDetector(cfg).Detect(img).empty());
  // Id list parsing.
  ck_assert(sg::ParseIdList("").empty());
  ck_assert_str_eq(sg::FormatIdList(sg::ParseIdList("7,3, 3")).c_str(), "3,7");
  for (const char *bad : {"1,,2", "a", "-1", "1.5"}) {
    bool threw = false;
    try {
      sg::ParseIdList(bad);
    } catch (const std::invalid_argument &) {
      threw = true;
    }
    ck_assert_msg(threw, "'%s' accepted", bad);
  }
  bool threw = false;
  try {
    sg::DetectorConfig c;
    c.dictionary = "DICT_BOGUS";
    sg::MarkerDetector d(c);
  } catch (const std::invalid_argument &e) {
    threw = std::string(e.what()).find("DICT_BOGUS") != std::string::npos;
  }
  ck_assert(threw);
}
GST_END_TEST;

GST_START_TEST(test_tracking_roi_and_loss) {
  Cell cell;
  const sg::Body body = sg::SingleMarkerBody(0, 50.0);
  sg::CameraRenderer ren(cell.calib, sg::CameraSide::kLeft, body);
  auto traj = sg::MakeTrajectory("figure8", sg::MakeTrajectoryFrame(cell.calib, body));
  sg::DetectorConfig cfg;
  sg::MarkerDetector det(cfg);
  sg::DetectionStats st;
  const cv::Mat a = ren.Render(traj->At(0), 0);
  ck_assert_uint_eq(det.Detect(a, &st).size(), 1);
  ck_assert(!st.tracked);  // first frame: full search
  const cv::Rect roi = det.NextRoi(a.size());
  ck_assert(roi.area() > 0 && roi.area() < a.size().area() / 4);
  // Consecutive frames at 50 fps: found inside the ROI.
  for (int i = 1; i <= 5; ++i) {
    const cv::Mat f = ren.Render(traj->At(i * 20000000LL), i);
    const auto found = det.Detect(f, &st);
    ck_assert_uint_eq(found.size(), 1);
    ck_assert_msg(st.tracked && !st.fell_back, "frame %d not tracked", i);
  }
  // Marker hidden: the ROI finds nothing, the full frame neither; tracking is dropped.
  cv::Mat empty(ren.height(), ren.width(), CV_8UC1);
  ren.Render(nullptr, 9, empty.data, empty.step);
  ck_assert(det.Detect(empty, &st).empty());
  ck_assert(st.fell_back);
  ck_assert(det.NextRoi(empty.size()).area() == 0);
  // It reappears far away (half a period later): full-frame search finds it at once.
  const cv::Mat far = ren.Render(traj->At(2000000000LL), 10);
  ck_assert_uint_eq(det.Detect(far, &st).size(), 1);
  ck_assert(!st.tracked);
  // A jump outside the ROI while tracking: the ROI misses, the fall-back finds it.
  const cv::Mat back = ren.Render(traj->At(6000000000LL), 11);
  ck_assert_uint_eq(det.Detect(back, &st).size(), 1);
  ck_assert(st.fell_back);
}
GST_END_TEST;

GST_START_TEST(test_multi_marker_body) {
  Cell cell;
  const sg::Body body = sg::LoadBody(SgSourcePath("data/virtual-cell/body.yml"));
  sg::DetectorConfig cfg;
  cfg.lens = cell.cam.left();
  const auto st = Measure(cell, body, cfg, {}, 8, 0);
  ck_assert_msg(st.markers >= 8, "only %zu markers in 8 frames", st.markers);
  ck_assert_msg(st.rms() < 0.05, "RMS %.4f px", st.rms());
  ck_assert_msg(std::fabs(st.bias()) < 0.02, "bias %.4f px", st.bias());
}
GST_END_TEST;

// Real photographs (OpenCV's tutorial photos from Debian's opencv-doc, fetched by
// scripts/fetch-photos.sh, which scripts/test.sh runs): with the default settings, every id
// OpenCV's standard detector finds is found, and no other. The 640x480 photo's markers are
// 23 px and up (the automatic size floor there: 13 px). Without the fall-back the ArUco3 path
// finds 1 of the 6.
GST_START_TEST(test_real_photos_as_the_standard_detector) {
  const char *env = std::getenv("SG_PHOTO_DIR");
  const std::string dir = env && *env ? env : "/var/cache/sensorguide/opencv-doc";
  const auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_6X6_250);
  int photos = 0, standard_total = 0;
  for (const char *name :
       {"singlemarkersoriginal.jpg", "singlemarkersrejected.jpg", "singlemarkersdetection.jpg",
        "singlemarkerssource.png", "charucoboard.jpg"}) {
    const cv::Mat gray = cv::imread(dir + "/" + name, cv::IMREAD_GRAYSCALE);
    ck_assert_msg(!gray.empty(), "%s/%s is missing: run scripts/fetch-photos.sh", dir.c_str(),
                  name);
    std::vector<std::vector<cv::Point2f>> corners;
    std::vector<int> ids;
    cv::aruco::detectMarkers(gray, dict, corners, ids);
    const std::set<int> standard(ids.begin(), ids.end());
    sg::DetectorConfig cfg;
    cfg.dictionary = "DICT_6X6_250";
    sg::DetectionStats st;
    std::set<int> ours;
    for (const auto &m : sg::MarkerDetector(cfg).Detect(gray, &st)) ours.insert(m.id);
    for (int id : standard) ck_assert_msg(ours.count(id), "%s: id %d missed", name, id);
    for (int id : ours) ck_assert_msg(standard.count(id), "%s: id %d is not there", name, id);
    if (std::string(name) == "singlemarkersoriginal.jpg") {
      ck_assert_uint_eq(standard.size(), 6);
      ck_assert(st.standard_search);
      cfg.fallback = false;
      const size_t fast = sg::MarkerDetector(cfg).Detect(gray).size();
      ck_assert_msg(fast < standard.size(),
                    "the fast path alone found %zu: the photo no longer "
                    "shows what the fall-back is for",
                    fast);
      ck_assert_int_eq(st.fallback_found, int(standard.size() - fast));
    }
    standard_total += int(standard.size());
    ++photos;
  }
  ck_assert_int_eq(photos, 5);
  ck_assert_int_ge(standard_total, 30);  // 6 + 6 + 1 + 6 + 17 on OpenCV 4.6
}
GST_END_TEST;

// A frame without a marker: the standard search runs once, then waits kFallbackIdleFrames
// frames; a marker searched in the tracking region is never searched again.
GST_START_TEST(test_fallback_rate) {
  Cell cell;
  const sg::Body body = sg::SingleMarkerBody(0, 50.0);
  sg::CameraRenderer ren(cell.calib, sg::CameraSide::kLeft, body);
  const cv::Mat empty(1200, 1920, CV_8UC1, cv::Scalar(128));
  sg::MarkerDetector det(sg::DetectorConfig{});
  sg::DetectionStats st;
  int runs = 0;
  const int frames = 3 * sg::MarkerDetector::kFallbackIdleFrames;
  for (int i = 0; i < frames; ++i) {
    det.Detect(empty, &st);
    runs += st.standard_search ? 1 : 0;
  }
  ck_assert_int_eq(runs, 3);
  // Tracked: the region finds the marker, no standard search.
  const auto poses = Poses(cell.calib, body, 400);  // 20 ms apart
  int tracked = 0;
  for (int i = 0; i < 4; ++i) {
    ck_assert_uint_eq(det.Detect(ren.Render(poses[i], i), &st).size(), 1);
    if (st.tracked) {
      ++tracked;
      ck_assert(!st.standard_search);
    }
  }
  ck_assert_int_ge(tracked, 3);
}
GST_END_TEST;

GST_START_TEST(test_stereo_detector) {
  Cell cell;
  const sg::Body body = sg::SingleMarkerBody(0, 50.0);
  sg::CameraRenderer rl(cell.calib, sg::CameraSide::kLeft, body);
  sg::CameraRenderer rr(cell.calib, sg::CameraSide::kRight, body);
  sg::DetectorConfig l, r;
  l.lens = cell.cam.left();
  r.lens = cell.cam.right();
  sg::StereoDetector sd(l, r);
  sgtest::CornerStats st[2];
  int i = 0;
  for (const auto &pose : Poses(cell.calib, body, 6)) {
    const cv::Mat a = rl.Render(pose, i), b = rr.Render(pose, i);
    ++i;
    sg::GrayView ga{a.data, a.cols, a.rows, a.step}, gb{b.data, b.cols, b.rows, b.step};
    sg::ViewResult ra, rb;
    sd.Process(&ga, &gb, &ra, &rb);
    ck_assert_uint_eq(ra.markers.size(), 1);
    ck_assert_uint_eq(rb.markers.size(), 1);
    st[0].Add(ra.markers[0], sgtest::TruthCorners(rl, body, pose).at(0));
    st[1].Add(rb.markers[0], sgtest::TruthCorners(rr, body, pose).at(0));
    // One view absent: only the other is processed.
    sd.Process(nullptr, &gb, &ra, &rb);
    ck_assert(ra.markers.empty());
    ck_assert_uint_eq(rb.markers.size(), 1);
  }
  for (auto &s : st) ck_assert_msg(s.rms() < 0.05, "RMS %.4f", s.rms());
}
GST_END_TEST;

GST_START_TEST(test_pairing_rules) {
  using sg::PairAction;
  sg::StereoPairer p(5);
  auto heads = [](bool hl, uint64_t tl, bool hr, uint64_t tr) {
    sg::PairHeads h;
    h.has[0] = hl, h.t[0] = tl, h.has[1] = hr, h.t[1] = tr;
    return h;
  };
  ck_assert(p.Decide(heads(true, 100, true, 100)).action == PairAction::kPair);
  ck_assert(p.Decide(heads(true, 100, true, 105)).action == PairAction::kPair);
  sg::PairDecision d = p.Decide(heads(true, 100, true, 106));
  ck_assert(d.action == PairAction::kDrop && d.view == 0);
  d = p.Decide(heads(true, 110, true, 100));
  ck_assert(d.action == PairAction::kDrop && d.view == 1);
  ck_assert(p.Decide(heads(true, 100, false, 0)).action == PairAction::kWait);
  sg::PairHeads h = heads(true, 100, false, 0);
  h.timeout = true;
  d = p.Decide(h);
  ck_assert(d.action == PairAction::kSingle && d.view == 0);
  h.timeout = false;
  h.eos[1] = true;
  ck_assert(p.Decide(h).action == PairAction::kSingle);
  h = heads(false, 0, false, 0);
  h.timeout = true;
  ck_assert(p.Decide(h).action == PairAction::kAdvance);
  h.timeout = false;
  h.eos[0] = h.eos[1] = true;
  ck_assert(p.Decide(h).action == PairAction::kEos);
  // After a left-only pair at 100, the right partner at 103 is late; 120 is not.
  const bool present[2] = {true, false};
  const uint64_t t[2] = {100, 0};
  p.Emitted(present, t);
  d = p.Decide(heads(false, 0, true, 103));
  ck_assert(d.action == PairAction::kDrop && d.view == 1);
  ck_assert(p.Decide(heads(true, 120, true, 120)).action == PairAction::kPair);
  // A left frame not newer than the last one sent is dropped.
  d = p.Decide(heads(true, 100, true, 100));
  ck_assert(d.action == PairAction::kDrop && d.view == 0);
}
GST_END_TEST;

GST_START_TEST(test_detection_window) {
  // arucostereo-stats' figures: means per searched view and per pair, reset per interval.
  sg::DetectionWindow w;
  sg::ViewResult a, b, c;
  a.ms = 2, a.cpu_ms = 1, a.stats.tracked = true, a.stats.rejected_ids = 1;
  b.ms = 4, b.cpu_ms = 3, b.stats.rejected_small = 2;
  c.ms = 3, c.cpu_ms = 2, c.stats.tracked = true, c.stats.rejected_edges = 4;
  w.AddView(0, a);
  w.AddView(0, b);
  w.AddView(1, c);
  w.AddPair(5);
  w.AddPair(7);
  sg::DetectionWindow::Summary s = w.Summarize();
  SG_ASSERT_NEAR(s.view_ms[0], 3, 1e-12);
  SG_ASSERT_NEAR(s.view_ms[1], 3, 1e-12);
  SG_ASSERT_NEAR(s.tracked[0], 0.5, 1e-12);
  SG_ASSERT_NEAR(s.tracked[1], 1, 1e-12);
  SG_ASSERT_NEAR(s.pair_ms, 6, 1e-12);
  SG_ASSERT_NEAR(s.pair_ms_max, 7, 1e-12);
  SG_ASSERT_NEAR(s.pair_cpu_ms, 3, 1e-12);  // (1 + 3 + 2) CPU ms over 2 pairs
  ck_assert_int_eq(s.rejected, 7);
  w.Reset();
  s = w.Summarize();
  ck_assert(s.view_ms[0] == 0 && s.pair_ms == 0 && s.pair_ms_max == 0 && s.rejected == 0);
  ck_assert(s.tracked[0] == 0 && s.tracked[1] == 0);
}
GST_END_TEST;

GST_START_TEST(test_resolve_stereo_configs) {
  // The element's settings become each view's configuration, bad ones named.
  sg::DetectorConfig base;
  base.min_marker_px = 30;
  const auto cfgs =
      sg::ResolveStereoConfigs(base, "DICT_6X6_250", "3, 1,2", std::nullopt, std::nullopt);
  for (const sg::DetectorConfig &c : cfgs) {
    ck_assert_str_eq(c.dictionary.c_str(), "DICT_6X6_250");
    ck_assert(c.ids == std::set<int>({1, 2, 3}));
    SG_ASSERT_NEAR(c.min_marker_px, 30, 0);
    ck_assert(!c.lens);
  }
  auto fails = [&](const char *dict, const char *ids, const char *prefix) {
    try {
      sg::ResolveStereoConfigs(base, dict, ids, std::nullopt, std::nullopt);
    } catch (const std::invalid_argument &e) {
      ck_assert_msg(std::string(e.what()).rfind(prefix, 0) == 0, "%s", e.what());
      return;
    }
    ck_abort_msg("accepted dictionary %s ids %s", dict, ids);
  };
  fails("DICT_NOPE", "", "dictionary: ");
  fails("DICT_4X4_50", "1,x", "ids: ");
}
GST_END_TEST;

static Suite *vision_suite(void) {
  Suite *s = suite_create("vision");
  TCase *tc = tcase_create("general");
  tcase_set_timeout(tc, 120);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_edge_corners_clean);
  tcase_add_test(tc, test_edge_corners_blur_noise);
  tcase_add_test(tc, test_all_refiners_run);
  tcase_add_test(tc, test_no_false_markers_on_clutter);
  tcase_add_test(tc, test_accepted_ids);
  tcase_add_test(tc, test_tracking_roi_and_loss);
  tcase_add_test(tc, test_multi_marker_body);
  tcase_add_test(tc, test_real_photos_as_the_standard_detector);
  tcase_add_test(tc, test_fallback_rate);
  tcase_add_test(tc, test_stereo_detector);
  tcase_add_test(tc, test_pairing_rules);
  tcase_add_test(tc, test_detection_window);
  tcase_add_test(tc, test_resolve_stereo_configs);
  return s;
}

GST_CHECK_MAIN(vision);
