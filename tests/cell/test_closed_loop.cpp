// The virtual cell end to end through aravissrc: fake GigE rig (network namespaces) ->
// virtual-cell.pipeline (arucostereo -> stereotriangulate -> posefilter -> rsisink) <-> krc4-sim.
// Half resolution (960x600, the same optics scaled) keeps the suite fast on two shared cores; the
// full 1920x1200 runs in scripts/virtual-cell-demo.sh and the bench.
//
// Checks: the closed loop (tracking, pose accuracy, following error, every telegram answered, no
// RSITimeout), the occlusion (halt, hold, resume without a jump), the faults (a camera stops: the
// robot holds and sg-run names the camera; the pipeline killed: krc4-sim reports RSITimeout), and
// record/replay determinism.
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "cell_report.h"
#include "cell_test_util.h"
#include "core/pose_csv.h"
#include "core/wire.h"
#include "geometry/calibration.h"
#include "rig_client.h"
#include "sgtest.h"

namespace {

using sgtest::Child;
using sgtest::Slurp;
using sgtest::WaitChild;

// Runs argv in the source tree (pipelines use relative data paths), output to `log`.
Child Spawn(const std::vector<std::string>& argv, const std::string& log) {
  return sgtest::Spawn(argv, log, "", SgSourcePath(""));
}

// rsisink has bound UDP 49152 in this (the client) namespace.
bool WaitForRsiPort(pid_t owner, double timeout_s) {
  const gint64 end = g_get_monotonic_time() + gint64(timeout_s * 1e6);
  while (g_get_monotonic_time() < end) {
    if (Slurp("/proc/net/udp").find(":C000 ") != std::string::npos) return true;
    if (waitpid(owner, nullptr, WNOHANG) == owner) return false;
    g_usleep(50000);
  }
  return false;
}

// The virtual cell's optics at half resolution.
std::string HalfCalibration(const std::string& dir) {
  sg::StereoCalibration c =
      sg::LoadStereoCalibration(SgSourcePath("data/virtual-cell/calibration.yml"));
  for (cv::Matx33d* m : {&c.M1, &c.M2}) {
    for (int k = 0; k < 2; ++k) {
      (*m)(k, k) *= 0.5;
      (*m)(k, 2) = ((*m)(k, 2) + 0.5) * 0.5 - 0.5;  // pixel centres: (0,0) is the first one
    }
  }
  c.image_width /= 2;
  c.image_height /= 2;
  const std::string path = dir + "/calibration-half.yml";
  sg::SaveStereoCalibration(path, c);
  return path;
}

struct Cell;
struct LoopResult {
  int sg_rc = -1, krc_rc = -1;
  std::string sg_log, krc_log;
};
LoopResult RunLoop(Cell* cell, double sg_seconds, double krc_seconds, int engage_cycle);

struct Cell {
  std::string dir, calib, prefix;
  sgtest::RigProcess rig;
};

// Starts the rig and joins its client namespace (this process and everything it spawns).
void StartCell(Cell* cell, const std::string& tag, const std::vector<std::string>& rig_args) {
  cell->dir = SgTempDir();
  cell->calib = HalfCalibration(cell->dir);
  cell->prefix = tag + std::to_string(getpid());
  std::vector<std::string> args = {"--calibration", cell->calib, "--body",
                                   SgSourcePath("data/virtual-cell/body.yml"), "--truth",
                                   cell->dir + "/truth.csv",
                                   // A render later than its frame is a skipped frame: keep the
                                   // rig's cost low on two shared cores.
                                   "--supersample", "2"};
  // The fake cameras' sending threads on the last CPU, the RSI exchange on CPU 0 (RunLoop,
  // Krc4Args), as the demo does.
  const long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
  if (ncpu >= 2) args.insert(args.end(), {"--cpu", std::to_string(ncpu - 1)});
  args.insert(args.end(), rig_args.begin(), rig_args.end());
  cell->rig = sgtest::StartRig(cell->prefix, args);
  ck_assert_msg(cell->rig.pid > 0, "fake-rig did not come up");
  ck_assert_msg(sgtest::JoinNetns(cell->prefix + "-client"), "cannot join the client namespace");
}

std::vector<std::string> SgRunArgs(const Cell& c, const std::string& pipeline, double seconds,
                                   const std::vector<std::string>& vars) {
  std::vector<std::string> a = {sgtest::BuildPath("tools/sg-run/sg-run"), "--stats",
                                c.dir + "/stats.txt", "--latency", c.dir + "/latency.csv",
                                "--duration", std::to_string(seconds),
                                SgSourcePath("pipelines/" + pipeline), "OUT=" + c.dir, "WIDTH=960",
                                "HEIGHT=600", "CALIBRATION=" + c.calib,
                                // ArUco3's fast mode misses 40 mm markers at half resolution.
                                "DETECTOR_OPTIONS=aruco3=false"};
  a.insert(a.end(), vars.begin(), vars.end());
  return a;
}

std::vector<std::string> Krc4Args(const Cell& c, double seconds, int engage_cycle) {
  return {sgtest::BuildPath("tools/krc4-sim/krc4-sim"),
          "--config",
          SgSourcePath("rsi/sensorguide.xml"),
          "--sensor",
          "127.0.0.1:49152",
          "--seconds",
          std::to_string(seconds),
          "--engage-at-cycle",
          std::to_string(engage_cycle),
          "--csv",
          c.dir + "/robot.csv",
          "--summary",
          c.dir + "/robot.txt",
          "--cpu",
          "0"};
}

// virtual-cell.pipeline's gate at half resolution: corners fitted on half as many pixels are
// about twice as noisy, and corner-sigma 0.05 px (full resolution's) rejected 67 of 650 clean
// pairs (the same 67 in every run), which the filter then had to bridge: zero-lag following
// 2.44 / 8.44 mm against 0.80 / 2.45 mm with 0.1 px (RMS / max).
const char* const kHalfResGate = "TRIANGULATE_OPTIONS=consistency-gate=1e-6 corner-sigma=0.1";

// sg-run (virtual-cell.pipeline) first, krc4-sim once rsisink is bound; then stops the rig.
LoopResult RunLoop(Cell* cell, double sg_seconds, double krc_seconds, int engage_cycle) {
  LoopResult r;
  // The RSI exchange on CPU 0, the fake cameras' traffic on the last CPU (fake-rig's default),
  // as the demo does.
  Child sg = Spawn(SgRunArgs(*cell, "virtual-cell.pipeline", sg_seconds,
                             {"RSI_OPTIONS=cpu-affinity=0 cycle-log=" + cell->dir + "/cycles.csv",
                              kHalfResGate}),
                   cell->dir + "/sg-run.log");
  ck_assert_msg(WaitForRsiPort(sg.pid, 20), "rsisink did not bind: %s", Slurp(sg.err).c_str());
  // The controller starts RSI once the sensor runs (its first status line), as in a cell.
  for (int i = 0; i < 200 && Slurp(sg.err).find("] cam") == std::string::npos; ++i) g_usleep(50000);
  Child krc = Spawn(Krc4Args(*cell, krc_seconds, engage_cycle), cell->dir + "/krc4-sim.log");
  r.krc_rc = WaitChild(&krc, 40);
  r.sg_rc = WaitChild(&sg, 40);
  sgtest::StopRig(&cell->rig);
  r.sg_log = Slurp(sg.err);
  r.krc_log = Slurp(krc.err);
  return r;
}

sg::CellReport Analyse(const Cell& c) {
  sg::CellRunFiles f;
  f.truth = c.dir + "/truth.csv";
  f.poses = c.dir + "/poses.csv";
  f.robot = c.dir + "/robot.csv";
  f.stats = c.dir + "/stats.txt";
  f.latency = c.dir + "/latency.csv";  // poses matched to the truth by exposure
  // Limits per cycle, and the halts (a re-anchor starts a new segment): where the test has one.
  if (g_file_test((c.dir + "/cycles.csv").c_str(), G_FILE_TEST_EXISTS))
    f.cycle_log = c.dir + "/cycles.csv";
  f.registration = SgSourcePath("data/virtual-cell/registration.yml");
  return sg::AnalyseCellRun(f);
}

}  // namespace

// The closed loop with the occlusion in the middle.
GST_START_TEST(test_closed_loop_and_occlusion) {
  Cell cell;
  // Engage at 2 s of the controller (~4 s of trajectory); hidden 7..8 s; the run ends ~13 s.
  // The demo's figure-eight (scripts/virtual-cell-demo.sh): it fits rsisink's box and rotation
  // cone from the engage near its centre crossing (the fake rig's default swings 10 mm below the
  // box floor: the robot rode the face, an error of the set-up, not of the loop).
  StartCell(&cell, "sgl",
            {"--hide", "7:1", "--trajectory", "figure8:period=7,ax=120,ay=70,az=30,rot=15"});
  const LoopResult run = RunLoop(&cell, 14, 10, 500);
  ck_assert_msg(run.krc_rc == 0, "krc4-sim exit %d:\n%s", run.krc_rc, run.krc_log.c_str());
  ck_assert_msg(run.sg_rc == 0, "sg-run exit %d:\n%s", run.sg_rc, run.sg_log.c_str());

  const sg::CellReport r = Analyse(cell);
  std::printf("%s", sg::FormatCellReport(r).c_str());
  std::fflush(stdout);
  sg::PlotCellReport(r, cell.dir + "/closed-loop.png");

  // RSI never stopped (krc4-sim exit 0: fewer than 100 late answers, no RSITimeout) and nearly
  // every cycle was answered in time. How many are late is a matter of load on this shared
  // machine (up to 42 of 2500 seen with the suite running two tests at once): the count is
  // printed, the bound has room for that.
  ck_assert_int_ge(r.cycles, 2000);
  ck_assert_msg(r.answer_us_all.size() >= r.cycles * 95 / 100, "%zu answers for %zu cycles",
                r.answer_us_all.size(), r.cycles);
  // Tracking: nearly every pair that showed the marker gives a pose (96.6 % measured on the
  // demo's figure-eight; 99.2-99.4 % on the rig's default, which turns the marker less edge-on).
  ck_assert_msg(r.poses_visible > 200, "only %zu pairs", r.poses_visible);
  ck_assert_msg(r.poses_visible_valid >= r.poses_visible * 90 / 100, "tracked %zu of %zu",
                r.poses_visible_valid, r.poses_visible);
  // No pose while the marker was hidden (nothing invented).
  ck_assert_uint_le(r.poses_valid, r.poses_visible_valid + 2);
  // Every pose found its exposure (the frame stamp) in sg-run's latency log.
  ck_assert_msg(r.poses_by_arrival == 0, "%zu poses matched by arrival", r.poses_by_arrival);
  // Accuracy at half resolution, matched to the truth by exposure: 0.109 mm and 0.210 deg RMS,
  // p95 0.233 mm (the render and the tracker are deterministic). Bounds ~2.5x on the p95: in about
  // one run in ten a few poses of the first frames are tens of mm off their truth with both views
  // agreeing (a start-up fault of the fake rig's stamps, issue 16, not yet found); three such poses
  // make an RMS of ~5 mm, so an RMS bound would be flaky.
  ck_assert_msg(r.pos_err_mm.p95 < 0.6, "pose error p95 %.3f mm (RMS %.3f, max %.3f)",
                r.pos_err_mm.p95, r.pos_err_mm.rms, r.pos_err_mm.max);
  ck_assert_msg(r.rot_err_deg.p95 < 1.2, "rotation error p95 %.3f deg (RMS %.3f)",
                r.rot_err_deg.p95, r.rot_err_deg.rms);
  // Following: the figure-eight peaks at ~180 mm/s; rsisink limits speed to 250 mm/s and
  // acceleration, so after removing the lag the robot stays within a few cm of the hand path.
  ck_assert_msg(r.follow_err_mm.n > 500, "following evaluated on %zu cycles", r.follow_err_mm.n);
  ck_assert_msg(r.follow_err_mm.rms < 3.5, "following RMS %.2f mm", r.follow_err_mm.rms);
  // What the welder sees, at zero lag: 0.26-0.53 / 0.68-1.02 mm (RMS / max) in four calm runs;
  // bounds 2-3x. Without posefilter's smooth moving model it was 1.28-1.65 / 4.16-4.32 mm, and on
  // the rig's default trajectory 0.80-2.82 / 2.45-10.0 mm (the robot rode the box floor). The
  // lead time leaves no lag to speak of (0 and -4 ms fitted).
  ck_assert_msg(r.follow_zero_mm.rms < 1.1, "zero-lag following RMS %.2f mm", r.follow_zero_mm.rms);
  ck_assert_msg(r.follow_zero_mm.max < 3.0, "zero-lag following max %.2f mm", r.follow_zero_mm.max);
  ck_assert_msg(std::fabs(r.lag_ms) < 20, "best-fit lag %.0f ms", r.lag_ms);
  // The occlusion: the robot had halted and was holding before the marker came back ...
  ck_assert_int_eq(r.hidden.size(), 1);
  ck_assert_msg(r.hold_speed_mm_s >= 0 && r.hold_speed_mm_s < 2.0,
                "robot speed %.2f mm/s at the end of the hidden window", r.hold_speed_mm_s);
  // ... and never jumped: no cycle moved more than the speed limit allows (250 mm/s x 4 ms =
  // 1 mm; the robot model's drive response may overshoot a step by a quarter), late cycles
  // included: the controller held its last correction through them, and rsisink, reading that
  // from Delay, steps on from the held one (the bound no longer grows with the late run). A
  // jump would be the distance the marker moved while hidden (~100 mm).
  const double step_bound = 1.0 * 1.25 + 0.25;
  ck_assert_msg(r.max_step_mm < step_bound, "largest step %.3f mm (bound %.2f, %d late in a row)",
                r.max_step_mm, step_bound, int(r.max_late_run));
  ck_assert_msg(r.max_step_after_hide_mm < step_bound, "step after the occlusion %.3f mm",
                r.max_step_after_hide_mm);
}
GST_END_TEST

// One camera stops mid-run: tracking halts, the robot holds, sg-run names the camera, nothing
// crashes and the controller keeps getting answers.
GST_START_TEST(test_camera_stops) {
  Cell cell;
  StartCell(&cell, "sgs", {"--stop-camera", "right:5"});
  const LoopResult run = RunLoop(&cell, 9, 7, 250);
  const std::string& sg_log = run.sg_log;
  ck_assert_msg(run.krc_rc == 0, "krc4-sim exit %d:\n%s", run.krc_rc, run.krc_log.c_str());
  ck_assert_msg(run.sg_rc == 5, "sg-run exit %d (5 = a camera failed):\n%s", run.sg_rc,
                sg_log.c_str());
  ck_assert_msg(sg_log.find("camera right: no frames") != std::string::npos,
                "no clear message about the stopped camera:\n%s", sg_log.c_str());
  // The robot: halted and holding over the last second of the run.
  auto cycles = sg::ReadPoseCsv(cell.dir + "/robot.csv");
  ck_assert_uint_gt(cycles.size(), 1000);
  const auto& a = cycles[cycles.size() - 250];
  const auto& b = cycles.back();
  const double moved =
      std::hypot(std::hypot(b.position_mm.x - a.position_mm.x, b.position_mm.y - a.position_mm.y),
                 b.position_mm.z - a.position_mm.z);
  ck_assert_msg(moved < 1.0, "the robot moved %.2f mm in the last second", moved);
}
GST_END_TEST

// The pipeline killed: the controller sees no answers and stops with RSITimeout, as a real KRC4
// does (expected, documented in pipelines/README.md).
GST_START_TEST(test_pipeline_killed_rsi_timeout) {
  Cell cell;
  StartCell(&cell, "sgk", {});
  Child sg =
      Spawn(SgRunArgs(cell, "virtual-cell.pipeline", 30, {kHalfResGate}), cell.dir + "/sg-run.log");
  ck_assert_msg(WaitForRsiPort(sg.pid, 20), "rsisink did not bind: %s", Slurp(sg.err).c_str());
  Child krc = Spawn(Krc4Args(cell, 20, 250), cell.dir + "/krc4-sim.log");
  g_usleep(3000000);
  kill(sg.pid, SIGKILL);
  WaitChild(&sg, 10);
  const gint64 t0 = g_get_monotonic_time();
  const int krc_rc = WaitChild(&krc, 20);
  const double after_s = (g_get_monotonic_time() - t0) / 1e6;
  sgtest::StopRig(&cell.rig);
  const std::string log = Slurp(krc.err);
  ck_assert_msg(krc_rc == 2, "krc4-sim exit %d (2 = RSITimeout):\n%s", krc_rc, log.c_str());
  ck_assert_msg(log.find("RSITimeout") != std::string::npos, "%s", log.c_str());
  ck_assert_msg(after_s < 10, "RSITimeout only %.1f s after the kill", after_s);
}
GST_END_TEST

namespace {
std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  for (std::string f; std::getline(ss, f, ',');) out.push_back(f);
  return out;
}

int Column(const std::string& path, const std::string& name) {
  std::istringstream in(Slurp(path));
  std::string header;
  std::getline(in, header);
  auto cols = Split(header);
  for (size_t i = 0; i < cols.size(); ++i)
    if (cols[i] == name) return int(i);
  return -1;
}

uint32_t Flags(const std::string& row, int col) {
  auto f = Split(row);
  return col < int(f.size()) ? uint32_t(std::strtoul(f[col].c_str(), nullptr, 10)) : 0;
}

// CSV rows by t_ns (header skipped).
std::map<std::string, std::string> RowsByTime(const std::string& path) {
  std::map<std::string, std::string> m;
  std::istringstream in(Slurp(path));
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) m[line.substr(0, line.find(','))] = line;
  return m;
}
}  // namespace

// Record while tracking; replaying the file twice gives byte-identical pose logs, and the same
// poses as the live run for the pairs both processed.
GST_START_TEST(test_record_replay_determinism) {
  Cell cell;
  StartCell(&cell, "sgr", {});
  const std::string rec = cell.dir + "/stereo.mkv";
  Child sg =
      Spawn(SgRunArgs(cell, "record.pipeline", 5, {"RECORDING=" + rec}), cell.dir + "/record.log");
  const int rc = WaitChild(&sg, 40);
  sgtest::StopRig(&cell.rig);
  ck_assert_msg(rc == 0, "record exit %d:\n%s", rc, Slurp(sg.err).c_str());
  const std::string live = cell.dir + "/poses.csv";
  std::string out[2];
  for (int i = 0; i < 2; ++i) {
    out[i] = cell.dir + "/replay" + std::to_string(i);
    ck_assert_int_eq(mkdir(out[i].c_str(), 0700), 0);
    Child rp =
        Spawn({sgtest::BuildPath("tools/sg-run/sg-run"), "-q",
               SgSourcePath("pipelines/replay.pipeline"), "RECORDING=" + rec, "OUT=" + out[i],
               "CALIBRATION=" + cell.calib, "DETECTOR_OPTIONS=aruco3=false"},
              out[i] + ".log");
    const int rrc = WaitChild(&rp, 120);  // ~10 s alone; seen over 60 s on a loaded 2-core box
    ck_assert_msg(rrc == 0, "replay exit %d:\n%s", rrc, Slurp(rp.err).c_str());
  }
  const std::string p0 = Slurp(out[0] + "/poses.csv"), p1 = Slurp(out[1] + "/poses.csv");
  ck_assert_msg(p0.size() > 1000, "replay wrote %zu bytes of poses", p0.size());
  ck_assert_msg(p0 == p1, "two replays of one file differ (poses.csv)");
  ck_assert_msg(Slurp(out[0] + "/states.csv") == Slurp(out[1] + "/states.csv"),
                "two replays of one file differ (states.csv)");
  // Live vs replay: the same pixels give the same pose for the pairs both made from two views
  // (a live pair may have timed out to one view). matroskademux starts its segment at the first
  // recorded frame, so replay running times are the live ones minus one constant offset: find
  // it from the rows, then every common pair must match.
  auto a = RowsByTime(live), b = RowsByTime(out[0] + "/poses.csv");
  const int flags_col = Column(live, "flags");
  ck_assert_int_ge(flags_col, 0);
  auto pose_key = [](const std::string& row) {  // valid,x,y,z,a,b,c,qw,qx,qy,qz
    auto f = Split(row);
    std::string k;
    for (size_t i = 1; i < 12 && i < f.size(); ++i) k += f[i] + ",";
    return k;
  };
  std::map<std::string, int64_t> replay_by_pose;
  for (auto& kv : b)
    if (kv.second.find(",1,") == kv.first.size())
      replay_by_pose[pose_key(kv.second)] = std::stoll(kv.first);
  std::map<int64_t, size_t> offsets;
  for (auto& kv : a) {
    auto it = replay_by_pose.find(pose_key(kv.second));
    if (it != replay_by_pose.end()) offsets[std::stoll(kv.first) - it->second]++;
  }
  ck_assert_msg(!offsets.empty(), "no live pose appears in the replay");
  auto best = std::max_element(offsets.begin(), offsets.end(),
                               [](auto& x, auto& y) { return x.second < y.second; });
  const int64_t offset = best->first;
  size_t common = 0, same = 0;
  std::string first_diff;
  for (auto& kv : a) {
    if (Flags(kv.second, flags_col) & sg::kPoseOneViewOnly) continue;
    auto it = b.find(std::to_string(std::stoll(kv.first) - offset));
    if (it == b.end()) continue;
    ++common;
    if (pose_key(kv.second) == pose_key(it->second))
      ++same;
    else if (first_diff.empty())
      first_diff = kv.second + "\n" + it->second;
  }
  std::printf(
      "record/replay: live %zu rows, replay %zu rows, offset %.3f ms, %zu two-view pairs "
      "in both, %zu identical poses\n",
      a.size(), b.size(), offset / 1e6, common, same);
  std::fflush(stdout);
  ck_assert_msg(common >= a.size() / 2, "only %zu of %zu live pairs were replayed", common,
                a.size());
  ck_assert_msg(same >= common * 95 / 100, "%zu of %zu poses differ; first:\n%s", common - same,
                common, first_diff.c_str());
}
GST_END_TEST

static Suite* closed_loop_suite() {
  Suite* s = suite_create("closed_loop");
  TCase* tc = tcase_create("cell");
  tcase_set_timeout(tc, 300);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_closed_loop_and_occlusion);
  tcase_add_test(tc, test_camera_stops);
  tcase_add_test(tc, test_pipeline_killed_rsi_timeout);
  tcase_add_test(tc, test_record_replay_determinism);
  return s;
}

GST_CHECK_MAIN(closed_loop)
