// The trajectory side of test_loop_sim in its own translation unit: lib/render and lib/robot
// each define an sg::BodyPose (trajectory sample / guidance input), which one file cannot include
// together.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

struct HandSample {
  Eigen::Vector3d position_mm;     // left camera frame
  Eigen::Quaterniond orientation;  // body -> camera
};

// bench/loop's figure-eight at peak_mm_s in the virtual cell's frame, sampled at t0 + k * step
// for k < n (ns of trajectory time); *period_s: its period.
std::vector<HandSample> SampleFigureEight(double peak_mm_s, int64_t t0_ns, int64_t step_ns,
                                          size_t n, double* period_s);
