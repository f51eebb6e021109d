#include "render/virtual_rig.h"

#include <sstream>

#include "core/pose_csv.h"
#include "geometry/body.h"
#include "geometry/calibration.h"

namespace sg {

TimeWindows ParseTimeWindowsMs(const std::string& spec) {
  TimeWindows out;
  std::stringstream ss(spec);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    const auto dash = item.find('-', 1);
    double a = 0, b = 0;
    bool ok = dash != std::string::npos;
    if (ok) {
      std::istringstream ia(item.substr(0, dash)), ib(item.substr(dash + 1));
      ia.imbue(std::locale::classic());
      ib.imbue(std::locale::classic());
      ok = (ia >> a) && ia.eof() && (ib >> b) && ib.eof() && a >= 0 && b > a && b < 1e12;
    }
    if (!ok)
      throw VirtualRigError("occlusion '" + spec + "': '" + item +
                            "' is not START-END in ms with 0 <= START < END (e.g. 9000-10000)");
    out.emplace_back(static_cast<int64_t>(a * 1e6), static_cast<int64_t>(b * 1e6));
  }
  return out;
}

const std::vector<std::string>& VirtualRigCamera::TruthExtraColumns() {
  static const std::vector<std::string> cols = {"frame", "visible"};
  return cols;
}

VirtualRigCamera::VirtualRigCamera(const VirtualRigSettings& s) {
  if (s.calibration.empty())
    throw VirtualRigError("no calibration file given (property 'calibration')");
  const StereoCalibration calib = LoadStereoCalibration(s.calibration);
  if (!s.board.empty())
    rig_ = std::make_unique<RigModel>(calib, ParseBoardSpec(s.board), s.trajectory);
  else
    rig_ = std::make_unique<RigModel>(
        calib,
        s.body.empty() ? SingleMarkerBody(s.marker_id, s.marker_size_mm, s.dictionary)
                       : LoadBody(s.body),
        s.trajectory);
  renderer_ = rig_->MakeRenderer(s.camera, s.render);
  rig_->set_hidden(ParseTimeWindowsMs(s.occlusion));
  if (!s.truth_location.empty())
    truth_ = std::make_unique<PoseCsvWriter>(s.truth_location, TruthExtraColumns());
}

VirtualRigCamera::~VirtualRigCamera() = default;

int VirtualRigCamera::width() const { return renderer_->width(); }
int VirtualRigCamera::height() const { return renderer_->height(); }

VirtualRigCamera::Frame VirtualRigCamera::At(int64_t t_ns) const {
  Frame f;
  f.pose = rig_->Pose(t_ns);
  // A body's position through the identity offset, as this camera has always computed it:
  // p + R * 0 is p, but for a coordinate that is exactly -0 (a csv: trajectory's row), which
  // becomes +0 in the truth (RigScene keeps it -0).
  if (!rig_->board()) {
    const Eigen::Vector3d origin = Eigen::Vector3d::Zero();
    f.pose.position_mm = f.pose.Isometry() * origin;
  }
  f.visible = !rig_->Hidden(t_ns);
  return f;
}

VirtualRigCamera::Frame VirtualRigCamera::Render(uint64_t frame_index, int64_t t_ns, uint8_t* dst,
                                                 size_t stride) {
  const Frame f = At(t_ns);
  renderer_->Render(f.visible ? &f.pose : nullptr, frame_index, dst, stride);
  if (truth_) {
    BodyPose truth = f.pose;
    truth.orientation = f.pose.orientation.normalized();
    // valid: the truth is known even while the marker is hidden
    const PoseRow row = RigModel::TruthRow(static_cast<uint64_t>(t_ns), true, truth);
    if (!truth_->Write(row, {std::to_string(frame_index), f.visible ? "1" : "0"}))
      throw VirtualRigError("cannot write the ground truth: " + truth_->error());
  }
  return f;
}

}  // namespace sg
