// The closed loop's headline figure as a deterministic suite check (lib/loop/loop_sim.h): the
// virtual cell's figure-eight at 150 mm/s peak, stereo-like pose noise, 20-40 ms from exposure to
// the filter, a three-frame detection dropout every 2 s and one of five frames, through
// posefilter's defaults, rsisink's cycle (two cycles + lead-time ahead, default limits, the demo's
// registration) and krc4-sim's robot model (3 cycles dead time, 10 Hz drives), in simulated
// time. The following error is the demo's: the robot's actual position against the hand through
// the registration, its median offset removed, from 0.5 s after engage.
#include <algorithm>
#include <cmath>
#include <random>

#include "core/data_path.h"
#include "core/kuka_rotation.h"
#include "filter/eskf.h"
#include "loop/loop_sim.h"
#include "loop_sim_trajectory.h"
#include "sgtest.h"

namespace {

constexpr int64_t kMs = 1000000;
// Measured (deterministic, the mean of three noise seeds, 10 s of following): RMS 0.764, max
// 3.956 mm; the old settings 4.590 mm RMS (x6.01). Deterministic, so the bounds sit close above:
// 1.25x the figures, and the ratio 2.5. What they catch: the filter without its smooth moving
// model (1.760 / 5.353 mm), jerk noise 10000, fresh-age 100. Before, the run engaged 12.8 s into
// its 14 s, so that 0.6 s of the engage's end were all it measured.
constexpr double kRmsBoundMm = 0.95, kMaxBoundMm = 4.95, kOldRatio = 2.5;

struct Figures {
  double rms = 0, max = 0;
};

struct Case {
  sg::LoopSimInput in;
  std::vector<Eigen::Vector3d> hand;  // per cycle, the hand at the cycle's instant (camera frame)
  size_t engage = 0;                  // first engaged cycle
};

Case MakeCase(uint64_t seed) {
  const int64_t seconds = 14, frame = 20 * kMs, tick = 4 * kMs;
  const int64_t start = 1000 * kMs;  // trajectory time at t = 0
  double period = 0;
  const std::vector<HandSample> frames =
      SampleFigureEight(150, start, frame, size_t(seconds * 1000 * kMs / frame), &period);
  const std::vector<HandSample> ticks =
      SampleFigureEight(150, start, tick, size_t((seconds * 1000 - 100) * kMs / tick), &period);

  Case c;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0, 1);
  std::uniform_real_distribution<double> u01(0, 1);
  const double sp[3] = {0.02, 0.02, 0.05}, sr = sg::DegToRad(0.03);
  int64_t last_arrival = 0;
  for (int64_t k = 0; k < int64_t(frames.size()); ++k) {
    const int64_t exposure = k * frame;
    const HandSample& b = frames[size_t(k)];
    sg::LoopSimInput::Measurement m;
    m.pose.pts_ns = uint64_t(exposure);
    m.pose.sequence = uint64_t(k);
    // Dropouts as the cell's: the pair arrives, without a marker.
    const bool dropped = (k % 100 >= 50 && k % 100 < 53) || (k >= 420 && k < 425);
    m.pose.valid = !dropped;
    m.pose.flags = dropped ? sg::kPoseNoMarker | sg::kPoseOneViewOnly : 0;
    Eigen::Vector3d p = b.position_mm, rv;
    for (int i = 0; i < 3; ++i) {
      p[i] += sp[i] * n01(rng);
      rv[i] = sr * n01(rng);
      m.pose.covariance[i * 7] = sp[i] * sp[i];
      m.pose.covariance[(3 + i) * 7] = std::pow(sg::RadToDeg(sr), 2);
    }
    const Eigen::Quaterniond q = (sg::ExpRotation(rv) * b.orientation).normalized();
    m.pose.position_mm = {p.x(), p.y(), p.z()};
    m.pose.orientation = {q.w(), q.x(), q.y(), q.z()};
    m.arrival_ns = std::max(exposure + 20 * kMs + int64_t(20 * kMs * u01(rng)), last_arrival + kMs);
    last_arrival = m.arrival_ns;
    c.in.measurements.push_back(m);
  }
  // Engage at the first crossing (phase 180 deg) at least 2 s in: the filter has settled, and
  // most of the run is following.
  int64_t engage_t = int64_t(period / 2 * 1e9) - start;
  while (engage_t < 2000 * kMs) engage_t += int64_t(period * 1e9);
  for (size_t k = 0; k < ticks.size(); ++k) {
    const int64_t t = int64_t(k) * tick;
    c.in.cycles.push_back({t, t >= engage_t});
    c.hand.push_back(ticks[k].position_mm);
  }
  c.engage = size_t((engage_t + tick - 1) / tick);
  c.in.start = {500, 0, 800, 180, 0, 180};
  return c;
}

Figures Follow(const Case& c, const sg::LoopSimSettings& s) {
  const std::vector<sg::LoopSimCycle> out = sg::SimulateLoop(c.in, s);
  const Eigen::Vector3d r0(out[c.engage].actual[0], out[c.engage].actual[1],
                           out[c.engage].actual[2]);
  std::vector<Eigen::Vector3d> err;
  for (size_t k = c.engage + 125; k < out.size(); ++k) {  // from 0.5 s after engage
    const Eigen::Vector3d r(out[k].actual[0], out[k].actual[1], out[k].actual[2]);
    err.push_back((r - r0) - s.registration.rotation * (c.hand[k] - c.hand[c.engage]));
  }
  Eigen::Vector3d median;
  for (int i = 0; i < 3; ++i) {
    std::vector<double> v;
    for (const auto& e : err) v.push_back(e[i]);
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    median[i] = v[v.size() / 2];
  }
  Figures f;
  for (const auto& e : err) {
    const double d = (e - median).norm();
    f.rms += d * d;
    f.max = std::max(f.max, d);
  }
  f.rms = std::sqrt(f.rms / double(err.size()));
  return f;
}

sg::LoopSimSettings Defaults() {
  sg::LoopSimSettings s;
  s.filter.frame_period_ms = 20;
  s.registration = sg::LoadRegistration(sg::DataFile("data/virtual-cell/registration.yml"));
  return s;
}

}  // namespace

// The defaults' figures, bounded at about twice what they measure, and against the settings
// before 2026-12-21 (fresh-age 100 / horizon 150 / damping 20 ms, jerk noise 3000, the query one
// cycle short) on the same poses.
GST_START_TEST(test_follows_at_zero_lag) {
  double rms_sum = 0, max_sum = 0, old_rms_sum = 0;
  for (uint64_t seed : {1, 2, 3}) {
    const Case c = MakeCase(seed);
    const Figures now = Follow(c, Defaults());
    sg::LoopSimSettings old = Defaults();
    old.filter.fresh_age_ms = 100;
    old.filter.horizon_ms = 150;
    old.filter.damping_ms = 20;
    old.filter.move_jerk_noise = 3000;
    old.ahead_correction_ms = -old.cycle_ms;
    const Figures before = Follow(c, old);
    std::printf(
        "seed %llu: following error at zero lag RMS %.3f max %.3f mm; old settings %.3f / "
        "%.3f mm\n",
        (unsigned long long)seed, now.rms, now.max, before.rms, before.max);
    rms_sum += now.rms;
    max_sum += now.max;
    old_rms_sum += before.rms;
  }
  const double rms = rms_sum / 3, max = max_sum / 3, old_rms = old_rms_sum / 3;
  std::printf("mean: RMS %.3f max %.3f mm; old settings RMS %.3f mm (x%.2f)\n", rms, max, old_rms,
              old_rms / rms);
  ck_assert_msg(rms < kRmsBoundMm, "zero-lag RMS %.3f mm (bound %.2f)", rms, kRmsBoundMm);
  ck_assert_msg(max < kMaxBoundMm, "zero-lag max %.3f mm (bound %.2f)", max, kMaxBoundMm);
  ck_assert_msg(old_rms > kOldRatio * rms, "old settings %.3f vs %.3f mm: the gain is gone",
                old_rms, rms);
}
GST_END_TEST;

static Suite* loop_sim_suite(void) {
  Suite* s = suite_create("loop_sim");
  TCase* tc = tcase_create("general");
  tcase_set_timeout(tc, 120);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_follows_at_zero_lag);
  return s;
}

GST_CHECK_MAIN(loop_sim);
