#include "vision/stereo_detector.h"

#include "geometry/body.h"

#include <pthread.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <stdexcept>

namespace sg {

namespace {
double ThreadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}
}  // namespace

class StereoDetector::Worker {
 public:
  // `name`: the thread's name (15 characters at most), so per-thread CPU figures (top -H,
  // /proc/PID/task) tell the two cameras' workers apart.
  Worker(const DetectorConfig& config, const char* name) : detector_(config) {
    thread_ = std::thread([this, name] {
      pthread_setname_np(pthread_self(), name);
      Run();
    });
  }
  ~Worker() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      quit_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  void Submit(const GrayView& view, ViewResult* out) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      view_ = view;
      out_ = out;
      busy_ = true;
    }
    cv_.notify_all();
  }
  void Wait() {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [this] { return !busy_; });
  }
  void ResetTracking() {  // only called while idle
    std::lock_guard<std::mutex> lock(mutex_);
    detector_.ResetTracking();
  }

 private:
  void Run() {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      cv_.wait(lock, [this] { return quit_ || busy_; });
      if (quit_) return;
      const GrayView v = view_;
      ViewResult* out = out_;
      lock.unlock();
      const auto t0 = std::chrono::steady_clock::now();
      const double c0 = ThreadCpuMs();
      try {
        const cv::Mat gray(v.height, v.width, CV_8UC1, const_cast<uint8_t*>(v.data), v.stride);
        out->markers = detector_.Detect(gray, &out->stats);
      } catch (const std::exception& e) {
        out->markers.clear();
        out->error = e.what();
        detector_.ResetTracking();
      }
      out->ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      out->cpu_ms = ThreadCpuMs() - c0;
      lock.lock();
      busy_ = false;
      cv_.notify_all();
    }
  }

  MarkerDetector detector_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool quit_ = false, busy_ = false;
  GrayView view_;
  ViewResult* out_ = nullptr;
  std::thread thread_;
};

StereoDetector::StereoDetector(const DetectorConfig& left, const DetectorConfig& right) {
  workers_[0] = std::make_unique<Worker>(left, "sg-detect-left");
  workers_[1] = std::make_unique<Worker>(right, "sg-detect-right");
}

StereoDetector::~StereoDetector() = default;

void StereoDetector::Process(const GrayView* left, const GrayView* right, ViewResult* left_out,
                             ViewResult* right_out) {
  const GrayView* views[2] = {left, right};
  ViewResult* outs[2] = {left_out, right_out};
  for (int i = 0; i < 2; ++i) {
    *outs[i] = ViewResult{};
    if (views[i]) workers_[i]->Submit(*views[i], outs[i]);
  }
  for (int i = 0; i < 2; ++i)
    if (views[i]) workers_[i]->Wait();
}

void StereoDetector::ResetTracking() {
  for (auto& w : workers_) w->ResetTracking();
}

std::array<DetectorConfig, 2> ResolveStereoConfigs(DetectorConfig base,
                                                   const std::string& dictionary,
                                                   const std::string& ids,
                                                   const std::optional<CameraView>& left_lens,
                                                   const std::optional<CameraView>& right_lens) {
  base.dictionary = dictionary;
  try {
    ArucoDictionaryId(dictionary);
  } catch (const std::exception& e) {
    throw std::invalid_argument(std::string("dictionary: ") + e.what());
  }
  try {
    base.ids = ParseIdList(ids);
  } catch (const std::exception& e) {
    throw std::invalid_argument(std::string("ids: ") + e.what());
  }
  std::array<DetectorConfig, 2> out = {base, base};
  out[0].lens = left_lens;
  out[1].lens = right_lens;
  return out;
}

void DetectionWindow::AddView(int view, const ViewResult& r) {
  sum_ms_[view] += r.ms;
  sum_cpu_ms_ += r.cpu_ms;
  const DetectionStats& ds = r.stats;
  rejected_ += ds.rejected_ids + ds.rejected_small + ds.rejected_edges + ds.rejected_duplicate;
  views_[view]++;
  tracked_[view] += ds.tracked ? 1 : 0;
  fallbacks_ += ds.standard_search ? 1 : 0;
  fallback_found_ += uint64_t(ds.fallback_found);
}

void DetectionWindow::AddPair(double pair_ms) {
  sum_pair_ms_ += pair_ms;
  max_pair_ms_ = std::max(max_pair_ms_, pair_ms);
  pairs_++;
}

DetectionWindow::Summary DetectionWindow::Summarize() const {
  auto mean = [](double sum, uint64_t n) { return n ? sum / n : 0.0; };
  Summary s;
  for (int v = 0; v < 2; ++v) {
    s.view_ms[v] = mean(sum_ms_[v], views_[v]);
    s.tracked[v] = views_[v] ? double(tracked_[v]) / views_[v] : 0.0;
  }
  s.pair_ms = mean(sum_pair_ms_, pairs_);
  s.pair_ms_max = max_pair_ms_;
  s.pair_cpu_ms = mean(sum_cpu_ms_, pairs_);
  s.rejected = rejected_;
  s.fallbacks = fallbacks_;
  s.fallback_found = fallback_found_;
  return s;
}

}  // namespace sg
