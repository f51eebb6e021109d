// Renderer: edges and areas where the analytic projection (cv::projectPoints) puts them,
// the fast path byte-identical to full-frame supersampling, determinism, options.
#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "core/kuka_rotation.h"
#include "render/renderer.h"
#include "sgtest.h"

namespace {

sg::StereoCalibration VirtualCell() {
  return sg::LoadStereoCalibration(SgSourcePath("data/virtual-cell/calibration.yml"));
}

// Pose whose marker z points back at the camera (upright), turned by abc (deg) about the
// camera axes, at p (mm).
sg::BodyPose Facing(const Eigen::Vector3d &p, double a, double b, double c) {
  sg::BodyPose pose;
  pose.position_mm = p;
  pose.orientation = sg::QuaternionFromAbc({a, b, c}) * Eigen::Quaterniond(0, 1, 0, 0);
  return pose;
}

// Pixel of a marker-frame point through OpenCV's own projection (independent of the renderer).
struct CvCamera {
  cv::Matx33d K;
  cv::Mat D;
  Eigen::Isometry3d cam_from_left = Eigen::Isometry3d::Identity();
  std::vector<cv::Point2d> Project(const std::vector<Eigen::Vector3d> &left) const {
    std::vector<cv::Point3d> pts;
    for (const auto &p : left) {
      const Eigen::Vector3d q = cam_from_left * p;
      pts.emplace_back(q.x(), q.y(), q.z());
    }
    std::vector<cv::Point2d> out;
    cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D, out);
    return out;
  }
};

CvCamera CameraOf(const sg::StereoCalibration &c, sg::CameraSide side) {
  CvCamera cam;
  if (side == sg::CameraSide::kLeft) {
    cam.K = c.M1;
    cam.D = c.D1;
  } else {
    cam.K = c.M2;
    cam.D = c.D2;
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) cam.cam_from_left.linear()(r, k) = c.R(r, k);
    cam.cam_from_left.translation() = Eigen::Vector3d(c.T[0], c.T[1], c.T[2]);
  }
  return cam;
}

}  // namespace

// The outer edges of the black border, measured by area coverage along rows (near-vertical
// edges) or columns (near-horizontal ones), against the analytic projected edge.
static void CheckEdges(sg::CameraSide side, const sg::BodyPose &pose) {
  const sg::StereoCalibration calib = VirtualCell();
  const double size = 100;
  sg::RenderOptions o;  // clean: no noise, blur, vignetting
  sg::CameraRenderer r(calib, side, sg::SingleMarkerBody(0, size), o);
  const cv::Mat img = r.Render(pose, 0);
  const CvCamera cam = CameraOf(calib, side);
  const double b = o.black, w = o.white, h = size / 2, cell = size / 6;
  const Eigen::Isometry3d left_from_marker = pose.Isometry();
  // corners in detection order; edge k from corner k to k+1
  const Eigen::Vector3d corner[4] = {{-h, h, 0}, {h, h, 0}, {h, -h, 0}, {-h, -h, 0}};
  double worst_bias = 0;
  for (int k = 0; k < 4; ++k) {
    std::vector<Eigen::Vector3d> pts;
    const int n = 4000;
    for (int i = 0; i <= n; ++i)
      pts.push_back(left_from_marker *
                    (corner[k] + (corner[(k + 1) % 4] - corner[k]) * (double(i) / n)));
    // outward direction of this edge, for the window's dark and light sides
    const Eigen::Vector3d mid = 0.5 * (corner[k] + corner[(k + 1) % 4]);
    const std::vector<cv::Point2d> curve = cam.Project(pts);
    const std::vector<cv::Point2d> io =
        cam.Project({left_from_marker * (mid * (1 - 0.5 * cell / h)),
                     left_from_marker * (mid * (1 + 0.5 * cell / h))});
    const cv::Point2d out_dir = io[1] - io[0];
    const bool vertical = std::fabs(out_dir.x) > std::fabs(out_dir.y);  // edge runs along y
    const int dir = vertical ? (out_dir.x > 0 ? 1 : -1) : (out_dir.y > 0 ? 1 : -1);
    const double along_lo = std::min(vertical ? curve.front().y : curve.front().x,
                                     vertical ? curve.back().y : curve.back().x);
    const double along_hi = std::max(vertical ? curve.front().y : curve.front().x,
                                     vertical ? curve.back().y : curve.back().x);
    std::vector<double> d;
    for (int line = static_cast<int>(std::ceil(along_lo)) + 20; line <= along_hi - 20; ++line) {
      // analytic crossing of the edge with this row (column)
      double e_true = NAN;
      for (size_t i = 0; i + 1 < curve.size(); ++i) {
        const double a0 = vertical ? curve[i].y : curve[i].x;
        const double a1 = vertical ? curve[i + 1].y : curve[i + 1].x;
        if ((a0 - line) * (a1 - line) <= 0 && a0 != a1) {
          const double t = (line - a0) / (a1 - a0);
          e_true = vertical ? curve[i].x + t * (curve[i + 1].x - curve[i].x)
                            : curve[i].y + t * (curve[i + 1].y - curve[i].y);
          break;
        }
      }
      ck_assert(std::isfinite(e_true));
      // Window from 12 px inside (black) to 12 px outside (white quiet zone), walking
      // outward: position = first pixel's outer boundary + summed dark coverage.
      const int start = static_cast<int>(std::lround(e_true)) - 12 * dir;
      double dark = 0;
      for (int s = 0; s <= 24; ++s) {
        const int p = start + s * dir;
        const double v = vertical ? img.at<uint8_t>(line, p) : img.at<uint8_t>(p, line);
        dark += (w - v) / (w - b);
      }
      const double e_meas = start - 0.5 * dir + dir * dark;
      d.push_back(e_meas - e_true);
    }
    ck_assert_msg(d.size() > 150, "edge %d: only %zu lines", k, d.size());
    // Least-squares line through the residuals: offset at both ends of the edge.
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (size_t i = 0; i < d.size(); ++i) {
      sx += i;
      sy += d[i];
      sxx += double(i) * i;
      sxy += i * d[i];
    }
    const double nn = d.size();
    const double slope = (nn * sxy - sx * sy) / (nn * sxx - sx * sx);
    const double icpt = (sy - slope * sx) / nn;
    const double end0 = icpt, end1 = icpt + slope * (nn - 1);
    double rms = 0;
    for (double v : d) rms += v * v;
    rms = std::sqrt(rms / nn);
    ck_assert_msg(std::fabs(end0) < 0.01 && std::fabs(end1) < 0.01,
                  "camera %d edge %d: fitted edge off by %.4f / %.4f px", int(side), k, end0, end1);
    ck_assert_msg(rms < 0.04, "camera %d edge %d: per-line RMS %.4f px", int(side), k, rms);
    worst_bias = std::max({worst_bias, std::fabs(end0), std::fabs(end1)});
  }
  printf("camera %d: worst fitted edge offset %.5f px\n", int(side), worst_bias);
}

GST_START_TEST(test_edges_left) {
  // off-centre (distortion bends the edges), rotated in plane and tilted
  CheckEdges(sg::CameraSide::kLeft, Facing({120, 80, 650}, 17, 12, -8));
  CheckEdges(sg::CameraSide::kLeft, Facing({-60, -40, 820}, -31, -15, 20));
}
GST_END_TEST;

GST_START_TEST(test_edges_right) {
  // Right camera: marker facing between the two cameras.
  const Eigen::Quaterniond turn = sg::QuaternionFromAbc({0, -24, 0});
  sg::BodyPose p = Facing({-40, 30, 840}, 13, 0, 6);
  p.orientation = turn * p.orientation;
  CheckEdges(sg::CameraSide::kRight, p);
}
GST_END_TEST;

// Total darkness = projected area of the black cells (everything else white).
GST_START_TEST(test_black_area) {
  const sg::StereoCalibration calib = VirtualCell();
  sg::RenderOptions o;
  o.neutral = o.white;
  o.background = o.white;
  const double size = 80;
  const sg::BodyPose pose = Facing({90, -60, 700}, 23, 18, -12);
  sg::CameraRenderer r(calib, sg::CameraSide::kLeft, sg::SingleMarkerBody(7, size), o);
  const cv::Mat img = r.Render(pose, 0);
  double measured = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x)
      measured += double(o.white - img.at<uint8_t>(y, x)) / (o.white - o.black);
  cv::Mat bits;
  cv::aruco::drawMarker(cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50), 7, 6, bits, 1);
  const CvCamera cam = CameraOf(calib, sg::CameraSide::kLeft);
  const double cell = size / 6;
  double analytic = 0;
  for (int row = 0; row < 6; ++row)
    for (int col = 0; col < 6; ++col) {
      if (bits.at<uint8_t>(row, col) > 127) continue;
      const double u0 = -size / 2 + col * cell, v0 = size / 2 - row * cell;
      const Eigen::Vector3d c[4] = {
          {u0, v0, 0}, {u0 + cell, v0, 0}, {u0 + cell, v0 - cell, 0}, {u0, v0 - cell, 0}};
      std::vector<Eigen::Vector3d> pts;
      for (int e = 0; e < 4; ++e)
        for (int i = 0; i < 200; ++i)
          pts.push_back(pose.Isometry() * (c[e] + (c[(e + 1) % 4] - c[e]) * (i / 200.0)));
      const auto poly = cam.Project(pts);
      double a = 0;
      for (size_t i = 0; i < poly.size(); ++i) {
        const auto &p = poly[i], &q = poly[(i + 1) % poly.size()];
        a += p.x * q.y - q.x * p.y;
      }
      analytic += std::fabs(a) / 2;
    }
  printf("black area: rendered %.3f px^2, analytic %.3f px^2 (%.2e relative)\n", measured, analytic,
         std::fabs(measured - analytic) / analytic);
  ck_assert(analytic > 10000);
  SG_ASSERT_NEAR(measured, analytic, 1e-4 * analytic);
}
GST_END_TEST;

// The fast path (bounding box, uniform cells, cached background) equals supersampling every
// pixel of the frame, with every option on, for a single marker and the cube body.
GST_START_TEST(test_fast_equals_naive) {
  const sg::StereoCalibration calib = VirtualCell();
  sg::RenderOptions o;
  o.clutter = true;
  o.noise_sigma = 3;
  o.blur_sigma_px = 0.8;
  o.vignetting = 0.3;
  o.random_seed = 5;
  const sg::Body bodies[2] = {sg::SingleMarkerBody(3, 50),
                              sg::LoadBody(SgSourcePath("data/virtual-cell/body.yml"))};
  for (const auto &body : bodies) {
    const sg::TrajectoryFrame frame = sg::MakeTrajectoryFrame(calib, body);
    auto traj = sg::MakeTrajectory("figure8:period=4", frame);
    for (int side = 0; side < 2; ++side) {
      sg::CameraRenderer r(calib, sg::CameraSide(side), body, o);
      // along the trajectory, plus a grazing view and a pose partly outside the image
      std::vector<sg::BodyPose> poses;
      for (int i = 0; i < 3; ++i) poses.push_back(traj->At(i * 1300000000LL));
      for (double tilt : {78.0, 86.0}) {  // acute, thin wedges at the corners
        sg::BodyPose graze = traj->At(0);
        graze.orientation = sg::QuaternionFromAbc({20, 0, tilt}) * graze.orientation;
        poses.push_back(graze);
      }
      sg::BodyPose edge = traj->At(0);
      edge.position_mm.x() += side ? -300 : 330;
      poses.push_back(edge);
      for (size_t i = 0; i < poses.size(); ++i) {
        const cv::Mat fast = r.Render(poses[i], i);
        const size_t super = r.last_supersampled();
        const cv::Rect region = r.last_region();
        const cv::Mat naive = r.RenderNaive(poses[i], i);
        const int diff = cv::countNonZero(fast != naive);
        ck_assert_msg(diff == 0, "body %zu camera %d pose %zu: %d pixels differ",
                      body.markers.size(), side, i, diff);
        if (i < 3) {
          ck_assert(!region.empty());
          ck_assert(super < 0.6 * region.area());
        }
      }
    }
  }
}
GST_END_TEST;

GST_START_TEST(test_deterministic) {
  const sg::StereoCalibration calib = VirtualCell();
  sg::RenderOptions o;
  o.clutter = true;
  o.noise_sigma = 2;
  o.random_seed = 9;
  const sg::Body body = sg::SingleMarkerBody(1, 50);
  const sg::BodyPose pose = Facing({10, 20, 780}, 5, 10, 0);
  sg::CameraRenderer a(calib, sg::CameraSide::kLeft, body, o);
  sg::CameraRenderer b(calib, sg::CameraSide::kLeft, body, o);
  const cv::Mat a1 = a.Render(pose, 4), b1 = b.Render(pose, 4);
  ck_assert_int_eq(cv::countNonZero(a1 != b1), 0);
  // rendering other frames in between leaves no trace
  a.Render(Facing({-50, 0, 700}, 0, 0, 0), 5);
  a.Render(nullptr, 6, a1.clone().data, a1.step);
  ck_assert_int_eq(cv::countNonZero(a.Render(pose, 4) != b1), 0);
  // noise changes with the frame; clutter and noise with the seed
  ck_assert_int_gt(cv::countNonZero(a.Render(pose, 5) != b1), 100000);
  o.random_seed = 10;
  sg::CameraRenderer c(calib, sg::CameraSide::kLeft, body, o);
  ck_assert_int_gt(cv::countNonZero(c.Render(pose, 4) != b1), 100000);
  // noise statistics: sigma as asked, zero mean (away from the marker, flat background)
  o.clutter = false;
  o.noise_sigma = 4;
  sg::CameraRenderer n(calib, sg::CameraSide::kLeft, body, o);
  cv::Mat img(n.height(), n.width(), CV_8U);
  n.Render(nullptr, 1, img.data, img.step);
  cv::Scalar mean, sd;
  cv::meanStdDev(img(cv::Rect(0, 0, 600, 400)), mean, sd);
  SG_ASSERT_NEAR(mean[0], o.background, 0.05);
  SG_ASSERT_NEAR(sd[0], 4.0, 0.1);
}
GST_END_TEST;

GST_START_TEST(test_hidden_and_options) {
  const sg::StereoCalibration calib = VirtualCell();
  sg::RenderOptions o;
  o.vignetting = 0.4;
  const sg::Body body = sg::SingleMarkerBody(1, 50);
  sg::CameraRenderer r(calib, sg::CameraSide::kLeft, body, o);
  cv::Mat hidden(r.height(), r.width(), CV_8U, cv::Scalar(0));
  r.Render(nullptr, 0, hidden.data, hidden.step);
  ck_assert(r.last_region().empty());
  // vignetting: centre at the background level, corners darker by the factor
  ck_assert_int_eq(hidden.at<uint8_t>(600, 960), o.background);
  SG_ASSERT_NEAR(hidden.at<uint8_t>(0, 0), o.background * (1 - o.vignetting), 1.0);
  // the marker seen: black and white present, ArUco detects it where it is projected
  const sg::BodyPose pose = Facing({0, 0, 800}, 0, 0, 0);
  const cv::Mat img = r.Render(pose, 0);
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  cv::aruco::detectMarkers(img, cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50), corners,
                           ids);
  ck_assert_int_eq(ids.size(), 1);
  ck_assert_int_eq(ids[0], 1);
  const cv::Point2d c0 = r.Project(pose.Isometry() * Eigen::Vector3d(-25, 25, 0));
  SG_ASSERT_NEAR(corners[0][0].x, c0.x, 1.0);
  SG_ASSERT_NEAR(corners[0][0].y, c0.y, 1.0);
  // a marker facing away shows its neutral back, nothing decodes
  const cv::Mat back = r.Render(Facing({0, 0, 800}, 0, 180, 0), 0);
  ids.clear();
  cv::aruco::detectMarkers(back, cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50),
                           corners, ids);
  ck_assert_int_eq(ids.size(), 0);
  ck_assert_int_eq(back.at<uint8_t>(600, 960), o.neutral);
  // bad inputs
  auto expect = [&](auto make, const char *needle) {
    try {
      make();
    } catch (const std::exception &e) {
      ck_assert_msg(std::string(e.what()).find(needle) != std::string::npos, "%s", e.what());
      return;
    }
    ck_abort_msg("accepted (%s)", needle);
  };
  expect([&] { sg::CameraRenderer(calib, sg::CameraSide::kLeft, sg::SingleMarkerBody(50, 50)); },
         "not in DICT_4X4_50");
  sg::BodyPose nan_pose = pose;
  nan_pose.position_mm.x() = NAN;
  expect([&] { r.Render(nan_pose, 0); }, "not finite");
  sg::RenderOptions bad;
  bad.supersample = 0;
  expect([&] { sg::CameraRenderer(calib, sg::CameraSide::kLeft, body, bad); }, "supersample");
  sg::StereoCalibration tilted = calib;
  tilted.D1 = cv::Mat::zeros(1, 14, CV_64F);
  tilted.D1.at<double>(12) = 0.01;
  expect([&] { sg::CameraRenderer(tilted, sg::CameraSide::kLeft, body); }, "tilted");
}
GST_END_TEST;

// Boards: OpenCV finds the rendered chessboard's and ChArUco board's corners where the board's
// corners project, and the fast path equals the reference.
GST_START_TEST(test_boards) {
  const sg::StereoCalibration calib = VirtualCell();
  const CvCamera cam = CameraOf(calib, sg::CameraSide::kLeft);
  for (const char *spec : {"chessboard:9x6:25", "charuco:7x5:35:26"}) {
    const sg::BoardSpec board = sg::ParseBoardSpec(spec);
    const auto corners = sg::BoardCorners(board);
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const auto &c : corners) centre += c;
    centre /= corners.size();
    sg::BodyPose pose;
    pose.orientation = sg::QuaternionFromAbc({8, 20, -12});
    pose.position_mm = Eigen::Vector3d(20, -10, 720) - pose.orientation * centre;
    sg::RenderOptions o;
    o.noise_sigma = 1;
    sg::CameraRenderer r(calib, sg::CameraSide::kLeft, board, o);
    const cv::Mat img = r.Render(pose, 0);
    ck_assert_int_eq(cv::countNonZero(img != r.RenderNaive(pose, 0)), 0);
    std::vector<Eigen::Vector3d> left;
    for (const auto &c : corners) left.push_back(pose.Isometry() * c);
    const auto expect = cam.Project(left);
    std::vector<cv::Point2f> found;
    std::vector<int> ids;
    if (board.kind == sg::BoardSpec::Kind::kChessboard) {
      ck_assert(cv::findChessboardCorners(img, cv::Size(board.cols, board.rows), found));
      cv::cornerSubPix(img, found, cv::Size(7, 7), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 50, 1e-4));
      // the detector may start at either end
      if (cv::norm(cv::Point2d(found[0]) - expect[0]) >
          cv::norm(cv::Point2d(found[0]) - expect.back()))
        std::reverse(found.begin(), found.end());
      for (size_t i = 0; i < found.size(); ++i) ids.push_back(static_cast<int>(i));
    } else {
      auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
      auto cb = cv::aruco::CharucoBoard::create(board.cols, board.rows, 35.f, 26.f, dict);
      std::vector<std::vector<cv::Point2f>> mc;
      std::vector<int> mids;
      cv::aruco::detectMarkers(img, dict, mc, mids);
      ck_assert_int_eq(mids.size(), cb->ids.size());
      cv::aruco::interpolateCornersCharuco(mc, mids, img, cb, found, ids);
      // OpenCV 4.6's interpolated corners sit (+0.5, +0.5) px off (its own convention slip;
      // measured here); cornerSubPix from there lands on the projection.
      double off = 0;
      for (size_t i = 0; i < found.size(); ++i) off += found[i].x - expect[ids[i]].x;
      printf("%s: interpolateCornersCharuco mean x offset %.3f px\n", spec, off / found.size());
      cv::cornerSubPix(img, found, cv::Size(5, 5), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 50, 1e-4));
    }
    ck_assert_int_eq(found.size(), corners.size());
    double rms = 0;
    for (size_t i = 0; i < found.size(); ++i)
      rms += std::pow(cv::norm(cv::Point2d(found[i]) - expect[ids[i]]), 2);
    rms = std::sqrt(rms / found.size());
    printf("%s: %zu corners, OpenCV's sub-pixel corners %.4f px RMS from the projection\n", spec,
           found.size(), rms);
    ck_assert_msg(rms < 0.1, "%s: %.3f px", spec, rms);
  }
  auto bad = [](const char *spec, const char *needle) {
    try {
      sg::ParseBoardSpec(spec);
    } catch (const sg::BoardError &e) {
      ck_assert_msg(std::string(e.what()).find(needle) != std::string::npos, "%s", e.what());
      return;
    }
    ck_abort_msg("accepted %s", spec);
  };
  bad("chessboard:9x6", "expected");
  bad("chessboard:9y6:25", "COLSxROWS");
  bad("chessboard:9x6:-1", "positive");
  bad("charuco:10x7:30:35", "smaller than the square");
  bad("charuco:20x20:30:20:DICT_4X4_50", "needs 200");
}
GST_END_TEST;

// The cluttered background holds no marker OpenCV would decode (checked for 40 backgrounds
// while writing this; 6 here).
GST_START_TEST(test_clutter_no_false_marker) {
  const sg::StereoCalibration calib = VirtualCell();
  auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  for (int seed = 0; seed < 3; ++seed)
    for (int side = 0; side < 2; ++side) {
      sg::RenderOptions o;
      o.clutter = true;
      o.random_seed = seed;
      o.noise_sigma = 1;
      sg::CameraRenderer r(calib, sg::CameraSide(side), sg::SingleMarkerBody(0, 50), o);
      cv::Mat img(r.height(), r.width(), CV_8U);
      r.Render(nullptr, 0, img.data, img.step);
      // clutter it is: many grey levels
      cv::Scalar mean, sd;
      cv::meanStdDev(img, mean, sd);
      ck_assert(sd[0] > 20);
      std::vector<std::vector<cv::Point2f>> c;
      std::vector<int> ids;
      cv::aruco::detectMarkers(img, dict, c, ids);
      ck_assert_msg(ids.empty(), "seed %d camera %d: %zu false markers", seed, side, ids.size());
    }
}
GST_END_TEST;

static Suite *renderer_suite(void) {
  Suite *s = suite_create("renderer");
  TCase *tc = tcase_create("general");
  tcase_set_timeout(tc, 120);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_edges_left);
  tcase_add_test(tc, test_edges_right);
  tcase_add_test(tc, test_black_area);
  tcase_add_test(tc, test_fast_equals_naive);
  tcase_add_test(tc, test_deterministic);
  tcase_add_test(tc, test_hidden_and_options);
  tcase_add_test(tc, test_boards);
  tcase_add_test(tc, test_clutter_no_false_marker);
  return s;
}

GST_CHECK_MAIN(renderer);
