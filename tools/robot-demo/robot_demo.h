// The robot half of the cell, end to end in one process: a scripted hand trajectory (appsrc,
// application/x-marker-pose at 50 Hz) -> rsisink <-> krc4-sim's emulator (Krc4Sim) over loopback
// UDP. Used by the robot-demo tool (scripts/demo.sh), the emulator tests and the answer-time
// benchmark, so that all three run exactly the same thing.
#pragma once

#include <array>
#include <functional>
#include <string>
#include <vector>

#include "rsi/krc4_sim.h"

namespace sg {

struct RobotDemoOptions {
  std::string config;        // RSI XML (rsi/sensorguide.xml)
  std::string registration;  // camera -> base YAML (data/virtual-cell/registration.yml)
  double seconds = 20;       // run length (cycles = seconds / cycle)
  int cycle_ms = 4;
  bool relative = false;
  // The scripted hand: at rest at p0 (camera frame, mm), moves smoothly by `move_mm` and turns by
  // `turn_deg` about the camera's y axis between move_start_s and move_end_s, then rests.
  std::array<double, 3> p0_mm{0, 0, 800};
  std::array<double, 3> move_mm{60, -40, -50};
  double turn_deg = 10;
  double move_start_s = 1.0, move_end_s = 4.0;
  double stop_stream_s = -1;  // >= 0: the pose stream stops here (marker lost / camera stalled)
  double max_speed_mm_s = 250, stale_timeout_ms = 200;
  std::string csv;       // robot trajectory CSV (krc4-sim format); "" = a temporary file
  bool realtime = true;  // SCHED_FIFO for both answering and emulator threads
  // Adjusts the emulator's options before the run (faults, Timeout, POSCORR, ...).
  std::function<void(Krc4SimOptions*)> sim_setup;
};

struct RobotDemoReport {
  bool ok = false;
  std::string error;  // pipeline error or why the run failed
  Krc4SimOptions sim_options;
  Krc4SimResult sim;
  // rsisink's own view.
  uint64_t telegrams = 0, answered = 0, late = 0, rejected = 0, superseded = 0, ipoc_gaps = 0;
  uint64_t controller_late = 0;  // answers the controller counted late (rsisink's view of Delay)
  double p50_us = 0, p99_us = 0, p999_us = 0, max_us = 0;
  double pose_fetch_max_us = 0, wake_max_us = 0;
  uint64_t pose_fetch_slow = 0;
  bool rsisink_realtime = false;
  std::string state;
  // The commanded correction: what the script's last pose asks for (base frame), and the robot
  // pose that should result; for a stopped stream, the correction at the stop.
  std::array<double, 6> commanded{}, expected_pose{};
  // From the trajectory: largest per-cycle TCP step (mm), travel after the stream stopped (mm),
  // cycles the robot was still at the end, answers after the stop.
  double max_step_mm = 0, travel_after_stop_mm = 0;
  uint64_t still_cycles_at_end = 0, answers_after_stop = 0;
  std::vector<std::array<double, 3>> positions;  // robot TCP per cycle (mm)
};

// Runs the whole thing; never throws.
RobotDemoReport RunRobotDemo(const RobotDemoOptions& options);
// Readable summary.
std::string FormatRobotDemoReport(const RobotDemoOptions& o, const RobotDemoReport& r);

}  // namespace sg
