// What the fake GigE stereo rig draws: both cameras of the calibrated pair on one trajectory clock.
// The scene and its cameras are a RigModel (rig_model.h, as for virtualrigsrc's camera); this adds
// the cameras' clock, render workers and the period cache. Pure C++ (no Aravis, no GLib), shared
// by the fake-rig tool (GigE cameras in network namespaces), sg-run's in-process fallback (Aravis
// "Fake" interface) and the cell tests.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace sg {

class PoseCsvWriter;
class CameraRenderer;
class RigModel;

struct RigSceneOptions {
  // "marker": lib/render's view of the marker body moving along `trajectory`;
  // "pattern": the checkable ramp of frame_stamp.h (no calibration needed).
  std::string scene = "marker";
  std::string calibration = "data/virtual-cell/calibration.yml";
  std::string body = "data/virtual-cell/body.yml";
  std::string trajectory = "figure8";  // lib/render/trajectory.h spec
  // Trajectory time windows [start, end) (s) in which the marker is hidden (occlusion).
  std::vector<std::pair<double, double>> hidden;
  double noise_sigma = 1.0;  // sensor noise (DN)
  int supersample = 4;       // samples per pixel along each axis (lib/render; 8 is its default)
  uint64_t random_seed = 1;
  int width = 1920;  // the pattern scene's size; the marker scene uses the calibration's
  int height = 1200;
  double fps = 50.0;
  bool stamp = true;       // write the frame stamp (frame_stamp.h) into row 0
  std::string truth_path;  // ground-truth CSV ("" = none)
  // Trajectory time zero, CLOCK_REALTIME ns; 0 = the instant of the first frame a camera takes
  // (acquisition start), so a slow pipeline start-up does not eat into the trajectory.
  uint64_t epoch_ns = 0;
  // false: no render workers; RenderInstant() renders (tests drive the timing themselves).
  bool render_workers = true;
  // A trajectory that repeats (period_frames() > 0): render its whole period in the
  // constructor (two threads; seconds at 1920x1200), so that no frame is ever skipped. false:
  // the workers render it ahead of the cameras while they run, skipping what comes too late.
  bool prerender = true;
};

class RigScene {
 public:
  // Throws std::runtime_error (bad options, calibration, body or trajectory; names the file).
  explicit RigScene(const RigSceneOptions& options);
  ~RigScene();
  RigScene(const RigScene&) = delete;
  RigScene& operator=(const RigScene&) = delete;

  // The image size the scene draws (the calibration's for the marker scene).
  int width() const { return width_; }
  int height() const { return height_; }

  // Draws camera `camera` (0 = left, 1 = right) into an 8-bit image for the frame whose camera
  // clock (CLOCK_REALTIME ns) reads `camera_time_ns`. The fake cameras fire on multiples of the
  // frame period, so both cameras' frames of one instant map to the same exposure instant.
  // The marker scene is rendered ahead by one worker thread per camera (render and transfer
  // overlap; the camera thread only composes: background, the rendered region, this frame's
  // noise). A trajectory that repeats after a whole number of frames (figure8, static) is
  // rendered once per instant of its period and then only composed: a 1920x1200 view costs
  // 15-25 ms to render, more than two cameras at 50 fps leave on two cores, so after the first
  // period the rig costs little. A frame shows exactly the instant it is stamped with, or
  // nothing: if the render of this instant is not ready within 3/4 of a period, the frame is
  // skipped, as a triggered camera skips a trigger it cannot serve. Returns false then: the
  // image is flat grey without a stamp (a GigE fake camera sends every frame it fills; sg-run's
  // in-process rig drops it), counted in skipped() and in the truth CSV's `skipped` column. A
  // size other than width() x height() gets a flat grey image, counts as a size error and
  // returns false.
  bool Draw(int camera, uint64_t camera_time_ns, uint8_t* pixels, int width, int height,
            size_t stride);

  // Renders instant `frame` of camera `camera` and publishes it, as a worker does (tests, with
  // render_workers = false).
  void RenderInstant(int camera, int64_t frame);

  // Instants per period of the render cache (0: the trajectory does not repeat on the frame
  // grid, or its period does not fit: renders are kept for a few instants ahead only).
  int64_t period_frames() const { return period_frames_; }
  // True once every instant of the period is rendered for both cameras (never without a
  // period).
  bool all_rendered() const;

  uint64_t period_ns() const { return period_ns_; }
  // The exposure instant of a frame whose camera woke at camera_time_ns: the cameras wake just
  // after a multiple of the period, so the multiple below.
  uint64_t ExposureNs(uint64_t camera_time_ns) const {
    return camera_time_ns / period_ns_ * period_ns_;
  }
  // Trajectory time zero (CLOCK_REALTIME); 0 until the first frame when not given.
  uint64_t epoch_ns() const { return epoch_ns_; }
  uint64_t frames_drawn(int camera) const;
  uint64_t size_errors() const;
  uint64_t skipped(int camera) const;  // frames skipped because their render was late
  // First error writing the ground truth ("" if none).
  std::string truth_error() const;

 private:
  bool HiddenInstant(int64_t frame) const;
  void RenderLoop(int camera);
  uint64_t NowNs() const;
  // The trajectory time an instant shows: on the period when renders are reused.
  int64_t TrajectoryNs(int64_t frame) const;
  size_t Key(int64_t frame) const;
  bool Cached(int camera, int64_t frame) const;  // mutex_ held
  // Renders instant `frame` (if `render`; else it shows the background) into its entry;
  // `advance`: the workers' progress moves to it (a camera stops waiting for earlier ones).
  void Store(int camera, int64_t frame, bool render, bool advance);

  // One render: the region that differs from the background, and its pixels (noise-free).
  struct Entry {
    int64_t frame = -1;  // the instant last rendered into this entry
    int x = 0, y = 0, w = 0, h = 0;
    std::vector<uint8_t> pixels;
  };
  // Renders by Key(frame): one per instant of the period, or a ring of a few instants ahead.
  struct Rendered {
    std::vector<Entry> entries;
    size_t filled = 0;  // entries holding a render
    int64_t upto = -1;  // the latest instant rendered (in order; earlier gaps never come)
    std::vector<uint8_t> background, work;  // noise-free background; the worker's frame
    std::condition_variable ready;
  };
  // A truth row waits until both cameras have drawn (or skipped) its instant.
  struct PendingTruth {
    int64_t mono_ns = 0;
    unsigned seen = 0, skipped = 0;  // bit c: camera c
  };
  void NoteTruth(int64_t frame, int camera, bool skipped, uint64_t exposure_ns);  // mutex_ held
  void WriteTruth(int64_t frame, const PendingTruth& p);                          // mutex_ held

  RigSceneOptions options_;
  int width_, height_;
  uint64_t period_ns_;
  int64_t period_frames_ = 0;
  std::unique_ptr<RigModel> model_;  // the marker scene's
  std::unique_ptr<CameraRenderer> renderer_[2];
  mutable std::mutex mutex_;
  std::atomic<uint64_t> epoch_ns_{0};
  int64_t last_truth_frame_ = -1;
  uint64_t drawn_[2] = {0, 0};
  uint64_t size_errors_ = 0;
  uint64_t skipped_[2] = {0, 0};
  std::map<int64_t, PendingTruth> pending_truth_;
  Rendered rendered_[2];
  std::atomic<bool> stop_{false};
  std::thread workers_[2];
  std::unique_ptr<PoseCsvWriter> truth_;
  std::string truth_error_;
};

}  // namespace sg
