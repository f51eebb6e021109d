#include "loop_sim_trajectory.h"

#include <cmath>
#include <cstdio>

#include "core/data_path.h"
#include "geometry/body.h"
#include "geometry/calibration.h"
#include "render/trajectory.h"

std::vector<HandSample> SampleFigureEight(double peak_mm_s, int64_t t0_ns, int64_t step_ns,
                                          size_t n, double* period_s) {
  const sg::StereoCalibration calib =
      sg::LoadStereoCalibration(sg::DataFile("data/virtual-cell/calibration.yml"));
  const sg::Body body = sg::LoadBody(sg::DataFile("data/virtual-cell/body.yml"));
  // At its centre crossing the figure-eight moves at 2 pi / period * sqrt(ax^2 + (2 ay)^2).
  const double ax = 150, ay = 80, period = 2 * M_PI * std::hypot(ax, 2 * ay) / peak_mm_s;
  char spec[160];
  std::snprintf(spec, sizeof spec, "figure8:period=%.3f,ax=%g,ay=%g,az=40,rot=20", period, ax, ay);
  const auto traj = sg::MakeTrajectory(spec, sg::MakeTrajectoryFrame(calib, body));
  std::vector<HandSample> out;
  out.reserve(n);
  for (size_t k = 0; k < n; ++k) {
    const sg::BodyPose b = traj->At(t0_ns + int64_t(k) * step_ns);
    out.push_back({b.position_mm, b.orientation});
  }
  *period_s = period;
  return out;
}
