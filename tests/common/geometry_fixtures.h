// Shared by the geometry tests: the virtual-cell camera and strong-distortion variants.
#pragma once

#include "geometry/calibration.h"
#include "geometry/camera_model.h"
#include "sgtest.h"

inline sg::StereoCalibration VirtualCell() {
  return sg::LoadStereoCalibration(SgSourcePath("data/virtual-cell/calibration.yml"));
}

// The virtual cell with a much stronger distortion (wide-angle lens class), coefficients n.
inline sg::StereoCalibration StrongDistortion(int n) {
  sg::StereoCalibration c = VirtualCell();
  const double all[14] = {-0.42, 0.25,  0.0015, -0.001, -0.08,  0.05, 0.02,
                          0.01,  0.002, -0.001, 0.0015, 0.0005, 0.01, -0.008};
  c.D1 = cv::Mat(1, n, CV_64F);
  c.D2 = cv::Mat(1, n, CV_64F);
  for (int i = 0; i < n; ++i) {
    c.D1.at<double>(0, i) = all[i];
    c.D2.at<double>(0, i) = all[i] * 0.9;
  }
  return c;
}
