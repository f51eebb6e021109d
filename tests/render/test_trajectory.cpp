// Trajectories: continuity, workspace bounds, visibility in both cameras, hand-like speeds and
// rates, static and CSV poses, spec errors.
#include <opencv2/calib3d.hpp>
#include <vector>

#include "core/kuka_rotation.h"
#include "core/pose_csv.h"
#include "render/renderer.h"
#include "render/trajectory.h"
#include "sgtest.h"

namespace {

sg::StereoCalibration VirtualCell() {
  return sg::LoadStereoCalibration(SgSourcePath("data/virtual-cell/calibration.yml"));
}

struct Rig {
  sg::StereoCalibration calib = VirtualCell();
  sg::Body body = sg::SingleMarkerBody(0, 50);
  sg::TrajectoryFrame frame = sg::MakeTrajectoryFrame(calib, body);
  Eigen::Isometry3d right_from_left = Eigen::Isometry3d::Identity();
  Rig() {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) right_from_left.linear()(r, c) = calib.R(r, c);
    right_from_left.translation() = Eigen::Vector3d(calib.T[0], calib.T[1], calib.T[2]);
  }
  // The marker's four corners inside both images (50 px margin) and its face turned toward
  // each camera by less than 65 deg.
  void CheckVisible(const sg::BodyPose &pose, const char *what, int64_t t) const {
    const cv::Matx33d K[2] = {calib.M1, calib.M2};
    const cv::Mat D[2] = {calib.D1, calib.D2};
    for (int cam = 0; cam < 2; ++cam) {
      const Eigen::Isometry3d cm =
          (cam ? right_from_left : Eigen::Isometry3d::Identity()) * pose.Isometry();
      const Eigen::Vector3d normal = cm.linear().col(2), to_cam = -cm.translation().normalized();
      const double angle = sg::RadToDeg(std::acos(normal.dot(to_cam)));
      ck_assert_msg(angle < 65, "%s t=%lld: camera %d sees the marker at %.1f deg", what,
                    (long long)t, cam, angle);
      std::vector<cv::Point3d> pts;
      for (const auto &c : sg::MarkerCorners(50)) {
        const Eigen::Vector3d q = cm * c;
        pts.emplace_back(q.x(), q.y(), q.z());
      }
      std::vector<cv::Point2d> px;
      cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K[cam], D[cam], px);
      for (const auto &p : px)
        ck_assert_msg(
            p.x > 50 && p.y > 50 && p.x < calib.image_width - 50 && p.y < calib.image_height - 50,
            "%s t=%lld: camera %d corner at (%.0f, %.0f)", what, (long long)t, cam, p.x, p.y);
    }
  }
  // Within the workspace box (+margin) around the centre, in workspace axes.
  void CheckBounds(const sg::BodyPose &pose, double mx, double my, double mz, double rot) const {
    const Eigen::Vector3d w = frame.workspace.conjugate() * (pose.position_mm - frame.centre_mm);
    ck_assert_msg(std::fabs(w.x()) <= mx && std::fabs(w.y()) <= my && std::fabs(w.z()) <= mz,
                  "outside the workspace: %.1f %.1f %.1f", w.x(), w.y(), w.z());
    ck_assert_msg(sg::AngleBetweenDeg(pose.orientation, frame.presentation) <= rot,
                  "turned %.1f deg from the presentation",
                  sg::AngleBetweenDeg(pose.orientation, frame.presentation));
  }
};

double RateDegPerS(const sg::BodyPose &a, const sg::BodyPose &b, double dt) {
  return sg::AngleBetweenDeg(a.orientation, b.orientation) / dt;
}

}  // namespace

GST_START_TEST(test_frame) {
  Rig rig;
  // The virtual cell's axes cross 786 mm in front of the baseline: at z = 860 on the left axis.
  SG_ASSERT_NEAR(rig.frame.centre_mm.x(), 0.0, 0.5);
  SG_ASSERT_NEAR(rig.frame.centre_mm.y(), 0.0, 0.5);
  SG_ASSERT_NEAR(rig.frame.centre_mm.z(), 860.5, 1.0);
  // presented: the marker normal bisects the two viewing directions (24 deg to each)
  sg::BodyPose p;
  p.position_mm = rig.frame.centre_mm;
  p.orientation = rig.frame.presentation;
  const Eigen::Vector3d n = p.orientation * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d to_left = -p.position_mm.normalized();
  const Eigen::Vector3d right_c =
      -(rig.right_from_left.linear().transpose() * rig.right_from_left.translation());
  const Eigen::Vector3d to_right = (right_c - p.position_mm).normalized();
  SG_ASSERT_NEAR(sg::RadToDeg(std::acos(n.dot(to_left))), 24.0, 0.1);
  SG_ASSERT_NEAR(sg::RadToDeg(std::acos(n.dot(to_right))), 24.0, 0.1);
  // upright: the marker's y points up in the image
  ck_assert((p.orientation * Eigen::Vector3d::UnitY()).y() < -0.9);
  rig.CheckVisible(p, "presentation", 0);
  // the cube body: its three markers' mean normal faces the rig
  const sg::Body cube = sg::LoadBody(SgSourcePath("data/virtual-cell/body.yml"));
  const sg::TrajectoryFrame f2 = sg::MakeTrajectoryFrame(rig.calib, cube);
  const Eigen::Vector3d front = f2.presentation * cube.markers[0].body_from_marker.linear().col(2);
  SG_ASSERT_NEAR(sg::RadToDeg(std::acos(front.dot(-(f2.workspace * Eigen::Vector3d::UnitZ())))),
                 0.0, 0.01);
}
GST_END_TEST;

GST_START_TEST(test_figure8) {
  Rig rig;
  auto t = sg::MakeTrajectory("figure8", rig.frame);
  const std::string desc = t->Describe();
  ck_assert_str_eq(desc.c_str(), "figure8:ax=150,ay=80,az=40,period=8,rot=25");
  double max_speed = 0, max_rate = 0, max_rot = 0;
  Eigen::Vector3d lo(1e9, 1e9, 1e9), hi(-1e9, -1e9, -1e9);
  sg::BodyPose prev = t->At(0);
  for (int64_t ns = 10000000; ns <= 8000000000LL; ns += 10000000) {
    const sg::BodyPose p = t->At(ns);
    rig.CheckBounds(p, 150.01, 80.01, 40.01, 30);
    rig.CheckVisible(p, "figure8", ns);
    max_speed = std::max(max_speed, (p.position_mm - prev.position_mm).norm() / 0.01);
    max_rate = std::max(max_rate, RateDegPerS(prev, p, 0.01));
    max_rot = std::max(max_rot, sg::AngleBetweenDeg(p.orientation, rig.frame.presentation));
    const Eigen::Vector3d w =
        rig.frame.workspace.conjugate() * (p.position_mm - rig.frame.centre_mm);
    lo = lo.cwiseMin(w);
    hi = hi.cwiseMax(w);
    prev = p;
  }
  // it really spans the workspace and turns by 20-30 deg
  ck_assert(hi.x() > 149 && lo.x() < -149 && hi.y() > 79 && lo.y() < -79);
  ck_assert_msg(max_rot > 20 && max_rot < 30, "max rotation %.1f", max_rot);
  ck_assert_msg(max_speed < 200, "max speed %.1f mm/s", max_speed);
  ck_assert_msg(max_rate < 60, "max rate %.1f deg/s", max_rate);
  // periodic
  const sg::BodyPose a = t->At(1234567890), b = t->At(1234567890 + 8000000000LL);
  SG_ASSERT_NEAR((a.position_mm - b.position_mm).norm(), 0.0, 1e-6);
  SG_ASSERT_NEAR(sg::AngleBetweenDeg(a.orientation, b.orientation), 0.0, 1e-6);
  // parameters
  auto slow = sg::MakeTrajectory("figure8:period=16,ax=100", rig.frame);
  const sg::BodyPose s = slow->At(4000000000LL);  // quarter period: x at +ax
  const Eigen::Vector3d w = rig.frame.workspace.conjugate() * (s.position_mm - rig.frame.centre_mm);
  SG_ASSERT_NEAR(w.x(), 100.0, 1e-9);
}
GST_END_TEST;

GST_START_TEST(test_hand) {
  Rig rig;
  auto t = sg::MakeTrajectory("hand:random-seed=3,length=120", rig.frame);
  const double dt = 0.002;
  const int64_t step = 2000000;
  std::vector<double> speed;
  double max_rate = 0, max_acc = 0;
  sg::BodyPose prev = t->At(0);
  double prev_v = 0;
  for (int64_t ns = step; ns <= 130000000000LL; ns += step) {
    const sg::BodyPose p = t->At(ns);
    rig.CheckBounds(p, 150.01, 80.01, 50.01, 45);
    if (ns % 100000000 == 0) rig.CheckVisible(p, "hand", ns);
    const double v = (p.position_mm - prev.position_mm).norm() / dt;
    speed.push_back(v);
    max_rate = std::max(max_rate, RateDegPerS(prev, p, dt));
    max_acc = std::max(max_acc, std::fabs(v - prev_v) / dt);
    prev = p;
    prev_v = v;
  }
  // moves: maximal runs above 1 mm/s; each one's peak within 0.1..0.5 m/s
  int moves = 0, stops = 0;
  double peak = 0;
  size_t run = 0;
  for (size_t i = 0; i < speed.size(); ++i) {
    if (speed[i] > 1.0) {
      peak = std::max(peak, speed[i]);
      ++run;
    } else if (run > 0) {
      ck_assert_msg(peak >= 99.0 && peak <= 500.5, "move %d: peak %.1f mm/s", moves, peak);
      ++moves;
      peak = 0;
      run = 0;
    } else {
      ++stops;
    }
  }
  printf("hand: %d moves, %.1f s still, max rate %.1f deg/s, max |dv/dt| %.0f mm/s^2\n", moves,
         stops * dt, max_rate, max_acc);
  ck_assert_int_gt(moves, 60);
  ck_assert(stops * dt > 10);  // it does stop
  ck_assert_msg(max_rate <= 90.0, "rate %.1f deg/s", max_rate);
  ck_assert_msg(max_rate > 45.0, "rate %.1f deg/s: hardly turns", max_rate);
  ck_assert_msg(max_acc < 20000, "acceleration %.0f mm/s^2: not smooth", max_acc);
  // starts at rest at the centre; repeats after its length seamlessly
  SG_ASSERT_NEAR((t->At(0).position_mm - rig.frame.centre_mm).norm(), 0.0, 1e-9);
  // deterministic for a seed, different between seeds
  auto again = sg::MakeTrajectory("hand:random-seed=3,length=120", rig.frame);
  auto other = sg::MakeTrajectory("hand:random-seed=4,length=120", rig.frame);
  ck_assert(again->At(33333333333LL).position_mm == t->At(33333333333LL).position_mm);
  ck_assert((other->At(33333333333LL).position_mm - t->At(33333333333LL).position_mm).norm() > 1.0);
  // seed= is the old name of random-seed: the same motion
  auto old_name = sg::MakeTrajectory("hand:seed=3,length=120", rig.frame);
  ck_assert(old_name->At(33333333333LL).position_mm == t->At(33333333333LL).position_mm);
}
GST_END_TEST;

GST_START_TEST(test_static_and_csv) {
  Rig rig;
  auto s = sg::MakeTrajectory("static:x=10,y=-20,z=780,a=0,b=0,c=0", rig.frame);
  const sg::BodyPose p = s->At(5000000000LL);
  ck_assert(p.position_mm == Eigen::Vector3d(10, -20, 780));
  SG_ASSERT_NEAR(sg::AngleBetweenDeg(p.orientation, rig.frame.presentation), 0.0, 1e-9);
  rig.CheckVisible(p, "static", 0);
  auto sa = sg::MakeTrajectory("static:a=30,abs=1", rig.frame);
  SG_ASSERT_NEAR(sg::AngleBetweenDeg(sa->At(0).orientation, sg::QuaternionFromAbc({30, 0, 0})), 0.0,
                 1e-9);
  ck_assert((sa->At(0).position_mm - rig.frame.centre_mm).norm() < 1e-9);

  // CSV: linear position, slerp, held at the ends, invalid rows skipped
  const std::string path = SgTempDir() + "/traj.csv";
  {
    sg::PoseCsvWriter w(path);
    sg::PoseRow r;
    r.valid = true;
    r.t_ns = 1000000000;
    r.position_mm = {0, 0, 700};
    r.orientation = {1, 0, 0, 0};
    ck_assert(w.Write(r));
    r.t_ns = 1500000000;
    r.valid = false;
    r.position_mm = {999, 999, 999};
    ck_assert(w.Write(r));
    r.valid = true;
    r.t_ns = 2000000000;
    r.position_mm = {100, -50, 800};
    const Eigen::Quaterniond q = sg::QuaternionFromAbc({40, 0, 0});
    r.orientation = {q.w(), q.x(), q.y(), q.z()};
    ck_assert(w.Write(r));
  }
  auto c = sg::MakeTrajectory("csv:" + path, rig.frame);
  const sg::BodyPose m = c->At(1250000000);
  SG_ASSERT_NEAR(m.position_mm.x(), 25.0, 1e-6);
  SG_ASSERT_NEAR(m.position_mm.y(), -12.5, 1e-6);
  SG_ASSERT_NEAR(m.position_mm.z(), 725.0, 1e-6);
  SG_ASSERT_NEAR(sg::AbcFromQuaternion(m.orientation).a_deg, 10.0, 1e-6);
  ck_assert(c->At(0).position_mm == Eigen::Vector3d(0, 0, 700));
  ck_assert(c->At(9000000000LL).position_mm == Eigen::Vector3d(100, -50, 800));
}
GST_END_TEST;

GST_START_TEST(test_spec_errors) {
  auto expect = [](const std::string &spec, const char *needle) {
    try {
      sg::MakeTrajectory(spec);
    } catch (const sg::TrajectoryError &e) {
      ck_assert_msg(std::string(e.what()).find(needle) != std::string::npos, "%s: %s", spec.c_str(),
                    e.what());
      return;
    }
    ck_abort_msg("accepted '%s'", spec.c_str());
  };
  expect("circle", "unknown trajectory");
  expect("figure8:speed=3", "unknown key 'speed'");
  expect("figure8:period=abc", "not a number");
  expect("figure8:period=0", "period");
  expect("figure8:period", "key=value");
  expect("hand:random-seed=1.5", "random-seed must be a non-negative integer");
  expect("hand:seed=1.5", "random-seed must be a non-negative integer");
  expect("hand:vmin=600", "vmin");
  expect("csv:", "csv:PATH");
  expect("csv:/nonexistent/x.csv", "/nonexistent/x.csv");
  // defaults work without a calibration
  auto t = sg::MakeTrajectory("figure8");
  ck_assert(std::isfinite(t->At(123).position_mm.z()));
}
GST_END_TEST;

static Suite *trajectory_suite(void) {
  Suite *s = suite_create("trajectory");
  TCase *tc = tcase_create("general");
  tcase_set_timeout(tc, 120);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_frame);
  tcase_add_test(tc, test_figure8);
  tcase_add_test(tc, test_hand);
  tcase_add_test(tc, test_static_and_csv);
  tcase_add_test(tc, test_spec_errors);
  return s;
}

GST_CHECK_MAIN(trajectory);
