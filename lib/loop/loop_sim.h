// The closed loop in simulated time: poses reach the filter (lib/filter) at given instants, and
// every RSI cycle runs rsisink's answer (lib/robot: Guidance on the pose fetched after the
// previous answer, RsiAnswerer::PoseAheadMs ahead) against krc4-sim's robot (RobotModel, the
// correction applied as krc4-sim applies it). No sockets, no threads, no host timing: the same
// input gives the same robot path, so settings can be compared on one set of poses and dropouts
// (bench/loop/loop_replay on a demo run's logs) and a test can hold the loop's figures to tight
// bounds (tests/robot/test_loop_sim.cpp).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/wire.h"
#include "filter/filter_config.h"
#include "robot/guidance.h"
#include "robot/registration.h"
#include "rsi/robot_model.h"

namespace sg {

struct LoopSimInput {
  struct Measurement {
    MarkerPose pose;         // pts_ns: running time, as posefilter receives it
    int64_t arrival_ns = 0;  // when it reached the filter, same clock as the cycles
  };
  std::vector<Measurement> measurements;  // in arrival order
  struct Cycle {
    int64_t t_ns = 0;  // the telegram's instant (CLOCK_MONOTONIC in the cell: IPOC x 1e6)
    bool engage = false;
  };
  std::vector<Cycle> cycles;      // one per RSI cycle, cycle_ms apart
  int64_t base_ns = 0;            // running time = t - base_ns (the pipeline's base time)
  std::array<double, 6> start{};  // robot pose at RSI_ON (X, Y, Z mm, A, B, C deg)
};

struct LoopSimSettings {
  FilterConfig filter;  // frame_period_ms as posefilter takes it from its caps
  LimiterParams limits;
  Registration registration;
  RobotModelParams robot;
  double cycle_ms = 4;
  double lead_ms = -1;             // rsisink lead-time; -1: the robot model's follow delay
  double ahead_correction_ms = 0;  // added to the query's lead (a test of the query's timing)
};

struct LoopSimCycle {
  std::array<double, 6> actual{};  // the robot's pose at this cycle's telegram (RIst)
  GuidanceState state = GuidanceState::kDisengaged;
  uint32_t limits = 0;  // LimitFlags of this cycle's answer
};

struct LoopSimStats {
  uint64_t rejected = 0;  // poses the filter rejected as outliers
};

// One output per input cycle; *stats (if given) says what the filter did. Throws
// std::invalid_argument for invalid settings.
std::vector<LoopSimCycle> SimulateLoop(const LoopSimInput& in, const LoopSimSettings& s,
                                       LoopSimStats* stats = nullptr);

}  // namespace sg
