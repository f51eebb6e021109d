#include "robot/guidance.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/pose_eigen.h"

namespace sg {

bool BodyPoseFromState(const PoseState& st, BodyPose* pose) {
  if (!st.usable()) return false;
  pose->position_mm = ToEigen(st.position_mm);
  pose->orientation = ToEigen(st.orientation);
  pose->velocity_mm_s = ToEigen(st.velocity_mm_s);
  pose->acceleration_mm_s2 = ToEigen(st.acceleration_mm_s2);
  pose->angular_velocity_deg_s = ToEigen(st.angular_velocity_deg_s);
  pose->angular_acceleration_deg_s2 = ToEigen(st.angular_acceleration_deg_s2);
  pose->rates_settled = !(st.flags & kStateRatesUnsettled);
  return true;
}

namespace {

bool Finite(const Eigen::Vector3d& v) { return v.allFinite(); }

void CheckParam(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(what);
}

// Rate of the rotation vector phi (deg) for a space-frame angular velocity w: the inverse left
// Jacobian of SO(3), phi_dot = Jl^-1(phi) * w (the two differ by a few % at 30 deg).
Eigen::Vector3d RotationVectorRate(const Eigen::Vector3d& phi_deg, const Eigen::Vector3d& w) {
  const Eigen::Vector3d phi = phi_deg * (M_PI / 180.0);
  const double t = phi.norm();
  if (t < 1e-9) return w;
  Eigen::Matrix3d k;
  k << 0, -phi.z(), phi.y(), phi.z(), 0, -phi.x(), -phi.y(), phi.x(), 0;
  const double c = 1.0 / (t * t) - (1 + std::cos(t)) / (2 * t * std::sin(t));
  return w - 0.5 * (k * w) + c * (k * (k * w));
}

// The motion generator's flags in terms of the translation or rotation limits.
uint32_t MapFlags(uint32_t m, bool rotation) {
  uint32_t f = 0;
  if (m & kMotionBound) f |= rotation ? kLimitRotation : kLimitBox;
  if (m & kMotionSpeed) f |= rotation ? kLimitAngularSpeed : kLimitSpeed;
  if (m & (kMotionAccel | kMotionBrake)) f |= rotation ? kLimitAngularAccel : kLimitAccel;
  if (m & kMotionJerk) f |= rotation ? kLimitAngularJerk : kLimitJerk;
  if (m & kMotionUnsafe) f |= kLimitUnsafe;
  return f;
}

// Engage on a moving hand matches its motion rather than chasing where it was at that instant:
// the target (moving at vt, at) starts where the output's stop in the target's frame (Brake from
// the relative velocity and acceleration) ends, so the time-optimal approach is the speed-matching
// ramp and ends on the target, with no catch-up surge. In relative guidance the offset between
// hand and robot is arbitrary; only the displacement from engage on is the hand's.
// Where the target is one cycle after the anchor instant (StepGroup's convention: where this
// cycle's output should land).
Eigen::Vector3d SpeedMatchedStart(const GroupState& out, const Eigen::Vector3d& vt,
                                  const Eigen::Vector3d& at, const AxisLimits& lim, double dt) {
  Eigen::Vector3d x;
  for (int i = 0; i < 3; ++i)
    x[i] = out.x[i] + vt[i] * dt + BrakeDistance(out.v[i] - vt[i], out.a[i] - at[i], lim, dt);
  return x;
}

// A target faster than the limits cannot be followed at its pace: feed forward no more.
void CapRates(GroupState* t, double v, double a) {
  t->v = t->v.cwiseMax(-v).cwiseMin(v);
  t->a = t->a.cwiseMax(-a).cwiseMin(a);
}

AxisLimits TranslationAxis(const LimiterParams& p) {
  return {p.max_speed_mm_s, p.max_accel_mm_s2, p.max_jerk_mm_s3};
}

}  // namespace

const char* CorrectionModeName(CorrectionMode m) {
  return m == CorrectionMode::kAbsolute ? "absolute" : "relative";
}

std::string LimitFlagNames(uint32_t flags) {
  static const char* const kNames[] = {"box",           "rotation",      "speed",      "accel",
                                       "angular-speed", "angular-accel", "non-finite", "jerk",
                                       "angular-jerk",  "unsafe"};
  static_assert(sizeof(kNames) / sizeof(kNames[0]) == kLimitFlagCount, "one name per flag");
  std::string out;
  for (int i = 0; i < kLimitFlagCount; ++i)
    if (flags & (1u << i)) {
      if (!out.empty()) out += ',';
      out += kNames[i];
    }
  return out;
}

const char* GuidanceStateName(GuidanceState s) {
  switch (s) {
    case GuidanceState::kDisengaged:
      return "disengaged";
    case GuidanceState::kWaitingForPose:
      return "waiting-for-pose";
    case GuidanceState::kTracking:
      return "tracking";
    case GuidanceState::kHalted:
      return "halted";
  }
  return "?";
}

void LimiterParams::Validate() const {
  CheckParam(Finite(box_min_mm) && Finite(box_max_mm), "workspace box: non-finite value");
  for (int i = 0; i < 3; ++i)
    CheckParam(box_min_mm[i] <= 0 && box_max_mm[i] >= 0,
               "workspace box: every axis must contain 0 (the pose at RSI_ON): min <= 0 <= max");
  CheckParam(std::isfinite(max_rotation_deg) && max_rotation_deg >= 0 && max_rotation_deg <= 180,
             "max-rotation must be within 0..180 deg");
  CheckParam(std::isfinite(max_speed_mm_s) && max_speed_mm_s >= 0, "max-speed must be >= 0 mm/s");
  CheckParam(std::isfinite(max_accel_mm_s2) && max_accel_mm_s2 > 0, "max-accel must be > 0 mm/s^2");
  CheckParam(std::isfinite(max_jerk_mm_s3) && max_jerk_mm_s3 > 0, "max-jerk must be > 0 mm/s^3");
  CheckParam(std::isfinite(max_angular_speed_deg_s) && max_angular_speed_deg_s >= 0,
             "max-angular-speed must be >= 0 deg/s");
  CheckParam(std::isfinite(max_angular_accel_deg_s2) && max_angular_accel_deg_s2 > 0,
             "max-angular-accel must be > 0 deg/s^2");
  CheckParam(std::isfinite(max_angular_jerk_deg_s3) && max_angular_jerk_deg_s3 > 0,
             "max-angular-jerk must be > 0 deg/s^3");
  CheckParam(std::isfinite(tracking_bandwidth_hz) && tracking_bandwidth_hz > 0 &&
                 tracking_bandwidth_hz <= 50,
             "tracking-bandwidth must be within 0..50 Hz");
  CheckParam(std::isfinite(stale_timeout_ms) && stale_timeout_ms > 0,
             "stale-timeout must be > 0 ms");
  CheckParam(std::isfinite(scale) && scale >= 0 && scale <= 10, "scale must be within 0..10");
}

Eigen::Matrix3d RotationFromVectorDeg(const Eigen::Vector3d& v_deg) {
  const double angle = v_deg.norm();
  if (angle < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(DegToRad(angle), v_deg / angle).toRotationMatrix();
}

Eigen::Vector3d VectorDegFromRotation(const Eigen::Matrix3d& r, const Eigen::Vector3d& near) {
  const Eigen::AngleAxisd aa(r);
  const double theta = RadToDeg(aa.angle());  // 0..180
  const Eigen::Vector3d n = aa.axis();
  // Equivalent vectors: (theta + k*360) * n; pick the k nearest to `near`.
  const double k0 = std::round((near.dot(n) - theta) / 360.0);
  Eigen::Vector3d best = theta * n;
  double best_d = (best - near).squaredNorm();
  for (double k = k0 - 1; k <= k0 + 1; k += 1) {
    const Eigen::Vector3d c = (theta + 360.0 * k) * n;
    const double dd = (c - near).squaredNorm();
    if (dd < best_d) {
      best = c;
      best_d = dd;
    }
  }
  return best;
}

Guidance::Guidance(const LimiterParams& params, const Registration& reg) {
  SetParams(params);
  SetRegistration(reg);
}

void Guidance::SetParams(const LimiterParams& params) {
  params.Validate();
  const bool rescaled = params.scale != params_.scale;
  params_ = params;
  // A new scale changes what the hand's displacement so far means: re-anchor, do not jump.
  if (rescaled && state_ == GuidanceState::kTracking) state_ = GuidanceState::kWaitingForPose;
}

void Guidance::SetRegistration(const Registration& reg) {
  ValidateRegistration(reg, reg.source);
  reg_ = reg;
  // A new frame changes what the hand's motion means: re-anchor rather than jump.
  if (state_ == GuidanceState::kTracking || state_ == GuidanceState::kHalted)
    state_ = GuidanceState::kWaitingForPose;
}

void Guidance::Engage() {
  if (state_ == GuidanceState::kDisengaged || state_ == GuidanceState::kHalted)
    state_ = GuidanceState::kWaitingForPose;
}

void Guidance::Disengage() { state_ = GuidanceState::kDisengaged; }

void Guidance::ResetSession() {
  trans_ = rot_ = target_t_ = target_r_ = raw_t_ = raw_r_ = GroupState();
  abc_ = KukaAbc();
  last_abs_ = RKorr();
  if (state_ != GuidanceState::kDisengaged) state_ = GuidanceState::kWaitingForPose;
}

void Guidance::RestoreOutput(const Output& o) {
  trans_ = o.trans;
  rot_ = o.rot;
  abc_ = o.abc;
  last_abs_ = o.abs;
}

bool Guidance::Usable(const BodyPose* pose, int64_t pose_time_ns, int64_t now_ns, BodyPose* clean) {
  if (!pose) return false;
  const Eigen::Vector4d q = pose->orientation.coeffs();
  if (!Finite(pose->position_mm) || !q.allFinite() || std::fabs(q.norm() - 1.0) > 1e-3 ||
      pose->position_mm.norm() > 1e6) {
    limits_ |= kLimitNonFiniteInput;
    return false;
  }
  const double age_ms = (now_ns - pose_time_ns) * 1e-6;
  if (age_ms > params_.stale_timeout_ms) return false;
  const bool rates_finite =
      pose->velocity_mm_s.allFinite() && pose->acceleration_mm_s2.allFinite() &&
      pose->angular_velocity_deg_s.allFinite() && pose->angular_acceleration_deg_s2.allFinite();
  *clean = *pose;
  clean->orientation = pose->orientation.normalized();
  if (!rates_finite) {  // a pose without usable rates is still a pose: follow it as if still
    limits_ |= kLimitNonFiniteInput;
    clean->velocity_mm_s.setZero();
    clean->acceleration_mm_s2.setZero();
    clean->angular_velocity_deg_s.setZero();
    clean->angular_acceleration_deg_s2.setZero();
  }
  return true;
}

void Guidance::Anchor(const BodyPose& pose, double dt_s) {
  anchor_ = pose;
  offset_pos_ = trans_.x;
  offset_rot_ = RotationFromVectorDeg(rot_.x);
  // Translation only: the rotation correction lives in a cone of a few tens of degrees around
  // the RSI_ON orientation, and a rotation offset of the same kind (~4 deg at 30 deg/s) moved the
  // demo's rotation onto that limit 4x as often; the box has room for a translation offset.
  if (dt_s > 0) {
    const AxisLimits tl = TranslationAxis(params_);
    GroupState target;  // the rates Step will feed forward this cycle
    target.v = params_.scale * (reg_.rotation * pose.velocity_mm_s);
    target.a = params_.scale * (reg_.rotation * pose.acceleration_mm_s2);
    CapRates(&target, tl.v, tl.a);
    const Eigen::Vector3d xt = SpeedMatchedStart(trans_, target.v, target.a, tl, dt_s);
    if (xt.allFinite()) offset_pos_ = xt;
  }
  delta_rvec_.setZero();
  raw_t_ = GroupState();
  raw_t_.x = trans_.x;
  raw_r_ = GroupState();
  raw_r_.x = rot_.x;
}

RKorr Guidance::Step(int64_t now_ns, double dt_s, const BodyPose* pose, int64_t pose_time_ns,
                     CorrectionMode mode) {
  limits_ = 0;
  BodyPose p;
  const bool have = Usable(pose, pose_time_ns, now_ns, &p);
  if (have) last_pose_ns_ = pose_time_ns;

  bool follow = false;
  switch (state_) {
    case GuidanceState::kDisengaged:
      break;
    case GuidanceState::kWaitingForPose:
    case GuidanceState::kHalted:
      if (have && p.rates_settled) {  // anchored on the hand's real speed (see BodyPose)
        Anchor(p, dt_s);
        state_ = GuidanceState::kTracking;
        follow = true;
      }
      break;
    case GuidanceState::kTracking:
      if (have) {
        follow = true;
      } else if ((now_ns - last_pose_ns_) * 1e-6 > params_.stale_timeout_ms) {
        state_ = GuidanceState::kHalted;
      }
      break;
  }

  if (follow) {
    const Eigen::Matrix3d& rbc = reg_.rotation;
    const double s = params_.scale;
    raw_t_.x = offset_pos_ + s * (rbc * (p.position_mm - anchor_.position_mm));
    raw_t_.v = s * (rbc * p.velocity_mm_s);
    raw_t_.a = s * (rbc * p.acceleration_mm_s2);
    const Eigen::Matrix3d delta_cam =
        p.orientation.toRotationMatrix() * anchor_.orientation.toRotationMatrix().transpose();
    delta_rvec_ = VectorDegFromRotation(rbc * delta_cam * rbc.transpose(), delta_rvec_);
    const Eigen::Matrix3d target_rot = RotationFromVectorDeg(s * delta_rvec_) * offset_rot_;
    raw_r_.x = VectorDegFromRotation(target_rot, raw_r_.x);
    raw_r_.v = RotationVectorRate(raw_r_.x, s * (rbc * p.angular_velocity_deg_s));
    raw_r_.a = RotationVectorRate(raw_r_.x, s * (rbc * p.angular_acceleration_deg_s2));
  }
  const bool moving_to_target = state_ == GuidanceState::kTracking;

  // The target, clamped to the workspace box and the rotation limit: where it lies beyond a
  // face, it stands on the face (its rate towards the face removed).
  target_t_ = moving_to_target ? raw_t_ : trans_;
  target_r_ = moving_to_target ? raw_r_ : rot_;
  if (moving_to_target) {
    for (int i = 0; i < 3; ++i) {
      const double c = std::clamp(target_t_.x[i], params_.box_min_mm[i], params_.box_max_mm[i]);
      if (c != target_t_.x[i]) {
        limits_ |= kLimitBox;
        target_t_.x[i] = c;
        target_t_.v[i] = target_t_.a[i] = 0;
      }
    }
    const double ang = target_r_.x.norm();
    if (ang > params_.max_rotation_deg) {
      limits_ |= kLimitRotation;
      const Eigen::Vector3d n = target_r_.x / ang;
      target_r_.x = n * params_.max_rotation_deg;
      target_r_.v -= std::max(0.0, target_r_.v.dot(n)) * n;
      target_r_.a -= std::max(0.0, target_r_.a.dot(n)) * n;
    }
  }

  CapRates(&target_t_, params_.max_speed_mm_s, params_.max_accel_mm_s2);
  CapRates(&target_r_, params_.max_angular_speed_deg_s, params_.max_angular_accel_deg_s2);

  GroupLimits tl;
  tl.axis = TranslationAxis(params_);
  tl.lo = params_.box_min_mm;
  tl.hi = params_.box_max_mm;
  tl.speed = params_.max_speed_mm_s;
  tl.bandwidth_hz = params_.tracking_bandwidth_hz;
  GroupLimits rl;
  rl.axis = {params_.max_angular_speed_deg_s, params_.max_angular_accel_deg_s2,
             params_.max_angular_jerk_deg_s3};
  rl.lo = Eigen::Vector3d::Constant(-params_.max_rotation_deg);
  rl.hi = Eigen::Vector3d::Constant(params_.max_rotation_deg);
  rl.radius = params_.max_rotation_deg;
  rl.speed = params_.max_angular_speed_deg_s;
  rl.bandwidth_hz = params_.tracking_bandwidth_hz;

  const GroupState prev_t = trans_, prev_r = rot_;
  limits_ |= MapFlags(StepGroup(&trans_, moving_to_target ? &target_t_ : nullptr, tl, dt_s), false);
  limits_ |= MapFlags(StepGroup(&rot_, moving_to_target ? &target_r_ : nullptr, rl, dt_s), true);

  KukaAbc abc = AbcFromRotation(RotationFromVectorDeg(rot_.x));
  RKorr abs{trans_.x.x(), trans_.x.y(), trans_.x.z(), abc.a_deg, abc.b_deg, abc.c_deg};
  const bool finite = Finite(trans_.x) && Finite(trans_.v) && Finite(trans_.a) && Finite(rot_.x) &&
                      Finite(rot_.v) && Finite(rot_.a) && std::isfinite(abs.a) &&
                      std::isfinite(abs.b) && std::isfinite(abs.c);
  if (!finite) {  // cannot happen with finite inputs; never output it if it does
    trans_ = prev_t;
    rot_ = prev_r;
    limits_ |= kLimitNonFiniteInput;
    abs = last_abs_;
    abc = abc_;
  }
  abc_ = abc;
  RKorr out = abs;
  if (mode == CorrectionMode::kRelative) {
    out.x = abs.x - last_abs_.x;
    out.y = abs.y - last_abs_.y;
    out.z = abs.z - last_abs_.z;
    out.a = WrapDeg(abs.a - last_abs_.a);
    out.b = WrapDeg(abs.b - last_abs_.b);
    out.c = WrapDeg(abs.c - last_abs_.c);
  }
  last_abs_ = abs;
  return out;
}

}  // namespace sg
