// cell-report's analysis of one run's files, on a synthetic run whose figures are known: poses
// matched to the truth by exposure (sg-run --latency) rather than by arrival, the robot's
// following error at zero lag and at the best-fit lag with each segment's offset removed, and
// the cycles in which a limit acted (rsisink's cycle-log).
#include <sys/stat.h>

#include <cmath>
#include <fstream>

#include "cell_report.h"
#include "core/pose_csv.h"
#include "robot/guidance.h"
#include "robot/registration.h"
#include "sgtest.h"

namespace {

constexpr int64_t kMs = 1000000;
constexpr int64_t kMono0 = 1000000000000;       // truth frame 0 on CLOCK_MONOTONIC
constexpr int64_t kReal0 = 5000000000000000;    // ... on CLOCK_REALTIME (the frame stamp)
constexpr int64_t kBase = kMono0 - 1000000000;  // the pipeline's base time
constexpr double kAmp = 100, kPeriod = 3;       // hand: x = 100 sin(2 pi t / 3) mm
constexpr double kEngage = 1.0, kHide0 = 3.0, kHide1 = 4.0, kEnd = 6.0;  // s

Eigen::Vector3d Hand(double t) { return {kAmp * std::sin(2 * M_PI * t / kPeriod), 0, 800}; }

sg::PoseRow Row(uint64_t t_ns, bool valid, const Eigen::Vector3d& p) {
  sg::PoseRow r;
  r.t_ns = t_ns;
  r.valid = valid;
  r.position_mm = {p.x(), p.y(), p.z()};
  r.orientation = {1, 0, 0, 0};
  return r;
}

struct Run {
  std::string dir;
  sg::CellRunFiles files;
};

// Truth at 50 fps, hidden in [kHide0, kHide1); poses of every frame, the first 25 delivered 60
// ms after their exposure (a start-up backlog), the others 6 ms; frame 200's pose 0.5 mm off.
// The robot follows the hand `lag_ms` late with a different offset in each segment. With
// `missing_frame`, instant 1 has no truth row and no pose (no camera fired), as the fake rig
// writes it when both cameras skip an instant.
// With `reanchor_s` >= 0 the robot also holds still for `hold_s` before it (cycle log "halted";
// with `outage`, its second half "disengaged", as after a link outage until a fresh engage) and
// goes on with yet another offset, as rsisink does when it re-anchors.
Run MakeRun(double lag_ms, bool with_latency, bool missing_frame = false, double reanchor_s = -1,
            double hold_s = 0.04, bool outage = false) {
  Run run;
  run.dir = SgTempDir();
  sg::CellRunFiles& f = run.files;
  f.truth = run.dir + "/truth.csv";
  f.poses = run.dir + "/poses.csv";
  f.robot = run.dir + "/robot.csv";
  f.stats = run.dir + "/stats.txt";
  f.registration = SgSourcePath("data/virtual-cell/registration.yml");
  if (with_latency) f.latency = run.dir + "/latency.csv";
  f.cycle_log = run.dir + "/cycles.csv";
  std::ofstream(f.stats) << "seconds=6\nbase_time_ns=" << kBase << "\n";
  {
    sg::PoseCsvWriter truth(f.truth, {"frame", "t_traj_ns", "mono_ns", "skipped"});
    sg::PoseCsvWriter poses(f.poses);
    std::ofstream latency(run.dir + "/latency.csv");
    for (int k = 0; k * 0.02 < kEnd; ++k) {
      if (missing_frame && k == 1) continue;
      const double t = k * 0.02;
      const bool hidden = t >= kHide0 && t < kHide1;
      truth.Write(Row(uint64_t(kReal0 + k * 20 * kMs), !hidden, Hand(t)),
                  {std::to_string(k), std::to_string(k * 20 * kMs),
                   std::to_string(kMono0 + k * 20 * kMs), "0"});
      const int64_t arrival = kMono0 + k * 20 * kMs + (k < 25 ? 60 : 6) * kMs;
      const uint64_t pts = uint64_t(arrival - kBase);
      const Eigen::Vector3d p = Hand(t) + Eigen::Vector3d(k == 200 ? 0.5 : 0, 0, 0);
      poses.Write(Row(pts, !hidden, p));
      latency << "frame,0," << pts << "," << kReal0 + k * 20 * kMs << ","
              << kReal0 + k * 20 * kMs + 6 * kMs << "\n";
    }
  }
  const sg::Registration reg = sg::LoadRegistration(f.registration);
  sg::PoseCsvWriter robot(f.robot, {"cycle", "ipoc", "answer", "answer_us", "send.Engage"});
  std::ofstream cycles(f.cycle_log);
  cycles << "ipoc,mono_ns,state,limits,x,y,z,a,b,c\n";
  const Eigen::Vector3d start(500, 0, 800);
  Eigen::Vector3d held = start;
  for (int c = 0; c * 0.004 < kEnd; ++c) {
    const double t = c * 0.004;
    const int64_t mono = kMono0 + c * 4 * kMs;
    const bool hidden = t >= kHide0 && t < kHide1;
    Eigen::Vector3d offset = t < kHide1 ? Eigen::Vector3d(1, 2, 3) : Eigen::Vector3d(-7, 5, 0);
    const bool holding = reanchor_s >= 0 && t >= reanchor_s - hold_s && t < reanchor_s - 1e-9;
    const char* state = !holding                                        ? "tracking"
                        : outage && t >= reanchor_s - hold_s / 2 - 1e-9 ? "disengaged"
                                                                        : "halted";
    if (reanchor_s >= 0 && t >= reanchor_s - 1e-9) offset += Eigen::Vector3d(30, -20, 10);
    Eigen::Vector3d p = start;
    if (t >= kEngage)
      p = hidden || holding ? held
                            : Eigen::Vector3d(reg.rotation * Hand(t - lag_ms / 1000)) + offset;
    held = p;
    robot.Write(Row(uint64_t(c) * 4 * kMs, true, p), {std::to_string(c), std::to_string(mono / kMs),
                                                      "ok", "150", t >= kEngage ? "1" : "0"});
    uint32_t limits = 0;
    if (t >= 2.0 && t < 2.2 - 1e-9) limits = sg::kLimitBox;
    if (c == 1250) limits = sg::kLimitSpeed | sg::kLimitAccel;  // 5.0 s: after the window
    if (t >= 2.5 && t < 2.6 - 1e-9) limits = sg::kLimitAccel | sg::kLimitJerk;  // profile only
    cycles << mono / kMs << "," << mono << "," << state << "," << limits << ",0,0,0,0,0,0\n";
  }
  return run;
}

}  // namespace

GST_START_TEST(test_pose_error_by_exposure) {
  const Run run = MakeRun(40, true);
  const sg::CellReport r = sg::AnalyseCellRun(run.files);
  std::printf("%s", sg::FormatCellReport(r).c_str());
  ck_assert_uint_eq(r.poses_by_arrival, 0);
  ck_assert_uint_eq(r.poses_by_exposure, 250);  // 300 frames, 50 hidden
  // Exactly the truth, but the one pose put 0.5 mm off.
  SG_ASSERT_NEAR(r.pos_err_mm.max, 0.5, 1e-6);
  ck_assert_uint_eq(r.poses_over_limit, 1);
  ck_assert_uint_eq(r.pos_err_mm.n, 250);
  // The first step between truth rows is two periods: the match must not slip by a frame (it
  // did: 1.8 mm at the hand's speed instead of the 0.5 mm outlier).
  const sg::CellReport m = sg::AnalyseCellRun(MakeRun(40, true, true).files);
  ck_assert_uint_eq(m.poses_by_exposure, 249);
  SG_ASSERT_NEAR(m.pos_err_mm.max, 0.5, 1e-6);
  // The same poses matched by arrival: the late start-up poses count as errors of several mm
  // (209 mm/s x 54 ms beyond the fitted 6 ms), and a note says how they were matched.
  const sg::CellReport a = sg::AnalyseCellRun(MakeRun(40, false).files);
  ck_assert_uint_eq(a.poses_by_arrival, 250);
  ck_assert_msg(a.pos_err_mm.max > 5, "by arrival max %.2f mm", a.pos_err_mm.max);
  bool noted = false;
  for (const auto& n : a.notes) noted = noted || n.find("arrival") != std::string::npos;
  ck_assert(noted);
}
GST_END_TEST;

GST_START_TEST(test_following_error_at_zero_and_best_lag) {
  // A robot 40 ms late: at zero lag it is off by about the hand's speed x 40 ms (peak 209
  // mm/s -> 8.4 mm); at the best lag (40 ms) only the interpolation of the truth remains.
  const sg::CellReport r = sg::AnalyseCellRun(MakeRun(40, true).files);
  const double peak = kAmp * 2 * M_PI / kPeriod * 0.040;
  ck_assert_msg(r.follow_zero_mm.max > 0.7 * peak && r.follow_zero_mm.max < 1.3 * peak,
                "zero-lag max %.2f mm, expected about %.2f", r.follow_zero_mm.max, peak);
  ck_assert_msg(r.follow_zero_mm.rms > 0.3 * peak, "zero-lag RMS %.2f", r.follow_zero_mm.rms);
  SG_ASSERT_NEAR(r.lag_ms, 40, 4.1);
  ck_assert_msg(r.follow_err_mm.rms < 0.1, "best-lag RMS %.3f mm", r.follow_err_mm.rms);
  ck_assert_uint_gt(r.follow_zero_mm.n, 450);  // 1.5-3 s and 5.5-6 s of 4 ms cycles
  // The error at a lag asked for (the remote demo's one-way delay): 40 ms is where the robot is.
  Run asked = MakeRun(40, true);
  asked.files.also_lag_ms = 40;
  const sg::CellReport a = sg::AnalyseCellRun(asked.files);
  SG_ASSERT_NEAR(a.also_lag_ms, 40, 0);
  ck_assert_msg(a.follow_also_mm.rms < 0.1, "at 40 ms RMS %.3f mm", a.follow_also_mm.rms);
  ck_assert(sg::FormatCellReport(a).find("one-way delay") != std::string::npos);
  ck_assert(sg::FormatCellReport(r).find("one-way delay") == std::string::npos);
  // A robot on the hand at the same instant, with its own offset after the re-anchor: nothing
  // left once each segment's offset is removed.
  const sg::CellReport z = sg::AnalyseCellRun(MakeRun(0, true).files);
  ck_assert_msg(z.follow_zero_mm.max < 0.05, "zero-lag max %.3f mm", z.follow_zero_mm.max);
  SG_ASSERT_NEAR(z.lag_ms, 0, 4.1);
  ck_assert_uint_eq(z.reanchors.size(), 0);
  // A halt on a stale pose at 2 s (marker in view) re-anchors with a new offset: a segment of
  // its own, counted as such; without the split it read as 40 mm of following error.
  const sg::CellReport h = sg::AnalyseCellRun(MakeRun(0, true, false, 2.0).files);
  ck_assert_uint_eq(h.reanchors.size(), 1);
  ck_assert_uint_eq(h.reanchors_visible, 1);
  ck_assert_msg(h.follow_zero_mm.max < 0.05, "zero-lag max %.3f mm after a re-anchor",
                h.follow_zero_mm.max);
  // A link outage at 2 s: halted, then disengaged until a fresh engage 0.6 s later; the robot
  // held still meanwhile while the hand went on. One hold, one segment, one halt in view; the
  // held span is not following (counted, it read as tens of mm).
  const sg::CellReport o = sg::AnalyseCellRun(MakeRun(0, true, false, 2.6, 0.6, true).files);
  ck_assert_uint_eq(o.reanchors.size(), 1);
  ck_assert_uint_eq(o.holds.size(), 1);
  ck_assert_uint_eq(o.reanchors_visible, 1);
  ck_assert_msg(o.follow_zero_mm.max < 0.05, "zero-lag max %.3f mm around an outage",
                o.follow_zero_mm.max);
}
GST_END_TEST;

GST_START_TEST(test_limit_cycles_and_plot) {
  const Run run = MakeRun(40, true);
  sg::CellReport r = sg::AnalyseCellRun(run.files);
  ck_assert(r.have_cycle_log);
  // 2.0-2.2 s: 50 box cycles, counted (engage 1 s + 0.5 s); 5.0 s: one speed + acceleration
  // cycle within 1.5 s after the hidden window (not counted).
  ck_assert_uint_eq(r.limit_cycles, 51);
  ck_assert_uint_eq(r.limit_cycles_counted, 50);
  ck_assert_uint_eq(r.limit_by_kind["box"], 50);
  ck_assert_uint_eq(r.limit_by_kind["speed"], 1);
  // 2.5-2.6 s: 25 cycles with only the acceleration / jerk profile flags: counted apart, not
  // a limit cutting the motion, not shaded.
  ck_assert_uint_eq(r.shaped_cycles_counted, 25);
  ck_assert_uint_eq(r.limit_by_kind["accel"], 26);
  ck_assert_uint_eq(r.limit_by_kind["jerk"], 25);
  ck_assert_uint_eq(r.limit_by_kind.count("other"), 0);
  ck_assert_uint_eq(r.limit_spans.size(), 2);
  ck_assert(sg::FormatCellReport(r).find("cycles a limit cut the motion") != std::string::npos);
  // Without a cycle log the column is optional: the summary says it is unknown.
  sg::CellRunFiles f = run.files;
  f.cycle_log.clear();
  const sg::CellReport n = sg::AnalyseCellRun(f);
  ck_assert(!n.have_cycle_log);
  ck_assert(sg::FormatCellReport(n).find("unknown (no rsisink cycle-log)") != std::string::npos);
  // A cycle log without the limits column is a clear error naming it.
  std::ofstream(run.dir + "/bad.csv") << "ipoc,mono_ns\n1,2\n";
  f.cycle_log = run.dir + "/bad.csv";
  bool threw = false;
  try {
    sg::AnalyseCellRun(f);
  } catch (const std::runtime_error& e) {
    threw = std::string(e.what()).find("limits") != std::string::npos;
  }
  ck_assert(threw);
  // The plot: matplotlib draws it from the series cell-report writes.
  std::string error;
  const std::string png = run.dir + "/plot.png";
  ck_assert_msg(sg::PlotCellReport(r, png, &error), "%s", error.c_str());
  struct stat st;
  ck_assert_int_eq(stat(png.c_str(), &st), 0);
  ck_assert_int_gt(st.st_size, 20000);
  ck_assert_int_eq(stat((run.dir + "/plot-series/follow.csv").c_str(), &st), 0);
}
GST_END_TEST;

GST_START_TEST(test_frame_arrival_after_exposure) {
  // Each frame's PTS is on the pipeline clock (CLOCK_MONOTONIC, base kBase), its exposure and
  // arrival on CLOCK_REALTIME: the truth's two columns put one on the other's clock. The run's
  // left frames arrive 6 ms after exposure; their PTS is 6 ms after it, the first 25 60 ms (an
  // arrival stamp of a pipeline starting); no right frame is logged.
  const Run run = MakeRun(40, true);
  const sg::CellReport r = sg::AnalyseCellRun(run.files);
  ck_assert_uint_eq(r.arrival_ms[0].n, 300);
  SG_ASSERT_NEAR(r.arrival_ms[0].p50, 6.0, 1e-9);
  SG_ASSERT_NEAR(r.arrival_ms[0].p99, 6.0, 1e-9);
  ck_assert_uint_eq(r.stamp_ms[0].n, 300);
  SG_ASSERT_NEAR(r.stamp_ms[0].p50, 6.0, 1e-9);
  SG_ASSERT_NEAR(r.stamp_ms[0].max, 60.0, 1e-9);
  ck_assert_uint_eq(r.arrival_ms[1].n + r.stamp_ms[1].n, 0);
  const std::string summary = sg::FormatCellReport(r);
  const size_t at = summary.find("frame arrival after exposure");
  ck_assert(at != std::string::npos);
  ck_assert(summary.find("left p50 6.00, p99 6.00 ms", at) != std::string::npos);
  ck_assert(summary.find("frame PTS after exposure") != std::string::npos);
  ck_assert(summary.find("left p50 6.000, max 60.000 ms") != std::string::npos);
  // Without the base time the PTS cannot be put on a clock: no stamp figure, no line.
  sg::CellRunFiles f = run.files;
  std::ofstream(run.dir + "/nobase.txt") << "seconds=6\n";
  f.stats = run.dir + "/nobase.txt";
  const sg::CellReport n = sg::AnalyseCellRun(f);
  ck_assert_uint_eq(n.stamp_ms[0].n, 0);
  ck_assert_uint_eq(n.arrival_ms[0].n, 300);
  ck_assert(sg::FormatCellReport(n).find("frame PTS after") == std::string::npos);
}
GST_END_TEST;

static Suite* cell_report_suite() {
  Suite* s = suite_create("cell_report");
  TCase* tc = tcase_create("report");
  tcase_set_timeout(tc, 60);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_pose_error_by_exposure);
  tcase_add_test(tc, test_following_error_at_zero_and_best_lag);
  tcase_add_test(tc, test_limit_cycles_and_plot);
  tcase_add_test(tc, test_frame_arrival_after_exposure);
  return s;
}

GST_CHECK_MAIN(cell_report)
