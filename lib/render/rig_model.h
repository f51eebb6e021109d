// The virtual rig's world: a calibrated stereo pair, what it sees (a marker body or a
// calibration board), how that moves (a trajectory, trajectory.h) and when it is hidden. The one
// place that says how a camera of the virtual rig is made and what it shows at a trajectory
// time. Both ways to run the rig are built on it: VirtualRigCamera (virtual_rig.h, one camera
// frame by frame, behind the virtualrigsrc element) and RigScene (rig_scene.h, both cameras on
// one clock with render workers and a period cache, the fake GigE rig). What they add is their
// own: settings and file loading, timing, and the truth CSV's extra columns.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "core/pose_csv.h"
#include "geometry/board_spec.h"
#include "geometry/body.h"
#include "geometry/calibration.h"
#include "render/renderer.h"
#include "render/trajectory.h"

namespace sg {

// Time windows [start, end) in ns in which the marker is hidden.
using TimeWindows = std::vector<std::pair<int64_t, int64_t>>;
bool InWindows(const TimeWindows& w, int64_t t_ns);
// Windows [start, end) given in seconds. A time t_ns >= 0 lies in a result window exactly when
// its seconds, computed as the double t_ns * 1e-9, lie in the given one: a boundary on the
// frame grid (9 s at 50 fps) stays on the side a comparison in seconds puts it. Windows that
// hold no time (end <= start, NaN) are dropped.
TimeWindows TimeWindowsFromSeconds(const std::vector<std::pair<double, double>>& windows_s);

class RigModel {
 public:
  // A marker body; poses are body -> left camera. Throws TrajectoryError.
  RigModel(const StereoCalibration& calib, const Body& body, const std::string& trajectory);
  // A calibration board (lib/geometry/board_spec.h): the trajectory moves the board's centre,
  // printed face toward the rig, board y down; poses are the board frame's. Throws BoardError or
  // TrajectoryError.
  RigModel(const StereoCalibration& calib, const BoardSpec& board, const std::string& trajectory);
  ~RigModel();
  RigModel(const RigModel&) = delete;
  RigModel& operator=(const RigModel&) = delete;

  const StereoCalibration& calibration() const { return calib_; }
  bool board() const { return std::holds_alternative<BoardSpec>(object_); }
  // The trajectory repeats after this time (Trajectory::period_ns; 0: it does not).
  int64_t period_ns() const { return trajectory_->period_ns(); }

  // A renderer of camera `side` showing the body or board. Throws RenderError, BodyError or
  // BoardError.
  std::unique_ptr<CameraRenderer> MakeRenderer(CameraSide side, const RenderOptions& options) const;

  // The body (board) -> left camera at trajectory time t_ns. Pose and Hidden only read: safe
  // from several threads at once (RigScene's render workers).
  BodyPose Pose(int64_t t_ns) const;
  // Trajectory time windows in which the marker is hidden (none until set).
  void set_hidden(TimeWindows hidden) { hidden_ = std::move(hidden); }
  bool Hidden(int64_t t_ns) const { return InWindows(hidden_, t_ns); }

  // The ground-truth row (lib/core/pose_csv.h) of `pose` at t_ns, without extra columns.
  static PoseRow TruthRow(uint64_t t_ns, bool valid, const BodyPose& pose);

 private:
  StereoCalibration calib_;
  std::variant<Body, BoardSpec> object_;
  std::unique_ptr<Trajectory> trajectory_;
  // A board: its frame's origin seen from its centre, the point the trajectory moves.
  Eigen::Vector3d board_origin_ = Eigen::Vector3d::Zero();
  TimeWindows hidden_;
};

}  // namespace sg
