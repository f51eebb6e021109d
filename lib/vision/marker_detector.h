// ArUco marker detection for one camera: OpenCV 4.6 aruco with the ArUco3 fast path, one
// adaptive-threshold window, an accepted-ids filter, a region of interest around the last
// detection (tracking) and unbiased sub-pixel corners (edge-line fit, vision/edge_corners.h).
// Fall-back: a search of the full frame (nothing tracked: at start, after a loss, a single
// photo) is done twice, by the fast search and by OpenCV's standard one (no ArUco3, its
// threshold-window sweep 3..23, the same size floor), and what the standard one adds is kept;
// not when the fast one found every accepted id. On real photos ArUco3 misses what the standard
// search finds (the OpenCV tutorial's 640x480 photo, markers of 23 px and more: 1 of 6 markers
// without, 6 with). A frame in the tracking region is not searched again:
// a marker the fast search drops there is mostly one turning edge-on, whose corners the
// standard search finds poorly (0.35 px off at 43 px). After a fall-back that added nothing,
// the next one waits kFallbackIdleFrames frames, so that frames without a marker cost the full
// standard search only now and then.
#pragma once

#include <array>
#include <chrono>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "core/wire.h"
#include "vision/edge_corners.h"

namespace sg {

enum class CornerRefinement { kNone, kSubpix, kContour, kAprilTag, kEdge };
// "none", "subpix", "contour", "apriltag", "edge"; ParseCornerRefinement throws
// std::invalid_argument for anything else.
const char* CornerRefinementName(CornerRefinement r);
CornerRefinement ParseCornerRefinement(const std::string& name);

// Accepted ids from "1,2, 7" (empty = all); throws std::invalid_argument naming the bad item.
std::set<int> ParseIdList(const std::string& text);
std::string FormatIdList(const std::set<int>& ids);

struct DetectorConfig {
  std::string dictionary = "DICT_4X4_50";
  std::set<int> ids;  // accepted ids; empty = all
  CornerRefinement refinement = CornerRefinement::kEdge;
  bool aruco3 = true;         // ArUco3 fast path (useAruco3Detection)
  int threshold_window = 13;  // the one adaptive-threshold window (px, odd); 0 = 3..23 sweep
  // Smallest marker side accepted (px); sets the ArUco3 scale too. 0: kAutoMinMarkerFraction of
  // the image's larger side (38 px at 1920x1200, 13 px at 640x480), at least 8 px.
  double min_marker_px = 0;
  bool fallback = true;            // full-frame searches also by OpenCV's standard search
  bool tracking = true;            // search around the last detection first
  double roi_margin_px = 64;       // ROI = last markers' box + half a marker side + this margin
  std::optional<CameraView> lens;  // for the edge-line fit in undistorted coordinates
};

struct DetectionStats {
  bool tracked = false;                 // this frame was searched in the ROI only
  bool fell_back = false;               // ROI searched, nothing found, full frame searched again
  int rejected_ids = 0;                 // decoded markers outside the accepted ids
  int rejected_small = 0;               // smaller than the size floor (min_marker_px)
  int rejected_edges = 0;               // edge-line fit failed (not a clean square)
  int rejected_duplicate = 0;           // same id seen twice in one image: all copies dropped
  bool standard_search = false;         // the fall-back (OpenCV's standard search) ran
  int fallback_found = 0;               // markers that only the fall-back found
  double detect_ms = 0, refine_ms = 0;  // wall time: OpenCV's detection; the corner refinement
};

class MarkerDetector {
 public:
  // Throws std::invalid_argument for an unknown dictionary or a bad configuration.
  explicit MarkerDetector(const DetectorConfig& config);
  ~MarkerDetector();
  MarkerDetector(const MarkerDetector&) = delete;
  MarkerDetector& operator=(const MarkerDetector&) = delete;

  // `gray`: CV_8UC1 (any stride). Markers sorted by id; corners in raw pixels, aruco order.
  std::vector<MarkerObservation> Detect(const cv::Mat& gray, DetectionStats* stats = nullptr);
  // Forget the last detection (the next frame is searched in full).
  void ResetTracking();
  const DetectorConfig& config() const { return config_; }
  // The automatic size floor (min_marker_px 0), a fraction of the image's larger side: the
  // cell's 40 px at 1920x1200, and a camera of a third the resolution sees its markers a third
  // the size.
  static constexpr double kAutoMinMarkerFraction = 0.02;
  // The size floor for an image (min_marker_px, or the automatic one).
  double MinMarkerPx(cv::Size image) const;
  // Frames a fall-back that added nothing waits before the next (10: 200 ms at 50 fps).
  static constexpr int kFallbackIdleFrames = 10;
  // The region searched first in the next frame (empty when not tracking).
  cv::Rect NextRoi(cv::Size image) const;

 private:
  struct Raw {
    int id;
    std::array<cv::Point2d, 4> corners;
  };
  // standard: OpenCV's standard search (no ArUco3, the threshold sweep, OpenCV's size floor).
  std::vector<Raw> Search(const cv::Mat& gray, cv::Rect rect, double min_side_px,
                          DetectionStats* st, bool standard = false);
  // min_side_px: the size floor (0: none beyond OpenCV's own).
  std::vector<MarkerObservation> Accept(const cv::Mat& gray, std::vector<Raw> raw,
                                        double min_side_px, DetectionStats* st);
  // Whether the full-frame search (fast path) is already OpenCV's standard one.
  bool FastIsStandard() const;

  DetectorConfig config_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  // Tracking state: box of the last detection, its displacement since the one before.
  bool have_last_ = false;
  cv::Rect2d last_box_;
  cv::Point2d last_shift_{0, 0};
  double last_min_side_ = 0, last_max_side_ = 0;
  int fallback_wait_ = 0;  // frames until the next fall-back may run
};

}  // namespace sg
