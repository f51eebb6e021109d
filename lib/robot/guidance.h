// Hand guidance: the correction model and the safety limiter that sit between a pose stream and
// the RSI corrections (DESIGN.md "Safety"). Pure C++, one instance per rsisink.
//
// Correction model. At engage the current body pose P0 (camera frame) becomes the anchor and the
// current output (what the robot already carries) the offset O. A hand that moves at engage is
// matched in speed, not chased: O.t is set back along the hand's motion by the distance the
// output loses while it ramps up to the hand's speed under the limits, so the ramp ends on the
// target with no catch-up surge (zero for a hand at rest). The rotation is anchored where it is
// (its limit is a cone around the RSI_ON orientation). Each cycle, with the body at P:
//   translation target = O.t + scale * R_bc * (p - p0)                         (mm, base frame)
//   rotation target    = exp(scale * log(R_bc * R * R0^T * R_bc^T)) * O.R       (base frame)
// where R_bc is the camera->base rotation of the registration, and the target's velocity and
// acceleration are the body's (from the filter's pose-at answer) mapped the same way. Rotations
// are kept as rotation vectors (deg) unwrapped against the previous cycle, so turning the hand
// through 180 deg does not flip the target. RKorr A, B, C are the KUKA angles
// (lib/core/kuka_rotation.h) of the output rotation; X, Y, Z its translation.
//   #ABSOLUTE: RKorr = the total correction since RSI_ON (the output itself).
//   #RELATIVE: RKorr = this cycle's increment: dX,dY,dZ, and dA,dB,dC as the difference of the
//              absolute A,B,C (wrapped to +-180), so a controller summing the components reproduces
//              the absolute correction exactly.
//
// Motion (lib/robot/motion.h), every cycle: the target is clamped to the workspace box (per axis,
// relative to the RSI_ON pose; the clamped axis's target velocity is zeroed) and to the rotation
// limit (the angle of the correction; the outward part of its rate removed), then the output
// tracks it under speed, acceleration and jerk limits (per base axis; speed also as a vector),
// always able to stop inside the box and the rotation limit: at a face only the motion towards
// it stops, motion along it goes on.
// Stale pose (no usable pose for stale_timeout): a jerk-limited halt and hold. The next usable
// pose whose rates are settled re-anchors (as engage does), so nothing jumps and a moving hand
// is matched in speed. Disengage: the same halt, until engaged.
// Non-finite or non-unit-quaternion input counts as no pose; a non-finite result is never output.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <string>

#include "core/kuka_rotation.h"
#include "core/wire.h"
#include "robot/motion.h"
#include "robot/registration.h"

namespace sg {

enum class CorrectionMode { kAbsolute, kRelative };
const char* CorrectionModeName(CorrectionMode m);

struct LimiterParams {
  // Workspace box of the translation correction, base frame, mm, relative to the pose at RSI_ON.
  // Default: the seed's cell, 300 deep (x), 500 wide (y), 300 high (z, the lower of its
  // 300..400 mm), centred on the engage pose.
  Eigen::Vector3d box_min_mm{-150, -250, -150};
  Eigen::Vector3d box_max_mm{150, 250, 150};
  double max_rotation_deg = 30;           // angle of the rotation correction, 0..180
  double max_speed_mm_s = 250;            // TCP correction speed, per axis and as a vector
                                          // (KUKA T1 is 250 mm/s)
  double max_accel_mm_s2 = 1000;          // correction acceleration, per base axis
  double max_jerk_mm_s3 = 10000;          // correction jerk, per base axis
  double max_angular_speed_deg_s = 45;    // rotation correction speed, per axis and as a vector
  double max_angular_accel_deg_s2 = 180;  // rotation correction acceleration, per axis
  double max_angular_jerk_deg_s3 = 1800;  // rotation correction jerk, per axis
  // How fast a tracking error closes (feedback poles). 4 Hz: each new pose moves the predicted
  // target by 0.5-2 mm (p90-p99; velocity noise x ~65 ms of prediction), which a 10 Hz
  // feedback chases. Demo, zero-lag RMS: 2.4-4.9 mm in four runs at 4 Hz, 2.9-8.5 mm in seven
  // at 10 Hz; test_closed_loop 3.9 against 7.3-7.5 mm. The target's velocity and acceleration
  // are fed forward, so a smooth motion is followed without lag at any bandwidth.
  double tracking_bandwidth_hz = 4;
  double stale_timeout_ms = 200;  // no usable pose for this long -> smooth halt
  double scale = 1.0;             // motion scale: robot displacement / hand displacement

  // Throws std::invalid_argument naming the bad parameter.
  void Validate() const;
};

struct BodyPose {  // tracked body in the left camera frame
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // body -> camera
  // Rates of the same instant (zero when the source has none): the target then moves with them.
  Eigen::Vector3d velocity_mm_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d acceleration_mm_s2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_velocity_deg_s = Eigen::Vector3d::Zero();  // camera frame
  Eigen::Vector3d angular_acceleration_deg_s2 = Eigen::Vector3d::Zero();
  // false: the source's rates are not observed yet (a filter that just re-acquired: zero
  // velocity). Followed, but never anchored on: a hand that moves would be taken for still and
  // then chased at the speed limit.
  bool rates_settled = true;
};

// The filter's answer (posefilter's pose-at, lib/filter) as guidance takes it: false when it is
// not usable (stale, invalid), and then `pose` is left as it was.
bool BodyPoseFromState(const PoseState& state, BodyPose* pose);

struct RKorr {
  double x = 0, y = 0, z = 0;  // mm
  double a = 0, b = 0, c = 0;  // deg, KUKA A/B/C
};

enum class GuidanceState {
  kDisengaged,      // not following; holding the last correction
  kWaitingForPose,  // engaged, no usable pose yet to anchor to
  kTracking,        // following the body
  kHalted,          // engaged, pose stale: stopped smoothly, holding; next pose re-anchors
};
const char* GuidanceStateName(GuidanceState s);

// What limited this cycle (bit set), for statistics and tests.
enum LimitFlags : uint32_t {
  kLimitBox = 1u << 0,
  kLimitRotation = 1u << 1,
  kLimitSpeed = 1u << 2,
  kLimitAccel = 1u << 3,
  kLimitAngularSpeed = 1u << 4,
  kLimitAngularAccel = 1u << 5,
  kLimitNonFiniteInput = 1u << 6,
  kLimitJerk = 1u << 7,
  kLimitAngularJerk = 1u << 8,
  kLimitUnsafe = 1u << 9,  // no viable motion existed (limits lowered at run time): hard clamp
};
inline constexpr int kLimitFlagCount = 10;
// The flags of a limit that cut the motion: the robot could not go where the hand asked. The
// others (accel, jerk and their angular twins) are also the motion generator's own profile,
// braking towards the target and shaping every start, and are set in most cycles of a moving hand.
inline constexpr uint32_t kLimitBoundFlags = kLimitBox | kLimitRotation | kLimitSpeed |
                                             kLimitAngularSpeed | kLimitNonFiniteInput |
                                             kLimitUnsafe;
// Comma-separated names of the set flags ("box,speed"), "" for none.
std::string LimitFlagNames(uint32_t flags);

// Rotation vector (deg) <-> rotation.
Eigen::Matrix3d RotationFromVectorDeg(const Eigen::Vector3d& v_deg);
// The rotation vector of r (deg) among the equivalent ones (angle + k*360) nearest to `near`.
Eigen::Vector3d VectorDegFromRotation(const Eigen::Matrix3d& r, const Eigen::Vector3d& near);

class Guidance {
 public:
  explicit Guidance(const LimiterParams& params = LimiterParams(),
                    const Registration& reg = Registration());

  // Validates (throws std::invalid_argument); a new scale re-anchors.
  void SetParams(const LimiterParams& params);
  const LimiterParams& params() const { return params_; }
  void SetRegistration(const Registration& reg);  // validates; throws RegistrationError
  const Registration& registration() const { return reg_; }

  // Engage: follow from the next usable pose on, anchored there (no jump). Disengage: smooth stop.
  void Engage();
  void Disengage();
  bool engaged() const { return state_ != GuidanceState::kDisengaged; }
  // A new RSI session (RSI_ON): the controller's correction is zero again, so is ours.
  void ResetSession();

  // One RSI cycle of dt_s seconds at monotonic time now_ns. pose: the newest usable body pose or
  // nullptr; pose_time_ns: when it was measured (same clock as now_ns).
  RKorr Step(int64_t now_ns, double dt_s, const BodyPose* pose, int64_t pose_time_ns,
             CorrectionMode mode);

  GuidanceState state() const { return state_; }
  uint32_t last_limits() const { return limits_; }
  // The absolute correction currently output (base frame).
  const Eigen::Vector3d& translation_mm() const { return trans_.x; }
  const Eigen::Vector3d& rotation_vector_deg() const { return rot_.x; }
  const Eigen::Vector3d& velocity_mm_s() const { return trans_.v; }
  const Eigen::Vector3d& angular_velocity_deg_s() const { return rot_.v; }
  const Eigen::Vector3d& acceleration_mm_s2() const { return trans_.a; }
  const Eigen::Vector3d& angular_acceleration_deg_s2() const { return rot_.a; }
  KukaAbc abc() const { return abc_; }
  // The output with its rates and last KUKA angles, as a value. When an answer did not reach the
  // controller in time (it held the previous correction, HOLDON=1, or added nothing, HOLDON=0),
  // the answerer puts back the output the controller holds (lib/robot/controller_hold.h), so
  // the next answer moves on one cycle's worth from what the robot has, never more, and a
  // relative correction's sum stays the output.
  struct Output {
    GroupState trans, rot;
    KukaAbc abc;
    RKorr abs;  // the absolute correction last output
  };
  Output output() const { return {trans_, rot_, abc_, last_abs_}; }
  void RestoreOutput(const Output& o);
  // The target of the last cycle after clamping (base frame; mm and rotation vector deg).
  const Eigen::Vector3d& target_mm() const { return target_t_.x; }
  const Eigen::Vector3d& target_rotation_deg() const { return target_r_.x; }

 private:
  bool Usable(const BodyPose* pose, int64_t pose_time_ns, int64_t now_ns, BodyPose* clean);
  void Anchor(const BodyPose& pose, double dt_s);

  LimiterParams params_;
  Registration reg_;
  GuidanceState state_ = GuidanceState::kDisengaged;
  uint32_t limits_ = 0;

  // Output (absolute correction) with its rates, and the clamped target.
  GroupState trans_, rot_;
  GroupState target_t_, target_r_;
  KukaAbc abc_;
  RKorr last_abs_;

  // Anchor and target.
  BodyPose anchor_;
  Eigen::Vector3d offset_pos_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d offset_rot_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d delta_rvec_ = Eigen::Vector3d::Zero();  // unwrapped hand rotation since anchor
  GroupState raw_t_, raw_r_;  // target before clamping (rotation: unwrapped vector)
  int64_t last_pose_ns_ = 0;
};

}  // namespace sg
