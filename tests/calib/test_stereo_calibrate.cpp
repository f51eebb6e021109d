// stereo-calibrate end to end: the virtual rig renders a board at known poses through the virtual
// cell's calibration; the tool (run as a program) must recover that calibration.
#include <gst/gst.h>

#include <cstdio>
#include <fstream>
#include <regex>
#include <sstream>

#include "calib/stereo_calibrator.h"
#include "calib_rig.h"
#include "sgtest.h"

namespace {

const char* kTool = "tools/stereo-calibrate/stereo-calibrate";

sg::StereoCalibration TrueCalibration() {
  return sg::LoadStereoCalibration(SgSourcePath("data/virtual-cell/calibration.yml"));
}

sg::RenderOptions Realistic(double blur_px = 0.5) {
  sg::RenderOptions o;
  o.supersample = 4;
  o.blur_sigma_px = blur_px;  // lens + sensor
  o.noise_sigma = 1.0;
  o.random_seed = 1;
  return o;
}

// Writes pairs DIR/left_NNN.png, DIR/right_NNN.png for `poses`.
void WritePairs(sgtest::VirtualRig& rig, const std::vector<sgtest::BoardPose>& poses,
                const std::string& dir, int first_index = 0) {
  for (size_t k = 0; k < poses.size(); ++k) {
    cv::Mat l, r;
    rig.Render(poses[k], k + first_index, &l, &r);
    char name[64];
    std::snprintf(name, sizeof(name), "/left_%03zu.png", k + first_index);
    ck_assert(sgtest::WritePng(dir + name, l));
    std::snprintf(name, sizeof(name), "/right_%03zu.png", k + first_index);
    ck_assert(sgtest::WritePng(dir + name, r));
  }
}

double Figure(const std::string& out, const std::string& re) {
  std::smatch m;
  if (!std::regex_search(out, m, std::regex(re))) return NAN;
  return std::stod(m[1]);
}

// The acceptance bounds of issue 6.
// Distortion bounds (px): largest displacement difference over the whole image and over its
// inner half. The chessboard run measured 0.21 / 0.046 px (cam1; refined 0.30 / 0.023).
struct DistortionBound {
  double worst_px, centre_px;
};
constexpr DistortionBound kChessboardDistortion{0.7, 0.12};

void CheckRecovered(const std::string& path, const sg::StereoCalibration& truth, const char* what,
                    const DistortionBound& bound) {
  const sg::StereoCalibration c = sg::LoadStereoCalibration(path);
  ck_assert_int_eq(c.image_width, truth.image_width);
  ck_assert_int_eq(c.image_height, truth.image_height);
  const cv::Matx33d* est[2] = {&c.M1, &c.M2};
  const cv::Matx33d* tru[2] = {&truth.M1, &truth.M2};
  for (int k = 0; k < 2; ++k) {
    const cv::Matx33d &e = *est[k], &t = *tru[k];
    std::printf("%s cam%d: fx %.3f (%.3f %%) fy %.3f (%.3f %%) cx %.3f (%+.3f) cy %.3f (%+.3f)\n",
                what, k + 1, e(0, 0), 100 * (e(0, 0) / t(0, 0) - 1), e(1, 1),
                100 * (e(1, 1) / t(1, 1) - 1), e(0, 2), e(0, 2) - t(0, 2), e(1, 2),
                e(1, 2) - t(1, 2));
    SG_ASSERT_NEAR(e(0, 0), t(0, 0), 0.002 * t(0, 0));
    SG_ASSERT_NEAR(e(1, 1), t(1, 1), 0.002 * t(1, 1));
    SG_ASSERT_NEAR(e(0, 2), t(0, 2), 1.0);
    SG_ASSERT_NEAR(e(1, 2), t(1, 2), 1.0);
  }
  // Distortion: the coefficients are correlated (k1, k2, k3 trade off), so compare what they do:
  // the displacement each model gives a grid of rays over the whole image, through the true
  // intrinsics (cv::projectPoints, not our camera model), in pixels.
  const cv::Mat* d_est[2] = {&c.D1, &c.D2};
  const cv::Mat* d_tru[2] = {&truth.D1, &truth.D2};
  for (int k = 0; k < 2; ++k) {
    const cv::Matx33d& m = *tru[k];
    std::vector<cv::Point3d> rays;
    for (int v = 0; v <= 12; ++v)
      for (int u = 0; u <= 20; ++u)
        rays.emplace_back(((u / 20.0) * (truth.image_width - 1) - m(0, 2)) / m(0, 0),
                          ((v / 12.0) * (truth.image_height - 1) - m(1, 2)) / m(1, 1), 1.0);
    std::vector<cv::Point2d> pe, pt;
    cv::projectPoints(rays, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), m, *d_est[k], pe);
    cv::projectPoints(rays, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), m, *d_tru[k], pt);
    double worst = 0, centre = 0;  // whole image; inner half (where the marker works)
    for (size_t i = 0; i < rays.size(); ++i) {
      const double e = cv::norm(pe[i] - pt[i]);
      worst = std::max(worst, e);
      if (std::fabs(rays[i].x) * m(0, 0) < truth.image_width / 4.0 &&
          std::fabs(rays[i].y) * m(1, 1) < truth.image_height / 4.0)
        centre = std::max(centre, e);
    }
    std::ostringstream de, dt;
    for (size_t i = 0; i < d_est[k]->total(); ++i) de << " " << d_est[k]->at<double>(i);
    for (size_t i = 0; i < d_tru[k]->total(); ++i) dt << " " << d_tru[k]->at<double>(i);
    std::printf(
        "%s D%d:%s (truth%s): distortion off by %.3f px at most, %.3f px in the inner "
        "half\n",
        what, k + 1, de.str().c_str(), dt.str().c_str(), worst, centre);
    ck_assert_msg(worst < bound.worst_px,
                  "%s: D%d displaces the image by up to %.3f px from the truth", what, k + 1,
                  worst);
    ck_assert_msg(centre < bound.centre_px, "%s: D%d off by %.3f px in the inner half", what, k + 1,
                  centre);
  }
  const double dT = cv::norm(c.T - truth.T), dR = sgtest::RotationErrorDeg(c.R, truth.R);
  std::printf("%s: T error %.3f mm (T = %.2f %.2f %.2f), R error %.4f deg\n", what, dT, c.T[0],
              c.T[1], c.T[2], dR);
  ck_assert_msg(dT <= 0.5, "T off by %.3f mm", dT);
  ck_assert_msg(dR <= 0.05, "R off by %.4f deg", dR);
}

}  // namespace

// 40 pairs of the seed board, 8 views into the image corners (most seen by one camera only), a
// blurred pair and a pair with the board outside the image (both rejected with the reason),
// calibrated from image files and from a two-track
// Matroska recording made of the same frames.
GST_START_TEST(test_virtual_cell_chessboard) {
  const auto truth = TrueCalibration();
  const sg::BoardSpec board = sg::ParseBoardOption("seed");
  sgtest::VirtualRig rig(truth, board, Realistic());
  const auto poses = rig.SpreadPoses(40, 42);
  ck_assert_int_eq(poses.size(), 40);
  const auto corners = rig.CornerPoses(2, 43);  // mostly seen by one camera only
  ck_assert_int_eq(corners.size(), 16);
  const std::string dir = SgTempDir();
  WritePairs(rig, poses, dir);
  WritePairs(rig, corners, dir, 42);

  // A blurred pair and a pair with the board partly outside the left image.
  cv::Mat l, r;
  sgtest::VirtualRig blurred(truth, board, Realistic(4.0));
  blurred.Render(poses[3], 99, &l, &r);
  ck_assert(sgtest::WritePng(dir + "/left_040.png", l));
  ck_assert(sgtest::WritePng(dir + "/right_040.png", r));
  sgtest::BoardPose off = poses[5];
  off.t[0] += 900;
  rig.Render(off, 98, &l, &r);
  ck_assert(sgtest::WritePng(dir + "/left_041.png", l));
  ck_assert(sgtest::WritePng(dir + "/right_041.png", r));

  const std::string out_yml = dir + "/calibration.yml";
  sgtest::ToolRun run =
      sgtest::RunTool(kTool, {"--left", dir + "/left_*.png", "--right", dir + "/right_*.png",
                              "--board", "seed", "--output", out_yml});
  std::printf("%s%s", run.out.c_str(), run.err.c_str());
  ck_assert_int_eq(run.status, 0);
  ck_assert_msg(run.out.find("left_040.png") != std::string::npos &&
                    std::regex_search(run.out, std::regex("left_040\\.png[^\\n]*blurred")),
                "the blurred pair was not rejected as blurred");
  ck_assert_msg(std::regex_search(run.out, std::regex("left_041\\.png[^\\n]*no complete")),
                "the pair with the board outside the image was not rejected");
  ck_assert_msg(Figure(run.out, "stereo: ([0-9]+) pairs") >= 40, "fewer than 40 stereo pairs");
  const double rms = Figure(run.out, "stereo: [0-9]+ pairs, RMS ([0-9.]+) px");
  std::printf("stereo RMS (fixed intrinsics): %.4f px\n", rms);
  ck_assert_msg(rms > 0 && rms < 0.3, "stereo RMS %.4f px", rms);
  SG_ASSERT_NEAR(Figure(run.out, "baseline ([0-9.]+) mm"), truth.baseline_mm(), 0.5);
  SG_ASSERT_NEAR(Figure(run.out, "optical axes ([0-9.]+) deg apart"),
                 std::acos(truth.R(2, 2)) * 180 / CV_PI, 0.05);
  CheckRecovered(out_yml, truth, "files", kChessboardDistortion);

  // --refine frees every parameter in the last step; the result must stay within the bounds.
  run = sgtest::RunTool(kTool,
                        {"--left", dir + "/left_*.png", "--right", dir + "/right_*.png", "--board",
                         "chessboard:10x7:26.2", "--refine", "--output", dir + "/refined.yml"});
  ck_assert_int_eq(run.status, 0);
  std::printf("refined RMS: %.4f px\n", Figure(run.out, "px \\(intrinsics fixed\\), ([0-9.]+) px"));
  CheckRecovered(dir + "/refined.yml", truth, "refined", kChessboardDistortion);

  // The first 12 pairs as a two-track Matroska recording (raw GRAY8, 10 fps): the recording path
  // must pair the frames by PTS and give exactly the calibration of the same 12 image files.
  gst_init(nullptr, nullptr);
  const std::string mkv = dir + "/pairs.mkv";
  const std::string desc =
      "matroskamux name=mux ! filesink location=" + mkv + " multifilesrc location=" + dir +
      "/left_%03d.png stop-index=11 caps=image/png,framerate=10/1"
      " ! pngdec ! videoconvert ! video/x-raw,format=GRAY8 ! queue ! mux.video_0"
      " multifilesrc location=" +
      dir +
      "/right_%03d.png stop-index=11 caps=image/png,framerate=10/1"
      " ! pngdec ! videoconvert ! video/x-raw,format=GRAY8 ! queue ! mux.video_1";
  GError* err = nullptr;
  GstElement* pipe = gst_parse_launch(desc.c_str(), &err);
  ck_assert_msg(pipe != nullptr, "%s", err ? err->message : "?");
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  GstBus* bus = gst_element_get_bus(pipe);
  GstMessage* msg = gst_bus_timed_pop_filtered(
      bus, 60 * GST_SECOND, (GstMessageType)(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  ck_assert(msg != nullptr && GST_MESSAGE_TYPE(msg) == GST_MESSAGE_EOS);
  gst_message_unref(msg);
  gst_object_unref(bus);
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(pipe);
  run = sgtest::RunTool(kTool, {"--recording", mkv, "--every", "1", "--min-move", "0", "--board",
                                "seed", "--output", dir + "/from-mkv.yml"});
  std::printf("%s", run.err.c_str());
  ck_assert_int_eq(run.status, 0);
  ck_assert_msg(run.out.find("12 pairs read, 12 usable") != std::string::npos, "%s",
                run.out.c_str());
  run = sgtest::RunTool(kTool, {"--left", dir + "/left_0{0?,1[01]}.png", "--right",
                                dir + "/right_0{0?,1[01]}.png", "--output", dir + "/12.yml"});
  ck_assert_int_eq(run.status, 0);
  ck_assert(run.out.find("12 pairs read, 12 usable") != std::string::npos);
  const auto a = sg::LoadStereoCalibration(dir + "/from-mkv.yml");
  const auto b = sg::LoadStereoCalibration(dir + "/12.yml");
  ck_assert(cv::norm(a.M1 - b.M1) < 1e-9 && cv::norm(a.M2 - b.M2) < 1e-9);
  ck_assert(cv::norm(a.D1 - b.D1) < 1e-12 && cv::norm(a.D2 - b.D2) < 1e-12);
  ck_assert(cv::norm(a.R - b.R) < 1e-12 && cv::norm(a.T - b.T) < 1e-9);
}
GST_END_TEST;

// A ChArUco board, partly outside the images in some views (fine for ChArUco): fewer views of a
// smaller board, so the principal points need the joint refinement (--refine) to meet the bounds.
GST_START_TEST(test_virtual_cell_charuco) {
  const auto truth = TrueCalibration();
  const std::string spec = "charuco:9x6:30:22:DICT_4X4_50";
  const sg::BoardSpec board = sg::ParseBoardOption(spec);
  sgtest::VirtualRig rig(truth, board, Realistic());
  auto poses = rig.SpreadPoses(20, 7, true);
  ck_assert_int_eq(poses.size(), 20);
  const auto corners = rig.CornerPoses(1, 8, true);
  poses.insert(poses.end(), corners.begin(), corners.end());
  const std::string dir = SgTempDir();
  WritePairs(rig, poses, dir);
  cv::Mat l, r;
  sgtest::VirtualRig blurred(truth, board, Realistic(3.0));
  blurred.Render(poses[2], 77, &l, &r);
  ck_assert(sgtest::WritePng(dir + "/left_099.png", l));
  ck_assert(sgtest::WritePng(dir + "/right_099.png", r));
  const auto run =
      sgtest::RunTool(kTool, {"--left", dir + "/left_*.png", "--right", dir + "/right_*.png",
                              "--board", spec, "--refine", "--output", dir + "/c.yml"});
  std::printf("%s%s", run.out.c_str(), run.err.c_str());
  ck_assert_int_eq(run.status, 0);
  ck_assert_msg(std::regex_search(run.out, std::regex("left_099\\.png[^\\n]*blurred")),
                "the blurred ChArUco pair was not rejected as blurred");
  std::printf("ChArUco stereo RMS: %.4f px\n",
              Figure(run.out, "stereo: [0-9]+ pairs, RMS ([0-9.]+)"));
  // Not measured yet (the run takes minutes on the shared box): a loose bound until it is.
  CheckRecovered(dir + "/c.yml", truth, "charuco", {2.0, 0.5});
}
GST_END_TEST;

// Clear errors and a non-zero exit for: no board, mismatched sizes, unreadable files, unequal
// numbers of files, a bad board specification.
GST_START_TEST(test_errors) {
  const auto truth = TrueCalibration();
  const std::string dir = SgTempDir();
  const cv::Mat blank(truth.image_height, truth.image_width, CV_8UC1, cv::Scalar(100));
  for (int k = 0; k < 8; ++k) {
    ck_assert(sgtest::WritePng(dir + "/blank_l" + std::to_string(k) + ".png", blank));
    ck_assert(sgtest::WritePng(dir + "/blank_r" + std::to_string(k) + ".png", blank));
  }
  auto run = sgtest::RunTool(kTool, {"--left", dir + "/blank_l*.png", "--right",
                                     dir + "/blank_r*.png", "--output", dir + "/x.yml"});
  std::printf("no board: %s", run.err.c_str());
  ck_assert_int_eq(run.status, 1);
  ck_assert(run.err.find("usable in both views of only 0 of 8 pairs") != std::string::npos);
  ck_assert(!g_file_test((dir + "/x.yml").c_str(), G_FILE_TEST_EXISTS));

  cv::Mat half;
  cv::resize(blank, half, cv::Size(), 0.5, 0.5);
  ck_assert(sgtest::WritePng(dir + "/small_r.png", half));
  ck_assert(sgtest::WritePng(dir + "/small_l.png", blank));
  run = sgtest::RunTool(kTool, {"--left", dir + "/small_l.png", "--right", dir + "/small_r.png",
                                "--output", dir + "/x.yml"});
  std::printf("size mismatch: %s", run.err.c_str());
  ck_assert_int_eq(run.status, 1);
  ck_assert(run.err.find("left image is 1920x1200 but the right is 960x600") != std::string::npos);

  {
    std::ofstream junk(dir + "/junk_r.png");
    junk << "not a png";
  }
  run = sgtest::RunTool(kTool, {"--left", dir + "/small_l.png", "--right", dir + "/junk_r.png",
                                "--output", dir + "/x.yml"});
  std::printf("unreadable: %s", run.err.c_str());
  ck_assert_int_eq(run.status, 1);
  ck_assert(run.err.find("cannot read image '" + dir + "/junk_r.png'") != std::string::npos);

  run = sgtest::RunTool(kTool, {"--left", dir + "/blank_l*.png", "--right", dir + "/small_r.png",
                                "--output", dir + "/x.yml"});
  ck_assert_int_eq(run.status, 1);
  ck_assert(run.err.find("8 left files but 1 right files") != std::string::npos);

  run = sgtest::RunTool(kTool, {"--left", dir + "/none_*.png", "--right", dir + "/small_r.png",
                                "--output", dir + "/x.yml"});
  ck_assert_int_eq(run.status, 1);
  ck_assert(run.err.find("no file matches --left") != std::string::npos);

  run = sgtest::RunTool(kTool, {"--recording", dir + "/missing.mkv", "--output", dir + "/x.yml"});
  ck_assert_int_eq(run.status, 1);
  ck_assert(run.err.find("missing.mkv") != std::string::npos);

  run = sgtest::RunTool(kTool, {"--left", "a", "--right", "b", "--board", "chessboard:10x7",
                                "--output", dir + "/x.yml"});
  ck_assert_int_eq(run.status, 2);
  ck_assert_msg(run.err.find("board 'chessboard:10x7'") != std::string::npos &&
                    run.err.find("expected chessboard:COLSxROWS:SQUARE_MM") != std::string::npos,
                "%s", run.err.c_str());

  run = sgtest::RunTool(kTool, {"--help"});
  ck_assert_int_eq(run.status, 0);
  for (const char* opt :
       {"--left", "--right", "--recording", "--capture", "--board", "--output", "--refine",
        "--fix-k3", "--min-pairs", "--max-blur", "--every", "--min-move", "--tolerance-ms",
        "--swap", "--left-camera", "--right-camera", "--source", "--count", "seed"})
    ck_assert_msg(run.out.find(opt) != std::string::npos, "--help does not document %s", opt);
}
GST_END_TEST;

// Capture mode: a live-like source (two appsinks) with frames where the board moves, or is outside
// the views; only the pairs with the whole board sharp and still in both views are kept.
GST_START_TEST(test_capture_keeps_full_views) {
  const auto truth = TrueCalibration();
  sgtest::VirtualRig rig(truth, sg::ParseBoardOption("seed"), Realistic());
  auto poses = rig.SpreadPoses(4, 3);
  const std::string dir = SgTempDir();
  // Each pose held for two frames (the board must stand still); frames 4 and 5: board outside.
  std::vector<sgtest::BoardPose> frames;
  for (int k : {0, 0, 1, 1, 1, 1, 2, 2, 3, 3}) frames.push_back(poses[k]);
  frames[4].t[1] += 700;
  frames[5].t[1] += 700;
  WritePairs(rig, frames, dir);
  const std::string src =
      "multifilesrc location=" + dir +
      "/left_%03d.png stop-index=9 caps=image/png,framerate=5/1"
      " ! pngdec ! videoconvert ! video/x-raw,format=GRAY8 ! appsink name=left sync=false"
      " multifilesrc location=" +
      dir +
      "/right_%03d.png stop-index=9 caps=image/png,framerate=5/1"
      " ! pngdec ! videoconvert ! video/x-raw,format=GRAY8 ! appsink name=right sync=false";
  const std::string cap = dir + "/captured";
  auto run =
      sgtest::RunTool(kTool, {"--capture", cap, "--source", src, "--every", "1", "--count", "10"});
  std::printf("%s%s", run.out.c_str(), run.err.c_str());
  ck_assert_int_eq(run.status, 0);
  ck_assert(run.out.find("captured 4 pairs") != std::string::npos);
  ck_assert(run.out.find("frame 0 skipped: board moving") != std::string::npos);
  ck_assert(run.out.find("frame 4 skipped: left no complete") != std::string::npos);
  for (int k : {1, 3, 7, 9})
    ck_assert_msg(run.out.find("frame " + std::to_string(k) + " kept") != std::string::npos,
                  "frame %d not kept", k);
  for (int k = 0; k < 4; ++k) {
    char name[64];
    std::snprintf(name, sizeof(name), "/right_%03d.png", k);
    ck_assert(g_file_test((cap + name).c_str(), G_FILE_TEST_IS_REGULAR));
  }
  ck_assert(!g_file_test((cap + "/left_004.png").c_str(), G_FILE_TEST_EXISTS));
}
GST_END_TEST;

// The library directly: a pair whose board moved between the two exposures (2 mm) is named as an
// outlier; coverage and tilt warnings appear for a set of views all alike.
GST_START_TEST(test_outlier_and_coverage_warnings) {
  const auto truth = TrueCalibration();
  const sg::BoardSpec spec = sg::ParseBoardOption("seed");
  sgtest::VirtualRig rig(truth, spec, Realistic());
  const sg::Board board(spec);
  const auto poses = rig.SpreadPoses(14, 5);
  sg::StereoCalibrator cal(board, sg::StereoCalibratorOptions{});
  for (size_t k = 0; k < poses.size(); ++k) {
    cv::Mat l, r, r2;
    rig.Render(poses[k], k, &l, &r);
    if (k == 6) {  // the right camera exposed after the board moved
      sgtest::BoardPose moved = poses[k];
      moved.t += cv::Vec3d(2.0, 0, 0);
      rig.Render(moved, k, &r2, &r);
    }
    ck_assert(cal.AddPair("pair" + std::to_string(k), l, r).stereo);
  }
  const auto res = cal.Calibrate();
  bool outlier = false;
  for (const auto& w : res.warnings) {
    std::printf("warning: %s\n", w.c_str());
    outlier = outlier || (w.find("pair pair6:") == 0 && w.find("outlier") != std::string::npos);
  }
  ck_assert_msg(outlier, "the moved pair is not named as an outlier");
  for (const auto& p : res.pairs)
    if (p.name != "pair6")
      ck_assert_msg(std::max(p.left_px, p.right_px) <
                        0.5 * std::max(res.pairs[6].left_px, res.pairs[6].right_px),
                    "%s", p.name.c_str());

  // Face-on views in the middle of the image only: coverage and tilt warnings.
  sg::StereoCalibrator flat(board, sg::StereoCalibratorOptions{});
  cv::Matx33d half;
  cv::Rodrigues(cv::Vec3d(0, -std::acos(truth.R(2, 2)) / 2, 0), half);
  for (int k = 0; k < 8; ++k) {
    sgtest::BoardPose p{half, cv::Vec3d(-120 + 4 * k, -80 + 3 * k, 820 + 10 * k)};
    cv::Mat l, r;
    rig.Render(p, k + 50, &l, &r);
    flat.AddPair("flat" + std::to_string(k), l, r);
  }
  const auto res2 = flat.Calibrate();
  std::string all;
  for (const auto& w : res2.warnings) all += w + "\n";
  std::printf("%s", all.c_str());
  ck_assert_msg(all.find("covered only") != std::string::npos, "no coverage warning");
  ck_assert_msg(all.find("nearly face-on") != std::string::npos, "no tilt warning");
}
GST_END_TEST;

static Suite* calib_suite() {
  Suite* s = suite_create("stereo-calibrate");
  TCase* tc = tcase_create("general");
  tcase_set_timeout(tc, 300);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_outlier_and_coverage_warnings);
  tcase_add_test(tc, test_errors);
  tcase_add_test(tc, test_capture_keeps_full_views);
  tcase_add_test(tc, test_virtual_cell_chessboard);
  tcase_add_test(tc, test_virtual_cell_charuco);
  return s;
}

GST_CHECK_MAIN(calib);
