// Trajectories of the virtual rig: the pose of the marker body (body -> left camera frame,
// position in mm, unit quaternion) as a function of time (ns).
//
// Spec strings (MakeTrajectory), "name" or "name:key=value,key=value":
//   figure8[:period=8,ax=150,ay=80,az=40,rot=25]
//       A figure-eight in the workspace plane (facing the rig) with rotations: x = ax sin(wt),
//       y = ay sin(2wt), depth az sin(wt + 90 deg); the body turns by up to `rot` degrees about
//       each workspace axis. period in s, amplitudes in mm, rot in degrees.
//   static[:x=..,y=..,z=..,a=..,b=..,c=..,abs=0]
//       A fixed pose. x, y, z: body origin in the left camera frame (mm, default the workspace
//       centre). a, b, c: KUKA angles (deg) relative to the presentation orientation (the body
//       facing the rig, upright); with abs=1 they are the orientation in the left camera frame.
//   csv:PATH
//       Poses from a pose CSV (lib/core/pose_csv.h, e.g. a ground-truth or posesink file):
//       linear interpolation of position, slerp of orientation, held at the ends; invalid rows
//       are skipped.
//   hand[:random-seed=1,vmin=100,vmax=500,wmax=90,length=600]
//       A hand-like motion, the same for the same random-seed (the old key seed= still
//       works): minimum-jerk moves between random targets in the workspace box, peak speed per
//       move in [vmin, vmax] mm/s, angular rate <= wmax deg/s, stops of 0-1.5 s and direction
//       changes; it starts and ends at the centre at rest and repeats after `length` seconds.
//
// The workspace frame (TrajectoryFrame): origin at the point where the two optical axes cross
// (closest approach), z pointing away from the rig along the bisector of the two viewing
// directions, y along the left camera's y (down). Figure-eight and hand motion stay within
// +-150 mm (x), +-80 mm (y), +-50 mm (z) and +-25 deg of the presentation orientation, so that
// a marker facing the rig stays visible in both views.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>

#include "core/error.h"

namespace sg {

struct Body;
struct StereoCalibration;

class TrajectoryError : public Error {
 public:
  explicit TrajectoryError(const std::string& what,
                           ErrorCategory category = ErrorCategory::kConfiguration, int os_error = 0)
      : Error(category, what, os_error) {}
};

struct BodyPose {
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();            // body origin, left cam
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // body -> left camera
  Eigen::Isometry3d Isometry() const;
};

struct TrajectoryFrame {
  Eigen::Vector3d centre_mm{0, 0, 780};
  // workspace axes -> left camera frame
  Eigen::Quaterniond workspace = Eigen::Quaterniond::Identity();
  // body orientation (body -> left camera) at zero rotation: the body's markers face the rig
  Eigen::Quaterniond presentation{0, 1, 0, 0};  // 180 deg about x: marker z toward the camera
};

// The workspace frame of a calibrated pair and the presentation orientation of a body: the
// mean of the body's marker normals points back along the bisector, the first marker upright.
TrajectoryFrame MakeTrajectoryFrame(const StereoCalibration& calib, const Body& body);
// The same for any object: `normal` (body frame) turned toward the rig, `up` (body frame) up.
TrajectoryFrame MakeTrajectoryFrame(const StereoCalibration& calib, const Eigen::Vector3d& normal,
                                    const Eigen::Vector3d& up);

class Trajectory {
 public:
  virtual ~Trajectory() = default;
  // Pose at time t (ns since the start of the stream); defined for every t >= 0.
  virtual BodyPose At(int64_t t_ns) const = 0;
  // The spec this trajectory was made from, normalised (all parameters).
  virtual std::string Describe() const = 0;
  // The trajectory repeats after this time, At(t + period_ns()) = At(t) up to rounding, so an
  // image of instant t can be shown again at t + period_ns(); 0: it does not repeat.
  virtual int64_t period_ns() const { return 0; }
};

// Throws TrajectoryError naming the spec and the problem (unknown name or key, bad number,
// unreadable CSV).
std::unique_ptr<Trajectory> MakeTrajectory(const std::string& spec,
                                           const TrajectoryFrame& frame = {});

}  // namespace sg
