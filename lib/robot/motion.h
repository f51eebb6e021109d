// Online motion generation for the RSI correction: every cycle, the next acceleration of each
// degree of freedom, so that the commanded pose tracks a moving target (position, velocity,
// acceleration) under velocity, acceleration and jerk limits, never leaves its bounds and can
// always halt inside them. The problem statement is Ruckig's (current state, target state and
// limits in, the next state out, every cycle); the solution is a receding-horizon choice per
// axis, checked by simulating the braking policy forward, not Ruckig's closed-form profiles.
//
// Discrete model per axis and cycle dt, chosen so that the limits hold on what the controller
// actually receives, the finite differences of the commanded positions:
//   a' = a + j*dt,   v' = v + a'*dt,   x' = x + v'*dt
// so (x'-x)/dt = v', (v'-v)/dt = a' and (a'-a)/dt = j exactly.
//
// One cycle of one group of three axes (translation, or the rotation vector):
//   1. Reach: the jerk and acceleration limits give the interval of a' each axis can take.
//   2. Viability (safety): a' is allowed only if Brake (the jerk-limited stop below), run from
//      the next state, stops with every position inside [lo, hi] and every |v| <= v limit.
//      Brake taken from a viable state leads to a viable state (its rollout's tail), so a halt
//      is possible from every state the generator ever commands. Viability is monotone in a',
//      so bisection finds the allowed sub-interval around Brake's own choice. At a box face
//      this slows only the axis that meets the face, which arrives with zero speed.
//   3. Tracking: near the target (captured), the jerk is a feedback on the error (x - x_T,
//      v - v_T, a - a_T) with all three discrete poles at exp(-2*pi*bandwidth*dt): a target
//      moving within the limits is followed with no steady lag, smoothly. Far from it (an
//      error beyond 10 mm or deg, until it is back within 1 um) the command is the most aggressive
//      one from which braking in the target's frame does not overshoot it: the time-optimal
//      approach. Near the target that same bound caps the feedback.
//   4. Group constraints (the ball of the rotation limit, the vector speed limit): each axis's
//      braking rollout spans an interval; if the worst corner of the three intervals lies
//      outside the ball (or the worst speeds exceed the vector limit), the commands are blended
//      toward Brake's until it does not. Brake's blend is viable by the same tail argument.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>

namespace sg {

struct AxisLimits {
  double v = 0;  // |velocity| per axis (units/s)
  double a = 0;  // |acceleration| per axis (units/s^2), > 0
  double j = 0;  // |jerk| per axis (units/s^3), > 0
};

struct GroupLimits {
  AxisLimits axis;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  double radius = std::numeric_limits<double>::infinity();  // |x| <= radius (ball)
  double speed = std::numeric_limits<double>::infinity();   // |v| (vector) <= speed
  double bandwidth_hz = 10;  // tracking feedback: all three poles at exp(-2*pi*bandwidth*dt)
};

struct GroupState {
  Eigen::Vector3d x = Eigen::Vector3d::Zero(), v = Eigen::Vector3d::Zero(),
                  a = Eigen::Vector3d::Zero();
  // Per axis: the feedback holds the target (true), or the time-optimal approach is under way.
  bool captured[3] = {true, true, true};
};

// What limited a step (bit set).
enum MotionFlags : uint32_t {
  kMotionBound = 1u << 0,   // a box face / the ball cut the tracking command
  kMotionSpeed = 1u << 1,   // the speed limit (per axis or vector) cut it
  kMotionAccel = 1u << 2,   // the acceleration limit cut it
  kMotionJerk = 1u << 3,    // the jerk limit cut it
  kMotionBrake = 1u << 4,   // braking to avoid overshooting the target
  kMotionUnsafe = 1u << 5,  // no viable command existed (limits changed at run time, or a dt
                            // change): braked as hard as allowed; the hard clamp may act
};

// The jerk-limited stop of one axis: the next acceleration that brings v to 0 (and then a to 0)
// as fast as the limits allow, without reversing where the limits permit.
double BrakeAccel(double v, double a, const AxisLimits& lim, double dt);

// Rolls Brake forward from (x, v, a). Returns false if a position leaves [lo, hi], a speed
// exceeds lim.v, or it does not stop within a bounded number of cycles; *why gets kMotionBound
// or kMotionSpeed. Fills the range of positions and the largest |v| along the way.
bool BrakeRollout(double x, double v, double a, const AxisLimits& lim, double dt, double lo,
                  double hi, double* xmin, double* xmax, double* vabs, uint32_t* why);

// Distance Brake travels from (v, a) until it stands still (signed, along v).
double BrakeDistance(double v, double a, const AxisLimits& lim, double dt);

// One cycle. target == nullptr: halt (Brake on every axis). Target state: position, velocity,
// acceleration; it should lie within the bounds (the caller clamps it). Returns MotionFlags.
uint32_t StepGroup(GroupState* s, const GroupState* target, const GroupLimits& lim, double dt);

}  // namespace sg
