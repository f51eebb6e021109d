// The virtual rig's renderer: what one camera of a calibrated stereo pair sees of a marker body.
//
// Image model (DN = 8-bit grey levels):
// - Each marker is a square plate: the ArUco bitmap (cv::aruco, the body's dictionary) with its
//   black border, a one-cell white quiet zone around it, then a neutral rim (default half a
//   cell, so that a 40 mm marker fills the 60 mm face of the virtual-cell cube). The back of a
//   plate is neutral too. Plates hide each other by depth.
// - Area sampling: each pixel is the mean of supersample x supersample samples spread evenly
//   over the pixel's square, with OpenCV's convention that (0, 0) is the centre of the first
//   pixel. Each sample's ray is the exactly undistorted (inverse of the calibration's
//   distortion) position of that sample: the undistorted rays of all pixel corners are computed
//   once per camera; a sample's ray is the bilinear blend of its pixel's four corner rays (the
//   distortion is smooth: the blend is within 1e-4 px of the exact inverse).
// - Only pixels whose footprint crosses a region boundary are supersampled; a pixel entirely
//   inside one region takes that region's value, which is exactly what the samples would give.
//   Only the bounding box of the plates is rendered; the rest is the cached background. The
//   result is byte-identical to RenderNaive (every pixel supersampled), only faster.
// - Then, in this order: vignetting (gain 1 - v (r / r_corner)^2), Gaussian blur (sigma px),
//   sensor noise (Gaussian, sigma DN, seeded by random_seed, camera and frame index), rounding.
// Deterministic: the same calibration, body, options, pose and frame index give the same bytes.
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <stdexcept>

#include "core/error.h"
#include "geometry/board_spec.h"
#include "geometry/body.h"
#include "geometry/calibration.h"
#include "render/trajectory.h"

namespace sg {

class RenderError : public Error {
 public:
  explicit RenderError(const std::string& what,
                       ErrorCategory category = ErrorCategory::kConfiguration, int os_error = 0)
      : Error(category, what, os_error) {}
};

enum class CameraSide { kLeft = 0, kRight = 1 };

struct RenderOptions {
  int supersample = 8;       // samples per pixel along each axis (1..16)
  int black = 20;            // DN of the marker's black cells
  int white = 225;           // DN of white cells and the quiet zone
  int neutral = 140;         // DN of the plates' rims and backs
  int background = 70;       // DN of the plain background (no clutter)
  bool clutter = false;      // a cluttered background instead (deterministic for random_seed)
  double rim_mm = -1;        // neutral rim around the quiet zone (mm); < 0: half a cell
  double vignetting = 0;     // relative darkening at the image corners (0..0.9)
  double blur_sigma_px = 0;  // Gaussian blur (px), 0 = none
  double noise_sigma = 0;    // sensor noise (DN), 0 = none
  uint64_t random_seed = 0;  // clutter and noise
};

class CameraRenderer {
 public:
  // Throws RenderError (unsupported distortion model, bad options, unknown marker id) or
  // BodyError (unknown dictionary).
  CameraRenderer(const StereoCalibration& calib, CameraSide side, const Body& body,
                 const RenderOptions& options = {});
  // A calibration board (lib/geometry/board_spec.h) instead of a marker body; poses are then
  // board -> left camera. The board has a white margin and a neutral back. Throws BoardError
  // for a board that cannot exist.
  CameraRenderer(const StereoCalibration& calib, CameraSide side, const BoardSpec& board,
                 const RenderOptions& options = {});
  ~CameraRenderer();
  CameraRenderer(const CameraRenderer&) = delete;
  CameraRenderer& operator=(const CameraRenderer&) = delete;

  int width() const;
  int height() const;

  // Renders the body at `pose` (body -> left camera), or the background only if pose is null
  // (the marker hidden), into a GRAY8 image of width() x height() at dst with `stride` bytes per
  // row. frame_index seeds the noise. Throws RenderError for a non-finite pose. Not
  // thread-safe (per-renderer work buffers): use one renderer per thread.
  void Render(const BodyPose* pose, uint64_t frame_index, uint8_t* dst, size_t stride);
  cv::Mat Render(const BodyPose& pose, uint64_t frame_index = 0);
  // Render in two steps, for a cache of renders that are reused with a new frame's noise:
  // RenderClean draws everything but the noise (only last_region() differs from the
  // background); AddNoise then adds frame_index's noise, giving exactly Render's bytes.
  // AddNoise only reads what the constructor built: safe from any thread, also while another
  // thread renders.
  void RenderClean(const BodyPose* pose, uint8_t* dst, size_t stride);
  void AddNoise(uint64_t frame_index, uint8_t* dst, size_t stride) const;
  // The reference: every pixel supersampled (skipping, per pixel, only the plates its corners
  // prove it cannot see; with every_sample, not even that: every sample against everything).
  // About 0.1 s (1-2 s with every_sample) at 1920x1200.
  cv::Mat RenderNaive(const BodyPose& pose, uint64_t frame_index = 0, bool every_sample = false);

  // The pixels re-rendered for the last Render (the plates' bounding box, clipped); empty if
  // nothing was visible.
  cv::Rect last_region() const;
  // Pixels supersampled in the last Render (the rest of the region was uniform).
  size_t last_supersampled() const;

  // Projection of a point in the left camera frame to this camera's raw (distorted) image, px.
  cv::Point2d Project(const Eigen::Vector3d& p_left_mm) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace sg
