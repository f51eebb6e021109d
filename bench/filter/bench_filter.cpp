// posefilter benchmark: the seed's nine 1-D Kalman filters against the IMM error-state filter on
// the virtual rig's hand-like trajectory (lib/render/trajectory.h, "hand"), both fed the same
// measurements in the same run and queried at every 4 ms robot instant.
//
// Measurements: one pose per 20 ms exposure, stereo-like noise at 0.75 m (x, y 0.02 mm, depth
// 0.05 mm; 0.03 deg tilt, 0.02 deg about the viewing axis), arriving 20-40 ms after exposure,
// with occasional outliers (1 % position 2-15 mm, 0.5 % rotation 3-20 deg), 1 % lost poses and
// one 0.5 s loss of the marker. Figures against the ground truth at the queried instant:
//   RMS / max position error, RMS rotation error, rest jitter (std of the output while the
//   marker is still, from 200 ms after it stopped), overshoot at stops (error along the motion
//   that just ended, max in [-0.1, +0.3] s around each stop of >= 0.3 s), the added lag (time
//   shift that best aligns the output with the truth while moving) and the time per query.
//
// The seed's q and r are tuned by grid search on a different random seed (training run):
// position q, r minimise the position RMS; the sine/cosine q, r the rotation RMS.
//
// bench_filter [--seconds S] [--random-seed N] [--train-random-seed N] [--tune-eskf] [--ahead MS]
// (--seed and --train-seed are the old names). --ahead: each query, and its truth, that far past
// the robot instant, as rsisink asks (~52 ms: two cycles and the lead time).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <initializer_list>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "core/kuka_rotation.h"
#include "core/pose_eigen.h"
#include "filter/eskf.h"
#include "filter/pose_filter.h"
#include "render/trajectory.h"

namespace {

using sg::FilterConfig;
using sg::FilterModel;
constexpr int64_t kMs = 1000000;
constexpr int64_t kTick = 4 * kMs, kFrame = 20 * kMs;
// --ahead: queries (and the truth they are held against) this far past each robot instant, as
// rsisink asks (two cycles and the lead time, ~52 ms); 0: the instant itself.
int64_t g_ahead_ns = 0;

struct Sim {
  std::vector<sg::MarkerPose> meas;
  std::vector<int64_t> arrival;
  std::vector<sg::BodyPose> truth;  // at every 4 ms tick
  int64_t duration_ns = 0;
};

Sim Simulate(const sg::Trajectory& traj, double seconds, uint64_t seed, bool outliers) {
  Sim s;
  s.duration_ns = static_cast<int64_t>(seconds * 1e9);
  std::mt19937_64 rng(seed * 7919 + 17);
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  const double sp[3] = {0.02, 0.02, 0.05};                                            // mm
  const double sr[3] = {sg::DegToRad(0.03), sg::DegToRad(0.03), sg::DegToRad(0.02)};  // rad
  const int64_t loss_from = s.duration_ns / 2, loss_to = loss_from + 500 * kMs;
  int64_t last_arrival = 0;
  for (int64_t t = 0; t < s.duration_ns; t += kFrame) {
    const sg::BodyPose b = traj.At(t);
    sg::MarkerPose m;
    m.pts_ns = t;
    m.sequence = t / kFrame;
    Eigen::Vector3d p = b.position_mm;
    Eigen::Vector3d rv = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) {
      p[k] += sp[k] * n(rng);
      rv[k] = sr[k] * n(rng);
      m.covariance[k * 7] = sp[k] * sp[k];
      m.covariance[(3 + k) * 7] = std::pow(sg::RadToDeg(sr[k]), 2);
    }
    const double draw = u(rng);
    const Eigen::Vector3d dir = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
    if (outliers && draw < 0.01) p += dir * (2 + 13 * u(rng));
    if (outliers && draw >= 0.01 && draw < 0.015) rv += dir * sg::DegToRad(3 + 17 * u(rng));
    m.valid = !(outliers && ((draw > 0.99) || (t >= loss_from && t < loss_to)));
    const Eigen::Quaterniond q = (sg::ExpRotation(rv) * b.orientation).normalized();
    m.position_mm = {p.x(), p.y(), p.z()};
    m.orientation = {q.w(), q.x(), q.y(), q.z()};
    int64_t arrival = t + 20 * kMs + static_cast<int64_t>(20 * kMs * u(rng));
    arrival = std::max(arrival, last_arrival + kMs);  // one streaming thread: arrivals in order
    last_arrival = arrival;
    s.meas.push_back(m);
    s.arrival.push_back(arrival);
  }
  for (int64_t t = 0; t < s.duration_ns; t += kTick) s.truth.push_back(traj.At(t + g_ahead_ns));
  return s;
}

struct Result {
  double pos_rms = 0, pos_max = 0, rot_rms = 0, jit_pos = 0, jit_rot = 0;
  double jit_pos_steady = 0, jit_rot_steady = 0;
  double over_mean = 0, over_max = 0, lag_ms = 0;
  double q_median_ns = 0, q_p99_ns = 0;
  int unusable = 0, stops = 0;
  uint64_t rejected = 0;
};

Eigen::Vector3d P(const sg::PoseState& s) {
  return {s.position_mm.x, s.position_mm.y, s.position_mm.z};
}
Eigen::Quaterniond Q(const sg::PoseState& s) { return sg::ToEigen(s.orientation); }

Result Run(const FilterConfig& cfg, const Sim& sim, const sg::Trajectory& traj, bool full) {
  sg::PoseFilter f(cfg);
  const size_t n = sim.truth.size();
  std::vector<sg::PoseState> out(n);
  std::vector<double> qtime;
  if (full) qtime.reserve(n);
  size_t next = 0;
  for (size_t i = 0; i < n; ++i) {
    const int64_t t = static_cast<int64_t>(i) * kTick;
    while (next < sim.meas.size() && sim.arrival[next] <= t) {
      f.Update(sim.meas[next], sim.arrival[next]);
      ++next;
    }
    if (full) {
      const auto a = std::chrono::steady_clock::now();
      out[i] = f.Query(t + g_ahead_ns);
      const auto b = std::chrono::steady_clock::now();
      qtime.push_back(std::chrono::duration<double, std::nano>(b - a).count());
    } else {
      out[i] = f.Query(t + g_ahead_ns);
    }
  }
  Result r;
  r.rejected = f.rejected();
  const size_t warm = 1000 * kMs / kTick;
  std::vector<char> moving(n, 0), use(n, 0);
  double sp = 0, sr = 0;
  int cnt = 0;
  for (size_t i = warm; i < n; ++i) {
    const sg::BodyPose& a = sim.truth[i - 1];
    const sg::BodyPose& b = sim.truth[i];
    moving[i] = (a.position_mm - b.position_mm).norm() > 1e-9 ||
                a.orientation.angularDistance(b.orientation) > 1e-12;
    if (!out[i].usable()) {
      ++r.unusable;
      continue;
    }
    use[i] = 1;
    const double ep = (P(out[i]) - b.position_mm).norm();
    const double er = sg::AngleBetweenDeg(Q(out[i]), b.orientation);
    sp += ep * ep;
    sr += er * er;
    r.pos_max = std::max(r.pos_max, ep);

    ++cnt;
  }
  r.pos_rms = std::sqrt(sp / std::max(cnt, 1));
  r.rot_rms = std::sqrt(sr / std::max(cnt, 1));
  if (!full) return r;

  // Rest jitter and overshoot, per still period.
  double jp0 = 0, jr0 = 0, jp1 = 0, jr1 = 0;
  int jn0 = 0, jn1 = 0;
  double over_sum = 0;
  for (size_t i = warm; i < n;) {
    if (moving[i]) {
      ++i;
      continue;
    }
    size_t j = i;
    while (j < n && !moving[j]) ++j;
    for (int w = 0; w < 2; ++w) {
      const size_t settle = i + (w == 0 ? 200 : 500) * kMs / kTick;
      double& jp = w == 0 ? jp0 : jp1;
      double& jr = w == 0 ? jr0 : jr1;
      int& jn = w == 0 ? jn0 : jn1;
      if (settle + 10 < j) {
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        int m = 0;
        for (size_t k = settle; k < j; ++k)
          if (use[k]) mean += P(out[k]), ++m;
        if (m > 10) {
          mean /= m;
          const Eigen::Quaterniond q0 = Q(out[(settle + j) / 2]);
          Eigen::Vector3d rmean = Eigen::Vector3d::Zero();
          for (size_t k = settle; k < j; ++k)
            if (use[k]) rmean += sg::LogRotation(Q(out[k]) * q0.conjugate());
          rmean /= m;
          for (size_t k = settle; k < j; ++k)
            if (use[k]) {
              jp += (P(out[k]) - mean).squaredNorm();
              jr += (sg::LogRotation(Q(out[k]) * q0.conjugate()) - rmean).squaredNorm();
              ++jn;
            }
        }
      }
    }
    const size_t back = 100 * kMs / kTick;
    if (j - i >= 300 * kMs / kTick && i > back) {
      const Eigen::Vector3d d = sim.truth[i].position_mm - sim.truth[i - back].position_mm;
      if (d.norm() > 1.0) {
        double worst = 0;
        for (size_t k = i - back; k < std::min(j, i + 300 * kMs / kTick); ++k)
          if (use[k])
            worst = std::max(worst, (P(out[k]) - sim.truth[k].position_mm).dot(d.normalized()));
        over_sum += worst;
        r.over_max = std::max(r.over_max, worst);
        ++r.stops;
      }
    }
    i = j;
  }
  r.jit_pos = std::sqrt(jp0 / std::max(jn0, 1));
  r.jit_rot = sg::RadToDeg(std::sqrt(jr0 / std::max(jn0, 1)));
  r.jit_pos_steady = std::sqrt(jp1 / std::max(jn1, 1));
  r.jit_rot_steady = sg::RadToDeg(std::sqrt(jr1 / std::max(jn1, 1)));
  r.over_mean = over_sum / std::max(r.stops, 1);

  // Added lag: the shift that best aligns the output with the truth while moving.
  double best = 1e300;
  for (int tau = -40; tau <= 120; ++tau) {
    double s = 0;
    int c = 0;
    for (size_t i = warm; i < n; i += 2)
      if (moving[i] && use[i]) {
        s += (P(out[i]) -
              traj.At(static_cast<int64_t>(i) * kTick + g_ahead_ns - tau * kMs).position_mm)
                 .squaredNorm();
        ++c;
      }
    if (c && s / c < best) best = s / c, r.lag_ms = tau;
  }
  std::sort(qtime.begin(), qtime.end());
  r.q_median_ns = qtime[qtime.size() / 2];
  r.q_p99_ns = qtime[qtime.size() * 99 / 100];
  return r;
}

void Print(const char* name, const Result& r) {
  std::printf(
      "%-22s %8.3f %8.2f %8.3f %8.4f %8.4f %8.4f %8.4f %8.3f %8.3f %6.0f %8.0f %8.0f %6llu %5d\n",
      name, r.pos_rms, r.pos_max, r.rot_rms, r.jit_pos, r.jit_rot, r.jit_pos_steady,
      r.jit_rot_steady, r.over_mean, r.over_max, r.lag_ms, r.q_median_ns, r.q_p99_ns,
      (unsigned long long)r.rejected, r.unusable);
}

void Header() {
  std::printf("%-22s %8s %8s %8s %8s %8s %8s %8s %8s %8s %6s %8s %8s %6s %5s\n", "model", "pos_rms",
              "pos_max", "rot_rms", "jit_pos", "jit_rot", "jitS_pos", "jitS_rot", "over_avg",
              "over_max", "lag", "q_med", "q_p99", "reject", "unus");
  std::printf("%-22s %8s %8s %8s %8s %8s %8s %8s %8s %8s %6s %8s %8s %6s %5s\n", "", "mm", "mm",
              "deg", "mm", "deg", "mm", "deg", "mm", "mm", "ms", "ns", "ns", "", "");
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 120;
  uint64_t seed = 1, train_seed = 2;
  bool tune_eskf = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--seconds") && i + 1 < argc)
      seconds = std::atof(argv[++i]);
    else if ((!std::strcmp(argv[i], "--random-seed") || !std::strcmp(argv[i], "--seed")) &&
             i + 1 < argc)
      seed = std::atoll(argv[++i]);
    else if ((!std::strcmp(argv[i], "--train-random-seed") ||
              !std::strcmp(argv[i], "--train-seed")) &&
             i + 1 < argc)
      train_seed = std::atoll(argv[++i]);
    else if (!std::strcmp(argv[i], "--tune-eskf"))
      tune_eskf = true;
    else if (!std::strcmp(argv[i], "--ahead") && i + 1 < argc)
      g_ahead_ns = static_cast<int64_t>(std::atof(argv[++i]) * 1e6);
    else {
      std::fprintf(stderr,
                   "usage: %s [--seconds S] [--random-seed N] [--train-random-seed N] "
                   "[--tune-eskf] [--ahead MS]\n",
                   argv[0]);
      return 2;
    }
  }
  auto traj = sg::MakeTrajectory("hand:random-seed=" + std::to_string(seed));
  auto train_traj = sg::MakeTrajectory("hand:random-seed=" + std::to_string(train_seed));
  std::printf("trajectory %s, %.0f s; seed model tuned on %s\n", traj->Describe().c_str(), seconds,
              train_traj->Describe().c_str());
  const Sim train = Simulate(*train_traj, std::min(seconds, 60.0), train_seed, true);

  // --- Tune the seed fairly: grid search on the training run ---
  FilterConfig seed_cfg;
  seed_cfg.model = FilterModel::kSeed;
  const double qs[] = {1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 1, 3, 10, 30, 100, 300, 1000};
  const double rs[] = {1e-4, 1e-3, 1e-2, 1e-1, 1};
  double best_p = 1e300, best_r = 1e300;
  FilterConfig tuned = seed_cfg;
  for (double q : qs)
    for (double r : rs) {
      FilterConfig c = seed_cfg;
      c.seed_q_position = q;
      c.seed_r_position = r;
      c.seed_q_angle = q * 1e-6;  // the same dynamics for sin/cos at ~1 rad per 1000 mm
      c.seed_r_angle = r * 1e-6;
      const Result res = Run(c, train, *train_traj, false);
      if (res.pos_rms < best_p)
        best_p = res.pos_rms, tuned.seed_q_position = q, tuned.seed_r_position = r;
    }
  const double qa[] = {1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2};
  const double ra[] = {1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4};
  for (double q : qa)
    for (double r : ra) {
      FilterConfig c = tuned;
      c.seed_q_angle = q;
      c.seed_r_angle = r;
      const Result res = Run(c, train, *train_traj, false);
      if (res.rot_rms < best_r)
        best_r = res.rot_rms, tuned.seed_q_angle = q, tuned.seed_r_angle = r;
    }
  std::printf(
      "seed tuned on the training run: q_pos=%g (mm/s)^2 r_pos=%g mm^2 (pos RMS %.3f mm), "
      "q_ang=%g r_ang=%g (rot RMS %.3f deg)\n",
      tuned.seed_q_position, tuned.seed_r_position, best_p, tuned.seed_q_angle, tuned.seed_r_angle,
      best_r);

  if (tune_eskf) {
    // The grid the eskf defaults were chosen from (training run only): one row per pair.
    Header();
    using Field = double FilterConfig::*;
    auto grid = [&](const char* label, Field fa, std::initializer_list<double> as, Field fb,
                    std::initializer_list<double> bs) {
      for (double va : as)
        for (double vb : bs) {
          FilterConfig c;
          c.*fa = va;
          c.*fb = vb;
          char name[64];
          std::snprintf(name, sizeof name, label, va, vb);
          Print(name, Run(c, train, *train_traj, true));
        }
    };
    grid("eps %.3f spread %.0f", &FilterConfig::outlier_prior, {0, 0.001, 0.01, 0.05},
         &FilterConfig::outlier_sigma_mm, {2, 5, 10});
    grid("gate %.0f jerk %.0f", &FilterConfig::gate, {16, 22, 30}, &FilterConfig::move_jerk_noise,
         {3000, 5000, 7000, 10000, 20000});
    grid("ang quiet %.2f jerk %.0f", &FilterConfig::quiet_angular_noise, {0.02, 0.05},
         &FilterConfig::move_angular_jerk_noise, {300, 600, 1000, 2000, 5000});
    grid("fresh %.0f damping %.0f", &FilterConfig::fresh_age_ms, {40, 60},
         &FilterConfig::damping_ms, {10, 20, 40});
    grid("sojourn %.0f quiet %.2f", &FilterConfig::mode_sojourn_ms, {2000, 5000, 20000, 100000},
         &FilterConfig::quiet_accel_noise, {0.01, 0.03, 0.1});
    return 0;
  }

  for (int pass = 0; pass < 2; ++pass) {
    const bool outliers = pass == 0;
    const Sim sim = Simulate(*traj, seconds, seed, outliers);
    std::printf("\n%s (%zu measurements, %zu queries at 4 ms):\n",
                outliers ? "with outliers, lost poses and a 0.5 s loss" : "clean measurements",
                sim.meas.size(), sim.truth.size());
    Header();
    const Result rs_ = Run(tuned, sim, *traj, true);
    Print("seed (tuned)", rs_);
    FilterConfig seed_default;
    seed_default.model = FilterModel::kSeed;
    Print("seed (element default)", Run(seed_default, sim, *traj, true));
    const Result re = Run(FilterConfig{}, sim, *traj, true);
    Print("eskf (default)", re);
    // The adaptivity choice: the IMM without its smooth moving model, each model alone (no
    // IMM), and one CV model with a middle noise.
    FilterConfig two;
    two.smooth_jerk_noise = 0;
    Print("eskf, two models", Run(two, sim, *traj, true));
    FilterConfig single;
    single.fixed_model = 1;
    Print("eskf moving model only", Run(single, sim, *traj, true));
    single.fixed_model = 0;
    Print("eskf quiet model only", Run(single, sim, *traj, true));
    single.quiet_accel_noise = 300;
    single.quiet_angular_noise = 100;
    Print("eskf one CV, q=300", Run(single, sim, *traj, true));
    FilterConfig noext;
    noext.fresh_age_ms = 0;
    noext.damping_ms = 0;
    Print("eskf, no extrapolation", Run(noext, sim, *traj, true));
    std::printf(
        "ratio seed/eskf: position RMS %.1fx, rotation RMS %.1fx, rest jitter %.1fx (pos) "
        "%.1fx (rot), overshoot %.1fx, lag %.0f vs %.0f ms, query %.0f vs %.0f ns\n",
        rs_.pos_rms / re.pos_rms, rs_.rot_rms / re.rot_rms, rs_.jit_pos / re.jit_pos,
        rs_.jit_rot / re.jit_rot, rs_.over_mean / std::max(re.over_mean, 1e-9), rs_.lag_ms,
        re.lag_ms, rs_.q_median_ns, re.q_median_ns);
  }
  // Query time while the streaming thread updates 50x faster than the camera (1 ms): the query
  // never waits for the update (seqlock snapshot; the seed takes a short mutex).
  {
    const Sim sim = Simulate(*traj, 20, seed, true);
    for (FilterModel model : {FilterModel::kSeed, FilterModel::kEskf}) {
      FilterConfig c = model == FilterModel::kSeed ? tuned : FilterConfig{};
      sg::PoseFilter f(c);
      std::atomic<bool> stop{false};
      std::atomic<int64_t> now{0};
      std::thread streaming([&] {
        for (size_t i = 0; !stop.load(); i = (i + 1) % sim.meas.size()) {
          if (i == 0) f.Reset();
          f.Update(sim.meas[i], sim.arrival[i]);
          now = sim.meas[i].pts_ns;
          std::this_thread::sleep_for(std::chrono::milliseconds(1));
        }
      });
      std::vector<double> ns;
      for (int i = 0; i < 20000; ++i) {
        const int64_t t = now.load() + 30 * kMs;
        const auto a = std::chrono::steady_clock::now();
        f.Query(t);
        ns.push_back(
            std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - a).count());
        if (i % 8 == 0) std::this_thread::sleep_for(std::chrono::microseconds(50));
      }
      stop = true;
      streaming.join();
      std::sort(ns.begin(), ns.end());
      std::printf("query while updating, %s: median %.0f ns, p99 %.0f ns, max %.0f ns\n",
                  sg::FilterModelName(model), ns[ns.size() / 2], ns[ns.size() * 99 / 100],
                  ns.back());
    }
  }
  return 0;
}
