// Test helpers of tests/calib: a virtual stereo rig that renders a calibration board at known poses
// through the virtual cell's calibration (lib/render's CameraRenderer), and a runner for the
// command-line tools.
#pragma once

#include <glib.h>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "geometry/board_spec.h"
#include "geometry/calibration.h"
#include "render/renderer.h"

namespace sgtest {

struct BoardPose {
  cv::Matx33d R;  // board -> left camera
  cv::Vec3d t;    // mm
};

// Printed area of a board (board frame, mm): the squares and lib/render's default margin of one
// square.
inline cv::Rect2d BoardExtent(const sg::BoardSpec& b) {
  const double s = b.square_mm;
  if (b.kind == sg::BoardSpec::Kind::kChessboard)
    return cv::Rect2d(-2 * s, -2 * s, (b.cols + 3) * s, (b.rows + 3) * s);
  return cv::Rect2d(-s, -s, (b.cols + 2) * s, (b.rows + 2) * s);
}

class VirtualRig {
 public:
  VirtualRig(const sg::StereoCalibration& c, const sg::BoardSpec& board,
             const sg::RenderOptions& options)
      : calib_(c),
        board_(board),
        left_(c, sg::CameraSide::kLeft, board, options),
        right_(c, sg::CameraSide::kRight, board, options) {}

  const sg::StereoCalibration& calibration() const { return calib_; }

  // The board pose in the right camera.
  BoardPose Right(const BoardPose& p) const { return {calib_.R * p.R, calib_.R * p.t + calib_.T}; }

  // True when the whole printed board lies inside both images with `margin_px` to spare.
  bool SeenByBoth(const BoardPose& p, double margin_px) const {
    return Inside(0, p, margin_px) && Inside(1, Right(p), margin_px);
  }

  // Both views; frame_index seeds the noise.
  void Render(const BoardPose& p, uint64_t frame_index, cv::Mat* left, cv::Mat* right) {
    sg::BodyPose bp;
    Eigen::Matrix3d r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r(i, j) = p.R(i, j);
    bp.orientation = Eigen::Quaterniond(r);
    bp.position_mm = Eigen::Vector3d(p.t[0], p.t[1], p.t[2]);
    *left = left_.Render(bp, frame_index);
    *right = right_.Render(bp, frame_index);
  }

  // Poses that put the board into each corner region of each camera's image (whole board in that
  // image, or with `partial` at least its centre), `per_corner` per corner and camera: the views
  // a user adds to cover the image corners, usually seen by one camera only.
  std::vector<BoardPose> CornerPoses(int per_corner, uint64_t seed, bool partial = false) const {
    cv::RNG rng(seed);
    std::vector<BoardPose> out;
    const cv::Rect2d e = BoardExtent(board_);
    const cv::Vec3d centre_board(e.x + e.width / 2, e.y + e.height / 2, 0);
    const double W = calib_.image_width, H = calib_.image_height, d2r = CV_PI / 180;
    for (int cam = 0; cam < 2; ++cam) {
      const cv::Matx33d& K = cam ? calib_.M2 : calib_.M1;
      for (int corner = 0; corner < 4; ++corner) {
        int got = 0;
        for (int tries = 0; got < per_corner && tries < 20000; ++tries) {
          const double fx = (corner % 2 ? 0.8 : 0.2) + rng.uniform(-0.08, 0.08);
          const double fy = (corner / 2 ? 0.8 : 0.2) + rng.uniform(-0.08, 0.08);
          const double z = rng.uniform(900.0, 1600.0);
          const cv::Vec3d c((fx * W - K(0, 2)) / K(0, 0) * z, (fy * H - K(1, 2)) / K(1, 1) * z, z);
          cv::Matx33d tilt;
          cv::Rodrigues(cv::Vec3d(rng.uniform(-30.0, 30.0) * d2r, rng.uniform(-30.0, 30.0) * d2r,
                                  rng.uniform(-25.0, 25.0) * d2r),
                        tilt);
          BoardPose in_cam{tilt, c - tilt * centre_board};
          // Back to the left camera frame: x_left = R^T (x_right - T).
          BoardPose p =
              cam ? BoardPose{calib_.R.t() * in_cam.R, calib_.R.t() * (in_cam.t - calib_.T)}
                  : in_cam;
          const std::vector<cv::Point3d> centre{{centre_board[0], centre_board[1], 0}};
          const bool ok = partial ? Inside(cam, in_cam, 50, &centre) : Inside(cam, in_cam, 12);
          if (!ok) continue;
          out.push_back(p);
          ++got;
        }
      }
    }
    return out;
  }

  // `n` poses, deterministic, spread over the overlap of both views, tilted up to ~30 deg from the
  // bisector of the optical axes; the board entirely in both images, or with `partial` only its
  // centre.
  std::vector<BoardPose> SpreadPoses(int n, uint64_t seed, bool partial = false) const {
    cv::RNG rng(seed);
    std::vector<BoardPose> out;
    const cv::Rect2d e = BoardExtent(board_);
    const cv::Vec3d centre_board(e.x + e.width / 2, e.y + e.height / 2, 0);
    // Face the bisector of the two optical axes (the cameras are toed in by half the angle each).
    const double half = std::acos(calib_.R(2, 2)) / 2 * (calib_.R(0, 2) > 0 ? -1 : 1);
    cv::Matx33d base;
    cv::Rodrigues(cv::Vec3d(0, half, 0), base);
    for (int tries = 0; static_cast<int>(out.size()) < n && tries < 200000; ++tries) {
      const cv::Vec3d c(rng.uniform(-450.0, 450.0), rng.uniform(-300.0, 300.0),
                        rng.uniform(650.0, 1400.0));
      const double d2r = CV_PI / 180;
      cv::Matx33d tilt;
      cv::Rodrigues(cv::Vec3d(rng.uniform(-30.0, 30.0) * d2r, rng.uniform(-30.0, 30.0) * d2r,
                              rng.uniform(-25.0, 25.0) * d2r),
                    tilt);
      BoardPose p;
      p.R = base * tilt;
      p.t = c - p.R * centre_board;
      const bool seen = partial ? CentreSeenByBoth(p) : SeenByBoth(p, 12);
      if (seen) out.push_back(p);
    }
    return out;
  }

 private:
  bool CentreSeenByBoth(const BoardPose& p) const {
    const cv::Rect2d e = BoardExtent(board_);
    const std::vector<cv::Point3d> c{{e.x + e.width / 2, e.y + e.height / 2, 0}};
    return Inside(0, p, 300, &c) && Inside(1, Right(p), 300, &c);
  }

  // Whole board (or only `only`) inside camera `cam`'s image; p = board -> that camera.
  bool Inside(int cam, const BoardPose& p, double m,
              const std::vector<cv::Point3d>* only = nullptr) const {
    const cv::Rect2d e = BoardExtent(board_);
    std::vector<cv::Point3d> pts;
    for (int k = 0; k <= 8; ++k) {
      const double f = k / 8.0;
      pts.emplace_back(e.x + f * e.width, e.y, 0);
      pts.emplace_back(e.x + f * e.width, e.y + e.height, 0);
      pts.emplace_back(e.x, e.y + f * e.height, 0);
      pts.emplace_back(e.x + e.width, e.y + f * e.height, 0);
    }
    if (only) pts = *only;
    for (const auto& q : pts)
      if ((p.R * cv::Vec3d(q.x, q.y, q.z) + p.t)[2] < 100) return false;
    cv::Vec3d rvec;
    cv::Rodrigues(p.R, rvec);
    std::vector<cv::Point2d> img;
    cv::projectPoints(pts, rvec, p.t, cam ? calib_.M2 : calib_.M1, cam ? calib_.D2 : calib_.D1,
                      img);
    for (const auto& q : img)
      if (q.x < m || q.y < m || q.x > calib_.image_width - 1 - m ||
          q.y > calib_.image_height - 1 - m)
        return false;
    return true;
  }

  sg::StereoCalibration calib_;
  sg::BoardSpec board_;
  sg::CameraRenderer left_, right_;
};

struct ToolRun {
  int status = -1;  // exit status, -1 when it did not exit normally
  std::string out, err;
};

// Runs a program of the build tree (relative to SG_BUILD_ROOT) with arguments.
inline ToolRun RunTool(const std::string& rel, const std::vector<std::string>& args) {
  const char* root = g_getenv("SG_BUILD_ROOT");
  std::vector<std::string> all{std::string(root ? root : ".") + "/" + rel};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  ToolRun r;
  gchar *out = nullptr, *err = nullptr;
  gint wait = 0;
  GError* e = nullptr;
  if (g_spawn_sync(nullptr, argv.data(), nullptr, G_SPAWN_DEFAULT, nullptr, nullptr, &out, &err,
                   &wait, &e)) {
    if (WIFEXITED(wait)) r.status = WEXITSTATUS(wait);
    r.out = out ? out : "";
    r.err = err ? err : "";
  } else {
    r.err = e ? e->message : "spawn failed";
    g_clear_error(&e);
  }
  g_free(out);
  g_free(err);
  return r;
}

inline bool WritePng(const std::string& path, const cv::Mat& img) {
  return cv::imwrite(path, img, {cv::IMWRITE_PNG_COMPRESSION, 1});
}

// Rotation angle (degrees) between two rotation matrices.
inline double RotationErrorDeg(const cv::Matx33d& a, const cv::Matx33d& b) {
  cv::Vec3d r;
  cv::Rodrigues(cv::Mat(a.t() * b), r);
  return cv::norm(r) * 180.0 / CV_PI;
}

}  // namespace sgtest
