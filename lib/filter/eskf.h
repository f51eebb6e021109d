// Error-state Kalman filter on position and unit quaternion with linear and angular velocity and
// acceleration, run as an IMM (interacting multiple models) of three motion models on the same
// state: "quiet", constant velocity driven by weak white acceleration (a hand held still: strong
// smoothing, no jitter; its acceleration is pinned to zero), "move", constant acceleration
// driven by white jerk (a hand moving: follows starts and stops without lag or overshoot), and
// "smooth", constant acceleration driven by weaker jerk (a hand in steady motion: a calmer
// velocity and acceleration, which rsisink's prediction ~80 ms ahead multiplies; off with
// smooth_jerk_noise 0). Process noise is the continuous model integrated over each dt.
// Orientation error is a small rotation in the camera frame, q_true = Exp(dtheta) * q_est;
// angular velocity/acceleration in that frame.
//
// Measurements are fused at their exposure time (MarkerPose::pts_ns). A late one (older than the
// newest fused) is re-fused in order from a short history; older than that window it is dropped.
// Prediction (Predict / PredictSnapshot) never changes the filter.
#pragma once

#include <array>
#include <cstdint>
#include <deque>

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include "core/wire.h"
#include "filter/filter_config.h"

namespace sg {

// Everything a prediction needs, as plain data (published through a seqlock).
struct EskfSnapshot {
  bool initialised = false;
  uint64_t t_ns = 0;  // time of the newest fused measurement
  uint64_t sequence = 0;
  uint32_t flags = 0;          // PoseStateFlags of the last processed measurement
  double p[3] = {0, 0, 0};     // mm
  double v[3] = {0, 0, 0};     // mm/s
  double a[3] = {0, 0, 0};     // mm/s^2
  double q[4] = {1, 0, 0, 0};  // w x y z
  double w[3] = {0, 0, 0};     // rad/s, camera frame
  double al[3] = {0, 0, 0};    // rad/s^2, camera frame
  double P[324] = {};          // 18x18 row-major: dp dv da dtheta domega dalpha
  double q_quiet[2] = {0, 0};  // quiet white acceleration: mm^2/s^3, rad^2/s^3
  double q_move[2] = {0, 0};   // moving white jerk, the moving models mixed: mm^2/s^5, rad^2/s^5
  double mu_move = 0;          // probability of moving (the moving models together)
  // prediction settings (ns)
  int64_t max_age_ns = 0, fresh_age_ns = 0, horizon_ns = 0, damping_ns = 0;
};

// The prediction for running time t_ns from a snapshot (pure function).
PoseState PredictSnapshot(const EskfSnapshot& s, uint64_t t_ns);

class EskfFilter {
 public:
  // Poses behind a state before its velocity and acceleration count as observed: the first
  // gives none, the second a velocity at 60 % of the truth (the prior pulls it to zero), the
  // fourth within ~3 % (the demo's re-acquisition at 160 mm/s).
  static constexpr int kRatesSettle = 4;

  explicit EskfFilter(const FilterConfig& config = {});
  void Reset();
  // Fuses one measurement; returns the PoseStateFlags describing what happened to it.
  uint32_t Update(const MarkerPose& m);
  EskfSnapshot Snapshot() const;
  PoseState Predict(uint64_t t_ns) const { return PredictSnapshot(Snapshot(), t_ns); }
  const FilterConfig& config() const { return config_; }
  double move_probability() const { return 1.0 - core_.mu[0]; }
  uint64_t rejected() const { return rejected_; }

  static constexpr int N = 18;  // dp dv da dtheta domega dalpha
  // Models: 0 quiet (constant velocity), 1 moving (constant acceleration, move_jerk_noise),
  // 2 smooth moving (constant acceleration, smooth_jerk_noise; off when that is 0).
  static constexpr int kMaxModels = 3;
  using MatN = Eigen::Matrix<double, N, N>;
  using VecN = Eigen::Matrix<double, N, 1>;
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  using Vec6 = Eigen::Matrix<double, 6, 1>;

  struct Model {
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), v = Eigen::Vector3d::Zero(),
                    a = Eigen::Vector3d::Zero();
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    Eigen::Vector3d w = Eigen::Vector3d::Zero(), al = Eigen::Vector3d::Zero();
    MatN P = MatN::Identity();
  };
  using Models = std::array<Model, kMaxModels>;
  struct Measurement {
    uint64_t t_ns = 0, sequence = 0;
    bool valid = false;
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    Mat6 R = Mat6::Identity();  // mm^2, rad^2
  };

 private:
  struct Core {
    bool initialised = false;
    uint64_t t_ns = 0, sequence = 0;
    Models m;
    std::array<double, kMaxModels> mu{};
    int consecutive_rejects = 0;
    int fused = 0;  // poses behind the state since (re)initialisation
    // The newest two rejected poses (valid while consecutive_rejects > 0 / > 1).
    Measurement last_rejected, last_rejected2;
    uint32_t flags = 0;
  };
  struct Entry {
    Measurement meas;
    Core before;  // the filter as it was before this measurement
  };

  Measurement MakeMeasurement(const MarkerPose& m) const;
  uint32_t Process(Core* c, const Measurement& z) const;
  // Starts over at z; with `prev` (and `prev2`), earlier poses of the same new track, the
  // velocities (and accelerations) are taken from them, so a re-initialisation during a fast
  // move neither stops the output nor starts it off the track again.
  void Init(Core* c, const Measurement& z, const Measurement* prev = nullptr,
            const Measurement* prev2 = nullptr) const;
  void Predict(Model* m, int model, double dt) const;
  int MostLikely(const Core& c) const;

  FilterConfig config_;
  int models_ = 2;                     // in use: 2, or 3 with the smooth moving model
  double q_quiet_[2];                  // linear, angular
  double q_jerk_[kMaxModels][2] = {};  // per moving model: linear, angular
  Core core_;
  std::deque<Entry> history_;  // ascending t_ns
  uint64_t rejected_ = 0;
};

// Rotation vector <-> quaternion.
Eigen::Quaterniond ExpRotation(const Eigen::Vector3d& v);
Eigen::Vector3d LogRotation(const Eigen::Quaterniond& q);

}  // namespace sg
