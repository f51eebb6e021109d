// RigModel: hidden windows given in seconds hide exactly the frames a comparison in seconds
// hides; a board's centre follows the trajectory.
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "render/rig_model.h"
#include "sgtest.h"

namespace {

// The oracle: the window test in seconds, as the fake rig made it before the windows were ns.
bool HiddenInSeconds(const std::vector<std::pair<double, double>> &w, int64_t frame,
                     uint64_t period_ns) {
  const double t_s = static_cast<double>(frame) * static_cast<double>(period_ns) * 1e-9;
  for (const auto &h : w)
    if (t_s >= h.first && t_s < h.second) return true;
  return false;
}

}  // namespace

// Windows as the tools take them (START:SECONDS, decimal text), at the usual frame rates and
// some odd ones: boundaries fall on the frame grid, where the rounding of seconds decides.
GST_START_TEST(test_seconds_windows_exact) {
  size_t checked = 0, on_boundary = 0;
  for (double fps : {50.0, 25.0, 30.0, 60.0, 100.0, 24.0, 7.5, 29.97, 1000.0}) {
    const uint64_t period = static_cast<uint64_t>(std::llround(1e9 / fps));
    for (int start_cs = 0; start_cs <= 300; start_cs += 7)
      for (int len_cs : {1, 2, 4, 6, 10, 50, 100}) {
        const double start = std::stod(std::to_string(start_cs / 100) + "." +
                                       std::to_string(100 + start_cs % 100).substr(1));
        const double len = len_cs * 0.01;
        const std::vector<std::pair<double, double>> w = {{start, start + len}};
        const sg::TimeWindows ns = sg::TimeWindowsFromSeconds(w);
        for (int64_t k = 0; k < 600; ++k) {
          const bool want = HiddenInSeconds(w, k, period);
          const int64_t t = k * static_cast<int64_t>(period);
          if (sg::InWindows(ns, t) != want)  // (ck_assert per frame costs a pipe write)
            ck_abort_msg("fps %g, window %.17g..%.17g, frame %lld: %d, want %d", fps, start,
                         start + len, static_cast<long long>(k), !want, want);
          ++checked;
          on_boundary += !ns.empty() && (t == ns[0].first || t == ns[0].second);
        }
      }
  }
  ck_assert_uint_gt(on_boundary, 1000);  // the edges were exercised
  ck_assert_uint_gt(checked, 1000000);
  // Windows that hold no time are dropped; one open to the past or the future is kept.
  const double inf = std::numeric_limits<double>::infinity(), nan = std::nan("");
  const std::vector<std::pair<double, double>> odd = {{2, 1},   {1, 1},     {nan, 3},
                                                      {0, nan}, {-5, 0.02}, {9, inf}};
  const sg::TimeWindows ns = sg::TimeWindowsFromSeconds(odd);
  ck_assert_uint_eq(ns.size(), 2);
  for (int64_t k : {0, 1, 2, 449, 450, 451, 1000000})
    ck_assert(sg::InWindows(ns, k * 20000000) == HiddenInSeconds(odd, k, 20000000));
}
GST_END_TEST

// A board: the trajectory moves its centre; the pose is the board frame's.
GST_START_TEST(test_board_centre_follows_trajectory) {
  const sg::StereoCalibration calib =
      sg::LoadStereoCalibration(SgSourcePath("data/virtual-cell/calibration.yml"));
  const sg::BoardSpec board = sg::ParseBoardSpec("chessboard:9x6:25");
  const sg::RigModel rig(calib, board, "figure8:period=4");
  const auto traj = sg::MakeTrajectory(
      "figure8:period=4",
      sg::MakeTrajectoryFrame(calib, -Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitY()));
  // The centre of the 9x6 inner corners of 25 mm squares, in the board frame.
  const Eigen::Vector3d centre(4 * 25.0, 2.5 * 25.0, 0);
  for (int64_t t : {int64_t(0), int64_t(700000000), int64_t(3100000000)}) {
    const sg::BodyPose p = rig.Pose(t), want = traj->At(t);
    SG_ASSERT_NEAR((p.Isometry() * centre - want.position_mm).norm(), 0.0, 1e-9);
    SG_ASSERT_NEAR(p.orientation.angularDistance(want.orientation), 0.0, 1e-12);
  }
}
GST_END_TEST

static Suite *rig_model_suite() {
  Suite *s = suite_create("rig_model");
  TCase *tc = tcase_create("rig_model");
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_seconds_windows_exact);
  tcase_add_test(tc, test_board_centre_follows_trajectory);
  return s;
}

GST_CHECK_MAIN(rig_model)
