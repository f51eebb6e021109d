#include "loop/loop_sim.h"

#include "filter/pose_filter.h"
#include "robot/answerer.h"
#include "rsi/krc4_sim.h"

namespace sg {

std::vector<LoopSimCycle> SimulateLoop(const LoopSimInput& in, const LoopSimSettings& s,
                                       LoopSimStats* stats) {
  PoseFilter filter(s.filter);
  Guidance guidance(s.limits, s.registration);
  guidance.ResetSession();
  const double cycle_s = s.cycle_ms * 1e-3;
  RobotModel robot(s.robot, cycle_s, in.start);
  const double lead_ms = RsiAnswerer::ResolveLeadMs(s.lead_ms, s.cycle_ms) + s.ahead_correction_ms;
  const int64_t ahead_ns = int64_t(RsiAnswerer::PoseAheadMs(s.cycle_ms, lead_ms) * 1e6);

  std::vector<LoopSimCycle> out;
  out.reserve(in.cycles.size());
  size_t next = 0;
  std::array<double, 6> command = in.start;
  bool have_pose = false, engaged = false;
  BodyPose pose;
  int64_t pose_ns = 0;
  for (const LoopSimInput::Cycle& cyc : in.cycles) {
    const int64_t now = cyc.t_ns;
    // krc4-sim: the robot moves on the set point of the previous answer, then the telegram.
    LoopSimCycle o;
    o.actual = robot.Step(command);
    // rsisink: engage edge, this cycle's answer from the pose fetched after the previous one.
    if (cyc.engage && !engaged) guidance.Engage();
    if (!cyc.engage && engaged) guidance.Disengage();
    engaged = cyc.engage;
    const RKorr c = guidance.Step(now, cycle_s, have_pose ? &pose : nullptr, pose_ns,
                                  CorrectionMode::kAbsolute);
    command = Krc4Sim::ApplyCorrection(in.start, {c.x, c.y, c.z, c.a, c.b, c.c});
    o.state = guidance.state();
    o.limits = guidance.last_limits();
    out.push_back(o);
    // After the answer: what has reached the filter by now, then the pose the next answer
    // commands (posefilter's pose-at answer).
    for (; next < in.measurements.size() && in.measurements[next].arrival_ns <= now; ++next)
      filter.Update(in.measurements[next].pose,
                    uint64_t(in.measurements[next].arrival_ns - in.base_ns));
    const int64_t rt_now = now - in.base_ns;
    const PoseState st = filter.Query(uint64_t(rt_now + ahead_ns));
    have_pose = BodyPoseFromState(st, &pose);
    const int64_t age =
        int64_t(st.measurement_ns) <= rt_now ? rt_now - int64_t(st.measurement_ns) : 0;
    pose_ns = now - age;
  }
  if (stats) stats->rejected = filter.rejected();
  return out;
}

}  // namespace sg
