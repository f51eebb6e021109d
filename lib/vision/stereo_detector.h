// Marker detection in both views of a stereo pair in parallel: one persistent worker thread and
// one MarkerDetector (with its own tracking state) per camera.
#pragma once

#include <array>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "vision/marker_detector.h"

namespace sg {

// An 8-bit grey image owned by the caller (e.g. a mapped video frame).
struct GrayView {
  const uint8_t* data = nullptr;
  int width = 0, height = 0;
  size_t stride = 0;  // bytes per row
};

struct ViewResult {
  std::vector<MarkerObservation> markers;
  DetectionStats stats;
  double ms = 0;      // wall time of this view's detection
  double cpu_ms = 0;  // CPU time of the worker thread for it
  std::string error;  // non-empty: detection threw (the view then has no markers)
};

// The detector configuration of each view from the element's settings: DICTIONARY and IDS as the
// user wrote them (checked here), the lenses for the edge-line fit (absent: raw pixels). Throws
// std::invalid_argument naming the setting ("dictionary: ...", "ids: ...").
std::array<DetectorConfig, 2> ResolveStereoConfigs(DetectorConfig base,
                                                   const std::string& dictionary,
                                                   const std::string& ids,
                                                   const std::optional<CameraView>& left_lens,
                                                   const std::optional<CameraView>& right_lens);

// Detection statistics over an interval (arucostereo's stats message): means per searched view
// and per pair, candidates rejected, the fraction of frames searched in the tracking region only.
class DetectionWindow {
 public:
  struct Summary {
    double view_ms[2] = {0, 0};  // mean wall time to detect one view (left, right)
    double pair_ms = 0, pair_ms_max = 0;
    double pair_cpu_ms = 0;       // mean CPU time of both workers per pair
    uint64_t rejected = 0;        // ids, size, edge fit, duplicates
    double tracked[2] = {0, 0};   // 0..1 per view
    uint64_t fallbacks = 0;       // views searched again by the standard search (both views)
    uint64_t fallback_found = 0;  // markers only that search found
  };
  // One view that was searched (absent views are not added).
  void AddView(int view, const ViewResult& result);
  void AddPair(double pair_ms);
  Summary Summarize() const;
  void Reset() { *this = DetectionWindow(); }

 private:
  double sum_ms_[2] = {0, 0}, sum_cpu_ms_ = 0, sum_pair_ms_ = 0, max_pair_ms_ = 0;
  uint64_t rejected_ = 0, views_[2] = {0, 0}, tracked_[2] = {0, 0}, pairs_ = 0;
  uint64_t fallbacks_ = 0, fallback_found_ = 0;
};

class StereoDetector {
 public:
  // left / right configs differ only in their lens models. Throws std::invalid_argument.
  StereoDetector(const DetectorConfig& left, const DetectorConfig& right);
  ~StereoDetector();  // joins the workers
  StereoDetector(const StereoDetector&) = delete;
  StereoDetector& operator=(const StereoDetector&) = delete;

  // Detects in the given views (null = absent, result left empty) concurrently, returns when
  // both are done. Not reentrant: one caller (the aggregator's streaming thread).
  void Process(const GrayView* left, const GrayView* right, ViewResult* left_out,
               ViewResult* right_out);
  void ResetTracking();

 private:
  class Worker;
  std::array<std::unique_ptr<Worker>, 2> workers_;
};

}  // namespace sg
