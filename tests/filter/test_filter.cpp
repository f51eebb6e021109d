// Filter math (lib/filter): convergence, lag, angle wraps, outliers, re-init, staleness, const
// prediction, late measurements, the seed baseline's documented behaviour, the seqlock, the
// re-timing of arrival stamps onto the frame grid, the smooth moving model's calmer prediction.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <random>
#include <thread>

#include "core/kuka_rotation.h"
#include "filter/eskf.h"
#include "filter/frame_clock.h"
#include "filter/pose_filter.h"
#include "filter/pose_log.h"
#include "filter/seed_filter.h"
#include "filter/seqlock.h"
#include "sgtest.h"

namespace {

constexpr uint64_t kMs = 1000000;
constexpr uint64_t kFrame = 20 * kMs;

Eigen::Vector3d P(const sg::PoseState &s) {
  return {s.position_mm.x, s.position_mm.y, s.position_mm.z};
}
Eigen::Quaterniond Q(const sg::PoseState &s) {
  return {s.orientation.w, s.orientation.x, s.orientation.y, s.orientation.z};
}

sg::MarkerPose Pose(uint64_t t, const Eigen::Vector3d &p, const Eigen::Quaterniond &q) {
  sg::MarkerPose m;
  m.pts_ns = t;
  m.sequence = t / kFrame;
  m.valid = true;
  m.position_mm = {p.x(), p.y(), p.z()};
  m.orientation = {q.w(), q.x(), q.y(), q.z()};
  return m;
}

// A measurement with stereo-like noise (sigma_p mm per axis, sigma_r deg per axis).
struct Noise {
  std::mt19937 rng{42};
  std::normal_distribution<double> n{0.0, 1.0};
  double sp = 0.03, sr = 0.03;
  sg::MarkerPose operator()(uint64_t t, const Eigen::Vector3d &p, const Eigen::Quaterniond &q) {
    const Eigen::Vector3d dp(n(rng), n(rng), n(rng));
    const Eigen::Vector3d dr(n(rng), n(rng), n(rng));
    return Pose(t, p + sp * dp, sg::ExpRotation(sg::DegToRad(sr) * dr) * q);
  }
};

double Trace3(const sg::PoseState &s, int first) {
  return s.covariance[first * 7] + s.covariance[(first + 1) * 7] + s.covariance[(first + 2) * 7];
}

const Eigen::Vector3d kP0(10.0, -20.0, 750.0);
const Eigen::Quaterniond kQ0 = sg::QuaternionFromAbc({30, -20, 170});

}  // namespace

GST_START_TEST(test_static_converges) {
  sg::PoseFilter f;
  Noise noise;
  sg::PoseState first, last;
  double sq_err_late = 0;
  for (int i = 0; i < 150; ++i) {
    const uint64_t t = 1000 * kMs + i * kFrame;
    sg::PoseState s = f.Update(noise(t, kP0, kQ0), t);
    if (i == 1) first = s;
    last = s;
    if (i >= 100) sq_err_late += (P(s) - kP0).squaredNorm() / 50;
  }
  ck_assert_int_eq(static_cast<int>(last.status), static_cast<int>(sg::PoseStatus::kFresh));
  // Three axes of 0.03 mm noise: a single measurement is 0.052 mm RMS off; the filter far less.
  ck_assert_msg(std::sqrt(sq_err_late) < 0.03, "static RMS error %.4f mm", std::sqrt(sq_err_late));
  ck_assert(sg::AngleBetweenDeg(Q(last), kQ0) < 0.02);
  ck_assert_msg(Trace3(last, 0) < 0.5 * Trace3(first, 0), "position covariance %.3g -> %.3g",
                Trace3(first, 0), Trace3(last, 0));
  ck_assert(Trace3(last, 3) < 0.5 * Trace3(first, 3));
  // Velocity estimate at rest is tiny, so the 4 ms predictions do not jitter.
  SG_ASSERT_NEAR(
      Eigen::Vector3d(last.velocity_mm_s.x, last.velocity_mm_s.y, last.velocity_mm_s.z).norm(), 0.0,
      0.2);
}
GST_END_TEST;

GST_START_TEST(test_constant_velocity_no_lag) {
  sg::PoseFilter f;
  Noise noise;
  noise.sp = noise.sr = 0.01;
  const Eigen::Vector3d v(250.0, -100.0, 50.0);  // mm/s
  const Eigen::Vector3d w = sg::DegToRad(40.0) * Eigen::Vector3d(0.3, 1, -0.5).normalized();
  auto truth_p = [&](uint64_t t) { return kP0 + v * (t * 1e-9); };
  auto truth_q = [&](uint64_t t) { return sg::ExpRotation(w * (t * 1e-9)) * kQ0; };
  uint64_t t = 0;
  for (int i = 0; i < 100; ++i, t += kFrame)
    f.Update(noise(t, truth_p(t), truth_q(t)), t + 30 * kMs);
  const uint64_t last = t - kFrame;
  // Robot instants 20..56 ms after the newest exposure: the latency the filter must bridge.
  for (uint64_t dt = 20 * kMs; dt <= 56 * kMs; dt += 4 * kMs) {
    const sg::PoseState s = f.Query(last + dt);
    ck_assert(s.usable());
    ck_assert_msg((P(s) - truth_p(last + dt)).norm() < 0.1, "lag %.3f mm at +%llu ms",
                  (P(s) - truth_p(last + dt)).norm(), (unsigned long long)(dt / kMs));
    ck_assert(sg::AngleBetweenDeg(Q(s), truth_q(last + dt)) < 0.05);
  }
  const sg::PoseState s = f.Query(last);
  SG_ASSERT_NEAR(s.velocity_mm_s.x, v.x(), 2.0);
  SG_ASSERT_NEAR(s.velocity_mm_s.y, v.y(), 2.0);
  SG_ASSERT_NEAR(s.angular_velocity_deg_s.y, sg::RadToDeg(w.y()), 0.5);
}
GST_END_TEST;

// rsisink asks for the pose ~52 ms past its query, 70-90 ms past the newest pose. The smooth
// moving model keeps that prediction calm in steady motion: what the motion generator tracks
// jumps less at each new pose and lies closer to the truth than with two models.
struct PredictionFigures {
  double rms = 0, jump = 0;  // mm: error against the truth; RMS second difference per 4 ms
};
static PredictionFigures PredictAhead(const sg::FilterConfig &cfg) {
  sg::PoseFilter f(cfg);
  Noise noise;                      // 0.03 mm, 0.03 deg
  const double w = 2 * M_PI / 5.0;  // a figure-eight of 5 s, ~200 mm/s at its centre
  auto truth = [&](uint64_t t) {
    const double s = t * 1e-9;
    return Eigen::Vector3d(kP0 + Eigen::Vector3d(150 * std::sin(w * s), 80 * std::sin(2 * w * s),
                                                 30 * std::sin(w * s + 1)));
  };
  PredictionFigures r;
  double e2 = 0, j2 = 0;
  int n = 0, nj = 0;
  Eigen::Vector3d prev[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  uint64_t next = 0;
  for (uint64_t now = 0; now < 30000 * kMs; now += 4 * kMs) {
    while (next + 30 * kMs <= now) {  // each pose arrives 30 ms after its exposure
      f.Update(noise(next, truth(next), kQ0), next + 30 * kMs);
      next += kFrame;
    }
    const uint64_t at = now + 52 * kMs;
    const sg::PoseState s = f.Query(at);
    if (now < 2000 * kMs || !s.usable()) continue;
    e2 += (P(s) - truth(at)).squaredNorm();
    ++n;
    if (n > 2) j2 += (P(s) - 2 * prev[1] + prev[0]).squaredNorm(), ++nj;
    prev[0] = prev[1];
    prev[1] = P(s);
  }
  r.rms = std::sqrt(e2 / std::max(n, 1));
  r.jump = std::sqrt(j2 / std::max(nj, 1));
  return r;
}

GST_START_TEST(test_smooth_model_steadies_the_prediction) {
  sg::FilterConfig two;
  two.smooth_jerk_noise = 0;
  const PredictionFigures a = PredictAhead(two), b = PredictAhead(sg::FilterConfig{});
  std::printf("prediction 52 ms ahead: two models RMS %.3f mm, jump %.3f mm; three %.3f, %.3f\n",
              a.rms, a.jump, b.rms, b.jump);
  ck_assert_msg(b.rms < 0.75 * a.rms, "RMS %.3f vs %.3f mm", b.rms, a.rms);
  ck_assert_msg(b.jump < 0.6 * a.jump, "jump %.3f vs %.3f mm", b.jump, a.jump);
}
GST_END_TEST;

// Sweeps one KUKA angle through a range at 60 deg/s; the output must follow without a jump.
static void SweepAngle(int axis, double from, double to, bool seed) {
  sg::FilterConfig cfg;
  cfg.model = seed ? sg::FilterModel::kSeed : sg::FilterModel::kEskf;
  sg::PoseFilter f(cfg);
  Noise noise;
  const double rate = 60.0;  // deg/s
  const int n = static_cast<int>(std::abs(to - from) / rate * 50) + 1;
  auto abc_at = [&](int i) {
    double v = from + (to - from) * i / (n - 1);
    sg::KukaAbc abc{20, 10, -30};
    (axis == 0 ? abc.a_deg : axis == 1 ? abc.b_deg : abc.c_deg) = v;
    return sg::QuaternionFromAbc(abc);
  };
  Eigen::Quaterniond prev_out;
  double max_step = 0, max_err = 0;
  for (int i = 0; i < n; ++i) {
    const uint64_t t = i * kFrame;
    sg::PoseState s = f.Update(noise(t, kP0, abc_at(i)), t);
    if (seed) s = f.Query(t);  // the seed answers the robot: predict on each request
    if (i > 10) {
      max_step = std::max(max_step, sg::AngleBetweenDeg(Q(s), prev_out));
      max_err = std::max(max_err, sg::AngleBetweenDeg(Q(s), abc_at(i)));
    }
    prev_out = Q(s);
  }
  // A frame moves 1.2 deg; a wrap artefact would be tens of degrees.
  ck_assert_msg(max_step < 2.5, "axis %d: step of %.2f deg", axis, max_step);
  ck_assert_msg(max_err < (seed ? 3.0 : 0.3), "axis %d: error %.2f deg", axis, max_err);
}

GST_START_TEST(test_angle_wraps) {
  SweepAngle(0, 150, 210, false);            // A through 180
  SweepAngle(0, -150, -210, false);          // A through -180
  SweepAngle(2, 150, 210, false);            // C through 180
  SweepAngle(1, 70, 110, false);             // B through +90 (gimbal lock)
  SweepAngle(1, -70, -110, false);           // B through -90
  SweepAngle(1, 179 - 60, 179 + 60, false);  // B through 180 (the representation flips)
  SweepAngle(0, 150, 210, true);             // the seed's sine/cosine filters handle the A wrap too
  SweepAngle(2, 150, 210, true);
}
GST_END_TEST;

GST_START_TEST(test_outlier_rejected) {
  sg::PoseFilter f;
  Noise noise;
  const Eigen::Vector3d v(200.0, 0.0, 0.0);
  uint64_t t = 0;
  for (int i = 0; i < 60; ++i, t += kFrame) f.Update(noise(t, kP0 + v * (t * 1e-9), kQ0), t);
  const sg::PoseState before = f.Query(t);
  // 8 mm off: far outside the 6-DoF gate (even of the moving model) but inside the jump limit.
  sg::MarkerPose bad = noise(t, kP0 + v * (t * 1e-9) + Eigen::Vector3d(0, 8, 0), kQ0);
  sg::PoseState s = f.Update(bad, t);
  ck_assert(s.flags & sg::kStateOutlierRejected);
  ck_assert(!(s.flags & sg::kStateJumpRejected));
  ck_assert_msg((P(s) - P(before)).norm() < 1e-9, "a rejected pose moved the state");
  ck_assert_uint_eq(f.rejected(), 1);
  // A rotation outlier too.
  t += kFrame;
  bad =
      noise(t, kP0 + v * (t * 1e-9), sg::ExpRotation(Eigen::Vector3d(0, 0, sg::DegToRad(8))) * kQ0);
  s = f.Update(bad, t);
  ck_assert(s.flags & sg::kStateOutlierRejected);
  // The next good pose is accepted and clears the flags.
  t += kFrame;
  s = f.Update(noise(t, kP0 + v * (t * 1e-9), kQ0), t);
  ck_assert_uint_eq(s.flags, 0);
  ck_assert((P(s) - (kP0 + v * (t * 1e-9))).norm() < 0.1);
  // At rest a 1.5 mm jump is an outlier for the mode-aware test, though a loose chi-square gate
  // (the moving model would explain it) lets it through.
  {
    sg::FilterConfig loose;
    loose.gate = 1e6;
    for (double eps : {0.01, 0.0}) {
      loose.outlier_prior = eps;
      sg::PoseFilter r(loose);
      uint64_t tr = 0;
      for (; tr < 100 * kFrame; tr += kFrame) r.Update(noise(tr, kP0, kQ0), tr);
      const sg::PoseState jump = r.Update(noise(tr, kP0 + Eigen::Vector3d(1.5, 0, 0), kQ0), tr);
      ck_assert_msg(((jump.flags & sg::kStateOutlierRejected) != 0) == (eps > 0), "eps %g", eps);
    }
  }
  // The hard limits work without the statistical gate.
  sg::FilterConfig cfg;
  cfg.gate = 0;
  cfg.outlier_prior = 0;
  sg::PoseFilter g(cfg);
  for (t = 0; t < 20 * kFrame; t += kFrame) g.Update(noise(t, kP0, kQ0), t);
  s = g.Update(noise(t, kP0 + Eigen::Vector3d(40, 0, 0), kQ0), t);
  ck_assert(s.flags & sg::kStateJumpRejected);
  ck_assert(!(s.flags & sg::kStateOutlierRejected));
  t += kFrame;
  s = g.Update(noise(t, kP0, sg::ExpRotation(Eigen::Vector3d(0.5, 0, 0)) * kQ0), t);
  ck_assert(s.flags & sg::kStateJumpRejected);
}
GST_END_TEST;

GST_START_TEST(test_reinit_after_rejections) {
  sg::FilterConfig cfg;
  cfg.reinit_after = 4;
  sg::PoseFilter f(cfg);
  Noise noise;
  uint64_t t = 0;
  for (int i = 0; i < 50; ++i, t += kFrame) f.Update(noise(t, kP0, kQ0), t);
  // The body "teleports" (e.g. a second marker took over): rejected, then re-initialised there.
  const Eigen::Vector3d moved = kP0 + Eigen::Vector3d(50, 0, 0);
  for (int i = 1; i <= 4; ++i, t += kFrame) {
    sg::PoseState s = f.Update(noise(t, moved, kQ0), t);
    ck_assert(s.flags & (sg::kStateJumpRejected | sg::kStateOutlierRejected));
    ck_assert_msg(((s.flags & sg::kStateReinitialised) != 0) == (i == 4), "rejection %d", i);
    if (i < 4) ck_assert((P(s) - kP0).norm() < 0.2);
    if (i == 4) ck_assert((P(s) - moved).norm() < 0.2);
  }
  for (int i = 0; i < 10; ++i, t += kFrame) {
    sg::PoseState s = f.Update(noise(t, moved, kQ0), t);
    ck_assert_uint_eq(s.flags, 0);
  }
  // Re-initialised during a fast move, the filter keeps moving (velocity from the rejected
  // poses of the new track) instead of restarting at rest.
  const Eigen::Vector3d v(400.0, 0.0, 0.0);
  const uint64_t t0 = t;
  Eigen::Vector3d offset(0, 0, 0);
  int reinits = 0;
  for (int i = 0; i < 60; ++i, t += kFrame) {
    if (i == 40) offset = Eigen::Vector3d(0, 40, 0);  // the track jumps and goes on moving
    sg::PoseState s = f.Update(noise(t, moved + offset + v * ((t - t0) * 1e-9), kQ0), t);
    if (s.flags & sg::kStateReinitialised) {
      ++reinits;
      ck_assert_msg(std::abs(s.velocity_mm_s.x - v.x()) < 20, "re-init velocity %.1f mm/s",
                    s.velocity_mm_s.x);
      const sg::PoseState ahead = f.Query(t + 40 * kMs);
      ck_assert((P(ahead) - (moved + offset + v * ((t + 40 * kMs - t0) * 1e-9))).norm() < 2.0);
    }
  }
  ck_assert(reinits >= 1);  // the jump (and the abrupt start of the move, a step in velocity)
  // A long gap (marker lost beyond max-age) also re-initialises, without a rejection. From one
  // pose the rates are unknown (zero): unsettled until the fourth pose of the new track, which
  // gives the velocity of a hand moving at 160 mm/s within 5 % (the first gives 0, the second
  // about 60 %).
  t += 500 * kMs;
  const Eigen::Vector3d hand_v(100, 120, 40);  // 162 mm/s
  const uint64_t t1 = t;
  sg::PoseState s = f.Update(noise(t, kP0, kQ0), t);
  ck_assert_uint_eq(s.flags, sg::kStateReinitialised | sg::kStateRatesUnsettled);
  ck_assert((P(s) - kP0).norm() < 0.2);
  ck_assert(f.Query(t).flags & sg::kStateRatesUnsettled);  // answers to pose-at carry it too
  for (int i = 2; i <= 5; ++i) {
    t += kFrame;
    s = f.Update(noise(t, kP0 + hand_v * ((t - t1) * 1e-9), kQ0), t);
    const bool settled = !(s.flags & sg::kStateRatesUnsettled);
    ck_assert_msg(settled == (i >= sg::EskfFilter::kRatesSettle), "pose %d: settled %d", i,
                  int(settled));
    const Eigen::Vector3d v(s.velocity_mm_s.x, s.velocity_mm_s.y, s.velocity_mm_s.z);
    if (settled)
      ck_assert_msg((v - hand_v).norm() < 0.05 * hand_v.norm(), "pose %d: %.1f mm/s off", i,
                    (v - hand_v).norm());
  }
}
GST_END_TEST;

GST_START_TEST(test_status_and_stale) {
  for (sg::FilterModel model : {sg::FilterModel::kEskf, sg::FilterModel::kSeed}) {
    sg::FilterConfig cfg;
    cfg.model = model;
    cfg.fresh_age_ms = 50;
    cfg.max_age_ms = 120;
    sg::PoseFilter f(cfg);
    ck_assert_int_eq(static_cast<int>(f.Query(0).status),
                     static_cast<int>(sg::PoseStatus::kInvalid));
    ck_assert(!f.Query(0).usable());
    Noise noise;
    uint64_t t = 0;
    for (int i = 0; i < 10; ++i, t += kFrame) f.Update(noise(t, kP0, kQ0), t);
    const uint64_t last = t - kFrame;
    // An invalid measurement (marker lost) does not refresh the filter.
    sg::MarkerPose lost;
    lost.pts_ns = t;
    sg::PoseState s = f.Update(lost, t);
    ck_assert(s.flags & sg::kStateMeasurementInvalid);
    ck_assert_uint_eq(s.measurement_ns, last);
    auto status_at = [&](uint64_t dt) { return f.Query(last + dt * kMs).status; };
    ck_assert(status_at(10) == sg::PoseStatus::kFresh);
    ck_assert(status_at(50) == sg::PoseStatus::kFresh);
    ck_assert(status_at(51) == sg::PoseStatus::kPredicted);
    ck_assert(status_at(120) == sg::PoseStatus::kPredicted);
    ck_assert(status_at(121) == sg::PoseStatus::kStale);
    ck_assert(!f.Query(last + 500 * kMs).usable());
    ck_assert_uint_eq(f.Query(last + 500 * kMs).measurement_ns, last);
  }
}
GST_END_TEST;

GST_START_TEST(test_prediction_is_const_and_damped) {
  sg::PoseFilter a, b;
  Noise na, nb;
  const Eigen::Vector3d v(300.0, 0.0, 0.0);
  uint64_t t = 0;
  for (int i = 0; i < 50; ++i, t += kFrame) {
    const sg::PoseState sa = a.Update(na(t, kP0 + v * (t * 1e-9), kQ0), t);
    // b is asked every 4 ms, a never: their states must stay identical.
    for (uint64_t q = t + 20 * kMs; q < t + 40 * kMs; q += 4 * kMs) b.Query(q);
    const sg::PoseState sb = b.Update(nb(t, kP0 + v * (t * 1e-9), kQ0), t);
    ck_assert(P(sa) == P(sb));
    ck_assert(Q(sa).coeffs() == Q(sb).coeffs());
  }
  const uint64_t last = t - kFrame;
  const sg::PoseState q1 = a.Query(last + 40 * kMs), q2 = a.Query(last + 40 * kMs);
  ck_assert(P(q1) == P(q2));
  ck_assert(q1.covariance == q2.covariance);
  // Beyond fresh-age the extrapolation slows down; beyond the horizon it stops and says so.
  const sg::FilterConfig cfg = a.config();
  const double x_fresh = a.Query(last + uint64_t(cfg.fresh_age_ms) * kMs).position_mm.x;
  const sg::PoseState far = a.Query(last + uint64_t(cfg.horizon_ms + 50) * kMs);
  ck_assert(far.flags & sg::kStateHorizonCapped);
  ck_assert(!(q1.flags & sg::kStateHorizonCapped));
  const double extra = far.position_mm.x - x_fresh;
  ck_assert_msg(extra > 0 && extra <= v.x() * cfg.damping_ms * 1e-3 + 0.5,
                "extrapolated %.2f mm past fresh-age", extra);
  SG_ASSERT_NEAR(far.velocity_mm_s.x, 0.0, 1e-9);
  SG_ASSERT_NEAR(far.position_mm.x,
                 a.Query(last + uint64_t(cfg.horizon_ms + 500) * kMs).position_mm.x, 1e-9);
  // The covariance of a prediction grows with its horizon.
  ck_assert(Trace3(a.Query(last + 100 * kMs), 0) > Trace3(a.Query(last), 0));
}
GST_END_TEST;

GST_START_TEST(test_late_measurement_refused_in_order) {
  Noise noise;
  std::vector<sg::MarkerPose> poses;
  const Eigen::Vector3d v(150.0, 50.0, 0.0);
  for (int i = 0; i < 40; ++i) {
    const uint64_t t = i * kFrame;
    poses.push_back(noise(t, kP0 + v * (t * 1e-9), kQ0));
  }
  sg::PoseFilter in_order, shuffled;
  for (const auto &m : poses) in_order.Update(m, m.pts_ns);
  for (size_t i = 0; i < poses.size(); ++i) {
    // Swap pairs 20/21 and 30/32: arrivals out of exposure order.
    size_t j = i == 20 ? 21 : i == 21 ? 20 : i == 30 ? 32 : i == 32 ? 30 : i;
    sg::PoseState s = shuffled.Update(poses[j], poses[j].pts_ns);
    ck_assert(!(s.flags & sg::kStateLateMeasurement));
  }
  const sg::PoseState a = in_order.Query(poses.back().pts_ns + 30 * kMs);
  const sg::PoseState b = shuffled.Query(poses.back().pts_ns + 30 * kMs);
  ck_assert_msg((P(a) - P(b)).norm() < 1e-9, "re-fused state differs by %.3g mm",
                (P(a) - P(b)).norm());
  // A duplicate and a measurement older than the replay window are dropped and say so.
  ck_assert(shuffled.Update(poses[35], poses[35].pts_ns).flags & sg::kStateLateMeasurement);
  ck_assert(shuffled.Update(poses[0], poses[0].pts_ns).flags & sg::kStateLateMeasurement);
  const sg::PoseState c = shuffled.Query(poses.back().pts_ns + 30 * kMs);
  ck_assert((P(c) - P(b)).norm() < 1e-12);
}
GST_END_TEST;

GST_START_TEST(test_seed_baseline_behaviour) {
  sg::FilterConfig cfg;
  cfg.model = sg::FilterModel::kSeed;
  sg::SeedFilter seed(cfg);
  const Eigen::Vector3d v(200.0, 0.0, 0.0);
  const uint64_t latency = 30 * kMs;
  uint64_t next_meas = 0;
  sg::PoseState s;
  uint64_t t = 0;
  // Robot every 4 ms; exact measurements every 20 ms, arriving 30 ms after exposure.
  for (; t < 3000 * kMs; t += 4 * kMs) {
    if (t >= next_meas + latency) {
      seed.Correct(Pose(next_meas, kP0 + v * (next_meas * 1e-9), kQ0), t);
      next_meas += kFrame;
    }
    s = seed.Query(t);
  }
  // Latency is not compensated: the seed trails the truth by about v * latency.
  const double lag_mm = (kP0 + v * (s.t_ns * 1e-9) - P(s)).x();
  ck_assert_msg(lag_mm > 0.5 * v.x() * latency * 1e-9, "seed lag %.2f mm", lag_mm);
  // Every request mutates it: a seed asked more often corrects differently.
  sg::SeedFilter a(cfg), b(cfg);
  a.Correct(Pose(0, kP0, kQ0), 0);
  b.Correct(Pose(0, kP0, kQ0), 0);
  a.Query(4 * kMs);
  a.Query(8 * kMs);
  b.Query(8 * kMs);
  a.Correct(Pose(20 * kMs, kP0 + Eigen::Vector3d(1, 0, 0), kQ0), 8 * kMs);
  b.Correct(Pose(20 * kMs, kP0 + Eigen::Vector3d(1, 0, 0), kQ0), 8 * kMs);
  ck_assert(a.Current().position_mm.x != b.Current().position_mm.x);
}
GST_END_TEST;

// Readers never see a half-written value.
GST_START_TEST(test_seqlock_no_torn_reads) {
  struct Big {
    double v[64];
  };
  sg::SeqlockSnapshot<Big> snap;
  std::atomic<bool> stop{false};
  std::atomic<long> torn{0}, reads{0};
  std::thread reader([&] {
    while (!stop.load()) {
      const Big b = snap.Load();
      for (int i = 1; i < 64; ++i)
        if (b.v[i] != b.v[0]) {
          ++torn;
          break;
        }
      ++reads;
    }
  });
  Big b;
  for (int k = 0; k < 200000; ++k) {
    for (double &x : b.v) x = k;
    snap.Store(b);
  }
  while (reads.load() < 1000) std::this_thread::yield();
  stop = true;
  reader.join();
  ck_assert_int_eq(torn.load(), 0);
  ck_assert_int_eq(static_cast<int>(snap.Load().v[63]), 199999);
}
GST_END_TEST;

// Queries from another thread while the streaming thread updates: always well-formed answers.
GST_START_TEST(test_concurrent_queries) {
  for (sg::FilterModel model : {sg::FilterModel::kEskf, sg::FilterModel::kSeed}) {
    sg::FilterConfig cfg;
    cfg.model = model;
    sg::PoseFilter f(cfg);
    Noise noise;
    std::atomic<bool> stop{false};
    std::atomic<long> bad{0}, n{0};
    std::atomic<uint64_t> now{0};
    std::thread robot([&] {
      while (!stop.load()) {
        const sg::PoseState s = f.Query(now.load() + 30 * kMs);
        const double qn = Q(s).norm();
        if (s.usable() &&
            (!P(s).allFinite() || std::abs(qn - 1) > 1e-9 || (P(s) - kP0).norm() > 200))
          ++bad;
        ++n;
      }
    });
    const Eigen::Vector3d v(100.0, 0.0, 0.0);
    for (uint64_t t = 0; t < 3000 * kFrame; t += kFrame) {
      f.Update(noise(t, kP0 + v * std::fmod(t * 1e-9, 1.0), kQ0), t + 30 * kMs);
      now = t;
    }
    while (n.load() < 1000) std::this_thread::yield();
    stop = true;
    robot.join();
    ck_assert_int_eq(bad.load(), 0);
  }
}
GST_END_TEST;

// Arrival = exposure + 12 ms + a delay like the virtual cell's (mostly under 2 ms, a quarter
// 2-9 ms, a few 9-16 ms), one frame in ten dropped.
struct Arrivals {
  std::mt19937 rng{7};
  std::uniform_real_distribution<double> u{0.0, 1.0};
  uint64_t Delay() {
    const double r = u(rng), x = u(rng);
    const double ms = 12 + (r < 0.7 ? 2 * x : r < 0.95 ? 2 + 7 * x : 9 + 7 * x);
    return uint64_t(ms * 1e6);
  }
  bool Dropped() { return u(rng) < 0.1; }
};

GST_START_TEST(test_frame_clock_envelope) {
  sg::FrameClock clock{int64_t(kFrame)};
  Arrivals arr;
  std::vector<double> err, raw;
  const uint64_t t0 = 5000 * kMs;
  for (int k = 0; k < 3000; ++k) {
    if (arr.Dropped()) continue;
    const uint64_t exposure = t0 + uint64_t(k) * kFrame, a = exposure + arr.Delay();
    const uint64_t t = clock.Retime(a);
    ck_assert_msg(t <= a, "re-timed after the arrival");
    if (k < sg::FrameClock::kWindowFrames) continue;
    err.push_back((double(t) - double(exposure + 12 * kMs)) / 1e6);
    raw.push_back((double(a) - double(exposure + 12 * kMs)) / 1e6);
  }
  auto within = [](const std::vector<double> &v, double lim) {
    return std::count_if(v.begin(), v.end(), [&](double x) { return std::fabs(x) <= lim; }) /
           double(v.size());
  };
  // The grid sits on the least delayed arrivals (0..2 ms over 12 ms): within 1 ms for 98 % of
  // the frames, where the raw stamps are within 1 ms for about a third only.
  ck_assert_msg(within(err, 1.0) > 0.98, "re-timed within 1 ms: %.3f", within(err, 1.0));
  ck_assert_msg(within(raw, 1.0) < 0.5, "raw within 1 ms: %.3f", within(raw, 1.0));
  // Time going back (a new segment) starts over: the arrivals are taken as they came until two
  // frames set the grid, which then holds.
  ck_assert_uint_eq(clock.Retime(t0), t0);
  ck_assert_uint_eq(clock.Retime(t0 + kFrame + 5 * kMs), t0 + kFrame + 5 * kMs);
  ck_assert_uint_eq(clock.Retime(t0 + 2 * kFrame), t0 + 2 * kFrame);
  ck_assert_uint_eq(clock.Retime(t0 + 3 * kFrame + 4 * kMs), t0 + 3 * kFrame);
  ck_assert_uint_eq(clock.Retime(t0 + 5 * kFrame + 9 * kMs), t0 + 5 * kFrame);  // one dropped
  // No period: no re-timing.
  sg::FrameClock off;
  ck_assert_uint_eq(off.Retime(t0 + 3), t0 + 3);
}
GST_END_TEST;

// A hand moving at 150 mm/s measured with arrival stamps: fused at the stamps, the jitter reads
// as motion; re-timed onto the frame grid (dejitter, period known), the velocity is right.
GST_START_TEST(test_dejitter_velocity) {
  auto velocity_error = [](bool dejitter) {
    sg::FilterConfig cfg;
    cfg.dejitter = dejitter;
    cfg.frame_period_ms = 20;
    sg::PoseFilter f(cfg);
    Noise noise;
    noise.sp = 0.02;
    Arrivals arr;
    const Eigen::Vector3d v(150, 0, 0);
    double ss = 0;
    int n = 0;
    for (int k = 0; k < 1000; ++k) {
      const uint64_t exposure = 1000 * kMs + uint64_t(k) * kFrame;
      if (arr.Dropped()) continue;
      const uint64_t a = exposure + arr.Delay();
      const sg::PoseState s = f.Update(noise(a, kP0 + v * (exposure * 1e-9), kQ0), a);
      if (k < 100) continue;
      ss += (Eigen::Vector3d(s.velocity_mm_s.x, s.velocity_mm_s.y, s.velocity_mm_s.z) - v)
                .squaredNorm();
      ++n;
    }
    return std::sqrt(ss / n);
  };
  const double with = velocity_error(true), without = velocity_error(false);
  std::printf("velocity error RMS: %.2f mm/s re-timed, %.2f mm/s at the arrival stamps\n", with,
              without);
  ck_assert_msg(with < 10, "re-timed: %.2f mm/s", with);
  ck_assert_msg(with < 0.5 * without, "re-timed %.2f vs %.2f mm/s", with, without);
}
GST_END_TEST;

// The pose log keeps the whole covariance, so that a run's poses replay through the filter as
// they ran (bench/loop/loop_replay): it reads back to %.6g, symmetric; malformed text is refused.
GST_START_TEST(test_pose_log_keeps_the_covariance) {
  std::array<double, 36> c{};
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) c[i * 6 + j] = i == j ? 1e-3 * (i + 1) : 1e-5 * (i + j + 1);
  ck_assert(sg::FormatCovariance(std::array<double, 36>{}).empty());
  const std::string text = sg::FormatCovariance(c);
  std::array<double, 36> back{};
  ck_assert_msg(sg::ParseCovariance(text, &back), "'%s' does not parse", text.c_str());
  for (int k = 0; k < 36; ++k) ck_assert(std::fabs(back[k] - c[k]) <= 1e-6 * std::fabs(c[k]));
  const std::array<double, 36> kept = back;
  for (const char *bad : {"", "1 2 3", "nan 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0",
                          "1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 1 7", "1 x"}) {
    ck_assert_msg(!sg::ParseCovariance(bad, &back), "'%s' parsed", bad);
    ck_assert(back == kept);
  }
  // Through a pose log file and the pose CSV reader.
  char path[] = "/tmp/sg-pose-log-XXXXXX";
  const int fd = mkstemp(path);
  ck_assert_int_ge(fd, 0);
  close(fd);
  {
    sg::PoseLog log(path);
    sg::MarkerPose m;
    m.valid = true;
    m.covariance = c;
    ck_assert(log.Write(m));
  }
  const std::vector<sg::PoseRow> rows = sg::ReadPoseCsv(path);
  unlink(path);
  ck_assert_uint_eq(rows.size(), 1);
  ck_assert(sg::ParseCovariance(rows[0].extra.at("covariance"), &back));
  ck_assert(std::fabs(back[1] - c[1]) <= 1e-6 * c[1]);
}
GST_END_TEST;

static Suite *filter_suite(void) {
  Suite *s = suite_create("filter");
  TCase *tc = tcase_create("general");
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_static_converges);
  tcase_add_test(tc, test_constant_velocity_no_lag);
  tcase_add_test(tc, test_angle_wraps);
  tcase_add_test(tc, test_outlier_rejected);
  tcase_add_test(tc, test_reinit_after_rejections);
  tcase_add_test(tc, test_status_and_stale);
  tcase_add_test(tc, test_prediction_is_const_and_damped);
  tcase_add_test(tc, test_late_measurement_refused_in_order);
  tcase_add_test(tc, test_seed_baseline_behaviour);
  tcase_add_test(tc, test_seqlock_no_torn_reads);
  tcase_add_test(tc, test_concurrent_queries);
  tcase_add_test(tc, test_frame_clock_envelope);
  tcase_add_test(tc, test_dejitter_velocity);
  tcase_add_test(tc, test_pose_log_keeps_the_covariance);
  tcase_add_test(tc, test_smooth_model_steadies_the_prediction);
  return s;
}

GST_CHECK_MAIN(filter);
