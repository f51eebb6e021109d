// lib/robot/motion: the online motion generator's promises, checked on the state it outputs
// (the finite differences the controller sees) over random target streams, random limits and
// random cycle times; the braking distance against an independent continuous-time oracle.
#include <random>

#include "motion_oracle.h"
#include "robot/motion.h"
#include "sgtest.h"

using sg::AxisLimits;
using sg::GroupLimits;
using sg::GroupState;

// Steps a group and checks every promise on the resulting finite differences.
struct Checker {
  GroupLimits lim;
  GroupState s;
  double dt_prev = 0;
  Eigen::Vector3d x_prev = Eigen::Vector3d::Zero(), v_prev = Eigen::Vector3d::Zero(),
                  a_prev = Eigen::Vector3d::Zero();
  uint32_t flags_seen = 0;
  int steps = 0;
  int random_seed = 0;

  uint32_t Step(const GroupState* target, double dt) {
    const uint32_t f = sg::StepGroup(&s, target, lim, dt);
    flags_seen |= f;
    ++steps;
    // Finite differences of the positions: what the controller sees.
    const Eigen::Vector3d v = (s.x - x_prev) / dt;
    const Eigen::Vector3d a = (v - v_prev) / dt;
    const Eigen::Vector3d j = (a - a_prev) / dt;
    const double tol = 1e-6;
    for (int i = 0; i < 3; ++i) {
      ck_assert_msg(std::isfinite(s.x[i]) && std::isfinite(s.v[i]) && std::isfinite(s.a[i]),
                    "non-finite state at step %d", steps);
      ck_assert_msg(s.x[i] >= lim.lo[i] - tol && s.x[i] <= lim.hi[i] + tol,
                    "step %d axis %d at %.9g outside [%g, %g]", steps, i, s.x[i], lim.lo[i],
                    lim.hi[i]);
      ck_assert_msg(std::fabs(v[i]) <= lim.axis.v * (1 + 1e-9) + tol,
                    "step %d axis %d speed %.9g > %g", steps, i, v[i], lim.axis.v);
      ck_assert_msg(std::fabs(a[i]) <= lim.axis.a * (1 + 1e-9) + 1e-4,
                    "step %d axis %d accel %.9g > %g", steps, i, a[i], lim.axis.a);
      ck_assert_msg(std::fabs(j[i]) <= lim.axis.j * (1 + 1e-9) + 1e-2,
                    "step %d axis %d jerk %.9g > %g (dt %g)", steps, i, j[i], lim.axis.j, dt);
    }
    ck_assert_msg(s.x.norm() <= lim.radius + tol, "step %d |x| %.9g > radius %g", steps, s.x.norm(),
                  lim.radius);
    ck_assert_msg(v.norm() <= lim.speed * (1 + 1e-9) + tol, "step %d |v| %.9g > %g", steps,
                  v.norm(), lim.speed);
    ck_assert_msg(!(f & sg::kMotionUnsafe), "seed %d step %d: no viable command (flags %x)",
                  random_seed, steps, f);
    x_prev = s.x;
    v_prev = v;
    a_prev = a;
    return f;
  }
};

static GroupLimits TranslationLimits() {
  GroupLimits l;
  l.axis = {250, 1000, 10000};
  l.lo = {-150, -250, -150};
  l.hi = {150, 250, 150};
  l.speed = 250;
  return l;
}

GST_START_TEST(test_brake_within_continuous_optimum) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  const AxisLimits lim{250, 1000, 10000};
  double worst = 0;
  for (int n = 0; n < 2000; ++n) {
    const double dt = 0.004;
    double v = 250 * u(rng), a = 1000 * u(rng);
    const double v0 = v, a0 = a;
    double x = 0, a_prev = a;
    int k = 0;
    for (; k < 5000 && (std::fabs(v) > 1e-9 || std::fabs(a) > 1e-7); ++k) {
      a = sg::BrakeAccel(v, a, lim, dt);
      ck_assert(std::fabs(a) <= lim.a + 1e-9);
      ck_assert(std::fabs(a - a_prev) <= lim.j * dt * (1 + 1e-9));
      a_prev = a;
      v += a * dt;
      x += v * dt;
    }
    ck_assert_msg(k < 5000, "brake from v %g a %g did not stop", v0, a0);
    SG_ASSERT_NEAR(sg::BrakeDistance(v0, a0, lim, dt), x, 1e-9);
    // Against the continuous optimum where it stops without reversing (v and the velocity left
    // once a is back at 0 agree in sign); a state that must reverse only has to stop.
    if (v0 * (v0 + a0 * std::fabs(a0) / (2 * lim.j)) <= 0) continue;
    const double opt = ContinuousStopDistance(v0, a0, lim.a, lim.j);
    // The discrete stop may exceed the continuous optimum by about one cycle of motion.
    const double over = std::fabs(x) - std::fabs(opt);
    worst = std::max(worst, over);
    ck_assert_msg(over <= std::fabs(v0) * dt + 0.5 * lim.a * dt * dt + 1e-3,
                  "v %g a %g: brake %g mm, continuous optimum %g mm", v0, a0, x, opt);
  }
  g_print("brake distance beyond the continuous optimum: worst %.4f mm\n", worst);
}
GST_END_TEST;

// A target moving within the limits is followed with no steady lag.
GST_START_TEST(test_tracks_moving_target_without_lag) {
  Checker c;
  c.lim = TranslationLimits();
  const double dt = 0.004;
  double worst = 0;
  for (int k = 0; k < 3000; ++k) {
    const double t = k * dt, w = 2 * M_PI / 4.0;  // 4 s period: 157 mm/s and 126 mm/s peaks
    GroupState tg;
    // The target is where this cycle's output should be: at the end of the cycle.
    const double te = t + dt;
    tg.x = {100 * std::sin(w * te), 40 * std::sin(2 * w * te), 0};
    tg.v = {100 * w * std::cos(w * te), 80 * w * std::cos(2 * w * te), 0};
    tg.a = {-100 * w * w * std::sin(w * te), -160 * w * w * std::sin(2 * w * te), 0};
    c.Step(&tg, dt);
    if (t > 2.0) worst = std::max(worst, (c.s.x - tg.x).norm());
  }
  g_print("moving target: largest error after 2 s %.6f mm\n", worst);
  // 0.036 mm measured at 157 mm/s (0.2 ms of motion): the feedback's response to the target's
  // jerk, which is not fed forward.
  ck_assert_msg(worst < 0.1, "tracking error %g mm", worst);
}
GST_END_TEST;

// From rest to a target 100 mm away: time-optimal-like, no overshoot.
GST_START_TEST(test_stopped_target_no_overshoot) {
  for (double dist : {0.05, 1.0, 20.0, 100.0, -140.0}) {
    Checker c;
    c.lim = TranslationLimits();
    GroupState tg;
    tg.x = {dist, 0, 0};
    double beyond = 0;
    int settled = -1;
    for (int k = 0; k < 2000; ++k) {
      c.Step(&tg, 0.004);
      beyond = std::max(beyond, (c.s.x.x() - dist) * (dist > 0 ? 1 : -1));
      if (settled < 0 && std::fabs(c.s.x.x() - dist) < 1e-3 && std::fabs(c.s.v.x()) < 1e-2)
        settled = k;
    }
    g_print("step %g mm: overshoot %.2e mm, settled after %d cycles\n", dist, beyond, settled);
    ck_assert_msg(beyond <= 1e-3, "step %g: overshoot %g mm", dist, beyond);
    ck_assert_msg(settled >= 0, "step %g never settled", dist);
    // Continuous time-optimal rest-to-rest (250 mm/s, 1 m/s^2, 10 m/s^3) for 100 mm: 0.75 s
    // (0.35 s up to 250 mm/s, 0.05 s at it, 0.35 s down); settled = within 1 um and 0.01 mm/s.
    if (dist == 100.0) ck_assert_msg(settled * 0.004 < 0.75 * 1.4, "slow: %d cycles", settled);
  }
}
GST_END_TEST;

// At a box face only the motion towards the face stops; motion along it goes on.
GST_START_TEST(test_box_face_slides) {
  Checker c;
  c.lim = TranslationLimits();
  const double dt = 0.004;
  double y_err_on_face = 0, x_speed_at_face = 1e9;
  for (int k = 0; k < 2500; ++k) {
    const double t = k * dt;
    const double te = t + dt;  // where this cycle's output should be
    GroupState tg;             // moves at 100 mm/s in x and y; x beyond the face (150) after 1.5 s
    tg.x = {std::min(100 * te, 150.0), -200 + 100 * std::min(te, 4.0), 0};
    tg.v = {100 * te < 150 ? 100.0 : 0.0, te < 4 ? 100.0 : 0.0, 0};
    c.Step(&tg, dt);
    if (t > 2.0 && t < 3.5) {
      y_err_on_face = std::max(y_err_on_face, std::fabs(c.s.x.y() - tg.x.y()));
      x_speed_at_face = std::min(x_speed_at_face, std::fabs(c.s.v.x()));
    }
  }
  ck_assert_msg(c.s.x.x() <= 150 + 1e-6 && c.s.x.x() > 149.99, "x %g", c.s.x.x());
  ck_assert_msg(y_err_on_face < 0.05, "y stopped with x at the face: error %g", y_err_on_face);
  ck_assert_msg(x_speed_at_face < 1e-6, "x still moving at the face: %g", x_speed_at_face);
}
GST_END_TEST;

// The braking check keeps the output inside the box even for a target pinned on the face.
GST_START_TEST(test_face_reached_with_zero_normal_speed) {
  Checker c;
  c.lim = TranslationLimits();
  GroupState tg;
  tg.x = {150, 0, 0};  // on the face, approached at full speed
  double vmax = 0;
  for (int k = 0; k < 1000; ++k) {
    c.Step(&tg, 0.004);
    vmax = std::max(vmax, c.s.v.x());
  }
  ck_assert(vmax > 200);
  SG_ASSERT_NEAR(c.s.x.x(), 150, 1e-6);
  SG_ASSERT_NEAR(c.s.v.x(), 0, 1e-6);
}
GST_END_TEST;

// Random target streams, random limits, random cycle times, several seeds: never a limit
// exceeded, never NaN, never a cycle without a viable command.
GST_START_TEST(test_random_streams_respect_every_limit) {
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    Checker c;
    c.random_seed = int(seed);
    const bool rotation = seed % 2 == 0;
    c.lim.axis = {20 + 400 * u(rng), 100 + 3000 * u(rng), 500 + 50000 * u(rng)};
    for (int i = 0; i < 3; ++i) {
      c.lim.lo[i] = -(10 + 300 * u(rng));
      c.lim.hi[i] = 10 + 300 * u(rng);
    }
    if (rotation) {
      const double r = 5 + 60 * u(rng);
      c.lim.radius = r;
      c.lim.lo = Eigen::Vector3d::Constant(-r);
      c.lim.hi = Eigen::Vector3d::Constant(r);
    }
    c.lim.speed = c.lim.axis.v * (0.6 + 0.8 * u(rng));
    // One cycle per run, 1..12 ms (rsisink steps at the controller's cycle, whatever the
    // lateness of single answers).
    const double dt = 0.001 * double(1 + (seed * 5) % 12);
    GroupState tg;
    for (int k = 0; k < 6000; ++k) {
      const double r = u(rng);
      if (r < 0.02) {  // jumps anywhere, even far outside the bounds, with absurd rates
        for (int i = 0; i < 3; ++i) {
          tg.x[i] = (u(rng) - 0.5) * 1000;
          tg.v[i] = (u(rng) - 0.5) * 2000;
          tg.a[i] = (u(rng) - 0.5) * 20000;
        }
      } else if (r < 0.04) {
        tg.v.setZero();
        tg.a.setZero();
      }
      // The caller clamps the target to the bounds (Guidance does).
      GroupState clamped = tg;
      clamped.x = tg.x.cwiseMax(c.lim.lo).cwiseMin(c.lim.hi);
      if (clamped.x.norm() > c.lim.radius) clamped.x *= c.lim.radius / clamped.x.norm();
      const bool halt = (k / 500) % 4 == 3;
      c.Step(halt ? nullptr : &clamped, dt);
      tg.x += tg.v * dt;
    }
    ck_assert(c.flags_seen & (sg::kMotionSpeed | sg::kMotionAccel | sg::kMotionJerk));
  }
}
GST_END_TEST;

// At rest on a noisy target, the output moves far less than the noise.
GST_START_TEST(test_rest_jitter) {
  Checker c;
  c.lim = TranslationLimits();
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, 0.005);
  double lo = 1e9, hi = -1e9;
  for (int k = 0; k < 5000; ++k) {
    GroupState tg;
    tg.x = {10 + n(rng), 0, 0};
    c.Step(&tg, 0.004);
    if (k > 1000) {
      lo = std::min(lo, c.s.x.x());
      hi = std::max(hi, c.s.x.x());
    }
  }
  g_print("rest on 0.005 mm noise: output spread %.5f mm\n", hi - lo);
  ck_assert_msg(hi - lo < 0.02, "spread %g", hi - lo);
}
GST_END_TEST;

static Suite* motion_suite(void) {
  Suite* s = suite_create("motion");
  TCase* tc = tcase_create("motion");
  tcase_set_timeout(tc, 120);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_brake_within_continuous_optimum);
  tcase_add_test(tc, test_tracks_moving_target_without_lag);
  tcase_add_test(tc, test_stopped_target_no_overshoot);
  tcase_add_test(tc, test_box_face_slides);
  tcase_add_test(tc, test_face_reached_with_zero_normal_speed);
  tcase_add_test(tc, test_random_streams_respect_every_limit);
  tcase_add_test(tc, test_rest_jitter);
  return s;
}

GST_CHECK_MAIN(motion);
