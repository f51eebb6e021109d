// krc4-sim's emulator <-> rsisink over loopback UDP at 4 ms, fed by a scripted pose stream
// (tools/robot-demo: appsrc -> rsisink, the same code scripts/demo.sh runs).
#include <algorithm>
#include <cmath>

#include "robot_demo.h"
#include "sgtest.h"

static sg::RobotDemoOptions Options() {
  sg::RobotDemoOptions o;
  o.config = SgSourcePath("rsi/sensorguide.xml");
  o.registration = SgSourcePath("data/virtual-cell/registration.yml");
  return o;
}

// Checks that hold for any run: RSI never timed out, every answer well-formed and carrying the
// IPOC of a telegram the controller sent (one that arrives after its cycle is a stale answer of a
// late cycle), every cycle accounted for.
static void CheckProtocol(const sg::RobotDemoReport& r, uint64_t cycles, bool faults = false) {
  // First, so that a failing run shows its figures.
  std::printf(
      "%llu cycles: %llu on time, %llu late (%llu sent behind time by the emulator, max %llu in "
      "a row), %llu late answers, %llu lost; rsisink: %llu telegrams, %llu superseded, %llu "
      "late by its clock, %llu reported late; emulator %s, rsisink %s\n",
      (unsigned long long)r.sim.cycles, (unsigned long long)r.sim.on_time,
      (unsigned long long)r.sim.late, (unsigned long long)r.sim.late_host,
      (unsigned long long)r.sim.max_consecutive_late, (unsigned long long)r.sim.stale_answers,
      (unsigned long long)r.sim.lost_answers, (unsigned long long)r.telegrams,
      (unsigned long long)r.superseded, (unsigned long long)r.late,
      (unsigned long long)r.controller_late, r.sim.realtime_note.c_str(),
      r.rsisink_realtime ? "SCHED_FIFO" : "normal scheduling");
  ck_assert_msg(r.error.empty(), "%s", r.error.c_str());
  ck_assert_msg(r.sim.stop == sg::Krc4SimStop::kDone, "emulator stopped: %s",
                r.sim.message.c_str());
  ck_assert_uint_eq(r.sim.cycles, cycles);
  ck_assert_uint_eq(r.sim.on_time + r.sim.late, cycles);
  ck_assert_uint_eq(r.sim.protocol_errors, 0);
  ck_assert_uint_le(r.sim.extra_answers, r.sim.duplicated);  // a duplicate gets its answer too
  ck_assert_uint_eq(r.sim.foreign, 0);
  ck_assert_uint_eq(r.sim.unknown_ipoc, 0);  // every answer's IPOC is one the controller sent
  ck_assert_msg(r.sim.stale_answers <= r.sim.late, "%llu stale answers, %llu late cycles",
                (unsigned long long)r.sim.stale_answers, (unsigned long long)r.sim.late);
  ck_assert_uint_eq(r.sim.wrong_ipoc, r.sim.stale_answers);
  ck_assert_uint_eq(r.rejected, r.sim.corrupted);
  // rsisink answered every telegram it did not skip for a newer one.
  ck_assert_uint_eq(r.answered + r.superseded, r.telegrams);
  // Every late cycle has its cause: a telegram lost, rejected or never answered (superseded),
  // or an answer the controller counted late (lost, or late on this machine), which rsisink
  // read from the next telegram's Delay; only the last cycle's verdict comes in no telegram.
  // (Duplicated, reordered and burst telegrams are superseded without a late cycle of their own.)
  if (r.sim.duplicated == 0 && r.sim.reordered == 0 && r.sim.burst_extra == 0) {
    const uint64_t explained = r.sim.dropped + r.rejected + r.superseded + r.controller_late;
    ck_assert_msg(explained <= r.sim.late && r.sim.late <= explained + 1,
                  "%llu late cycles; %llu dropped + %llu rejected + %llu superseded + %llu "
                  "reported late",
                  (unsigned long long)r.sim.late, (unsigned long long)r.sim.dropped,
                  (unsigned long long)r.rejected, (unsigned long long)r.superseded,
                  (unsigned long long)r.controller_late);
  } else {
    ck_assert_uint_le(r.sim.dropped + r.rejected + r.controller_late, r.sim.late);
  }
  if (!faults) {
    // Every telegram means every telegram: every cycle got its answer, on time or late, except
    // those rsisink skipped because a newer telegram was already queued (it answers the newest),
    // and only the last cycle's late answer may arrive after the emulator stopped reading. So the
    // unanswered cycles are exactly the superseded telegrams, and each of those is a cycle the
    // controller counted late. Whether a late cycle is this shared machine's doing or rsisink's
    // is the late-host / late-sink attribution of the reliability issue, not in main when this
    // was written; with it, assert superseded == 0 where late-host == 0.
    ck_assert_uint_ge(r.telegrams, cycles - 1);
    const uint64_t unanswered = cycles - std::min(cycles, r.sim.on_time + r.sim.stale_answers);
    ck_assert_msg(unanswered <= r.superseded + 1, "%llu cycles never answered, %llu superseded",
                  (unsigned long long)unanswered, (unsigned long long)r.superseded);
    ck_assert_msg(r.superseded <= r.sim.late, "%llu superseded, %llu late cycles",
                  (unsigned long long)r.superseded, (unsigned long long)r.sim.late);
  }
  ck_assert(r.ok);
}

// The end pose written out by hand (not the emulator's own model): the default RSI_ON pose
// {500, 0, 800, A 180, B 0, C 180} has R = Rz(180) Rx(180) = diag(-1, 1, -1); the correction
// A = -10 about base z gives Rz(-10) diag(-1, 1, -1) = [[-c, s, 0], [s, c, 0], [0, 0, -1]]
// (c = cos 10, s = sin 10), so A = atan2(s, -c) = 170, B = 0, C = 180; X, Y, Z add.
static void CheckEndPose(const std::array<double, 6>& pose, double tol) {
  const double want[6] = {550, 60, 840, 170, 0, 180};
  for (int i = 0; i < 3; ++i) SG_ASSERT_NEAR(pose[i], want[i], tol);
  for (int i = 3; i < 6; ++i)  // angles modulo 360 (C = 180 and -180 are one angle)
    SG_ASSERT_NEAR(std::remainder(pose[i] - want[i], 360.0), 0.0, tol);
}

// With answers lost on the way back (every 37th: RSI holds the previous correction and counts
// the cycle in Delay) and telegrams lost on the way out (every 53rd: never answered), as a
// lossy link does.
GST_START_TEST(test_follows_the_pose_stream) {
  sg::RobotDemoOptions o = Options();
  o.seconds = 10.4;  // 2,600 cycles at 4 ms
  o.sim_setup = [](sg::Krc4SimOptions* so) {
    so->lose_answer = sg::CycleSet::Parse("%37");
    so->drop = sg::CycleSet::Parse("%53");
    so->timeout = 1000;  // ~120 late cycles by design; RSITimeout is not the point
  };
  const sg::RobotDemoReport r = sg::RunRobotDemo(o);
  CheckProtocol(r, 2600, true);
  ck_assert_uint_ge(r.sim.lost_answers, 2600 / 37 - 1);
  ck_assert_uint_ge(r.sim.dropped, 2600 / 53 - 1);
  ck_assert_uint_ge(r.controller_late, r.sim.lost_answers);
  // The robot ends where the pose stream commands: 60/-40/-50 mm in the camera frame is
  // 50/60/40 mm in base; 10 deg about camera y is A = -10.
  SG_ASSERT_NEAR(r.commanded[0], 50, 1e-9);
  SG_ASSERT_NEAR(r.commanded[1], 60, 1e-9);
  SG_ASSERT_NEAR(r.commanded[2], 40, 1e-9);
  SG_ASSERT_NEAR(r.commanded[3], -10, 1e-9);
  for (int i = 0; i < 6; ++i) SG_ASSERT_NEAR(r.sim.final_pose[i], r.expected_pose[i], 0.01);
  CheckEndPose(r.sim.final_pose, 0.01);
  ck_assert_uint_eq(r.sim.clamped_cycles, 0);
  // Within the speed limit: one cycle's step at most, after late cycles too (the next answer
  // steps on from the correction the controller held).
  ck_assert_msg(r.max_step_mm <= 1.0 + 1e-6, "step %g mm (%llu in a row late at most)",
                r.max_step_mm, (unsigned long long)r.sim.max_consecutive_late);
  ck_assert_str_eq(r.state.c_str(), "tracking");
}
GST_END_TEST;

GST_START_TEST(test_stream_stopped_mid_run_halts) {
  sg::RobotDemoOptions o = Options();
  o.seconds = 5;
  o.stop_stream_s = 2.5;  // in the middle of the 1..4 s move
  const sg::RobotDemoReport r = sg::RunRobotDemo(o);
  CheckProtocol(r, 1250);
  ck_assert_str_eq(r.state.c_str(), "halted");
  // It stopped short of the commanded end pose (50/60/40 mm) and did not run on: at most the
  // distance the hand moves in stale-timeout plus the braking distance (< 46 mm/s * 0.2 s + 1 mm).
  const auto& f = r.sim.correction;
  ck_assert(f[0] < 45 && f[1] < 55);
  ck_assert_msg(r.travel_after_stop_mm < 12, "travelled %g mm after the stop",
                r.travel_after_stop_mm);
  // Then stood still, held, for well over a second while the answers continued.
  ck_assert_uint_ge(r.still_cycles_at_end, 400);
  const uint64_t after = 1250 - 625;
  ck_assert_uint_ge(r.answers_after_stop + r.sim.late, after);
}
GST_END_TEST;

GST_START_TEST(test_faults_from_the_controller_side) {
  // Dropped, duplicated, reordered, corrupted telegrams and an IPOC jump: never a malformed
  // answer, corrupted ones rejected, and the robot still ends where the stream commands.
  sg::RobotDemoOptions o = Options();
  o.seconds = 6;
  o.sim_setup = [](sg::Krc4SimOptions* so) {
    so->drop = sg::CycleSet::Parse("%97");
    so->duplicate = sg::CycleSet::Parse("%89");
    so->reorder = sg::CycleSet::Parse("%83");
    so->corrupt = sg::CycleSet::Parse("%79");
    so->ipoc_jump = sg::CycleSet::Parse("700");
    so->timeout = 1000;  // the faults themselves make late cycles; RSITimeout is not the point
  };
  const sg::RobotDemoReport r = sg::RunRobotDemo(o);
  CheckProtocol(r, 1500, true);
  ck_assert_uint_gt(r.sim.dropped, 10);
  ck_assert_uint_gt(r.sim.corrupted, 10);
  ck_assert_uint_gt(r.sim.duplicated, 10);
  ck_assert_uint_gt(r.rejected, 10);
  ck_assert_uint_ge(r.ipoc_gaps, 1);
  for (int i = 0; i < 6; ++i) SG_ASSERT_NEAR(r.sim.final_pose[i], r.expected_pose[i], 0.01);
  CheckEndPose(r.sim.final_pose, 0.01);
}
GST_END_TEST;

GST_START_TEST(test_relative_mode) {
  // #RELATIVE with HOLDON=0: the robot sums the increments, and RSI drops the increment of a late
  // cycle. rsisink reads the late cycles from Delay and sends the lost increment again with the
  // next one, so the robot still ends at the commanded pose (without that, every 41st answer
  // lost left it short by the steps lost: 1.2 mm here).
  sg::RobotDemoOptions o = Options();
  o.config = SgSourcePath("rsi/sensorguide-relative.xml");
  o.relative = true;
  o.seconds = 5;
  o.sim_setup = [](sg::Krc4SimOptions* so) { so->lose_answer = sg::CycleSet::Parse("%41"); };
  const sg::RobotDemoReport r = sg::RunRobotDemo(o);
  CheckProtocol(r, 1250, true);
  ck_assert_uint_ge(r.sim.lost_answers, 1250 / 41 - 1);
  ck_assert_uint_ge(r.controller_late, r.sim.lost_answers);
  for (int i = 0; i < 6; ++i) SG_ASSERT_NEAR(r.sim.final_pose[i], r.expected_pose[i], 0.01);
  CheckEndPose(r.sim.final_pose, 0.01);
  ck_assert_msg(r.max_step_mm <= 1.0 + 1e-6, "step %g mm", r.max_step_mm);
}
GST_END_TEST;

static Suite* loop_suite(void) {
  Suite* s = suite_create("krc4_loop");
  TCase* tc = tcase_create("general");
  tcase_set_timeout(tc, 120);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_follows_the_pose_stream);
  tcase_add_test(tc, test_stream_stopped_mid_run_halts);
  tcase_add_test(tc, test_faults_from_the_controller_side);
  tcase_add_test(tc, test_relative_mode);
  return s;
}

GST_CHECK_MAIN(loop);
