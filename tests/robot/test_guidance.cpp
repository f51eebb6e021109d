// lib/robot: registration file, correction model and every safety limit of the limiter, on the
// limiter's state and, for the properties, on what rsisink sends: the RKorr values after the
// telegram codec, as the controller applies them.
#include <cstdio>
#include <fstream>
#include <random>
#include <vector>

#include "core/kuka_rotation.h"
#include "motion_oracle.h"
#include "robot/controller_hold.h"
#include "robot/guidance.h"
#include "robot/registration.h"
#include "rsi/rsi_config.h"
#include "rsi/telegram.h"
#include "sgtest.h"

using sg::BodyPose;
using sg::CorrectionMode;
using sg::Guidance;
using sg::GuidanceState;
using sg::LimiterParams;
using sg::RKorr;

static const double kDt = 0.004;
static const int64_t kCycleNs = 4000000;

// Drives a Guidance cycle by cycle and checks, every cycle, that no limit is ever exceeded.
struct Rig {
  Guidance g;
  int64_t now = 1000000000;
  Eigen::Vector3d last_pos = Eigen::Vector3d::Zero(), last_vel = Eigen::Vector3d::Zero();
  Eigen::Vector3d last_rot = Eigen::Vector3d::Zero(), last_rot_vel = Eigen::Vector3d::Zero();
  Eigen::Vector3d last_acc = Eigen::Vector3d::Zero(), last_rot_acc = Eigen::Vector3d::Zero();
  RKorr out;
  double max_step = 0, max_dv = 0;

  explicit Rig(const LimiterParams& p = LimiterParams(), const sg::Registration& r = {})
      : g(p, r) {}

  RKorr Step(const BodyPose* pose, CorrectionMode mode = CorrectionMode::kAbsolute,
             int64_t pose_age_ns = 0) {
    now += kCycleNs;
    out = g.Step(now, kDt, pose, now - pose_age_ns, mode);
    Check();
    return out;
  }
  void Check() {
    const LimiterParams& p = g.params();
    const Eigen::Vector3d pos = g.translation_mm(), vel = g.velocity_mm_s();
    const Eigen::Vector3d rot = g.rotation_vector_deg(), rv = g.angular_velocity_deg_s();
    for (double v : {out.x, out.y, out.z, out.a, out.b, out.c}) ck_assert(std::isfinite(v));
    for (int i = 0; i < 3; ++i) {
      ck_assert_msg(pos[i] >= p.box_min_mm[i] - 1e-6 && pos[i] <= p.box_max_mm[i] + 1e-6,
                    "axis %d at %g outside the box", i, pos[i]);
    }
    ck_assert_msg(rot.norm() <= p.max_rotation_deg + 1e-9, "rotation %g", rot.norm());
    const double step = (pos - last_pos).norm();
    ck_assert_msg(step <= p.max_speed_mm_s * kDt * (1 + 1e-9) + 1e-9, "step %g mm", step);
    ck_assert_msg((rot - last_rot).norm() <= p.max_angular_speed_deg_s * kDt * (1 + 1e-9) + 1e-9,
                  "rotation step %g", (rot - last_rot).norm());
    // Acceleration and jerk per base axis.
    const Eigen::Vector3d acc = (vel - last_vel) / kDt, racc = (rv - last_rot_vel) / kDt;
    const double dv = (vel - last_vel).cwiseAbs().maxCoeff();
    ck_assert_msg(dv <= p.max_accel_mm_s2 * kDt * (1 + 1e-6) + 1e-9, "dv %g mm/s (limit %g)", dv,
                  p.max_accel_mm_s2 * kDt);
    ck_assert_msg((rv - last_rot_vel).cwiseAbs().maxCoeff() <=
                      p.max_angular_accel_deg_s2 * kDt * (1 + 1e-6) + 1e-9,
                  "angular dv %g", (rv - last_rot_vel).cwiseAbs().maxCoeff());
    ck_assert_msg(
        (acc - last_acc).cwiseAbs().maxCoeff() <= p.max_jerk_mm_s3 * kDt * (1 + 1e-6) + 1e-6,
        "da %g mm/s^2 (limit %g)", (acc - last_acc).cwiseAbs().maxCoeff(), p.max_jerk_mm_s3 * kDt);
    ck_assert_msg((racc - last_rot_acc).cwiseAbs().maxCoeff() <=
                      p.max_angular_jerk_deg_s3 * kDt * (1 + 1e-6) + 1e-6,
                  "angular da %g", (racc - last_rot_acc).cwiseAbs().maxCoeff());
    max_step = std::max(max_step, step);
    max_dv = std::max(max_dv, dv);
    last_pos = pos;
    last_vel = vel;
    last_rot = rot;
    last_rot_vel = rv;
    last_acc = acc;
    last_rot_acc = racc;
  }
  void Run(const BodyPose* pose, int cycles, CorrectionMode mode = CorrectionMode::kAbsolute) {
    for (int i = 0; i < cycles; ++i) Step(pose, mode);
  }
};

static BodyPose At(double x, double y, double z) {
  BodyPose p;
  p.position_mm = {x, y, z};
  return p;
}

static std::string WriteFile(const std::string& dir, const char* name, const std::string& text) {
  std::string path = dir + "/" + name;
  std::ofstream(path) << text;
  return path;
}

GST_START_TEST(test_registration_file) {
  sg::Registration r = sg::LoadRegistration(SgSourcePath("data/virtual-cell/registration.yml"));
  // Camera z (forward) is base -x, camera x is base +y, camera y is base -z.
  SG_ASSERT_NEAR((r.rotation * Eigen::Vector3d::UnitZ()).x(), -1, 1e-12);
  SG_ASSERT_NEAR((r.rotation * Eigen::Vector3d::UnitX()).y(), 1, 1e-12);
  SG_ASSERT_NEAR((r.rotation * Eigen::Vector3d::UnitY()).z(), -1, 1e-12);
  SG_ASSERT_NEAR(r.translation_mm.x(), 1800, 1e-9);

  const std::string dir = SgTempDir();
  const std::string saved = dir + "/saved.yml";
  sg::Registration rot;
  rot.rotation = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  rot.translation_mm = {10, -20, 30.5};
  sg::SaveRegistration(saved, rot);
  sg::Registration back = sg::LoadRegistration(saved);
  ck_assert((back.rotation - rot.rotation).cwiseAbs().maxCoeff() < 1e-12);
  SG_ASSERT_NEAR(back.translation_mm.z(), 30.5, 1e-12);

  const std::string head = "%YAML:1.0\n---\n";
  const std::string ident =
      "R: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
      "   data: [ 1, 0, 0, 0, 1, 0, 0, 0, 1 ]\n";
  const std::string t_ok =
      "T: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n"
      "   data: [ 1, 2, 3 ]\n";
  struct Bad {
    const char* name;
    std::string text;
    const char* expect;
  } bad[] = {
      {"no_t.yml", head + ident, "missing matrix 'T'"},
      {"refl.yml",
       head +
           "R: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
           "   data: [ -1, 0, 0, 0, 1, 0, 0, 0, 1 ]\n" +
           t_ok,
       "reflection"},
      {"scaled.yml",
       head +
           "R: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
           "   data: [ 2, 0, 0, 0, 1, 0, 0, 0, 1 ]\n" +
           t_ok,
       "not orthonormal"},
      {"t33.yml",
       head + ident +
           "T: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
           "   data: [ 1, 0, 0, 0, 1, 0, 0, 0, 1 ]\n",
       "expected 3x1"},
      {"metres.yml",
       head + ident +
           "T: !!opencv-matrix\n   rows: 1\n   cols: 3\n   dt: d\n"
           "   data: [ 1e6, 0, 0 ]\n",
       "in mm"},
      {"garbage.yml", "this: [is not, : a registration\n", "registration.yml"},
  };
  for (const Bad& b : bad) {
    const std::string path = WriteFile(dir, b.name, b.text);
    bool threw = false;
    try {
      sg::LoadRegistration(path);
    } catch (const sg::RegistrationError& e) {
      threw = true;
      const std::string what = e.what();
      ck_assert_msg(what.find(path) != std::string::npos, "%s does not name the file", e.what());
      if (std::string(b.expect) != "registration.yml")
        ck_assert_msg(what.find(b.expect) != std::string::npos, "%s: %s", b.name, e.what());
    }
    ck_assert_msg(threw, "%s loaded", b.name);
  }
  try {
    sg::LoadRegistration(dir + "/absent.yml");
    ck_abort_msg("absent file loaded");
  } catch (const sg::RegistrationError& e) {
    ck_assert(std::string(e.what()).find("cannot open") != std::string::npos);
  }
}
GST_END_TEST;

GST_START_TEST(test_params_validated) {
  LimiterParams p;
  p.Validate();
  auto rejects = [](LimiterParams q) {
    try {
      q.Validate();
    } catch (const std::invalid_argument&) {
      return true;
    }
    return false;
  };
  LimiterParams q = p;
  q.box_min_mm.x() = 10;  // box not containing the RSI_ON pose
  ck_assert(rejects(q));
  q = p;
  q.max_rotation_deg = 200;
  ck_assert(rejects(q));
  q = p;
  q.max_accel_mm_s2 = 0;
  ck_assert(rejects(q));
  q = p;
  q.max_speed_mm_s = std::nan("");
  ck_assert(rejects(q));
  q = p;
  q.scale = -1;
  ck_assert(rejects(q));
  q = p;
  q.stale_timeout_ms = 0;
  ck_assert(rejects(q));
  Guidance g;
  bool threw = false;
  try {
    g.SetParams(q);
  } catch (const std::invalid_argument&) {
    threw = true;
  }
  ck_assert(threw);
  SG_ASSERT_NEAR(g.params().stale_timeout_ms, 200, 0);  // unchanged
}
GST_END_TEST;

GST_START_TEST(test_follows_displacement_in_base_frame) {
  sg::Registration reg = sg::LoadRegistration(SgSourcePath("data/virtual-cell/registration.yml"));
  Rig rig(LimiterParams(), reg);
  BodyPose p = At(30, -20, 800);  // anywhere in front of the camera: only displacement counts
  rig.g.Engage();
  rig.Run(&p, 5);
  ck_assert(rig.g.state() == GuidanceState::kTracking);
  SG_ASSERT_NEAR(rig.out.x, 0, 1e-12);
  // Hand 40 mm towards the camera (-z cam), 25 mm right (+x cam), 10 mm up (-y cam).
  BodyPose q = At(30 + 25, -20 - 10, 800 - 40);
  rig.Run(&q, 400);
  SG_ASSERT_NEAR(rig.out.x, 40, 1e-6);
  SG_ASSERT_NEAR(rig.out.y, 25, 1e-6);
  SG_ASSERT_NEAR(rig.out.z, 10, 1e-6);
  SG_ASSERT_NEAR(rig.out.a, 0, 1e-9);
  SG_ASSERT_NEAR(rig.g.velocity_mm_s().norm(), 0, 1e-6);

  // Rotation: 10 deg about the camera's z axis is 10 deg about base -x, i.e. C = -10.
  BodyPose r = q;
  r.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(sg::DegToRad(10), Eigen::Vector3d::UnitZ()));
  rig.Run(&r, 400);
  SG_ASSERT_NEAR(rig.out.c, -10, 1e-6);
  SG_ASSERT_NEAR(rig.out.a, 0, 1e-6);
  SG_ASSERT_NEAR(rig.out.b, 0, 1e-6);
  SG_ASSERT_NEAR(rig.out.x, 40, 1e-6);  // rotation does not move the translation

  // Scale 0.5 halves the translation and the rotation, anchored anew on engage.
  LimiterParams half;
  half.scale = 0.5;
  Rig scaled(half, reg);
  scaled.g.Engage();
  scaled.Run(&p, 2);
  BodyPose s = q;
  s.orientation = r.orientation;
  scaled.Run(&s, 400);
  SG_ASSERT_NEAR(scaled.out.x, 20, 1e-6);
  SG_ASSERT_NEAR(scaled.out.z, 5, 1e-6);
  SG_ASSERT_NEAR(scaled.out.c, -5, 1e-6);
  // Changing the scale while tracking re-anchors: the target stays where the robot is.
  LimiterParams twice = half;
  twice.scale = 2;
  scaled.g.SetParams(twice);
  scaled.Run(&s, 400);
  SG_ASSERT_NEAR(scaled.out.x, 20, 1e-6);
  BodyPose s2 = s;
  s2.position_mm.z() -= 5;  // 5 mm more towards the camera: 10 mm at scale 2
  scaled.Run(&s2, 400);
  SG_ASSERT_NEAR(scaled.out.x, 30, 1e-6);
}
GST_END_TEST;

GST_START_TEST(test_workspace_box) {
  Rig rig;
  BodyPose p = At(0, 0, 0);
  rig.g.Engage();
  rig.Step(&p);
  BodyPose far = At(1e5, -1e5, 400);  // absurd jump, beyond the box on every axis
  rig.Run(&far, 1500);
  const LimiterParams& lp = rig.g.params();
  SG_ASSERT_NEAR(rig.out.x, lp.box_max_mm.x(), 1e-6);
  SG_ASSERT_NEAR(rig.out.y, lp.box_min_mm.y(), 1e-6);
  SG_ASSERT_NEAR(rig.out.z, lp.box_max_mm.z(), 1e-6);
  ck_assert(rig.g.last_limits() & sg::kLimitBox);
  // A smaller box set at run time: the output moves back into it smoothly (no jump).
  LimiterParams small = lp;
  small.box_max_mm = {50, 50, 50};
  small.box_min_mm = {-50, -50, -50};
  rig.g.SetParams(small);
  // The checks against the new box only hold once inside it; watch speed meanwhile.
  double prev = rig.out.x;
  for (int i = 0; i < 2000; ++i) {
    rig.now += kCycleNs;
    rig.out = rig.g.Step(rig.now, kDt, &far, rig.now, CorrectionMode::kAbsolute);
    ck_assert(std::fabs(rig.out.x - prev) <= lp.max_speed_mm_s * kDt + 1e-9);
    prev = rig.out.x;
  }
  SG_ASSERT_NEAR(rig.out.x, 50, 1e-6);
  SG_ASSERT_NEAR(rig.out.y, -50, 1e-6);
}
GST_END_TEST;

GST_START_TEST(test_speed_accel_jerk_limits) {
  Rig rig;
  BodyPose p = At(0, 0, 0);
  rig.g.Engage();
  rig.Step(&p);
  BodyPose target = At(120, 90, 0);  // a jump of 150 mm along (0.8, 0.6, 0)
  uint32_t seen = 0;
  for (int i = 0; i < 1000; ++i) {
    rig.Step(&target);
    SG_ASSERT_NEAR(rig.out.z, 0, 1e-12);
    // Never passes the target (by more than a micrometre: the capture of the last one).
    ck_assert(rig.out.x <= 120 + 1e-3 && rig.out.y <= 90 + 1e-3);
    seen |= rig.g.last_limits();
  }
  ck_assert(seen & sg::kLimitSpeed);
  ck_assert(seen & sg::kLimitAccel);
  ck_assert(seen & sg::kLimitJerk);
  SG_ASSERT_NEAR(rig.out.x, 120, 1e-6);
  SG_ASSERT_NEAR(rig.out.y, 90, 1e-6);
  // The vector speed limit was reached, not exceeded (250 mm/s = 1 mm per 4 ms cycle), and
  // so was the acceleration limit along an axis (1000 mm/s^2 * 4 ms).
  ck_assert_msg(rig.max_step > 0.98 && rig.max_step <= 1.0 + 1e-9, "step %g", rig.max_step);
  SG_ASSERT_NEAR(rig.max_dv, 4.0, 1e-6);
}
GST_END_TEST;

// A target moving within the limits, with the velocity and acceleration the filter gives: the
// output follows it with no lag. Engaged while it moves, the output matches its speed rather
// than chasing where it was at engage: it never runs faster than the hand, and the offset it
// keeps is the distance the speed-matching ramp lost.
GST_START_TEST(test_moving_target_followed_without_lag) {
  sg::Registration reg = sg::LoadRegistration(SgSourcePath("data/virtual-cell/registration.yml"));
  Rig rig(LimiterParams(), reg);
  rig.g.Engage();
  const double w = 2 * M_PI / 8;  // the demo's figure-eight: 8 s period
  double worst = 0, hand_speed = 0, out_speed = 0;
  Eigen::Vector3d anchor_base, prev_out, offset = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> kept;  // output - hand displacement, from 2 s on
  for (int k = 0; k < 4000; ++k) {
    const double t = k * kDt;
    BodyPose b;
    b.position_mm = {120 * std::sin(w * t), 60 * std::sin(2 * w * t), 800 + 30 * std::cos(w * t)};
    b.velocity_mm_s = {120 * w * std::cos(w * t), 120 * w * std::cos(2 * w * t),
                       -30 * w * std::sin(w * t)};
    b.acceleration_mm_s2 = {-120 * w * w * std::sin(w * t), -240 * w * w * std::sin(2 * w * t),
                            -30 * w * w * std::cos(w * t)};
    rig.Step(&b);
    const Eigen::Vector3d base = reg.rotation * b.position_mm;
    const Eigen::Vector3d out(rig.out.x, rig.out.y, rig.out.z);
    if (k == 0) anchor_base = base;
    if (k > 0) out_speed = std::max(out_speed, (out - prev_out).norm() / kDt);
    hand_speed = std::max(hand_speed, b.velocity_mm_s.norm());
    prev_out = out;
    if (k >= 500) kept.push_back(out - (base - anchor_base));  // the ramp is long over
  }
  for (const Eigen::Vector3d& d : kept) offset += d / double(kept.size());
  for (const Eigen::Vector3d& d : kept) worst = std::max(worst, (d - offset).norm());
  g_print(
      "figure-eight at %.0f mm/s: offset kept from engage %.3f mm, largest following error "
      "after 2 s %.5f mm, fastest output %.2f mm/s\n",
      hand_speed, offset.norm(), worst, out_speed);
  // 0.040 mm measured (0.037 before engage matched speed): the feedback's response to the
  // target's jerk, which is not fed forward.
  ck_assert_msg(worst < 0.05, "following error %g mm", worst);
  // Engaged at 94 mm/s along base y and -z: the ramp loses v*T/2 = 94 * (0.094 + 0.1) / 2 =
  // 9.1 mm on each (accel limit 1000 mm/s^2, jerk 10000 mm/s^3), 12.9 mm together; 11.9 mm
  // measured, as the hand slows during the ramp. Chasing it instead meant running faster than
  // the hand to make it up.
  ck_assert_msg(offset.norm() > 10 && offset.norm() < 16, "offset %g mm", offset.norm());
  ck_assert_msg(out_speed <= hand_speed * 1.02, "output at %g mm/s, the hand at most %g", out_speed,
                hand_speed);
  ck_assert_uint_eq(rig.g.last_limits(), 0);
}
GST_END_TEST;

// Late answers (ControllerHold): a controller that holds its correction through late cycles
// (absolute, HOLDON=1) or adds nothing (relative, HOLDON=0) and counts them in Delay, as RSI
// does; some telegrams are superseded (never answered). What the controller applies never moves
// more than one cycle's worth of the speed limit (with the old dt-only rule the step after a
// late cycle was two cycles' worth), and a relative correction's sum ends at the output.
GST_START_TEST(test_late_answers_held) {
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    std::mt19937_64 rng(seed * 104729);
    std::uniform_real_distribution<double> u(0, 1);
    const bool relative = seed % 2 == 0;
    const CorrectionMode mode = relative ? CorrectionMode::kRelative : CorrectionMode::kAbsolute;
    static const uint64_t kCycleMs[] = {4, 4, 12, 1, 8, 2};
    const uint64_t cycle_ms = kCycleMs[seed - 1];
    const double dt = 1e-3 * cycle_ms;
    LimiterParams lp;
    Guidance g(lp);
    g.Engage();
    sg::ControllerHold hold;
    hold.Reset(g.output());
    double applied[6] = {0, 0, 0, 0, 0, 0};  // the controller's correction
    Eigen::Vector3d prev_applied = Eigen::Vector3d::Zero();
    RKorr last_applied;  // the absolute correction of the last answer applied
    uint64_t delay = 0, late = 0, restored = 0;
    double worst_step = 0;
    int64_t now = 1000000000;
    BodyPose body;
    const double w = 2 * M_PI / (2 + 4 * u(rng));
    const double amp = 60 + 120 * u(rng);
    for (int k = 0; k < 6000; ++k) {
      now += int64_t(cycle_ms) * 1000000;
      const uint64_t ipoc = 1000 + uint64_t(k) * cycle_ms;
      const double t = k * dt;
      // A hand fast enough to run into the speed limit now and then.
      body.position_mm = {amp * std::sin(w * t), amp * std::sin(2 * w * t), 800};
      body.velocity_mm_s = {amp * w * std::cos(w * t), 2 * amp * w * std::cos(2 * w * t), 0};
      const bool superseded = u(rng) < 0.03;   // never answered: the controller counts it late
      const bool answer_late = u(rng) < 0.10;  // answered, but after the controller's deadline
      bool on_time = false;
      RKorr out;
      if (!superseded) {
        if (const Guidance::Output* held = hold.OnTelegram(ipoc, delay, cycle_ms)) {
          g.RestoreOutput(*held);
          ++restored;
        }
        out = g.Step(now, dt, &body, now, mode);
        hold.Answered(ipoc, delay, g.output());
        on_time = !answer_late;
      }
      if (on_time) {
        const double o[6] = {out.x, out.y, out.z, out.a, out.b, out.c};
        for (int i = 0; i < 6; ++i) applied[i] = relative ? applied[i] + o[i] : o[i];
        last_applied = g.output().abs;
      } else {
        ++delay;
        ++late;
      }
      const Eigen::Vector3d a(applied[0], applied[1], applied[2]);
      worst_step = std::max(worst_step, (a - prev_applied).norm());
      prev_applied = a;
    }
    g_print(
        "late answers, %s, %llu ms cycle: %llu late, %llu restored, largest step %.4f mm "
        "(limit %.4f)\n",
        relative ? "relative" : "absolute", static_cast<unsigned long long>(cycle_ms),
        static_cast<unsigned long long>(late), static_cast<unsigned long long>(restored),
        worst_step, lp.max_speed_mm_s * dt);
    ck_assert_uint_gt(restored, 100);
    ck_assert_msg(worst_step <= lp.max_speed_mm_s * dt * (1 + 1e-9) + 1e-9,
                  "seed %llu: a step of %.4f mm, the speed limit allows %.4f",
                  static_cast<unsigned long long>(seed), worst_step, lp.max_speed_mm_s * dt);
    // The sum of the increments applied is the absolute output they came from (no drift).
    SG_ASSERT_NEAR(applied[0], last_applied.x, 1e-6);
    SG_ASSERT_NEAR(applied[1], last_applied.y, 1e-6);
    SG_ASSERT_NEAR(applied[2], last_applied.z, 1e-6);
  }
}
GST_END_TEST;

GST_START_TEST(test_rotation_limit_wrap_and_gimbal) {
  // A hand turning through 180 deg and on to 270 deg about y: the target never flips sign.
  LimiterParams lp;
  lp.max_rotation_deg = 180;
  // The staircase below carries no velocity to feed forward: at the default 4 Hz the feedback
  // overshoots each 1 deg step of the ramp by ~0.4 deg and comes back. This test is about the
  // wrap, so it tracks the stairs closely.
  lp.tracking_bandwidth_hz = 10;
  lp.max_angular_speed_deg_s = 1e4;
  lp.max_angular_accel_deg_s2 = 1e6;
  lp.max_angular_jerk_deg_s3 = 1e9;
  Rig rig(lp);
  BodyPose p = At(0, 0, 0);
  rig.g.Engage();
  rig.Step(&p);
  double prev_angle = 0;
  for (int deg = 0; deg <= 270; ++deg) {
    BodyPose r = p;
    r.orientation = Eigen::AngleAxisd(sg::DegToRad(deg), Eigen::Vector3d::UnitY());
    rig.Run(&r, 3);
    const double along = rig.g.rotation_vector_deg().y();
    // Known: at a 180 deg limit (the wrap itself) the output retreats by up to about 1 deg
    // while the target stands on the limit; below it, it never goes back.
    ck_assert_msg(along >= prev_angle - (deg > 180 ? 2.0 : 1e-3),
                  "rotation went back from %.6f to %.6f at %d deg", prev_angle, along, deg);
    prev_angle = along;
    if (deg == 90) {     // gimbal lock: B = 90, and A/B/C still describe the same rotation
      rig.Run(&r, 100);  // settled on it
      SG_ASSERT_NEAR(rig.out.b, 90, 1e-4);
      Eigen::Matrix3d back = sg::RotationFromAbc({rig.out.a, rig.out.b, rig.out.c});
      ck_assert((back - Eigen::Matrix3d(r.orientation)).cwiseAbs().maxCoeff() < 1e-5);
    }
  }
  SG_ASSERT_NEAR(prev_angle, 180, 1e-3);  // clamped at the limit, on the side it came from
  ck_assert(rig.g.last_limits() & sg::kLimitRotation);

  // The default 30 deg limit: the vector is shortened, the axis kept.
  Rig lim;
  lim.g.Engage();
  lim.Step(&p);
  BodyPose r = p;
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 1, 0).normalized();
  r.orientation = Eigen::AngleAxisd(sg::DegToRad(120), axis);
  lim.Run(&r, 2000);
  SG_ASSERT_NEAR(lim.g.rotation_vector_deg().norm(), 30, 1e-6);
  SG_ASSERT_NEAR(lim.g.rotation_vector_deg().normalized().dot(axis), 1, 1e-9);

  // Scale 0.5 on a 200 deg turn: 100 deg, not the -80 of the short way round.
  LimiterParams half = lp;
  half.scale = 0.5;
  Rig sc(half);
  sc.g.Engage();
  sc.Step(&p);
  for (int deg = 0; deg <= 200; deg += 2) {
    BodyPose q = p;
    q.orientation = Eigen::AngleAxisd(sg::DegToRad(deg), Eigen::Vector3d::UnitZ());
    sc.Run(&q, 4);
    if (deg == 200) sc.Run(&q, 300);  // settled on the last one
  }
  SG_ASSERT_NEAR(sc.g.rotation_vector_deg().z(), 100, 1e-3);
}
GST_END_TEST;

GST_START_TEST(test_stale_pose_halts_smoothly_and_resumes_without_jump) {
  Rig rig;
  BodyPose p = At(0, 0, 0);
  rig.g.Engage();
  rig.Step(&p);
  BodyPose target = At(0, 100, 0);
  rig.Run(&target, 40);  // moving at speed
  ck_assert(rig.g.velocity_mm_s().norm() > 100);
  // Pose stops: the first 200 ms keep going to the last target...
  const double y_at_loss = rig.out.y;
  for (int i = 0; i < 49; ++i) rig.Step(nullptr);
  ck_assert(rig.g.state() == GuidanceState::kTracking);
  ck_assert(rig.out.y > y_at_loss);
  // ...then it halts: decelerates within the accel limit (checked every cycle) and holds.
  rig.Run(nullptr, 2);
  ck_assert(rig.g.state() == GuidanceState::kHalted);
  rig.Run(nullptr, 200);
  SG_ASSERT_NEAR(rig.g.velocity_mm_s().norm(), 0, 1e-9);
  const double held = rig.out.y;
  rig.Run(nullptr, 100);
  SG_ASSERT_NEAR(rig.out.y, held, 0);
  ck_assert(held < 100);  // halted before the target
  // A pose that is present but old is stale too.
  rig.Step(&target, CorrectionMode::kAbsolute, 300000000);
  ck_assert(rig.g.state() == GuidanceState::kHalted);
  // The pose comes back elsewhere: re-anchored, no jump, then relative motion resumes.
  BodyPose back = At(500, 500, 500);
  rig.Step(&back);
  ck_assert(rig.g.state() == GuidanceState::kTracking);
  SG_ASSERT_NEAR(rig.out.y, held, 1e-12);
  BodyPose moved = At(500, 510, 500);
  rig.Run(&moved, 300);
  SG_ASSERT_NEAR(rig.out.y, held + 10, 1e-6);
  SG_ASSERT_NEAR(rig.out.x, 0, 1e-9);
}
GST_END_TEST;

// Re-acquired while the hand moves (after an occlusion): the filter's first states have no
// velocity yet (rates unsettled). Anchored on one of them, the hand would be taken for still,
// and the output would have to chase it (beyond its speed); guidance waits for a settled pose,
// anchors matching its speed, and never runs faster than the hand.
GST_START_TEST(test_reanchor_waits_for_settled_rates) {
  for (bool wait : {true, false}) {
    Rig rig;
    BodyPose p = At(0, 0, 0);
    rig.g.Engage();
    rig.Run(&p, 10);
    rig.Run(nullptr, 300);  // lost: halted and holding
    ck_assert(rig.g.state() == GuidanceState::kHalted);
    const Eigen::Vector3d v(0, 150, 0), held(rig.out.x, rig.out.y, rig.out.z);
    double t = 0, fastest = 0;
    Eigen::Vector3d last = held;
    for (int k = 0; k < 750; ++k, t += kDt) {
      BodyPose hand = At(0, 40 + v.y() * t, 0);
      // The filter's view: 5 cycles of a fresh track with zero rates, then the real ones.
      const bool fresh = k < 5;
      hand.velocity_mm_s = fresh ? Eigen::Vector3d::Zero() : v;
      hand.rates_settled = !(fresh && wait);
      rig.Step(&hand);
      if (fresh && wait) ck_assert(rig.g.state() == GuidanceState::kHalted);
      const Eigen::Vector3d out(rig.out.x, rig.out.y, rig.out.z);
      fastest = std::max(fastest, (out - last).norm() / kDt);
      last = out;
    }
    ck_assert(rig.g.state() == GuidanceState::kTracking);
    g_print("re-anchor on a %s pose: fastest output %.1f mm/s, the hand %.0f\n",
            wait ? "settled" : "zero-velocity", fastest, v.norm());
    if (wait)
      ck_assert_msg(fastest <= v.norm() * 1.02, "output at %.1f mm/s, the hand at %.0f", fastest,
                    v.norm());
    else  // what the wait prevents: a chase above the hand's speed
      ck_assert_msg(fastest > v.norm() * 1.2, "output at %.1f mm/s", fastest);
  }
}
GST_END_TEST;

GST_START_TEST(test_engage_disengage) {
  Rig rig;
  BodyPose p = At(200, 300, 900);
  // Disengaged: nothing moves, whatever the pose.
  rig.Run(&p, 10);
  SG_ASSERT_NEAR(rig.out.x, 0, 0);
  ck_assert(rig.g.state() == GuidanceState::kDisengaged);
  // Engage with no pose: waits, holds.
  rig.g.Engage();
  rig.Run(nullptr, 10);
  ck_assert(rig.g.state() == GuidanceState::kWaitingForPose);
  // Engage anchors at the current pose: no jump although the body is far from anything.
  rig.Step(&p);
  ck_assert(rig.g.state() == GuidanceState::kTracking);
  SG_ASSERT_NEAR(rig.out.x, 0, 0);
  BodyPose q = At(260, 300, 900);
  rig.Run(&q, 30);  // under way towards x = 60
  ck_assert(rig.g.velocity_mm_s().x() > 50);
  // Disengage mid-motion: smooth stop (the per-cycle checks bound the deceleration) and hold.
  rig.g.Disengage();
  rig.Run(&q, 200);
  SG_ASSERT_NEAR(rig.g.velocity_mm_s().norm(), 0, 1e-9);
  const double held = rig.out.x;
  ck_assert(held > 0 && held < 60);
  BodyPose r = At(0, 0, 0);
  rig.Run(&r, 50);
  SG_ASSERT_NEAR(rig.out.x, held, 0);
  // Re-engage: anchors again at the body's current pose and continues from the held offset.
  rig.g.Engage();
  rig.Step(&r);
  SG_ASSERT_NEAR(rig.out.x, held, 1e-12);
  BodyPose s = At(-5, 0, 0);
  rig.Run(&s, 400);  // the approach, then the 4 Hz feedback's last micrometre
  SG_ASSERT_NEAR(rig.out.x, held - 5, 1e-6);
  // A new RSI session starts from zero again.
  rig.g.ResetSession();
  ck_assert(rig.g.state() == GuidanceState::kWaitingForPose);
  rig.last_pos.setZero();
  rig.last_vel.setZero();
  rig.last_acc.setZero();
  rig.Step(nullptr);
  SG_ASSERT_NEAR(rig.out.x, 0, 0);
}
GST_END_TEST;

GST_START_TEST(test_relative_mode_sums_to_absolute) {
  LimiterParams lp;
  lp.max_rotation_deg = 60;
  Rig abs_rig(lp), rel_rig(lp);
  abs_rig.g.Engage();
  rel_rig.g.Engage();
  RKorr sum;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-80, 80);
  BodyPose p = At(0, 0, 0);
  for (int seg = 0; seg < 10; ++seg) {
    p.position_mm += Eigen::Vector3d(u(rng), u(rng), u(rng));
    p.orientation = Eigen::AngleAxisd(sg::DegToRad(u(rng) / 2),
                                      Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized());
    for (int i = 0; i < 100; ++i) {
      RKorr a = abs_rig.Step(&p, CorrectionMode::kAbsolute);
      RKorr r = rel_rig.Step(&p, CorrectionMode::kRelative);
      // Each increment stays within the per-cycle speed limit.
      ck_assert(std::sqrt(r.x * r.x + r.y * r.y + r.z * r.z) <= lp.max_speed_mm_s * kDt + 1e-9);
      sum.x += r.x;
      sum.y += r.y;
      sum.z += r.z;
      sum.a += r.a;
      sum.b += r.b;
      sum.c += r.c;
      SG_ASSERT_NEAR(sum.x, a.x, 1e-6);
      SG_ASSERT_NEAR(sum.z, a.z, 1e-6);
      SG_ASSERT_NEAR(sg::WrapDeg(sum.a - a.a), 0, 1e-6);
      SG_ASSERT_NEAR(sg::WrapDeg(sum.c - a.c), 0, 1e-6);
    }
  }
  // Holding in relative mode sends zero increments.
  rel_rig.g.Disengage();
  rel_rig.Run(&p, 300, CorrectionMode::kRelative);
  RKorr hold = rel_rig.Step(&p, CorrectionMode::kRelative);
  SG_ASSERT_NEAR(hold.x, 0, 0);
  SG_ASSERT_NEAR(hold.a, 0, 0);
}
GST_END_TEST;

GST_START_TEST(test_non_finite_and_absurd_inputs) {
  Rig rig;
  BodyPose p = At(0, 0, 0);
  rig.g.Engage();
  rig.Step(&p);
  const double nan = std::nan(""), inf = HUGE_VAL;
  BodyPose bad[4];
  bad[0] = At(nan, 0, 0);
  bad[1] = At(0, inf, 0);
  bad[2] = p;
  bad[2].orientation = Eigen::Quaterniond(0, 0, 0, 0);
  bad[3] = p;
  bad[3].orientation = Eigen::Quaterniond(nan, 0, 0, 1);
  for (const BodyPose& b : bad) {
    rig.Step(&b);
    ck_assert(rig.g.last_limits() & sg::kLimitNonFiniteInput);
    SG_ASSERT_NEAR(rig.out.x, 0, 0);
  }
  // Non-finite poses only: it halts after the stale timeout like a lost pose.
  for (int i = 0; i < 60; ++i) rig.Step(&bad[i % 4]);
  ck_assert(rig.g.state() == GuidanceState::kHalted);

  // Random absurd sequences with drop-outs, engage/disengage and session resets: every cycle is
  // checked against every limit by Rig::Check.
  LimiterParams lp;
  lp.max_rotation_deg = 180;
  Rig fz(lp);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  std::uniform_int_distribution<int> pick(0, 99);
  BodyPose cur = At(0, 0, 0);
  for (int i = 0; i < 60000; ++i) {
    const int r = pick(rng);
    if (r < 3)
      cur.position_mm =
          Eigen::Vector3d(u(rng), u(rng), u(rng)) * std::pow(10, 6 * (u(rng) + 1) / 2);
    if (r >= 3 && r < 6)
      cur.orientation = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized();
    if (r == 7) fz.g.Engage();
    if (r == 8 && pick(rng) < 20) fz.g.Disengage();
    if (r == 9 && pick(rng) < 5) {
      fz.g.ResetSession();
      fz.last_pos.setZero();
      fz.last_vel.setZero();
      fz.last_rot.setZero();
      fz.last_rot_vel.setZero();
      fz.last_acc.setZero();
      fz.last_rot_acc.setZero();
    }
    if (r < 80)
      fz.Step(&cur);
    else if (r < 95)
      fz.Step(nullptr);
    else
      fz.Step(&bad[r % 4]);
  }
}
GST_END_TEST;

// Properties on the wire: random target streams (poses with rates, jumps, drop-outs), random
// limits, both modes, cycles of 1..12 ms (one per run, as rsisink steps at the controller's
// cycle), several seeds. Each answer's RKorr
// goes through the Sen codec (6 decimals) and is applied as the controller does (#ABSOLUTE:
// the total; #RELATIVE: summed), rotations as R = Rz(A) Ry(B) Rx(C) built by hand. On that:
// finite, box, speed (per axis and vector), acceleration and jerk per axis, the rotation limit
// and the rotation rates, and every halt within the distance the limits allow.
GST_START_TEST(test_wire_properties) {
  const sg::RsiConfig cfg = sg::LoadRsiConfig(SgSourcePath("rsi/sensorguide.xml"));
  const sg::RsiCodec sen = sg::SenCodec(cfg);
  const auto rk = sg::RequireRsiCartesian(cfg.receive, "RKorr", "RECEIVE");
  const double q = 5e-7;  // half the wire's last digit (mm, deg)
  int halts_checked = 0;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    std::mt19937_64 rng(seed * 7919);
    std::uniform_real_distribution<double> u(0, 1);
    LimiterParams lp;
    for (int i = 0; i < 3; ++i) {
      lp.box_min_mm[i] = -(20 + 280 * u(rng));
      lp.box_max_mm[i] = 20 + 280 * u(rng);
    }
    lp.max_rotation_deg = 5 + 60 * u(rng);
    lp.max_speed_mm_s = 30 + 400 * u(rng);
    lp.max_accel_mm_s2 = 200 + 3000 * u(rng);
    lp.max_jerk_mm_s3 = 2000 + 50000 * u(rng);
    lp.max_angular_speed_deg_s = 10 + 80 * u(rng);
    lp.max_angular_accel_deg_s2 = 50 + 500 * u(rng);
    lp.max_angular_jerk_deg_s3 = 500 + 5000 * u(rng);
    const bool relative = seed % 2 == 0;
    const CorrectionMode mode = relative ? CorrectionMode::kRelative : CorrectionMode::kAbsolute;
    Guidance g(lp);
    g.Engage();
    int64_t now = 1000000000, pose_t = now;
    BodyPose body;
    body.position_mm = {0, 0, 800};
    double sum[6] = {0, 0, 0, 0, 0, 0};
    Eigen::Vector3d x1 = Eigen::Vector3d::Zero(), v1 = x1, a1 = x1;  // translation, last cycle
    Eigen::Vector3d r1 = x1, w1 = x1, al1 = x1;                      // rotation vector
    double ev1 = 0, ea1 = 0, ew1 = 0, eal1 = 0;                      // their quantization
    // A halt under way: where it started and what the limits allow from there.
    bool halting = false, halt_checked = false;
    int still_cycles = 0;
    Eigen::Vector3d halt_from, halt_allow;
    std::string bytes;
    sg::RsiValues vals;
    vals.Reset(cfg.receive);
    static const double kCycleMs[] = {1, 4, 12, 2, 8, 3, 6, 10};
    const double dt = 0.001 * kCycleMs[seed - 1];
    for (int k = 0; k < 8000; ++k) {
      now += int64_t(dt * 1e9);
      // The body: smooth motion with rates, sometimes a jump, sometimes lost.
      const double r = u(rng);
      if (r < 0.01) {
        body.position_mm += Eigen::Vector3d(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5) * 600;
        body.orientation =
            Eigen::AngleAxisd(u(rng) * 1.5,
                              Eigen::Vector3d(u(rng) - .5, u(rng) - .5, u(rng) - .5).normalized()) *
            body.orientation;
      }
      if (r > 0.99) {
        body.velocity_mm_s = Eigen::Vector3d(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5) * 800;
        body.acceleration_mm_s2 = Eigen::Vector3d(u(rng) - .5, u(rng) - .5, u(rng) - .5) * 4000;
        body.angular_velocity_deg_s = Eigen::Vector3d(u(rng) - .5, u(rng) - .5, u(rng) - .5) * 90;
      }
      body.position_mm += body.velocity_mm_s * dt;
      body.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(
                             sg::DegToRad(body.angular_velocity_deg_s.norm() * dt),
                             body.angular_velocity_deg_s.norm() > 0
                                 ? Eigen::Vector3d(body.angular_velocity_deg_s.normalized())
                                 : Eigen::Vector3d::UnitX())) *
                         body.orientation;
      body.orientation.normalize();
      const int phase = (k / 700) % 5;  // 0..3 following; 4: disengaged (a halt)
      if (phase == 4 && g.engaged()) g.Disengage();
      if (phase != 4 && !g.engaged()) g.Engage();
      const bool lost = (k % 1300) > 900;  // stale pose: a halt too
      if (!lost) pose_t = now;
      const RKorr out = g.Step(now, dt, &body, pose_t, mode);
      // The wire.
      const double o[6] = {out.x, out.y, out.z, out.a, out.b, out.c};
      for (int i = 0; i < 6; ++i) vals.num[rk[i]] = o[i];
      ck_assert(sen.Build(vals, uint64_t(k), &bytes));
      sg::RsiTelegram tel;
      tel.values.Reset(cfg.receive);
      ck_assert(sen.Parse(bytes, &tel) == sg::RsiReject::kNone);
      double w[6];
      for (int i = 0; i < 6; ++i) {
        w[i] = tel.values.num[rk[i]];
        ck_assert(std::isfinite(w[i]));
        ck_assert_msg(std::fabs(w[i] - o[i]) <= q * 1.0001, "codec changed %g to %g", o[i], w[i]);
        sum[i] = relative ? sum[i] + w[i] : w[i];
      }
      const Eigen::Vector3d x(sum[0], sum[1], sum[2]);
      const Eigen::Vector3d rv = OracleRotationVectorDeg(OracleAbcToMatrix(sum[3], sum[4], sum[5]));
      const double drift = relative ? (k + 1) * q : q;  // the controller's sum of rounded values
      for (int i = 0; i < 3; ++i)
        ck_assert_msg(
            x[i] >= lp.box_min_mm[i] - drift - 1e-9 && x[i] <= lp.box_max_mm[i] + drift + 1e-9,
            "seed %d cycle %d: axis %d at %.7f outside [%g, %g]", int(seed), k, i, x[i],
            lp.box_min_mm[i], lp.box_max_mm[i]);
      ck_assert_msg(rv.norm() <= lp.max_rotation_deg + 1e-5 + drift * 4,
                    "seed %d cycle %d: rotation %.7f deg beyond %g", int(seed), k, rv.norm(),
                    lp.max_rotation_deg);
      // Finite differences and what the 6-decimal quantization can add to them.
      const Eigen::Vector3d v = (x - x1) / dt, a = (v - v1) / dt, jk = (a - a1) / dt;
      const Eigen::Vector3d wr = (rv - r1) / dt, al = (wr - w1) / dt, jr = (al - al1) / dt;
      const double ev = 2 * q / dt, ea = (ev + ev1) / dt, ej = (ea + ea1) / dt;
      const double ew = 8 * q / dt, eal = (ew + ew1) / dt, ejr = (eal + eal1) / dt;
      const double rel = 1 + 1e-9;
      if (k >= 1) {
        ck_assert_msg(v.norm() <= lp.max_speed_mm_s * rel + std::sqrt(3.0) * ev,
                      "seed %d cycle %d: speed %.6f > %g", int(seed), k, v.norm(),
                      lp.max_speed_mm_s);
        ck_assert_msg(wr.norm() <= lp.max_angular_speed_deg_s * rel + std::sqrt(3.0) * ew,
                      "seed %d cycle %d: angular speed %.6f > %g", int(seed), k, wr.norm(),
                      lp.max_angular_speed_deg_s);
      }
      for (int i = 0; i < 3 && k >= 2; ++i) {
        ck_assert_msg(std::fabs(a[i]) <= lp.max_accel_mm_s2 * rel + ea,
                      "seed %d cycle %d axis %d: accel %.4f > %g", int(seed), k, i, a[i],
                      lp.max_accel_mm_s2);
        ck_assert_msg(std::fabs(al[i]) <= lp.max_angular_accel_deg_s2 * rel + eal,
                      "seed %d cycle %d axis %d: angular accel %.4f > %g", int(seed), k, i, al[i],
                      lp.max_angular_accel_deg_s2);
      }
      for (int i = 0; i < 3 && k >= 3; ++i) {
        ck_assert_msg(std::fabs(jk[i]) <= lp.max_jerk_mm_s3 * rel + ej,
                      "seed %d cycle %d axis %d: jerk %.2f > %g (dt %g ms)", int(seed), k, i, jk[i],
                      lp.max_jerk_mm_s3, dt * 1e3);
        ck_assert_msg(std::fabs(jr[i]) <= lp.max_angular_jerk_deg_s3 * rel + ejr,
                      "seed %d cycle %d axis %d: angular jerk %.2f > %g", int(seed), k, i, jr[i],
                      lp.max_angular_jerk_deg_s3);
      }
      // A halt (disengage or stale pose) stops within what the limits allow from where it began.
      const bool halted = !g.engaged() || g.state() == GuidanceState::kHalted;
      if (halted && !halting && k >= 2) {
        halting = true;
        halt_checked = false;
        still_cycles = 0;
        halt_from = x1;
        for (int i = 0; i < 3; ++i)
          halt_allow[i] = std::fabs(
              ContinuousStopDistance(v1[i], a1[i], lp.max_accel_mm_s2, lp.max_jerk_mm_s3));
      }
      still_cycles = v.norm() < 1e-3 + 2 * ev ? still_cycles + 1 : 0;
      if (halting && halted && !halt_checked && still_cycles == 3) {  // it has stopped
        halt_checked = true;
        for (int i = 0; i < 3; ++i) {
          const double went = std::fabs(x[i] - halt_from[i]);
          // One cycle of reaction at up to 12 ms, and the quantization.
          const double margin = std::fabs(v1[i]) * 0.012 + lp.max_accel_mm_s2 * 1.5e-4 + 1e-3;
          ck_assert_msg(went <= halt_allow[i] + margin,
                        "seed %d cycle %d axis %d: halt took %.4f mm, the limits allow %.4f",
                        int(seed), k, i, went, halt_allow[i]);
        }
        ++halts_checked;
      }
      if (!halted) halting = false;
      x1 = x, v1 = v, a1 = a, r1 = rv, w1 = wr, al1 = al;
      ev1 = ev, ea1 = ea, ew1 = ew, eal1 = eal;
    }
  }
  ck_assert_msg(halts_checked >= 20, "only %d halts checked", halts_checked);
}
GST_END_TEST;

static Suite* guidance_suite(void) {
  Suite* s = suite_create("guidance");
  TCase* tc = tcase_create("general");
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_registration_file);
  tcase_add_test(tc, test_params_validated);
  tcase_add_test(tc, test_follows_displacement_in_base_frame);
  tcase_add_test(tc, test_workspace_box);
  tcase_add_test(tc, test_speed_accel_jerk_limits);
  tcase_add_test(tc, test_moving_target_followed_without_lag);
  tcase_add_test(tc, test_late_answers_held);
  tcase_add_test(tc, test_wire_properties);
  tcase_add_test(tc, test_rotation_limit_wrap_and_gimbal);
  tcase_add_test(tc, test_stale_pose_halts_smoothly_and_resumes_without_jump);
  tcase_add_test(tc, test_reanchor_waits_for_settled_rates);
  tcase_add_test(tc, test_engage_disengage);
  tcase_add_test(tc, test_relative_mode_sums_to_absolute);
  tcase_add_test(tc, test_non_finite_and_absurd_inputs);
  return s;
}

GST_CHECK_MAIN(guidance);
