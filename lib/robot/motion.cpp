#include "robot/motion.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace sg {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPosTol = 1e-9;   // rounding, not a margin
constexpr double kVelTol = 1e-9;   // a rollout has stopped below these
constexpr double kHardTol = 1e-6;  // beyond a bound by more than rounding
constexpr double kAccTol = 1e-7;
constexpr double kOvershootTol = 1e-6;  // 1 nm: crossing the target by less is no overshoot
// Within kCaptureZone of the target (mm or deg: 1 um) the feedback takes over from the time-optimal
// approach, and keeps it until the error exceeds kReleaseZone: the hysteresis keeps the two from
// alternating around one threshold. The release is wide: the filter's prediction of the hand
// ~120 ms ahead wanders by 1-3 mm, and the approach answered each such wander with a full-limit
// correction that overshot it (demo replays: 3.7 -> 2.8 mm max at 0.5 -> 10 mm). Large errors
// (an engage on a fast hand, a return from a face, a re-anchor) still get the approach.
constexpr double kCaptureZone = 1e-3;
constexpr double kReleaseZone = 10;
constexpr int kBisections = 18;

double Clamp(double x, double lo, double hi) { return std::min(std::max(x, lo), hi); }

// Braking at rate r removes u = r*dt of a quantity's rate per cycle. From a rate w that this
// cycle moves at, the distance until standing still is  D(w) = dt * sum_{i>=0} max(0, w - i*u).
// BrakingSpeed is the largest w with D(w) <= d (exact inverse of the piecewise-linear sum).
double BrakingSpeed(double d, double r, double dt) {
  const double u = r * dt;
  const double k = d / (u * dt);
  double n = std::floor(0.5 * (-1.0 + std::sqrt(1.0 + 8.0 * k)));
  while (n > 0 && n * (n + 1) / 2 > k) n -= 1;
  while ((n + 1) * (n + 2) / 2 <= k) n += 1;
  return u * (k + n * (n + 1) / 2) / (n + 1);
}

// The accelerations reachable next cycle from a under the jerk and acceleration limits.
void Reach(double a, const AxisLimits& lim, double dt, double* lo, double* hi) {
  const double du = lim.j * dt;
  *lo = std::max(-lim.a, a - du);
  *hi = std::min(lim.a, a + du);
  if (*lo > *hi) *lo = *hi = a > 0 ? a - du : a + du;  // a limit lowered at run time
}

// Cycles Brake needs at most from (v, a): ramp a down, remove v, ramp the braking back, twice
// over for the overshoot a large |a| may cause, plus slack.
int RolloutSteps(double v, double a, const AxisLimits& lim, double dt) {
  const double t = 2 * (std::fabs(a) + 2 * lim.a) / lim.j + 2 * std::fabs(v) / lim.a;
  return static_cast<int>(std::min(1e6, std::ceil(t / dt) + 20));
}

// Smallest (or largest, when the predicate holds at the low end) value of [lo, hi] at which a
// monotone predicate still holds, given that it holds at `good` and fails at `bad`.
template <class Pred>
double Bisect(double good, double bad, Pred ok) {
  for (int i = 0; i < kBisections; ++i) {
    const double m = 0.5 * (good + bad);
    (ok(m) ? good : bad) = m;
  }
  return good;
}

// Gains of the tracking feedback j = -k . (e, e', e'') for the discrete jerk-driven chain
// e'' += j dt, e' += e'' dt, e += e' dt, with all three poles at p (Ackermann's formula).
Eigen::RowVector3d TrackingGains(double dt, double p) {
  Eigen::Matrix3d a;
  a << 1, dt, dt * dt, 0, 1, dt, 0, 0, 1;
  const Eigen::Vector3d b(dt * dt * dt, dt * dt, dt);
  Eigen::Matrix3d c;
  c << b, a * b, a * a * b;
  const Eigen::Matrix3d m = a - p * Eigen::Matrix3d::Identity();
  return Eigen::RowVector3d(0, 0, 1) * c.inverse() * (m * m * m);
}

struct Next {
  double x, v, a;
};
Next Advance(double x, double v, double a_next, double dt) {
  const double v1 = v + a_next * dt;
  return {x + v1 * dt, v1, a_next};
}

}  // namespace

double BrakeAccel(double v, double a, const AxisLimits& lim, double dt) {
  double lo, hi;
  Reach(a, lim, dt, &lo, &hi);
  const double d = std::fabs(v);
  const double want = d > 0 ? -std::copysign(std::min(lim.a, BrakingSpeed(d, lim.j, dt)), v) : 0;
  return Clamp(want, lo, hi);
}

bool BrakeRollout(double x, double v, double a, const AxisLimits& lim, double dt, double lo,
                  double hi, double* xmin, double* xmax, double* vabs, uint32_t* why) {
  double mn = x, mx = x, va = std::fabs(v);
  const int steps = RolloutSteps(v, a, lim, dt);
  bool stopped = false;
  // Whether the stop so far leaves [lo, hi] or exceeds the speed limit (which one in *why).
  auto violates = [&] {
    const uint32_t w = mx > hi + kPosTol || mn < lo - kPosTol ? kMotionBound
                       : va > lim.v + kVelTol                 ? kMotionSpeed
                                                              : 0u;
    if (w && why) *why |= w;
    return w != 0;
  };
  for (int k = 0; k < steps; ++k) {
    if (std::fabs(v) <= kVelTol && std::fabs(a) <= kAccTol) {
      stopped = true;
      break;
    }
    a = BrakeAccel(v, a, lim, dt);
    v += a * dt;
    x += v * dt;
    mn = std::min(mn, x);
    mx = std::max(mx, x);
    va = std::max(va, std::fabs(v));
    if (violates()) return false;
  }
  if (violates()) return false;  // also the start itself, when no step was needed
  if (xmin) *xmin = mn;
  if (xmax) *xmax = mx;
  if (vabs) *vabs = va;
  if (!stopped && why) *why |= kMotionSpeed;
  return stopped;
}

double BrakeDistance(double v, double a, const AxisLimits& lim, double dt) {
  AxisLimits free = lim;
  free.v = kInf;
  double x = 0;
  const int steps = RolloutSteps(v, a, lim, dt);
  for (int k = 0; k < steps && (std::fabs(v) > kVelTol || std::fabs(a) > kAccTol); ++k) {
    a = BrakeAccel(v, a, free, dt);
    v += a * dt;
    x += v * dt;
  }
  return x;
}

uint32_t StepGroup(GroupState* s, const GroupState* target, const GroupLimits& lim, double dt) {
  if (!(dt > 0)) return 0;
  uint32_t flags = 0;
  const AxisLimits& al = lim.axis;
  AxisLimits unbounded_speed = al;
  unbounded_speed.v = kInf;
  Eigen::Vector3d cmd, stop, lo_eff, hi_eff;
  const Eigen::RowVector3d k = TrackingGains(dt, std::exp(-2 * M_PI * lim.bandwidth_hz * dt));
  // An output already outside (limits changed at run time) may only move back in.
  const double radius = std::max(lim.radius, s->x.norm());
  const double speed = std::max(lim.speed, s->v.norm());

  for (int i = 0; i < 3; ++i) {
    const double x = s->x[i], v = s->v[i], a = s->a[i];
    const double lo = std::min(lim.lo[i], x), hi = std::max(lim.hi[i], x);
    lo_eff[i] = lo;
    hi_eff[i] = hi;
    double rlo, rhi;
    Reach(a, al, dt, &rlo, &rhi);
    const double c_stop = BrakeAccel(v, a, al, dt);
    stop[i] = c_stop;
    auto viable = [&](double c, uint32_t* why) {
      const Next n = Advance(x, v, c, dt);
      if (n.x > hi + kPosTol || n.x < lo - kPosTol) {
        *why |= kMotionBound;
        return false;
      }
      if (std::fabs(n.v) > al.v + kVelTol) {
        *why |= kMotionSpeed;
        return false;
      }
      return BrakeRollout(n.x, n.v, n.a, al, dt, lo, hi, nullptr, nullptr, nullptr, why);
    };

    double c = c_stop;
    if (target) {
      // 3. Tracking. The target is where this cycle's output should be; the error is taken
      // against where it was one cycle earlier (same integration as the output), so that the
      // output lands on it.
      const double at = target->a[i];
      const double vt0 = target->v[i] - at * dt, xt0 = target->x[i] - target->v[i] * dt;
      const double e = x - xt0, ed = v - vt0, edd = a - at;
      c = a - (k(0) * e + k(1) * ed + k(2) * edd) * dt;  // the feedback
      if (std::fabs(e) > kReleaseZone) s->captured[i] = false;
      if (std::fabs(e) < kCaptureZone) s->captured[i] = true;
      // No overshoot: braking in the target's frame from the next state must not cross it.
      const double side = e > 0 ? 1 : -1;
      auto no_overshoot = [&](double cc) {
        const double ue = cc - at;
        const double ed1 = ed + ue * dt;
        const double e1 = e + ed1 * dt;
        if (side * e1 < -kOvershootTol) return false;
        const double blo = side > 0 ? -kOvershootTol : -kInf, bhi = side > 0 ? kInf : kOvershootTol;
        return BrakeRollout(e1, ed1, ue, unbounded_speed, dt, blo, bhi, nullptr, nullptr, nullptr,
                            nullptr);
      };
      const double aggressive = side > 0 ? rlo : rhi, gentle = side > 0 ? rhi : rlo;
      if (!s->captured[i]) {
        // Far away: the most aggressive command that still does not overshoot, the
        // time-optimal approach, shaped by the limits (say which).
        c = no_overshoot(aggressive) ? aggressive
            : no_overshoot(gentle)   ? Bisect(gentle, aggressive, no_overshoot)
                                     : gentle;
        if (c != aggressive)
          flags |= kMotionBrake;
        else
          flags |= std::fabs(c) >= al.a ? kMotionAccel : kMotionJerk;
      } else {
        if (c > rhi || c < rlo) {
          const double cl = Clamp(c, rlo, rhi);
          flags |= (std::fabs(cl) >= al.a) ? kMotionAccel : kMotionJerk;
          c = cl;
        }
        // Near: the feedback, never more aggressive than the approach.
        if (std::fabs(e) > kOvershootTol && !no_overshoot(c)) {
          c = no_overshoot(gentle) ? Bisect(gentle, c, no_overshoot) : gentle;
          flags |= kMotionBrake;
        }
      }
    }
    // 2. Viability: the command must leave a state from which the stop stays inside; Brake's
    // own command does (the tail argument), so bisect towards it.
    uint32_t why = 0;
    if (!viable(c, &why)) {
      uint32_t w0 = 0;
      if (viable(c_stop, &w0)) {
        c = Bisect(c_stop, c, [&](double cc) {
          uint32_t w = 0;
          return viable(cc, &w);
        });
        if (target) flags |= why;
      } else {
        c = c_stop;
        flags |= kMotionUnsafe | why;
      }
    }
    cmd[i] = c;
  }

  // 4. Group constraints on the braking envelopes.
  const bool has_ball = std::isfinite(lim.radius), has_speed = std::isfinite(lim.speed);
  if (has_ball || has_speed) {
    uint32_t why = 0;
    auto joint = [&](double lambda, uint32_t* w) {
      double corner2 = 0, speed2 = 0;
      for (int i = 0; i < 3; ++i) {
        const double c = (1 - lambda) * cmd[i] + lambda * stop[i];
        const Next n = Advance(s->x[i], s->v[i], c, dt);
        double mn, mx, va;
        AxisLimits free = al;
        free.v = kInf;
        if (!BrakeRollout(n.x, n.v, n.a, free, dt, -kInf, kInf, &mn, &mx, &va, nullptr))
          return false;
        const double m = std::max(std::fabs(mn), std::fabs(mx));
        corner2 += m * m;
        speed2 += va * va;
      }
      bool ok = true;
      if (has_ball && corner2 > (radius + kPosTol) * (radius + kPosTol)) {
        *w |= kMotionBound;
        ok = false;
      }
      if (has_speed && speed2 > (speed + kVelTol) * (speed + kVelTol)) {
        *w |= kMotionSpeed;
        ok = false;
      }
      return ok;
    };
    if (!joint(0, &why)) {
      uint32_t w1 = 0;
      double lambda = 1;
      if (joint(1, &w1)) {
        lambda = Bisect(1.0, 0.0, [&](double lam) {
          uint32_t w = 0;
          return joint(lam, &w);
        });
      } else {
        flags |= kMotionUnsafe;
      }
      flags |= why;
      cmd = (1 - lambda) * cmd + lambda * stop;
    }
  }

  // Advance; the hard limits are the last line of defence, not reached while the state above
  // stays viable.
  const Eigen::Vector3d x0 = s->x, v0 = s->v;
  s->a = cmd;
  s->v += cmd * dt;
  s->x += s->v * dt;
  Eigen::Vector3d hard = s->x.cwiseMax(lo_eff).cwiseMin(hi_eff);
  if (hard.norm() > radius) hard *= radius / hard.norm();
  // Rounding (the checks above allow kPosTol) is left alone: clamping it would be a jerk; more is
  // a failure of the viability argument (limits lowered at run time), clamped and reported.
  if ((hard - s->x).cwiseAbs().maxCoeff() > kHardTol) {
    flags |= kMotionUnsafe | kMotionBound;
    s->x = hard;
    s->v = (s->x - x0) / dt;
    s->a = (s->v - v0) / dt;
  }
  return flags;
}

}  // namespace sg
