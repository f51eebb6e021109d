// One camera of the virtual rig, frame by frame: the element's settings loaded into a RigModel
// (calibration, marker body or board, trajectory, occlusion; rig_model.h), one renderer and the
// ground truth. The logic behind the virtualrigsrc element (plugins/virtualrig), also usable on
// its own (two of them on one trajectory make a synchronised stereo pair).
#pragma once

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "render/renderer.h"
#include "render/rig_model.h"
#include "render/trajectory.h"

namespace sg {

class PoseCsvWriter;

// Bad settings (names the setting and what is wrong); calibration, body and trajectory problems
// keep their own types (CalibrationError, BodyError, TrajectoryError).
class VirtualRigError : public Error {
 public:
  explicit VirtualRigError(const std::string& what,
                           ErrorCategory category = ErrorCategory::kConfiguration, int os_error = 0)
      : Error(category, what, os_error) {}
};

// "START-END[,START-END...]" in ms (e.g. "9000-10000"); "" = none (TimeWindows: rig_model.h).
// Throws VirtualRigError.
TimeWindows ParseTimeWindowsMs(const std::string& spec);

struct VirtualRigSettings {
  CameraSide camera = CameraSide::kLeft;
  std::string calibration;     // stereo calibration YAML (required)
  std::string body;            // body YAML; "" = a single marker:
  double marker_size_mm = 50;  //   its black square edge (mm)
  int marker_id = 0;           //   its id
  std::string dictionary = "DICT_4X4_50";
  // A calibration board (ParseBoardSpec) instead of the marker body; the trajectory then moves
  // the board's centre, the truth is the board frame's pose (lib/geometry/board_spec.h).
  std::string board;
  std::string trajectory = "figure8";  // MakeTrajectory spec
  std::string occlusion;               // ParseTimeWindowsMs spec
  std::string truth_location;          // ground-truth pose CSV ("" = none)
  RenderOptions render;
};

class VirtualRigCamera {
 public:
  // Loads and validates everything; throws CalibrationError, BodyError, TrajectoryError,
  // RenderError, BoardError, VirtualRigError or PoseCsvError (truth file cannot be created).
  explicit VirtualRigCamera(const VirtualRigSettings& settings);
  ~VirtualRigCamera();

  int width() const;
  int height() const;
  const StereoCalibration& calibration() const { return rig_->calibration(); }

  struct Frame {
    BodyPose pose;         // body -> left camera at the exposure time
    bool visible = false;  // false inside an occlusion window
  };
  // Renders the frame exposed at t_ns (the stream's running time; frame_index seeds the noise)
  // into dst (GRAY8, width() x height(), `stride` bytes per row) and appends the ground-truth
  // row. Throws VirtualRigError if the truth file cannot be written (disk full).
  Frame Render(uint64_t frame_index, int64_t t_ns, uint8_t* dst, size_t stride);
  // The pose at t_ns (no rendering).
  Frame At(int64_t t_ns) const;

  // Columns the truth CSV carries after the standard ones.
  static const std::vector<std::string>& TruthExtraColumns();

 private:
  std::unique_ptr<RigModel> rig_;
  std::unique_ptr<CameraRenderer> renderer_;
  std::unique_ptr<PoseCsvWriter> truth_;
};

}  // namespace sg
