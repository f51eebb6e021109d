// Rendered marker images with exact ground-truth corners, and corner error statistics (tests and
// bench/vision).
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "core/wire.h"
#include "geometry/body.h"
#include "geometry/calibration.h"
#include "render/renderer.h"
#include "render/trajectory.h"

namespace sgtest {

// Ground-truth corners (raw pixels of camera `r`) of every marker of `body` at `pose`.
inline std::map<int, std::array<cv::Point2d, 4>> TruthCorners(const sg::CameraRenderer &r,
                                                              const sg::Body &body,
                                                              const sg::BodyPose &pose) {
  std::map<int, std::array<cv::Point2d, 4>> out;
  const Eigen::Isometry3d cam_from_body = pose.Isometry();
  for (const auto &m : body.markers) {
    const auto c = m.CornersInBody();
    std::array<cv::Point2d, 4> px;
    for (int k = 0; k < 4; ++k) px[k] = r.Project(cam_from_body * c[k]);
    out[m.id] = px;
  }
  return out;
}

// Corner errors: RMS of |detected - truth| and the mean signed error along the direction from
// the true corner towards the true marker centre (positive = biased inwards).
struct CornerStats {
  double sum_sq = 0, sum_inward = 0, max_err = 0;
  size_t corners = 0, markers = 0;
  void Add(const sg::MarkerObservation &m, const std::array<cv::Point2d, 4> &truth) {
    cv::Point2d centre = (truth[0] + truth[1] + truth[2] + truth[3]) * 0.25;
    for (int k = 0; k < 4; ++k) {
      const cv::Point2d e(m.corners[k].x - truth[k].x, m.corners[k].y - truth[k].y);
      cv::Point2d in = centre - truth[k];
      in *= 1.0 / cv::norm(in);
      sum_sq += e.dot(e);
      sum_inward += e.dot(in);
      max_err = std::max(max_err, cv::norm(e));
      ++corners;
    }
    ++markers;
  }
  double rms() const { return corners ? std::sqrt(sum_sq / corners) : NAN; }
  double bias() const { return corners ? sum_inward / corners : NAN; }
};

inline sg::StereoCalibration VirtualCellCalibration(const std::string &root) {
  return sg::LoadStereoCalibration(root + "/data/virtual-cell/calibration.yml");
}

}  // namespace sgtest
