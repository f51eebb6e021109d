// The filter's headline claim as a suite-level check: on a hand-like motion, queried at every
// 4 ms robot instant with the measurements 20-40 ms late, the default filter beats the seed's
// nine 1-D filters (tuned by grid search on another trajectory) by a wide ratio. A short,
// deterministic form of bench/filter (which reports the long figures): no outliers, no loss.
//
// Not enough for the moving model's jerk noise (issue 15's mutant, 10000 -> 300): on these clean
// measurements the mutant still passed. That mutant is retired: with the smooth moving model the
// setting barely matters (docs/architecture.md, the mutation check).
#include <random>

#include "core/kuka_rotation.h"
#include "filter/eskf.h"
#include "filter/pose_filter.h"
#include "render/trajectory.h"
#include "sgtest.h"

namespace {

constexpr int64_t kMs = 1000000;
constexpr int64_t kTick = 4 * kMs, kFrame = 20 * kMs;
constexpr double kSeconds = 20;
// Measured (deterministic): filter 0.866 mm / 0.247 deg RMS, the tuned seed 3.26 mm / 0.709 deg,
// ratios 3.8x and 2.9x (jerk noise 1000; 0.62 mm at 10000, 0.46 at 3000: the lower noise trades
// this open-loop figure for a steadier velocity, which the closed loop needs, see
// filter_config.h). Bounds: about 1.5x the filter's error, the ratios' 2/3.
constexpr double kPosBoundMm = 1.3, kRotBoundDeg = 0.4, kPosRatio = 2.5, kRotRatio = 1.8;

struct Run {
  std::vector<sg::MarkerPose> meas;  // one per exposure, in arrival order
  std::vector<int64_t> arrival;
};

// Stereo-like noise at 0.75 m (x, y 0.02 mm, depth 0.05 mm; 0.03 deg, 0.02 deg about z).
Run Measure(const sg::Trajectory &traj, uint64_t seed) {
  Run r;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  const double sp[3] = {0.02, 0.02, 0.05};
  const double sr[3] = {0.03, 0.03, 0.02};
  int64_t last = 0;
  for (int64_t t = 0; t < kSeconds * 1e9; t += kFrame) {
    const sg::BodyPose b = traj.At(t);
    sg::MarkerPose m;
    m.pts_ns = t;
    m.sequence = t / kFrame;
    m.valid = true;
    Eigen::Vector3d rv;
    for (int k = 0; k < 3; ++k) {
      m.covariance[k * 7] = sp[k] * sp[k];
      m.covariance[(3 + k) * 7] = sr[k] * sr[k];
      rv[k] = sg::DegToRad(sr[k]) * n(rng);
    }
    const Eigen::Vector3d p =
        b.position_mm + Eigen::Vector3d(sp[0] * n(rng), sp[1] * n(rng), sp[2] * n(rng));
    const Eigen::Quaterniond q = (sg::ExpRotation(rv) * b.orientation).normalized();
    m.position_mm = {p.x(), p.y(), p.z()};
    m.orientation = {q.w(), q.x(), q.y(), q.z()};
    last = std::max(t + 20 * kMs + static_cast<int64_t>(20 * kMs * u(rng)), last + kMs);
    r.meas.push_back(m);
    r.arrival.push_back(last);
  }
  return r;
}

struct Error {
  double pos_rms = 0, rot_rms = 0;
};

// Error against the truth at every 4 ms query, after 1 s of warm-up.
Error Score(const sg::FilterConfig &cfg, const Run &run, const sg::Trajectory &traj) {
  sg::PoseFilter f(cfg);
  size_t next = 0;
  double sp = 0, sr = 0;
  int n = 0;
  for (int64_t t = 0; t < kSeconds * 1e9; t += kTick) {
    while (next < run.meas.size() && run.arrival[next] <= t) {
      f.Update(run.meas[next], run.arrival[next]);
      ++next;
    }
    const sg::PoseState s = f.Query(t);
    if (t < 1000 * kMs) continue;
    ck_assert_msg(s.usable(), "no usable prediction at %lld ms", (long long)(t / kMs));
    const sg::BodyPose b = traj.At(t);
    const Eigen::Vector3d p(s.position_mm.x, s.position_mm.y, s.position_mm.z);
    const Eigen::Quaterniond q(s.orientation.w, s.orientation.x, s.orientation.y, s.orientation.z);
    sp += (p - b.position_mm).squaredNorm();
    const double r = sg::AngleBetweenDeg(q, b.orientation);
    sr += r * r;
    ++n;
  }
  return {std::sqrt(sp / n), std::sqrt(sr / n)};
}

}  // namespace

GST_START_TEST(test_filter_beats_tuned_seed) {
  const auto traj = sg::MakeTrajectory("hand:random-seed=1");
  const auto train_traj = sg::MakeTrajectory("hand:random-seed=2");
  const Run run = Measure(*traj, 1), train = Measure(*train_traj, 2);

  // The seed gets its best position and angle noises on the training run (as bench_filter).
  sg::FilterConfig seed;
  seed.model = sg::FilterModel::kSeed;
  double best = 1e300;
  for (double q : {0.1, 1.0, 10.0, 100.0, 1000.0, 3000.0, 10000.0, 30000.0})
    for (double r : {1e-4, 1e-3, 1e-2, 1e-1}) {
      sg::FilterConfig c = seed;
      c.seed_q_position = q;
      c.seed_r_position = r;
      const double e = Score(c, train, *train_traj).pos_rms;
      if (e < best) best = e, seed.seed_q_position = q, seed.seed_r_position = r;
    }
  best = 1e300;
  for (double q : {1e-8, 1e-6, 1e-4, 1e-2})
    for (double r : {1e-8, 1e-6, 1e-4}) {
      sg::FilterConfig c = seed;
      c.seed_q_angle = q;
      c.seed_r_angle = r;
      const double e = Score(c, train, *train_traj).rot_rms;
      if (e < best) best = e, seed.seed_q_angle = q, seed.seed_r_angle = r;
    }

  const Error s = Score(seed, run, *traj);
  const Error e = Score(sg::FilterConfig{}, run, *traj);
  std::printf(
      "seed (q_pos %g, r_pos %g, q_ang %g, r_ang %g): position RMS %.3f mm, rotation RMS %.4f "
      "deg\nfilter: position RMS %.3f mm, rotation RMS %.4f deg\nratio seed/filter: position "
      "%.2fx, rotation %.2fx\n",
      seed.seed_q_position, seed.seed_r_position, seed.seed_q_angle, seed.seed_r_angle, s.pos_rms,
      s.rot_rms, e.pos_rms, e.rot_rms, s.pos_rms / e.pos_rms, s.rot_rms / e.rot_rms);
  ck_assert_msg(e.pos_rms < kPosBoundMm, "filter position RMS %.3f mm", e.pos_rms);
  ck_assert_msg(e.rot_rms < kRotBoundDeg, "filter rotation RMS %.4f deg", e.rot_rms);
  ck_assert_msg(s.pos_rms / e.pos_rms > kPosRatio, "position ratio %.2fx", s.pos_rms / e.pos_rms);
  ck_assert_msg(s.rot_rms / e.rot_rms > kRotRatio, "rotation ratio %.2fx", s.rot_rms / e.rot_rms);
}
GST_END_TEST;

static Suite *filter_vs_seed_suite(void) {
  Suite *s = suite_create("filter_vs_seed");
  TCase *tc = tcase_create("general");
  tcase_set_timeout(tc, 120);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_filter_beats_tuned_seed);
  return s;
}

GST_CHECK_MAIN(filter_vs_seed);
