// Binary payloads of the project's custom caps (DESIGN.md "Data between elements").
//
// Every payload starts with a 12-byte header: magic (4 ASCII bytes), version (u16), reserved (u16),
// body length (u32); then the body, little-endian, fixed layout per version. Decoders reject a
// wrong magic, an unknown version, a short or over-long buffer and non-finite numbers, and say why.
//
//   caps                          magic   struct
//   application/x-aruco-stereo    SGAS    StereoObservation
//   application/x-marker-pose     SGMP    MarkerPose
//   application/x-pose-state      SGPS    PoseState
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace sg {

inline constexpr char kArucoStereoCaps[] = "application/x-aruco-stereo";
inline constexpr char kMarkerPoseCaps[] = "application/x-marker-pose";
inline constexpr char kPoseStateCaps[] = "application/x-pose-state";
inline constexpr int kWireVersion = 1;
// x-pose-state is at version 2 (adds the accelerations); its decoder still reads version 1.
inline constexpr int kPoseStateWireVersion = 2;

struct Vec3 {
  double x = 0, y = 0, z = 0;
};
struct Quat {  // unit quaternion, Hamilton convention, w first
  double w = 1, x = 0, y = 0, z = 0;
};

// --- application/x-aruco-stereo ------------------------------------------------------------
struct Point2 {
  double x = 0,
         y = 0;  // pixels, raw (distorted) image, OpenCV convention: (0,0) = centre of pixel 0
};
struct MarkerObservation {
  int32_t id = -1;
  std::array<Point2, 4> corners{};  // in aruco detection order
  float sharpness = 0.f;            // detector-specific quality figure, 0 = unknown
};
struct ViewObservation {
  uint64_t pts_ns = 0;   // running time of this camera's exposure
  bool present = false;  // false: no frame from this camera for this pair (timeout, gap)
  std::vector<MarkerObservation> markers;
};
struct StereoObservation {
  uint64_t pts_ns = 0;  // running time of the pair
  uint64_t sequence = 0;
  uint32_t width = 0, height = 0;
  ViewObservation left, right;
};

// --- application/x-marker-pose -------------------------------------------------------------
enum MarkerPoseFlags : uint32_t {
  kPoseNoMarker = 1u << 0,          // nothing seen in one or both views
  kPoseTooFewPoints = 1u << 1,      // not enough stereo correspondences for a fit
  kPoseResidualTooLarge = 1u << 2,  // fit residual above the threshold
  kPoseReprojTooLarge = 1u << 3,    // reprojection error above the threshold
  kPoseDegenerate = 1u << 4,        // points nearly collinear, fit not unique
  kPoseOneViewOnly = 1u << 5,       // a view missing in this pair
  // Reprojection error beyond what the corner noise explains (chi-square test): the two views
  // do not show one rigid pose, e.g. a pair whose frames show different instants.
  kPoseViewsDisagree = 1u << 6,
};
constexpr int kMarkerPoseFlagCount = 7;
static_assert(kPoseViewsDisagree == 1u << (kMarkerPoseFlagCount - 1), "a new flag needs a name");
// The reason bit BIT (0..kMarkerPoseFlagCount-1) stands for, in words: "no marker", ...
const char* MarkerPoseFlagName(int bit);
struct MarkerPose {
  uint64_t pts_ns = 0;  // running time of the pair's exposure
  uint64_t sequence = 0;
  bool valid = false;
  uint32_t flags = 0;  // MarkerPoseFlags
  Vec3 position_mm;    // body origin in the left camera frame
  Quat orientation;    // body -> left camera
  // 6x6 covariance, row-major: [x y z] mm^2, [rx ry rz] deg^2 (small rotation in camera frame).
  std::array<double, 36> covariance{};
  double residual_mm = 0;    // RMS 3-D fit residual
  double reproj_px = 0;      // RMS reprojection error
  std::vector<int32_t> ids;  // marker ids used in the fit
};

// --- application/x-pose-state --------------------------------------------------------------
enum class PoseStatus : uint32_t {
  kInvalid = 0,    // never initialised, or reset
  kFresh = 1,      // the state at (or within the fresh window of) a measurement
  kPredicted = 2,  // extrapolated from the last measurement
  kStale = 3,      // last measurement older than max-age: do not use
};
enum PoseStateFlags : uint32_t {
  kStateOutlierRejected = 1u << 0,     // the last measurement was rejected by the gate
  kStateReinitialised = 1u << 1,       // filter re-initialised (after consecutive rejections)
  kStateHorizonCapped = 1u << 2,       // prediction horizon capped
  kStateJumpRejected = 1u << 3,        // measurement rejected by the hard jump / speed limit
  kStateMeasurementInvalid = 1u << 4,  // the last input pose was flagged invalid
  kStateLateMeasurement = 1u << 5,     // the last measurement came too late (or twice): dropped
  // Too few measurements since the filter (re)started for its rates to be observed (the first
  // state after a re-acquisition has zero velocity): follow it, but do not anchor a motion on it.
  kStateRatesUnsettled = 1u << 6,
};
struct PoseState {
  uint64_t t_ns = 0;            // running time this state refers to
  uint64_t measurement_ns = 0;  // running time of the newest fused measurement
  uint64_t sequence = 0;        // sequence of the newest fused measurement
  PoseStatus status = PoseStatus::kInvalid;
  uint32_t flags = 0;  // PoseStateFlags
  Vec3 position_mm;
  Quat orientation;
  Vec3 velocity_mm_s;
  Vec3 angular_velocity_deg_s;          // in the camera frame
  std::array<double, 36> covariance{};  // as MarkerPose::covariance
  Vec3 acceleration_mm_s2;              // version 2 (0 from a version 1 payload)
  Vec3 angular_acceleration_deg_s2;     // in the camera frame, version 2
  bool usable() const { return status == PoseStatus::kFresh || status == PoseStatus::kPredicted; }
};

// Encoders never fail. Decoders return false and fill *error on a bad buffer.
std::vector<uint8_t> Encode(const StereoObservation& v);
std::vector<uint8_t> Encode(const MarkerPose& v);
std::vector<uint8_t> Encode(const PoseState& v);
bool Decode(const uint8_t* data, size_t size, StereoObservation* out, std::string* error);
bool Decode(const uint8_t* data, size_t size, MarkerPose* out, std::string* error);
bool Decode(const uint8_t* data, size_t size, PoseState* out, std::string* error);

const char* PoseStatusName(PoseStatus s);

}  // namespace sg
