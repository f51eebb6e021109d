// The virtual cell's figures from one run's files: the fake rig's ground truth, the pose logs
// (posesink), krc4-sim's per-cycle CSV, sg-run's --stats and --latency files and rsisink's
// cycle log. Used by the cell-report tool (the demo's summary table and plot), the closed-loop
// tests and the closed-loop benchmark.
//
// Clocks: truth rows carry t_ns (CLOCK_REALTIME of the exposure, the frame stamp's clock) and
// mono_ns (the same instant on CLOCK_MONOTONIC); a pose's PTS + sg-run's base_time_ns is
// CLOCK_MONOTONIC at its arrival (aravissrc do-timestamp=true), and sg-run --latency maps each
// stamped frame's PTS to its exposure; krc4-sim's IPOC is CLOCK_MONOTONIC in ms.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace sg {

struct CellRunFiles {
  std::string truth;         // fake-rig --truth
  std::string poses;         // posesink of stereotriangulate (may be empty)
  std::string robot;         // krc4-sim --csv (may be empty)
  std::string stats;         // sg-run --stats (base_time_ns; may be empty)
  std::string registration;  // left camera -> base (R, T)
  std::string latency;       // sg-run --latency: PTS -> exposure per frame ("" = none)
  std::string cycle_log;     // rsisink cycle-log: limits per answered cycle ("" = none)
  double also_lag_ms = -1;   // >= 0: the following error at this lag too (the remote link's
                             // one-way delay); < 0 = none
};

struct Percentiles {
  size_t n = 0;
  double rms = 0, p50 = 0, p95 = 0, p99 = 0, p999 = 0, max = 0;
};
Percentiles Summarise(std::vector<double> v);

struct TimedPoint {
  int64_t t_ns;  // CLOCK_MONOTONIC
  Eigen::Vector3d p;
};

struct CellReport {
  std::map<std::string, std::string> stats;  // sg-run's
  // Ground truth.
  size_t truth_rows = 0;
  std::vector<std::pair<int64_t, int64_t>> hidden;  // [start, end) mono ns, marker hidden
  // Returns to tracking after engage from any other state (rsisink's cycle log: a halt on a
  // stale pose, or a disengage and a fresh engage), mono ns: the robot re-anchored there, so the
  // following error is taken per segment between them.
  std::vector<int64_t> reanchors;
  // The spans [left tracking, back to tracking) after engage: the robot held (halted or
  // disengaged); they and the 500 ms after each are not counted as following.
  std::vector<std::pair<int64_t, int64_t>> holds;
  // Halts on a stale pose (entries into "halted") outside hidden windows: while the marker
  // showed (a link outage, a tracker that stalled).
  size_t reanchors_visible = 0;
  // Pose accuracy (valid triangulated poses against the truth of their exposure).
  size_t poses = 0, poses_valid = 0;
  size_t poses_visible = 0, poses_visible_valid = 0;  // pairs whose exposure showed the marker
  // How each pose found its truth row: by its left frame's exposure (frame stamp, sg-run
  // --latency), or, where that map is missing, by arrival minus the best-fit offset.
  size_t poses_by_exposure = 0, poses_by_arrival = 0;
  double exposure_to_pts_ms = 0;  // the fallback's offset (whole frames)
  Percentiles pos_err_mm, rot_err_deg;
  // Per camera (0 left, 1 right), ms, from sg-run --latency's stamped frames (those that
  // reached arucostereo; the leaky queues before it may drop some):
  // - arrival_ms: the frame's arrival at arucostereo after its exposure (the frame stamp): what
  //   the link, the camera's sending and the host take (fake-rig --link-rate);
  // - stamp_ms: its PTS after its exposure, the stamp's error (gigecamsrc: ~0; an arrival
  //   stamp, aravissrc do-timestamp=true: the arrival). PTS + base_time_ns, put on
  //   CLOCK_REALTIME by the truth's t_ns - mono_ns; needs --stats (base_time_ns) and the truth.
  Percentiles arrival_ms[2], stamp_ms[2];
  double pose_error_limit_mm = 0.1;
  size_t poses_over_limit = 0;      // valid poses with a position error above pose_error_limit_mm
  size_t poses_views_disagree = 0;  // rejected by stereotriangulate's consistency gate
  // Robot (krc4-sim).
  size_t cycles = 0, answers_ok = 0, answers_late = 0;
  size_t max_late_run = 0;  // most late cycles in a row (the controller held its correction)
  Percentiles answer_us;
  std::vector<double> answer_us_all;
  int64_t engage_ns = -1;     // first cycle with the engage input set
  double engage_traj_s = -1;  // the trajectory time then (truth's t_traj_ns; -1: unknown)
  // Following error: the robot's actual pose (krc4-sim's pose columns, its RIst) against the
  // hand's motion through the registration, each segment (from engage, and from the end of each
  // hidden window: rsisink re-anchors there) with its constant offset removed (per-axis
  // median). Counted while tracked: from 0.5 s after engage, outside hidden windows and 1.5 s
  // after each.
  Percentiles follow_zero_mm;  // the hand at the same instant: what a welder sees
  Percentiles follow_err_mm;   // the hand `lag_ms` earlier, the lag that fits best
  double lag_ms = 0;           // best fit, -200..400 ms in 4 ms steps (> 0: robot behind)
  double also_lag_ms = -1;     // CellRunFiles::also_lag_ms, and the error there:
  Percentiles follow_also_mm;
  std::vector<TimedPoint> robot_disp, marker_disp;  // base frame, since engage (zero lag)
  std::vector<std::pair<int64_t, double>> follow_zero_t, follow_err_t;  // every engaged cycle
  // Limits (rsisink cycle-log): engaged cycles in which one acted, by sg::LimitFlags name.
  bool have_cycle_log = false;
  // Engaged cycles where a bound (box, rotation, speed, non-finite input, unsafe) acted, and
  // counted cycles with only the acceleration / jerk profile flags (the motion generator's
  // shaping). limit_spans shade the first kind.
  size_t limit_cycles = 0, limit_cycles_counted = 0, counted_cycles = 0;
  size_t shaped_cycles_counted = 0;
  std::map<std::string, size_t> limit_by_kind;
  std::vector<std::pair<int64_t, int64_t>> limit_spans;  // [start, end) mono ns
  double max_step_mm = 0;                                // largest robot move in one cycle
  double max_step_after_hide_mm = 0;  // ... within 1 s after a hidden window ends
  double hold_speed_mm_s = -1;        // robot speed over the last 200 ms of the hidden window
  std::vector<std::string> notes;     // what could not be computed, and why
};

// NAME=VALUE lines (sg-run --stats); throws std::runtime_error if the file cannot be read.
std::map<std::string, std::string> ReadKeyValues(const std::string& path);

// Throws std::runtime_error naming a file that is missing or malformed.
CellReport AnalyseCellRun(const CellRunFiles& files);

// The summary table (plain text, one figure a line).
std::string FormatCellReport(const CellReport& r);

// PNG drawn with matplotlib (Debian's /usr/bin/python3, tools/cell-report/plot_cell_report.py):
// hand and robot paths at true scale (base y-z and x-y), following error over time with the
// hidden and limit-active spans shaded, the answer-time histogram. The series go to CSV files
// in `<png without .png>-series/` first. Returns false (with *error set) if it cannot draw.
bool PlotCellReport(const CellReport& r, const std::string& png_path, std::string* error = nullptr);

// Exposure-to-answer latency from sg-run --latency (CLOCK_REALTIME ns, the fake rig's frame
// stamp). Per stereo pair (matched by the left frame's PTS; the right frame by its exposure):
struct LatencyReport {
  size_t frames = 0, pairs = 0, states = 0, answered = 0;
  double states_per_s = 0;    // sustained: filtered states (one per pair) over the run
  Percentiles transfer_ms;    // exposure -> the later of its two frames at arucostereo's sink pads
  Percentiles state_ms;       // exposure -> posefilter's state out
  Percentiles answer_ms;      // exposure -> the first RSI answer (pose-at) that uses the pair
  Percentiles beyond_ms;      // answer - the later frame's arrival: processing beyond the transfer
  Percentiles processing_ms;  // state out - the later frame's arrival (detection to filter)
  Percentiles wait_ms;        // first answer - state out (the wait for the next RSI cycle)
};

// Throws std::runtime_error on a missing or malformed file.
LatencyReport AnalyseLatency(const std::string& latency_csv);
std::string FormatLatencyReport(const LatencyReport& r);

}  // namespace sg
