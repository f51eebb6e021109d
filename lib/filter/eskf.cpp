#include "filter/eskf.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/kuka_rotation.h"

namespace sg {
namespace {

constexpr int N = EskfFilter::N;
using MatN = EskfFilter::MatN;
using VecN = EskfFilter::VecN;
using Mat6 = EskfFilter::Mat6;
using Vec6 = EskfFilter::Vec6;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
// Error-state layout.
constexpr int kP = 0, kV = 3, kA = 6, kT = 9, kW = 12, kAl = 15;

constexpr double kDeg = kPi / 180.0;
constexpr double kInitSpeedSigma = 300.0;          // mm/s: a hand may be moving when we start
constexpr double kInitAngularSigma = 60.0 * kDeg;  // rad/s
// The quiet model pins the acceleration to zero with this spread, so that the moving model,
// mixed from a quiet state, can pick up an acceleration within a frame or two.
constexpr double kQuietAccelSigma = 700.0;            // mm/s^2
constexpr double kQuietAngAccelSigma = 300.0 * kDeg;  // rad/s^2

int64_t MsToNs(double ms) { return static_cast<int64_t>(std::llround(ms * 1e6)); }

// x (-) ref as an 18-vector.
VecN BoxMinus(const EskfFilter::Model& x, const EskfFilter::Model& ref) {
  VecN d;
  d.segment<3>(kP) = x.p - ref.p;
  d.segment<3>(kV) = x.v - ref.v;
  d.segment<3>(kA) = x.a - ref.a;
  d.segment<3>(kT) = LogRotation(x.q * ref.q.conjugate());
  d.segment<3>(kW) = x.w - ref.w;
  d.segment<3>(kAl) = x.al - ref.al;
  return d;
}

void BoxPlus(EskfFilter::Model* m, const VecN& d) {
  m->p += d.segment<3>(kP);
  m->v += d.segment<3>(kV);
  m->a += d.segment<3>(kA);
  m->q = (ExpRotation(d.segment<3>(kT)) * m->q).normalized();
  m->w += d.segment<3>(kW);
  m->al += d.segment<3>(kAl);
}

// Moment-matched combination of models (weights sum to 1), linearised around model `ref`.
EskfFilter::Model Mix(const EskfFilter::Models& ms, int n, const double* w, int ref) {
  VecN d[EskfFilter::kMaxModels];
  VecN mean = VecN::Zero();
  for (int i = 0; i < n; ++i) {
    d[i] = BoxMinus(ms[i], ms[ref]);
    mean += w[i] * d[i];
  }
  EskfFilter::Model out = ms[ref];
  BoxPlus(&out, mean);
  out.P.setZero();
  for (int i = 0; i < n; ++i) {
    const VecN e = d[i] - mean;
    out.P += w[i] * (ms[i].P + e * e.transpose());
  }
  return out;
}

// Continuous white acceleration (CV: blocks p, v) integrated over dt, per axis.
void AddWhiteAccel(MatN* P, int p, double dt, double q) {
  const double a = std::abs(dt), s = dt < 0 ? -1.0 : 1.0;
  for (int k = 0; k < 3; ++k) {
    (*P)(p + k, p + k) += q * a * a * a / 3.0;
    (*P)(p + k, p + 3 + k) += q * s * a * a / 2.0;
    (*P)(p + 3 + k, p + k) += q * s * a * a / 2.0;
    (*P)(p + 3 + k, p + 3 + k) += q * a;
  }
}

// Continuous white jerk (CA: blocks p, v, a) integrated over dt, per axis.
void AddWhiteJerk(MatN* P, int p, double dt, double q) {
  const double a = std::abs(dt), s = dt < 0 ? -1.0 : 1.0;
  const double c[3][3] = {{std::pow(a, 5) / 20, s * std::pow(a, 4) / 8, std::pow(a, 3) / 6},
                          {s * std::pow(a, 4) / 8, std::pow(a, 3) / 3, s * a * a / 2},
                          {std::pow(a, 3) / 6, s * a * a / 2, a}};
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) (*P)(p + 3 * i + k, p + 3 * j + k) += q * c[i][j];
}

// Error-state transition over dt; `ca` selects constant acceleration (else the acceleration is
// dropped: constant velocity).
MatN Transition(double dt, const Vector3d& w, const Vector3d& al, bool ca) {
  MatN F = MatN::Identity();
  const Matrix3d I = Matrix3d::Identity();
  F.block<3, 3>(kP, kV) = I * dt;
  // Global orientation error under q' = Exp(w dt + al dt^2/2) q.
  F.block<3, 3>(kT, kT) = ExpRotation(w * dt + (ca ? 0.5 * dt * dt : 0.0) * al).toRotationMatrix();
  F.block<3, 3>(kT, kW) = I * dt;
  if (ca) {
    F.block<3, 3>(kP, kA) = I * (0.5 * dt * dt);
    F.block<3, 3>(kV, kA) = I * dt;
    F.block<3, 3>(kT, kAl) = I * (0.5 * dt * dt);
    F.block<3, 3>(kW, kAl) = I * dt;
  } else {
    F.block<3, 3>(kA, kA).setZero();
    F.block<3, 3>(kAl, kAl).setZero();
  }
  return F;
}

}  // namespace

Quaterniond ExpRotation(const Vector3d& v) {
  const double angle = v.norm();
  if (angle < 1e-12) return Quaterniond(1.0, 0.5 * v.x(), 0.5 * v.y(), 0.5 * v.z()).normalized();
  return Quaterniond(Eigen::AngleAxisd(angle, v / angle));
}

Vector3d LogRotation(const Quaterniond& q_in) {
  Quaterniond q = q_in.normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // shortest rotation
  const Vector3d xyz = q.vec();
  const double s = xyz.norm();
  if (s < 1e-12) return 2.0 * xyz;
  return (2.0 * std::atan2(s, q.w()) / s) * xyz;
}

int EskfFilter::MostLikely(const Core& c) const {
  return int(std::max_element(c.mu.begin(), c.mu.begin() + models_) - c.mu.begin());
}

EskfFilter::EskfFilter(const FilterConfig& config) : config_(config) {
  q_quiet_[0] = std::pow(config.quiet_accel_noise, 2);
  q_quiet_[1] = std::pow(config.quiet_angular_noise * kDeg, 2);
  q_jerk_[1][0] = std::pow(config.move_jerk_noise, 2);
  q_jerk_[1][1] = std::pow(config.move_angular_jerk_noise * kDeg, 2);
  q_jerk_[2][0] = std::pow(config.smooth_jerk_noise, 2);
  q_jerk_[2][1] = std::pow(config.smooth_angular_jerk_noise * kDeg, 2);
  models_ = config.smooth_jerk_noise > 0 && config.smooth_angular_jerk_noise > 0 ? 3 : 2;
  Reset();
}

void EskfFilter::Reset() {
  core_ = Core{};
  history_.clear();
  rejected_ = 0;
}

EskfFilter::Measurement EskfFilter::MakeMeasurement(const MarkerPose& m) const {
  Measurement z;
  z.t_ns = m.pts_ns;
  z.sequence = m.sequence;
  z.p = Vector3d(m.position_mm.x, m.position_mm.y, m.position_mm.z);
  const Quaterniond q(m.orientation.w, m.orientation.x, m.orientation.y, m.orientation.z);
  z.valid = m.valid && z.p.allFinite() && q.coeffs().allFinite() && q.norm() > 0.5;
  if (!z.valid) return z;
  z.q = q.normalized();
  const double sp = config_.position_noise_mm, sr = config_.rotation_noise_deg * kDeg;
  z.R = Vec6(sp * sp, sp * sp, sp * sp, sr * sr, sr * sr, sr * sr).asDiagonal();
  if (config_.use_measurement_covariance) {
    Mat6 C = Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(m.covariance.data());
    bool usable = C.allFinite() && (C - C.transpose()).cwiseAbs().maxCoeff() <=
                                       1e-9 * std::max(1e-30, C.cwiseAbs().maxCoeff());
    for (int i = 0; i < 6 && usable; ++i) usable = C(i, i) > 0;
    if (usable) {
      const Vec6 s(1, 1, 1, kDeg, kDeg, kDeg);
      C = s.asDiagonal() * C * s.asDiagonal();
      // Floors keep an over-confident upstream estimate from freezing the gate shut.
      const double fp = 0.005 * 0.005, fr = std::pow(0.005 * kDeg, 2);
      for (int i = 0; i < 6; ++i) C(i, i) = std::max(C(i, i), i < 3 ? fp : fr);
      if (Eigen::LLT<Mat6>(C).info() == Eigen::Success) z.R = C;
    }
  }
  return z;
}

void EskfFilter::Init(Core* c, const Measurement& z, const Measurement* prev,
                      const Measurement* prev2) const {
  Vector3d v0 = Vector3d::Zero(), w0 = Vector3d::Zero(), a0 = Vector3d::Zero(),
           al0 = Vector3d::Zero();
  Matrix3d Pv = Matrix3d::Identity() * kInitSpeedSigma * kInitSpeedSigma;
  Matrix3d Pw = Matrix3d::Identity() * kInitAngularSigma * kInitAngularSigma;
  Matrix3d Pa = Matrix3d::Identity() * kQuietAccelSigma * kQuietAccelSigma;
  Matrix3d Pal = Matrix3d::Identity() * kQuietAngAccelSigma * kQuietAngAccelSigma;
  const double dt = prev && prev->t_ns < z.t_ns ? (z.t_ns - prev->t_ns) * 1e-9 : 0.0;
  const double dt2 =
      prev2 && prev && prev2->t_ns < prev->t_ns ? (prev->t_ns - prev2->t_ns) * 1e-9 : 0.0;
  bool moving = false;
  if (dt > 0 && dt <= 0.1) {
    v0 = (z.p - prev->p) / dt;
    w0 = LogRotation(z.q * prev->q.conjugate()) / dt;
    // Two noisy poses, plus what an acceleration over dt can change.
    Pv = (z.R.block<3, 3>(0, 0) + prev->R.block<3, 3>(0, 0)) / (dt * dt) +
         Matrix3d::Identity() * std::pow(kQuietAccelSigma * dt, 2);
    Pw = (z.R.block<3, 3>(3, 3) + prev->R.block<3, 3>(3, 3)) / (dt * dt) +
         Matrix3d::Identity() * std::pow(kQuietAngAccelSigma * dt, 2);
    if (dt2 > 0 && dt2 <= 0.1) {
      // Three poses: second differences give the acceleration, the velocity at z follows.
      const Vector3d v1 = (prev->p - prev2->p) / dt2;
      const Vector3d w1 = LogRotation(prev->q * prev2->q.conjugate()) / dt2;
      a0 = 2.0 * (v0 - v1) / (dt + dt2);
      al0 = 2.0 * (w0 - w1) / (dt + dt2);
      v0 += 0.5 * dt * a0;
      w0 += 0.5 * dt * al0;
      const double k = 6.0 / std::pow(0.5 * (dt + dt2), 4);
      Pa = z.R.block<3, 3>(0, 0) * k + Matrix3d::Identity() * 1e4;
      Pal = z.R.block<3, 3>(3, 3) * k + Matrix3d::Identity() * 1e-2;
    }
    moving = v0.norm() > 50.0 || w0.norm() > 10.0 * kDeg;
  }
  const bool two = dt > 0 && dt <= 0.1, three = two && dt2 > 0 && dt2 <= 0.1;
  c->fused = 1 + (two ? 1 : 0) + (three ? 1 : 0);
  for (int j = 0; j < models_; ++j) {
    Model& m = c->m[j];
    m = Model{};
    m.p = z.p;
    m.v = v0;
    m.q = z.q;
    m.w = w0;
    m.P.setZero();
    m.P.block<3, 3>(kP, kP) = z.R.block<3, 3>(0, 0);
    m.P.block<3, 3>(kV, kV) = Pv;
    m.P.block<3, 3>(kA, kA) = Pa;
    m.P.block<3, 3>(kT, kT) = z.R.block<3, 3>(3, 3);
    m.P.block<3, 3>(kW, kW) = Pw;
    m.P.block<3, 3>(kAl, kAl) = Pal;
  }
  for (int j = 1; j < models_; ++j) {  // only the moving models carry an acceleration
    c->m[j].a = a0;
    c->m[j].al = al0;
  }
  // The prior: quiet 0.5 (0.1 when the first poses move), the rest shared by the moving models.
  c->mu.fill(0.0);
  if (config_.fixed_model >= 0 && config_.fixed_model < models_) {
    c->mu[config_.fixed_model] = 1.0;
  } else {
    c->mu[0] = moving ? 0.1 : 0.5;
    for (int j = 1; j < models_; ++j) c->mu[j] = (1.0 - c->mu[0]) / (models_ - 1);
  }
  c->initialised = true;
  c->t_ns = z.t_ns;
  c->sequence = z.sequence;
  c->consecutive_rejects = 0;
}

void EskfFilter::Predict(Model* m, int model, double dt) const {
  const bool ca = model >= 1;
  const MatN F = Transition(dt, m->w, m->al, ca);
  if (ca) {
    m->p += m->v * dt + 0.5 * dt * dt * m->a;
    m->v += m->a * dt;
    m->q = (ExpRotation(m->w * dt + 0.5 * dt * dt * m->al) * m->q).normalized();
    m->w += m->al * dt;
  } else {
    m->p += m->v * dt;
    m->q = (ExpRotation(m->w * dt) * m->q).normalized();
    m->a.setZero();
    m->al.setZero();
  }
  m->P = F * m->P * F.transpose();
  if (ca) {
    AddWhiteJerk(&m->P, kP, dt, q_jerk_[model][0]);
    AddWhiteJerk(&m->P, kT, dt, q_jerk_[model][1]);
  } else {
    AddWhiteAccel(&m->P, kP, dt, q_quiet_[0]);
    AddWhiteAccel(&m->P, kT, dt, q_quiet_[1]);
    m->P.block<3, 3>(kA, kA) = Matrix3d::Identity() * kQuietAccelSigma * kQuietAccelSigma;
    m->P.block<3, 3>(kAl, kAl) = Matrix3d::Identity() * kQuietAngAccelSigma * kQuietAngAccelSigma;
  }
}

uint32_t EskfFilter::Process(Core* c, const Measurement& z) const {
  if (!z.valid) return kStateMeasurementInvalid;
  if (!c->initialised) {
    Init(c, z);
    return 0;
  }
  if (z.t_ns <= c->t_ns) return kStateLateMeasurement;
  if (static_cast<double>(z.t_ns - c->t_ns) > config_.max_age_ms * 1e6) {
    // The marker was lost for longer than max-age: the old velocity means nothing any more.
    Init(c, z);
    return kStateReinitialised;
  }
  const double dt = static_cast<double>(z.t_ns - c->t_ns) * 1e-9;

  // IMM interaction: Markov switching with a mean sojourn time, for any dt (none when one
  // model is fixed).
  const int n = models_;
  const double stay = config_.fixed_model >= 0
                          ? 1.0
                          : std::exp(-dt / std::max(1e-3, config_.mode_sojourn_ms * 1e-3));
  const double leave = (1 - stay) / (n - 1);  // to each other model
  Models pred;
  double cbar[kMaxModels];
  for (int j = 0; j < n; ++j) {
    cbar[j] = 0;
    double w[kMaxModels];
    for (int i = 0; i < n; ++i) cbar[j] += (w[i] = (i == j ? stay : leave) * c->mu[i]);
    cbar[j] = std::max(1e-300, cbar[j]);
    for (int i = 0; i < n; ++i) w[i] /= cbar[j];
    pred[j] = Mix(c->m, n, w, j);
    Predict(&pred[j], j, dt);
  }

  Vec6 y[kMaxModels];
  Mat6 S[kMaxModels], R[kMaxModels];
  double nis[kMaxModels], logdet[kMaxModels];
  Eigen::LDLT<Mat6> ldlt[kMaxModels];
  const double st =
      config_.dejitter && config_.frame_period_ms > 0 ? config_.timing_noise_ms * 1e-3 : 0.0;
  for (int j = 0; j < n; ++j) {
    y[j].head<3>() = z.p - pred[j].p;
    y[j].tail<3>() = LogRotation(z.q * pred[j].q.conjugate());
    // The measurement's time is known to timing_noise only: the pose is uncertain along the
    // motion by that much (position v st, rotation w st, fully correlated).
    Vec6 motion;
    motion << pred[j].v * st, pred[j].w * st;
    R[j] = z.R + motion * motion.transpose();
    Mat6& s = S[j];
    s.block<3, 3>(0, 0) = pred[j].P.block<3, 3>(kP, kP);
    s.block<3, 3>(0, 3) = pred[j].P.block<3, 3>(kP, kT);
    s.block<3, 3>(3, 0) = pred[j].P.block<3, 3>(kT, kP);
    s.block<3, 3>(3, 3) = pred[j].P.block<3, 3>(kT, kT);
    s += R[j];
    ldlt[j].compute(s);
    nis[j] = y[j].dot(ldlt[j].solve(y[j]));
    logdet[j] = ldlt[j].vectorD().array().log().sum();
  }
  // Gate on the model that explains the pose best (a real motion must pass the moving model).
  int best = int(std::min_element(nis, nis + n) - nis);
  if (config_.fixed_model >= 0 && config_.fixed_model < n) best = config_.fixed_model;

  uint32_t reject = 0;
  if (config_.gate > 0 && !(nis[best] <= config_.gate)) reject |= kStateOutlierRejected;
  // Mode-aware outlier test, position and rotation apart (an outlier usually spoils one): the
  // pose is an outlier if a broad "jump" density (prior outlier_prior) explains the block better
  // than the IMM's predictive mixture, each model weighted by its prior probability. At rest the
  // moving model is unlikely, so it cannot vouch for a millimetre jump; in motion it can vouch
  // only for what it predicts.
  if (config_.outlier_prior > 0 && config_.fixed_model < 0) {
    const double eps = std::min(config_.outlier_prior, 0.5);
    for (int blk = 0; blk < 2 && !(reject & kStateOutlierRejected); ++blk) {
      const int o = 3 * blk;
      const double so = blk == 0 ? config_.outlier_sigma_mm : config_.outlier_sigma_deg * kDeg;
      auto log_density = [](const Vector3d& r, const Matrix3d& C) {
        const Eigen::LLT<Matrix3d> llt(C);
        const Matrix3d L = llt.matrixL();
        return -0.5 * r.dot(llt.solve(r)) - L.diagonal().array().log().sum();
      };
      double lin[kMaxModels], lmax = -std::numeric_limits<double>::infinity();
      for (int j = 0; j < n; ++j) {
        lin[j] = std::log(cbar[j]) + log_density(y[j].segment<3>(o), S[j].block<3, 3>(o, o));
        lmax = std::max(lmax, lin[j]);
      }
      double sum = 0;
      for (int j = 0; j < n; ++j) sum += std::exp(lin[j] - lmax);
      const double inlier = std::log1p(-eps) + lmax + std::log(sum);
      const double outlier =
          std::log(eps) + log_density(y[best].segment<3>(o),
                                      S[best].block<3, 3>(o, o) + Matrix3d::Identity() * so * so);
      if (outlier > inlier) reject |= kStateOutlierRejected;
    }
  }
  if (y[best].head<3>().norm() > config_.max_jump_mm ||
      y[best].tail<3>().norm() > config_.max_jump_deg * kDeg)
    reject |= kStateJumpRejected;
  const Model& last = c->m[MostLikely(*c)];
  if ((z.p - last.p).norm() > config_.reject_speed_mm_s * dt ||
      LogRotation(z.q * last.q.conjugate()).norm() > config_.reject_angular_speed_deg_s * kDeg * dt)
    reject |= kStateJumpRejected;
  if (reject) {
    if (++c->consecutive_rejects >= std::max(1, config_.reinit_after)) {
      const Measurement prev = c->last_rejected, prev2 = c->last_rejected2;
      const int n = c->consecutive_rejects;
      Init(c, z, n > 1 ? &prev : nullptr, n > 2 ? &prev2 : nullptr);
      return reject | kStateReinitialised;
    }
    c->last_rejected2 = c->last_rejected;
    c->last_rejected = z;
    return reject;
  }

  double loglik[kMaxModels];
  for (int j = 0; j < n; ++j) {
    Model& m = pred[j];
    Eigen::Matrix<double, N, 6> PHt;
    PHt.leftCols<3>() = m.P.middleCols<3>(kP);
    PHt.rightCols<3>() = m.P.middleCols<3>(kT);
    const Eigen::Matrix<double, N, 6> K = ldlt[j].solve(PHt.transpose()).transpose();
    BoxPlus(&m, K * y[j]);
    MatN IKH = MatN::Identity();
    IKH.middleCols<3>(kP) -= K.leftCols<3>();
    IKH.middleCols<3>(kT) -= K.rightCols<3>();
    m.P = IKH * m.P * IKH.transpose() + K * R[j] * K.transpose();
    m.P = 0.5 * (m.P + m.P.transpose());
    loglik[j] = -0.5 * (nis[j] + logdet[j]);
  }
  const double lmax = *std::max_element(loglik, loglik + n);
  double mu[kMaxModels], sum = 0;
  for (int j = 0; j < n; ++j) sum += (mu[j] = cbar[j] * std::exp(loglik[j] - lmax));
  if (config_.fixed_model < 0)
    for (int j = 0; j < n; ++j) c->mu[j] = std::clamp(mu[j] / sum, 1e-6, 1 - 1e-6);
  c->m = pred;
  c->t_ns = z.t_ns;
  c->sequence = z.sequence;
  c->consecutive_rejects = 0;
  ++c->fused;
  return 0;
}

uint32_t EskfFilter::Update(const MarkerPose& pose) {
  const Measurement z = MakeMeasurement(pose);
  uint32_t flags = 0;
  if (!z.valid) {
    flags = kStateMeasurementInvalid;
  } else if (history_.empty() || z.t_ns > history_.back().meas.t_ns) {
    history_.push_back({z, core_});
    flags = Process(&core_, z);
  } else {
    auto it = std::lower_bound(history_.begin(), history_.end(), z.t_ns,
                               [](const Entry& e, uint64_t t) { return e.meas.t_ns < t; });
    if (it == history_.begin() || it->meas.t_ns == z.t_ns) {
      flags = kStateLateMeasurement;  // older than the replay window, or a duplicate
    } else {
      // Re-fuse in exposure order from the state just before the late measurement.
      Core c = it->before;
      it = history_.insert(it, {z, c});
      flags = Process(&c, z);
      for (++it; it != history_.end(); ++it) {
        it->before = c;
        Process(&c, it->meas);
      }
      core_ = c;
    }
  }
  while (history_.size() > std::max<size_t>(2, config_.replay_window)) history_.pop_front();
  if (flags & (kStateOutlierRejected | kStateJumpRejected)) ++rejected_;
  core_.flags = flags;
  return flags;
}

EskfSnapshot EskfFilter::Snapshot() const {
  EskfSnapshot s;
  s.initialised = core_.initialised;
  s.t_ns = core_.t_ns;
  s.sequence = core_.sequence;
  s.flags = core_.flags;
  if (core_.initialised && core_.fused < kRatesSettle) s.flags |= kStateRatesUnsettled;
  const Model m = Mix(core_.m, models_, core_.mu.data(), MostLikely(core_));
  for (int k = 0; k < 3; ++k) {
    s.p[k] = m.p[k];
    s.v[k] = m.v[k];
    s.a[k] = m.a[k];
    s.w[k] = m.w[k];
    s.al[k] = m.al[k];
  }
  s.q[0] = m.q.w();
  s.q[1] = m.q.x();
  s.q[2] = m.q.y();
  s.q[3] = m.q.z();
  Eigen::Map<Eigen::Matrix<double, N, N, Eigen::RowMajor>>(s.P) = m.P;
  for (int k = 0; k < 2; ++k) {
    s.q_quiet[k] = core_.mu[0] * q_quiet_[k];
    s.q_move[k] = 0;
    for (int j = 1; j < models_; ++j) s.q_move[k] += core_.mu[j] * q_jerk_[j][k];
  }
  s.mu_move = 1.0 - core_.mu[0];
  s.max_age_ns = MsToNs(config_.max_age_ms);
  s.fresh_age_ns = MsToNs(config_.fresh_age_ms);
  s.horizon_ns = MsToNs(std::max(config_.horizon_ms, 0.0));
  s.damping_ns = MsToNs(std::max(config_.damping_ms, 0.0));
  return s;
}

PoseState PredictSnapshot(const EskfSnapshot& s, uint64_t t_ns) {
  PoseState out;
  out.t_ns = t_ns;
  out.measurement_ns = s.t_ns;
  out.sequence = s.sequence;
  out.flags = s.flags & ~uint32_t{kStateHorizonCapped};
  if (!s.initialised) {
    out.status = PoseStatus::kInvalid;
    return out;
  }
  const int64_t age = static_cast<int64_t>(t_ns - s.t_ns);
  out.status = age > s.max_age_ns     ? PoseStatus::kStale
               : age > s.fresh_age_ns ? PoseStatus::kPredicted
                                      : PoseStatus::kFresh;
  // Extrapolation: the full model (constant acceleration, weighted by the modes) up to
  // fresh-age, the normal latency; beyond it the acceleration is dropped and the velocity decays
  // with the damping time constant; nothing moves past the horizon.
  int64_t tau_ns = age;
  bool capped = false;
  if (tau_ns > s.horizon_ns) tau_ns = s.horizon_ns, capped = true;
  if (tau_ns < -s.horizon_ns) tau_ns = -s.horizon_ns, capped = true;
  const double tau = tau_ns * 1e-9, fresh = std::min(s.fresh_age_ns, s.horizon_ns) * 1e-9;
  const double T = s.damping_ns * 1e-9;
  const double t1 = std::min(tau, fresh), t2 = std::max(0.0, tau - fresh);
  const double decay = T > 0 ? std::exp(-t2 / T) : 0.0;
  const double d2 = T > 0 ? T * (1.0 - decay) : 0.0;  // distance factor of the decaying part
  // p(tau) = p + g v + h a;  v(tau) = gd (v + t1 a)
  const double g = t1 + d2, h = 0.5 * t1 * t1 + t1 * d2, gd = capped ? 0.0 : decay;
  if (capped) out.flags |= kStateHorizonCapped;
  const Vector3d p(s.p[0], s.p[1], s.p[2]), v(s.v[0], s.v[1], s.v[2]), a(s.a[0], s.a[1], s.a[2]);
  const Vector3d w(s.w[0], s.w[1], s.w[2]), al(s.al[0], s.al[1], s.al[2]);
  const Quaterniond q0(s.q[0], s.q[1], s.q[2], s.q[3]);
  const Vector3d pp = p + g * v + h * a;
  const Quaterniond qq = (ExpRotation(g * w + h * al) * q0).normalized();
  out.position_mm = {pp.x(), pp.y(), pp.z()};
  out.orientation = {qq.w(), qq.x(), qq.y(), qq.z()};
  const Vector3d vv = gd * (v + t1 * a), ww = gd * (w + t1 * al) / kDeg;
  out.velocity_mm_s = {vv.x(), vv.y(), vv.z()};
  out.angular_velocity_deg_s = {ww.x(), ww.y(), ww.z()};
  // The rates' own rate along the same extrapolation: the model's acceleration inside the
  // fresh window, the velocity's decay beyond it, nothing past the horizon.
  Vector3d aa = a, wa = al / kDeg;
  if (capped) {
    aa.setZero();
    wa.setZero();
  } else if (t2 > 0) {
    aa = T > 0 ? Vector3d(-vv / T) : Vector3d::Zero();
    wa = T > 0 ? Vector3d(-ww / T) : Vector3d::Zero();
  }
  out.acceleration_mm_s2 = {aa.x(), aa.y(), aa.z()};
  out.angular_acceleration_deg_s2 = {wa.x(), wa.y(), wa.z()};

  // Pose covariance: J P J^T (J maps the error state to the predicted pose) plus the process
  // noise of the horizon, modes weighted.
  const Eigen::Map<const Eigen::Matrix<double, N, N, Eigen::RowMajor>> P(s.P);
  Eigen::Matrix<double, 6, N> J = Eigen::Matrix<double, 6, N>::Zero();
  const Matrix3d I = Matrix3d::Identity();
  J.block<3, 3>(0, kP) = I;
  J.block<3, 3>(0, kV) = g * I;
  J.block<3, 3>(0, kA) = h * I;
  J.block<3, 3>(3, kT) = ExpRotation(g * w).toRotationMatrix();
  J.block<3, 3>(3, kW) = g * I;
  J.block<3, 3>(3, kAl) = h * I;
  Mat6 C = J * P * J.transpose();
  const double at = std::abs(tau);
  for (int k = 0; k < 3; ++k) {
    C(k, k) += s.q_quiet[0] * at * at * at / 3 + s.q_move[0] * std::pow(at, 5) / 20;
    C(3 + k, 3 + k) += s.q_quiet[1] * at * at * at / 3 + s.q_move[1] * std::pow(at, 5) / 20;
  }
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j)
      out.covariance[i * 6 + j] =
          C(i, j) * (i >= 3 ? 1.0 / kDeg : 1.0) * (j >= 3 ? 1.0 / kDeg : 1.0);
  return out;
}

}  // namespace sg
