#include "render/rig_model.h"

#include <cmath>
#include <limits>

#include "core/pose_eigen.h"

namespace sg {
namespace {

// The first t_ns >= 0 whose seconds t_ns * 1e-9 (double) are >= s (s not NaN); INT64_MAX if
// no time in range is. t_ns * 1e-9 never decreases as t_ns grows, so from the nearest guess
// a step or two finds it.
int64_t FirstNsAtOrAfter(double s) {
  if (!(s > 0)) return 0;
  if (!(s < 9e9)) return std::numeric_limits<int64_t>::max();
  auto seconds = [](int64_t t) { return static_cast<double>(t) * 1e-9; };
  int64_t t = static_cast<int64_t>(std::ceil(s * 1e9));
  while (t > 0 && seconds(t - 1) >= s) --t;
  while (seconds(t) < s) ++t;
  return t;
}

}  // namespace

bool InWindows(const TimeWindows& w, int64_t t) {
  for (const auto& [a, b] : w)
    if (t >= a && t < b) return true;
  return false;
}

TimeWindows TimeWindowsFromSeconds(const std::vector<std::pair<double, double>>& windows_s) {
  TimeWindows out;
  for (const auto& [a, b] : windows_s)
    if (b > a) out.emplace_back(FirstNsAtOrAfter(a), FirstNsAtOrAfter(b));
  return out;
}

RigModel::RigModel(const StereoCalibration& calib, const Body& body, const std::string& trajectory)
    : calib_(calib),
      object_(body),
      trajectory_(MakeTrajectory(trajectory, MakeTrajectoryFrame(calib, body))) {}

RigModel::RigModel(const StereoCalibration& calib, const BoardSpec& board,
                   const std::string& trajectory)
    : calib_(calib), object_(board) {
  const auto corners = BoardCorners(board);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& c : corners) centre += c;
  centre /= static_cast<double>(corners.size());
  board_origin_ = -centre;
  // printed face toward -z, board y down
  trajectory_ = MakeTrajectory(
      trajectory, MakeTrajectoryFrame(calib, -Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitY()));
}

RigModel::~RigModel() = default;

std::unique_ptr<CameraRenderer> RigModel::MakeRenderer(CameraSide side,
                                                       const RenderOptions& options) const {
  return std::visit(
      [&](const auto& object) {
        return std::make_unique<CameraRenderer>(calib_, side, object, options);
      },
      object_);
}

BodyPose RigModel::Pose(int64_t t_ns) const {
  BodyPose pose = trajectory_->At(t_ns);
  // a board: the trajectory moves its centre
  if (board()) pose.position_mm = pose.Isometry() * board_origin_;
  return pose;
}

PoseRow RigModel::TruthRow(uint64_t t_ns, bool valid, const BodyPose& pose) {
  PoseRow row;
  row.t_ns = t_ns;
  row.valid = valid;
  row.position_mm = ToVec3(pose.position_mm);
  row.orientation = ToQuat(pose.orientation);
  return row;
}

}  // namespace sg
