// Configuration shared by the pose filters (posefilter's properties map 1:1 onto these fields).
// Units as at every interface: mm, degrees, milliseconds.
#pragma once

#include <cstddef>

namespace sg {

enum class FilterModel {
  kSeed,  // the seed's nine 1-D constant-velocity Kalman filters (baseline)
  kEskf,  // error-state filter on position + unit quaternion, IMM of a quiet and two moving models
};

struct FilterConfig {
  FilterModel model = FilterModel::kEskf;

  // --- Status and prediction (both models) ---
  double max_age_ms = 200;  // newest measurement older than this: stale (not usable)
  // Up to this age: fresh; beyond: predicted, extrapolation damped. It covers the normal
  // latency (~15 ms), rsisink's two cycles and lead time (~52 ms; the pose age it queries is
  // ~65 ms typical, ~100 ms at p99) and a dropout of three frames: at 100 ms / 150 / 20 a
  // two-frame dropout already froze the target, the robot braked, then lunged when poses came
  // back. bench/loop/loop_replay on four demo runs' poses, following error RMS / max mean:
  // 2.04 / 10.3 mm at 100 / 150 / 20 (jerk noise 3000), 1.48 / 5.9 at 150 / 200 / 40, and
  // 0.92 / 3.6 at 150 / 200 / 40 with jerk noise 1000.
  double fresh_age_ms = 150;
  double horizon_ms = 200;  // extrapolation never reaches further than this past the measurement
  double damping_ms = 40;   // velocity decay time constant beyond fresh_age (0: hold)

  // --- Re-timing (ESKF): poses stamped on arrival are moved onto the camera's frame grid
  // before fusion (filter/frame_clock.h), so that transfer and scheduling jitter is not read as
  // motion. posefilter takes the period from its caps' framerate. 0: fused at their PTS.
  bool dejitter = true;
  double frame_period_ms = 0;
  // 1 sigma uncertainty of a re-timed measurement's time (only while re-timing, i.e. dejitter
  // with a frame period: the grid is the earliest arrival, not the exposure, and a delayed
  // frame may sit a little off it): the pose is uncertain along the motion by velocity x this
  // (ESKF). Poses whose time is exact (no re-timing) are not widened. The demo's re-timed stamps
  // lie within +-1.4 ms of the exposure (p1..p99), so 1 ms is a conservative sigma. 3 ms (the
  // earlier setting, chosen when an older filter rejected valid poses at 1 ms) made the
  // along-motion measurement 50 times noisier than the pose at 165 mm/s, and with the smooth
  // moving model the robot led the hand by 8 ms (demo 0.9 mm RMS). bench/loop/loop_replay on six
  // demo runs, following error RMS / max: 0.36 / 1.30 mm (two models, 3 ms), 0.82 / 1.66
  // (smooth 100, 3 ms), 0.24 / 0.56 (smooth 300, 1 ms); no pose rejected in any of them.
  double timing_noise_ms = 1;

  // --- Measurement noise used when a pose carries no usable covariance (1 sigma) ---
  double position_noise_mm = 0.03;
  double rotation_noise_deg = 0.03;
  bool use_measurement_covariance = true;

  // --- ESKF process noise (1 sigma spectral densities) ---
  // quiet model: constant velocity driven by white acceleration (a hand held still);
  // moving model: constant acceleration driven by white jerk (a hand moving: starts and stops).
  double quiet_accel_noise = 0.01;  // mm/s^2/sqrt(Hz)
  // 1000, not 10000: its velocity swung +-25 mm/s from pose to pose, which rsisink's lead time
  // and the motion generator turned into 2-3 mm target jumps and 15-27 mm lunges (demo, four
  // runs each, following error RMS / max: 3.28 / 14.4 mm at 10000, 2.07 / 11.2 at 3000, 2.10 /
  // 12.5 at 1000, all at fresh-age 100). With fresh-age 150 the lower noise pays: replay of four
  // runs 1.48 / 5.9 mm at 3000, 1.22 / 5.9 at 1500, 0.92 / 3.6 at 1000, 0.84 / 3.4 at 700.
  double move_jerk_noise = 1000;          // mm/s^3/sqrt(Hz)
  double quiet_angular_noise = 0.05;      // deg/s^2/sqrt(Hz)
  double move_angular_jerk_noise = 1000;  // deg/s^3/sqrt(Hz)
  // A third model: constant acceleration driven by weaker jerk, a hand in steady motion. The
  // moving model must follow a move's start and stop; that jerk noise makes its velocity and
  // acceleration noisy, and rsisink's prediction ~80 ms ahead of the newest pose multiplies it
  // into target jumps that spend the motion generator's jerk budget. With two moving models
  // the quiet model also weighs less in motion. bench/loop (exact stamps), following error RMS,
  // figure-eight 50 / 150 / 250 mm/s, hand 50 / 150: two models 0.47 / 1.50 / 2.13 / 0.70 /
  // 2.77 mm, smooth 100: 0.36 / 0.40 / 1.60 / 0.30 / 2.46, smooth 300: 0.48 / 0.49 / 1.44 /
  // 0.36 / 2.46; the demo's replays (re-timed stamps, above) prefer 300 to 100. 0: off.
  double smooth_jerk_noise = 300;          // mm/s^3/sqrt(Hz)
  double smooth_angular_jerk_noise = 100;  // deg/s^3/sqrt(Hz)
  double mode_sojourn_ms = 20000;          // mean time in one model before a switch (IMM prior)
  int fixed_model = -1;  // -1: IMM; 0 / 1 / 2: only the quiet / moving / smooth moving model

  // --- Outlier rejection (ESKF) ---
  double gate = 30;                 // chi-square threshold of the 6-DoF innovation (0: off)
  double outlier_prior = 0.01;      // prior probability of an outlier pose (0: test off)
  double outlier_sigma_mm = 5;      // spread of outlier jumps (position)
  double outlier_sigma_deg = 5;     // spread of outlier jumps (rotation)
  double max_jump_mm = 30;          // hard limit: distance from the prediction
  double max_jump_deg = 20;         // hard limit: rotation from the prediction
  double reject_speed_mm_s = 3000;  // hard limit: implied speed since the last accepted pose
  double reject_angular_speed_deg_s = 1000;
  int reinit_after = 3;       // consecutive rejections that re-initialise the filter
  size_t replay_window = 32;  // measurements kept to re-fuse a late (out-of-order) one

  // --- Seed model (nine 1-D filters): Q = diag(0, q) per prediction, R = r ---
  double seed_q_position = 5.0;   // (mm/s)^2 added to each position velocity per robot request
  double seed_r_position = 0.01;  // mm^2
  double seed_q_angle = 1e-5;     // (1/s)^2 added to each sin/cos velocity per robot request
  double seed_r_angle = 1e-6;     // sin/cos units^2
};

}  // namespace sg
