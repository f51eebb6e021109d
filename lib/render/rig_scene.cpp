#include "render/rig_scene.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <stdexcept>

#include "core/pose_csv.h"
#include "geometry/body.h"
#include "geometry/calibration.h"
#include "render/frame_stamp.h"
#include "render/renderer.h"
#include "render/rig_model.h"

namespace sg {
namespace {

// Renders kept per camera: a trajectory's period up to 20 s at 50 fps (each is the region the
// body covers, tens of kB); without one, a ring a few instants ahead of the cameras.
constexpr int64_t kMaxPeriodFrames = 1000;
constexpr size_t kRingEntries = 8;

}  // namespace

RigScene::RigScene(const RigSceneOptions& options)
    : options_(options), width_(options.width), height_(options.height) {
  if (!(options.fps > 0 && options.fps <= 1000))
    throw std::runtime_error("fake rig: frame rate must be in (0, 1000] fps");
  period_ns_ = static_cast<uint64_t>(std::llround(1e9 / options.fps));
  if (options.scene == "marker") {
    const StereoCalibration calib = LoadStereoCalibration(options.calibration);
    model_ = std::make_unique<RigModel>(calib, LoadBody(options.body), options.trajectory);
    RenderOptions ro;
    ro.noise_sigma = options.noise_sigma;
    ro.random_seed = options.random_seed;
    ro.supersample = options.supersample;
    for (int c = 0; c < 2; ++c)
      renderer_[c] = model_->MakeRenderer(c ? CameraSide::kRight : CameraSide::kLeft, ro);
    width_ = calib.image_width;
    height_ = calib.image_height;
    const int64_t repeat = model_->period_ns();
    const int64_t per = static_cast<int64_t>(period_ns_);
    if (repeat > 0 && repeat % per == 0 && repeat / per <= kMaxPeriodFrames)
      period_frames_ = repeat / per;
  } else if (options.scene != "pattern") {
    throw std::runtime_error("fake rig: unknown scene '" + options.scene + "' (marker or pattern)");
  }
  for (const auto& h : options.hidden)
    if (!(h.second > h.first)) throw std::runtime_error("fake rig: empty hidden window");
  if (model_) model_->set_hidden(TimeWindowsFromSeconds(options.hidden));
  if (!options.truth_path.empty())
    truth_ = std::make_unique<PoseCsvWriter>(
        options.truth_path, std::vector<std::string>{"frame", "t_traj_ns", "mono_ns", "skipped"});
  epoch_ns_ = options.epoch_ns / period_ns_ * period_ns_;  // on the cameras' grid (0: later)
  if (renderer_[0]) {
    for (int c = 0; c < 2; ++c) {
      Rendered& r = rendered_[c];
      r.entries.resize(period_frames_ > 0 ? static_cast<size_t>(period_frames_) : kRingEntries);
      r.background.assign(static_cast<size_t>(width_) * height_, 0);
      r.work = r.background;
      renderer_[c]->RenderClean(nullptr, r.background.data(), static_cast<size_t>(width_));
    }
    if (period_frames_ > 0 && options.prerender) {
      // Every instant of the period, both cameras in parallel, before any camera fires: from
      // the first frame on, no render can be late.
      std::thread other([this] {
        for (int64_t k = 0; k < period_frames_; ++k) Store(1, k, true, false);
      });
      for (int64_t k = 0; k < period_frames_; ++k) Store(0, k, true, false);
      other.join();
    }
    for (int c = 0; c < 2; ++c)
      if (options.render_workers) workers_[c] = std::thread(&RigScene::RenderLoop, this, c);
  }
}

RigScene::~RigScene() {
  stop_ = true;
  for (auto& w : workers_)
    if (w.joinable()) w.join();
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& kv : pending_truth_) WriteTruth(kv.first, kv.second);
}

uint64_t RigScene::NowNs() const {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);  // the fake cameras' clock (g_get_real_time)
  return static_cast<uint64_t>(ts.tv_sec) * 1000000000ull + ts.tv_nsec;
}

// Renders, in order, the first instant ahead that has no render yet: with a period, until
// every instant of it has one; else a few instants ahead of the cameras.
void RigScene::RenderLoop(int camera) {
  Rendered& r = rendered_[camera];
  const int64_t horizon = period_frames_ > 0 ? period_frames_ : kRingEntries - 2;
  while (!stop_) {
    const uint64_t epoch = epoch_ns_;
    if (epoch == 0) {  // the trajectory starts with the first frame
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      continue;
    }
    const uint64_t now = NowNs();
    const int64_t current = now < epoch ? -1 : static_cast<int64_t>((now - epoch) / period_ns_);
    int64_t next = -1;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (period_frames_ > 0 && r.filled == r.entries.size()) return;  // all rendered
      for (int64_t k = std::max(r.upto + 1, current + 1); k <= current + horizon; ++k)
        if (!HiddenInstant(k) && !Cached(camera, k)) {
          next = k;
          break;
        }
    }
    if (next < 0) {  // nothing to do before the next instant
      const uint64_t due = epoch + static_cast<uint64_t>(current + 1) * period_ns_;
      std::this_thread::sleep_for(
          std::chrono::nanoseconds(due > now ? due - now + 100000 : 100000));
      continue;
    }
    RenderInstant(camera, next);
  }
}

int64_t RigScene::TrajectoryNs(int64_t frame) const {
  return (period_frames_ > 0 ? frame % period_frames_ : frame) * static_cast<int64_t>(period_ns_);
}

size_t RigScene::Key(int64_t frame) const {
  const int64_t n = static_cast<int64_t>(rendered_[0].entries.size());
  return static_cast<size_t>(frame % n);
}

bool RigScene::Cached(int camera, int64_t frame) const {
  const Entry& e = rendered_[camera].entries[Key(frame)];
  return period_frames_ > 0 ? e.frame >= 0 : e.frame == frame;
}

bool RigScene::HiddenInstant(int64_t frame) const {
  return model_->Hidden(frame * static_cast<int64_t>(period_ns_));
}

bool RigScene::all_rendered() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return period_frames_ > 0 && renderer_[0] && rendered_[0].filled == rendered_[0].entries.size() &&
         rendered_[1].filled == rendered_[1].entries.size();
}

void RigScene::RenderInstant(int camera, int64_t frame) {
  camera = camera ? 1 : 0;
  if (!renderer_[camera] || frame < 0) return;
  // A hidden instant shows the background only: nothing to render.
  Store(camera, frame, !HiddenInstant(frame), true);
}

void RigScene::Store(int camera, int64_t frame, bool render, bool advance) {
  Rendered& r = rendered_[camera];
  cv::Rect region;
  if (render) {
    const BodyPose pose = model_->Pose(TrajectoryNs(frame));
    renderer_[camera]->RenderClean(&pose, r.work.data(), static_cast<size_t>(width_));
    region = renderer_[camera]->last_region();
  }
  {
    // Draw composes under this lock, so no camera is reading the entry.
    std::lock_guard<std::mutex> lock(mutex_);
    if (render) {
      Entry& e = r.entries[Key(frame)];
      if (e.frame < 0) ++r.filled;
      e.frame = frame;
      e.x = region.x;
      e.y = region.y;
      e.w = region.width;
      e.h = region.height;
      e.pixels.resize(static_cast<size_t>(e.w) * e.h);
      for (int y = 0; y < e.h; ++y)
        std::memcpy(e.pixels.data() + static_cast<size_t>(y) * e.w,
                    r.work.data() + static_cast<size_t>(e.y + y) * width_ + e.x, e.w);
    }
    if (advance) r.upto = std::max(r.upto, frame);
  }
  r.ready.notify_all();
}

bool RigScene::Draw(int camera, uint64_t camera_time_ns, uint8_t* pixels, int width, int height,
                    size_t stride) {
  camera = camera ? 1 : 0;
  const uint64_t exposure_ns = ExposureNs(camera_time_ns);
  std::unique_lock<std::mutex> lock(mutex_);
  if (epoch_ns_ == 0) epoch_ns_ = exposure_ns;  // this frame is trajectory time zero
  const uint64_t epoch = epoch_ns_;
  // Before the trajectory starts there is no instant to show.
  const bool started = exposure_ns >= epoch;
  const int64_t frame = started ? static_cast<int64_t>((exposure_ns - epoch) / period_ns_) : -1;
  const uint64_t shown_ns = epoch + static_cast<uint64_t>(frame) * period_ns_;
  ++drawn_[camera];
  const bool sized = width == width_ && height == height_;
  bool shown = sized && started;
  if (!sized) {
    ++size_errors_;
  } else if (!started) {
    ++skipped_[camera];
  } else if (renderer_[camera]) {
    Rendered& r = rendered_[camera];
    const bool hidden = HiddenInstant(frame);
    // Ready, or never coming (the renderer has moved past this instant).
    r.ready.wait_for(lock, std::chrono::nanoseconds(period_ns_ * 3 / 4),
                     [&] { return hidden || Cached(camera, frame) || r.upto >= frame; });
    shown = hidden || Cached(camera, frame);
    if (shown) {
      for (int y = 0; y < height; ++y)
        std::memcpy(pixels + y * stride, r.background.data() + static_cast<size_t>(y) * width_,
                    width);
      const Entry& e = r.entries[Key(frame)];
      if (!hidden)
        for (int y = 0; y < e.h; ++y)
          std::memcpy(pixels + static_cast<size_t>(e.y + y) * stride + e.x,
                      e.pixels.data() + static_cast<size_t>(y) * e.w, e.w);
    } else {
      ++skipped_[camera];
    }
  }
  if (sized && started) NoteTruth(frame, camera, !shown, shown_ns);
  lock.unlock();
  if (!shown) {
    for (int y = 0; y < height; ++y) std::memset(pixels + y * stride, 128, width);
    return false;
  }
  if (renderer_[camera]) {
    renderer_[camera]->AddNoise(static_cast<uint64_t>(frame), pixels, stride);
  } else {
    for (int y = 0; y < height; ++y) {
      uint8_t* row = pixels + static_cast<size_t>(y) * stride;
      for (int x = 0; x < width; ++x)
        row[x] = PatternPixel(x, y, static_cast<uint32_t>(frame), camera);
    }
  }
  if (options_.stamp && static_cast<size_t>(width) >= kFrameStampPixels)
    WriteFrameStamp(
        pixels, FrameStamp{shown_ns, static_cast<uint32_t>(frame), static_cast<uint8_t>(camera)});
  return true;
}

void RigScene::NoteTruth(int64_t frame, int camera, bool skipped, uint64_t exposure_ns) {
  if (!truth_ || frame <= last_truth_frame_) return;
  PendingTruth& p = pending_truth_[frame];
  if (!p.seen) {
    // The same instant on CLOCK_MONOTONIC: the clock of GStreamer's pipelines and of krc4-sim's
    // IPOC, so poses (PTS + base time) and robot cycles can be matched with the truth.
    timespec mono;
    clock_gettime(CLOCK_MONOTONIC, &mono);
    p.mono_ns = static_cast<int64_t>(exposure_ns) - static_cast<int64_t>(NowNs()) +
                static_cast<int64_t>(mono.tv_sec) * 1000000000ll + mono.tv_nsec;
  }
  p.seen |= 1u << camera;
  if (skipped) p.skipped |= 1u << camera;
  // Written in order once both cameras had it, or once a later instant is well under way (a
  // camera that stopped firing).
  while (!pending_truth_.empty()) {
    auto it = pending_truth_.begin();
    if (it->second.seen != 3u && it->first + 2 > frame) break;
    WriteTruth(it->first, it->second);
    pending_truth_.erase(it);
  }
}

void RigScene::WriteTruth(int64_t frame, const PendingTruth& p) {
  last_truth_frame_ = std::max(last_truth_frame_, frame);
  const uint64_t t_ns = static_cast<uint64_t>(frame) * period_ns_;
  // The pattern scene has no pose: its rows are invalid.
  const PoseRow row = RigModel::TruthRow(epoch_ns_ + t_ns, model_ && !HiddenInstant(frame),
                                         model_ ? model_->Pose(TrajectoryNs(frame)) : BodyPose());
  // skipped: bit 0 left, bit 1 right (that camera's frame of this instant was not sent).
  if (!truth_->Write(row, {std::to_string(frame), std::to_string(t_ns), std::to_string(p.mono_ns),
                           std::to_string(p.skipped)}) &&
      truth_error_.empty())
    truth_error_ = truth_->error();
}

uint64_t RigScene::frames_drawn(int camera) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return drawn_[camera ? 1 : 0];
}

uint64_t RigScene::skipped(int camera) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return skipped_[camera ? 1 : 0];
}

uint64_t RigScene::size_errors() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return size_errors_;
}

std::string RigScene::truth_error() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return truth_error_;
}

}  // namespace sg
