// Deterministic closed-loop replay of a virtual-cell run: the run's triangulated poses, at the
// instants they reached posefilter, go through the filter (lib/filter), rsisink's cycle
// (lib/robot: the pose-at query lead-time ahead, Guidance) and krc4-sim's robot model
// (lib/rsi) in simulated time, on the run's own 4 ms cycle grid and engage cycle. The figures
// are cell-report's (the demo's summary), so the live run and each replayed setting are compared
// on the same poses, the same dropouts and the same truth: what the live demo cannot do, since
// no two of its runs see the same frames.
//
// What the replay leaves out: rendering and vision (it reuses their output), the host's timing
// (no late answers: every cycle is answered on time), POSCORR's clamp (rsisink's own limits are
// inside it). Logs written before the pose log's "covariance" column (2026-12-21) have only its
// 1-sigma figures; then depth gets 2.5x the lateral sigma along the viewing ray, and the filter
// states differ from posefilter's logged ones by ~0.06 mm / 2 mm/s RMS (up to 1 mm / 30 mm/s),
// enough to move the following error's max by several mm. CheckFilter prints that difference
// for each run first; compare settings with each other in one replay, and trust the live
// figure only where the difference is small.
//
//   loop_replay [--set "key=value ..."]... [--keep DIR] RUN_DIR...
// RUN_DIR: a demo's OUT (truth.csv, poses.csv, robot.csv, stats.txt, latency.csv, cycles.csv).
// Each --set is one more arm beside the defaults; keys: FilterConfig fields (fresh_age_ms,
// horizon_ms, damping_ms, move_jerk_noise, move_angular_jerk_noise, smooth_jerk_noise,
// smooth_angular_jerk_noise, mode_sojourn_ms, quiet_accel_noise, timing_noise_ms, gate,
// max_age_ms) and lead_ms (rsisink lead-time). --keep writes each arm's robot.csv and cycle log
// under DIR/<run>-<arm>/.
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "cell_report.h"
#include "core/kuka_rotation.h"
#include "core/latency_log.h"
#include "core/pose_csv.h"
#include "core/pose_eigen.h"
#include "core/wire.h"
#include "filter/pose_filter.h"
#include "filter/pose_log.h"
#include "loop/loop_sim.h"
#include "robot/guidance.h"
#include "robot/registration.h"

namespace {

struct Arm {
  std::string name = "defaults";
  sg::FilterConfig filter;
  double lead_ms = -1;           // -1: the robot model's follow delay, as rsisink's default
  bool one_cycle_short = false;  // the query of rsisink before 2026-12-21 (one_cycle_short=1)
};

bool SetKey(Arm* arm, const std::string& key, double v) {
  sg::FilterConfig& c = arm->filter;
  static const std::map<std::string, double sg::FilterConfig::*> fields = {
      {"fresh_age_ms", &sg::FilterConfig::fresh_age_ms},
      {"horizon_ms", &sg::FilterConfig::horizon_ms},
      {"damping_ms", &sg::FilterConfig::damping_ms},
      {"move_jerk_noise", &sg::FilterConfig::move_jerk_noise},
      {"move_angular_jerk_noise", &sg::FilterConfig::move_angular_jerk_noise},
      {"smooth_jerk_noise", &sg::FilterConfig::smooth_jerk_noise},
      {"smooth_angular_jerk_noise", &sg::FilterConfig::smooth_angular_jerk_noise},
      {"mode_sojourn_ms", &sg::FilterConfig::mode_sojourn_ms},
      {"quiet_accel_noise", &sg::FilterConfig::quiet_accel_noise},
      {"timing_noise_ms", &sg::FilterConfig::timing_noise_ms},
      {"gate", &sg::FilterConfig::gate},
      {"max_age_ms", &sg::FilterConfig::max_age_ms},
  };
  if (key == "lead_ms") {
    arm->lead_ms = v;
    return true;
  }
  if (key == "one_cycle_short") {
    arm->one_cycle_short = v != 0;
    return true;
  }
  auto it = fields.find(key);
  if (it == fields.end()) return false;
  c.*(it->second) = v;
  return true;
}

struct Run {
  std::string dir;
  // Poses on CLOCK_MONOTONIC (arrival_ns) in arrival order, base_ns = sg-run's base_time_ns,
  // the cycles and start pose from krc4-sim's rows.
  sg::LoopSimInput in;
  size_t exact_covariance = 0;      // poses whose log row held the whole covariance
  std::vector<sg::PoseRow> cycles;  // krc4-sim's rows (their IPOC text for the output files)
};

std::string Extra(const sg::PoseRow& r, const char* key) {
  auto it = r.extra.find(key);
  return it == r.extra.end() ? std::string() : it->second;
}

double Num(const std::string& s) { return s.empty() ? NAN : std::strtod(s.c_str(), nullptr); }

// Reads what the replay needs; throws std::runtime_error naming the file.
Run ReadRun(const std::string& dir) {
  Run run;
  run.dir = dir;
  {
    const auto stats = sg::ReadKeyValues(dir + "/stats.txt");
    auto it = stats.find("base_time_ns");
    if (it == stats.end()) throw std::runtime_error(dir + "/stats.txt: no base_time_ns");
    run.in.base_ns = std::stoll(it->second);
  }
  // CLOCK_REALTIME - CLOCK_MONOTONIC, from the truth (both clocks of one instant).
  const std::vector<sg::PoseRow> truth = sg::ReadPoseCsv(dir + "/truth.csv");
  if (truth.empty()) throw std::runtime_error(dir + "/truth.csv: empty");
  const int64_t real_minus_mono = int64_t(truth[0].t_ns) - std::stoll(Extra(truth[0], "mono_ns"));
  // When each pose's filtered state left posefilter (sg-run --latency "state,PTS,realtime").
  std::map<uint64_t, int64_t> out_real;
  sg::ForEachLatencyRow(dir + "/latency.csv",
                        [&](const std::string& kind, const std::vector<long long>& v) {
                          if (kind == "state") out_real.emplace(uint64_t(v[0]), int64_t(v[1]));
                        });
  for (const sg::PoseRow& r : sg::ReadPoseCsv(dir + "/poses.csv")) {
    sg::LoopSimInput::Measurement m;
    sg::MarkerPose& p = m.pose;
    p.pts_ns = r.t_ns;
    p.valid = r.valid;
    p.sequence = std::strtoull(Extra(r, "sequence").c_str(), nullptr, 10);
    p.flags = uint32_t(std::strtoul(Extra(r, "flags").c_str(), nullptr, 10));
    p.position_mm = r.position_mm;
    p.orientation = r.orientation;
    p.residual_mm = Num(Extra(r, "residual_mm"));
    p.reproj_px = Num(Extra(r, "reproj_px"));
    const double sp = Num(Extra(r, "sigma_pos_mm")), sr = Num(Extra(r, "sigma_rot_deg"));
    if (sg::ParseCovariance(Extra(r, "covariance"), &p.covariance)) {
      ++run.exact_covariance;
    } else if (std::isfinite(sp) && std::isfinite(sr)) {
      // A log from before the covariance column: RMS over the axes -> lateral s, depth 2.5 s
      // along the viewing ray (the rig's baseline against its distance): 3 sp^2 = (2 + 6.25) s^2.
      const double k2 = 6.25;
      const double lat2 = 3 * sp * sp / (2 + k2);
      const Eigen::Vector3d u = sg::ToEigen(r.position_mm).normalized();
      const Eigen::Matrix3d c =
          lat2 * (Eigen::Matrix3d::Identity() - u * u.transpose()) + k2 * lat2 * u * u.transpose();
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) p.covariance[i * 6 + j] = c(i, j);
      p.covariance[21] = p.covariance[28] = p.covariance[35] = sr * sr;
    }
    auto it = out_real.find(r.t_ns);
    // Without a latency row: the median pose arrives ~2 ms after its pair's PTS.
    m.arrival_ns = it != out_real.end() ? it->second - real_minus_mono
                                        : int64_t(r.t_ns) + run.in.base_ns + 2000000;
    run.in.measurements.push_back(m);
  }
  std::stable_sort(
      run.in.measurements.begin(), run.in.measurements.end(),
      [](const sg::LoopSimInput::Measurement& a, const sg::LoopSimInput::Measurement& b) {
        return a.arrival_ns < b.arrival_ns;
      });
  run.cycles = sg::ReadPoseCsv(dir + "/robot.csv");
  if (run.cycles.empty()) throw std::runtime_error(dir + "/robot.csv: empty");
  const char* cmd[6] = {"cmd_x", "cmd_y", "cmd_z", "cmd_a", "cmd_b", "cmd_c"};
  for (int i = 0; i < 6; ++i) run.in.start[i] = Num(Extra(run.cycles[0], cmd[i]));
  for (const sg::PoseRow& row : run.cycles)
    run.in.cycles.push_back(
        {std::stoll(Extra(row, "ipoc")) * 1000000, Num(Extra(row, "send.Engage")) > 0.5});
  return run;
}

// The replay of one run with one arm; writes robot.csv and cycles.csv into out_dir. Returns the
// poses its filter rejected as outliers (each run's poses are all real: a setting that rejects
// more throws measurements away).
uint64_t Replay(const Run& run, const Arm& arm, const std::string& out_dir) {
  const sg::LoopSimInput& in = run.in;
  sg::LoopSimSettings set;
  set.filter = arm.filter;
  set.filter.frame_period_ms = 20;  // posefilter takes it from the caps: the rig's 50 fps
  set.registration = sg::LoadRegistration("data/virtual-cell/registration.yml");
  set.lead_ms = arm.lead_ms;
  set.ahead_correction_ms = arm.one_cycle_short ? -set.cycle_ms : 0;
  sg::LoopSimStats stats;
  const std::vector<sg::LoopSimCycle> sim = sg::SimulateLoop(in, set, &stats);

  sg::PoseCsvWriter robot_csv(out_dir + "/robot.csv",
                              {"cycle", "ipoc", "answer", "answer_us", "send.Engage"});
  robot_csv.set_flush_every_row(false);
  std::FILE* cyc = std::fopen((out_dir + "/cycles.csv").c_str(), "w");
  if (!cyc) throw std::runtime_error(out_dir + "/cycles.csv: cannot create");
  std::fprintf(cyc, "ipoc,mono_ns,state,limits\n");
  for (size_t k = 0; k < sim.size(); ++k) {
    const std::array<double, 6>& a = sim[k].actual;
    sg::PoseRow out;
    out.t_ns = k * 4000000ull;
    out.valid = true;
    out.position_mm = {a[0], a[1], a[2]};
    out.orientation = sg::ToQuat(sg::QuaternionFromAbc({a[3], a[4], a[5]}));
    const std::string ipoc = Extra(run.cycles[k], "ipoc");
    robot_csv.Write(out, {std::to_string(k), ipoc, "ok", "50", in.cycles[k].engage ? "1" : "0"});
    std::fprintf(cyc, "%s,%lld,%s,%u\n", ipoc.c_str(), static_cast<long long>(in.cycles[k].t_ns),
                 sg::GuidanceStateName(sim[k].state), sim[k].limits);
  }
  std::fclose(cyc);
  if (!robot_csv.Flush()) throw std::runtime_error(robot_csv.error());
  return stats.rejected;
}

// How closely the replayed filter reproduces the live one: its state after each measurement
// against posefilter's logged state (states.csv) for the same pose.
void CheckFilter(const Run& run) {
  std::map<uint64_t, sg::PoseRow> live;
  for (sg::PoseRow& r : sg::ReadPoseCsv(run.dir + "/states.csv")) live.emplace(r.t_ns, r);
  sg::FilterConfig fc;
  fc.frame_period_ms = 20;
  sg::PoseFilter filter(fc);
  double dp2 = 0, dv2 = 0, dpmax = 0, dvmax = 0;
  size_t n = 0;
  for (const sg::LoopSimInput::Measurement& m : run.in.measurements) {
    const sg::PoseState st = filter.Update(m.pose, uint64_t(m.arrival_ns - run.in.base_ns));
    auto it = live.find(st.t_ns);
    if (it == live.end() || !st.usable() || !it->second.valid) continue;
    const Eigen::Vector3d dp = sg::ToEigen(st.position_mm) - sg::ToEigen(it->second.position_mm);
    const Eigen::Vector3d v(Num(Extra(it->second, "vx")), Num(Extra(it->second, "vy")),
                            Num(Extra(it->second, "vz")));
    const double dv = (sg::ToEigen(st.velocity_mm_s) - v).norm();
    dp2 += dp.squaredNorm();
    dv2 += dv * dv;
    dpmax = std::max(dpmax, dp.norm());
    dvmax = std::max(dvmax, dv);
    ++n;
  }
  std::printf(
      "%s: replayed filter vs live states, %zu states: position RMS %.4f max %.4f mm, "
      "velocity RMS %.2f max %.2f mm/s (%zu of %zu poses with their whole covariance)\n",
      run.dir.c_str(), n, std::sqrt(dp2 / std::max<size_t>(n, 1)), dpmax,
      std::sqrt(dv2 / std::max<size_t>(n, 1)), dvmax, run.exact_covariance,
      run.in.measurements.size());
}

sg::CellReport Analyse(const std::string& run_dir, const std::string& robot_dir) {
  sg::CellRunFiles f;
  f.truth = run_dir + "/truth.csv";
  f.poses = run_dir + "/poses.csv";
  f.stats = run_dir + "/stats.txt";
  f.latency = run_dir + "/latency.csv";
  f.registration = "data/virtual-cell/registration.yml";
  f.robot = robot_dir + "/robot.csv";
  f.cycle_log = robot_dir + "/cycles.csv";
  return sg::AnalyseCellRun(f);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<Arm> arms(1);
  std::vector<std::string> dirs;
  std::string keep;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--set" && i + 1 < argc) {
      Arm arm;
      arm.name = argv[++i];
      std::istringstream s(arm.name);
      std::string kv;
      while (s >> kv) {
        const size_t eq = kv.find('=');
        if (eq == std::string::npos ||
            !SetKey(&arm, kv.substr(0, eq), std::strtod(kv.c_str() + eq + 1, nullptr))) {
          std::fprintf(stderr, "loop_replay: bad setting '%s'\n", kv.c_str());
          return 2;
        }
      }
      arms.push_back(arm);
    } else if (a == "--keep" && i + 1 < argc) {
      keep = argv[++i];
    } else if (!a.empty() && a[0] != '-') {
      dirs.push_back(a);
    } else {
      std::fprintf(stderr,
                   "usage: loop_replay [--set \"key=value ...\"]... [--keep DIR] RUN_DIR...\n");
      return 2;
    }
  }
  if (dirs.empty()) {
    std::fprintf(stderr, "loop_replay: no run directory\n");
    return 2;
  }
  std::vector<std::vector<sg::CellReport>> results(arms.size() + 1);
  std::vector<uint64_t> rejected(arms.size() + 1, 0);  // per arm, summed over the runs
  std::printf("following error at zero lag, RMS / max mm (best-fit lag ms), per run\n");
  for (const std::string& dir : dirs) {
    try {
      const Run run = ReadRun(dir);
      CheckFilter(run);
      results[0].push_back(Analyse(dir, dir));
      for (size_t a = 0; a < arms.size(); ++a) {
        std::string out = keep.empty() ? std::string("/tmp") : keep;
        out += "/replay-" + std::to_string(::getpid()) + "-" + std::to_string(a);
        mkdir(out.c_str(), 0755);
        rejected[a + 1] += Replay(run, arms[a], out);
        results[a + 1].push_back(Analyse(dir, out));
        if (keep.empty()) {
          std::remove((out + "/robot.csv").c_str());
          std::remove((out + "/cycles.csv").c_str());
          rmdir(out.c_str());
        }
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "loop_replay: %s: %s\n", dir.c_str(), e.what());
      return 1;
    }
  }
  for (size_t a = 0; a <= arms.size(); ++a) {
    const char* name = a == 0 ? "live run" : arms[a - 1].name.c_str();
    double rms = 0, mx = 0;
    std::printf("  %-40s", name);
    for (const sg::CellReport& r : results[a]) {
      std::printf("  %5.2f / %5.2f (%+3.0f)", r.follow_zero_mm.rms, r.follow_zero_mm.max, r.lag_ms);
      rms += r.follow_zero_mm.rms;
      mx += r.follow_zero_mm.max;
    }
    const double n = double(results[a].size());
    std::printf("   mean %5.2f / %5.2f", rms / n, mx / n);
    if (a > 0) std::printf(", %.1f poses rejected per run", double(rejected[a]) / n);
    std::printf("\n");
  }
  return 0;
}
