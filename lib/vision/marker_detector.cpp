#include "vision/marker_detector.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "geometry/body.h"

namespace sg {

namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

struct RefinementName {
  CornerRefinement value;
  const char* name;
};
constexpr RefinementName kRefinements[] = {
    {CornerRefinement::kNone, "none"},       {CornerRefinement::kSubpix, "subpix"},
    {CornerRefinement::kContour, "contour"}, {CornerRefinement::kAprilTag, "apriltag"},
    {CornerRefinement::kEdge, "edge"},
};

int OpenCvMethod(CornerRefinement r) {
  switch (r) {
    case CornerRefinement::kContour:
      return cv::aruco::CORNER_REFINE_CONTOUR;
    case CornerRefinement::kAprilTag:
      return cv::aruco::CORNER_REFINE_APRILTAG;
    default:  // subpix and edge start from OpenCV's unrefined corners (see Search)
      return cv::aruco::CORNER_REFINE_NONE;
  }
}

double MinSide(const std::array<cv::Point2d, 4>& c) {
  double s = 1e18;
  for (int i = 0; i < 4; ++i) s = std::min(s, cv::norm(c[(i + 1) % 4] - c[i]));
  return s;
}
double MaxSide(const std::array<cv::Point2d, 4>& c) {
  double s = 0;
  for (int i = 0; i < 4; ++i) s = std::max(s, cv::norm(c[(i + 1) % 4] - c[i]));
  return s;
}

// Markers in id order, as Detect returns them.
void SortById(std::vector<MarkerObservation>* v) {
  std::sort(v->begin(), v->end(),
            [](const MarkerObservation& a, const MarkerObservation& b) { return a.id < b.id; });
}

}  // namespace

const char* CornerRefinementName(CornerRefinement r) {
  for (const auto& n : kRefinements)
    if (n.value == r) return n.name;
  return "?";
}

CornerRefinement ParseCornerRefinement(const std::string& name) {
  for (const auto& n : kRefinements)
    if (name == n.name) return n.value;
  throw std::invalid_argument("unknown corner refinement '" + name +
                              "' (none, subpix, contour, apriltag or edge)");
}

std::set<int> ParseIdList(const std::string& text) {
  std::set<int> ids;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto b = item.find_first_not_of(" \t"), e = item.find_last_not_of(" \t");
    if (b == std::string::npos) {
      if (text.find_first_not_of(" \t,") == std::string::npos) continue;  // all empty
      throw std::invalid_argument("empty item in id list '" + text + "'");
    }
    const std::string t = item.substr(b, e - b + 1);
    size_t used = 0;
    long v = -1;
    try {
      v = std::stol(t, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != t.size() || v < 0 || v > 100000)
      throw std::invalid_argument("bad marker id '" + t + "' in '" + text +
                                  "' (expected comma-separated non-negative integers)");
    ids.insert(static_cast<int>(v));
  }
  return ids;
}

std::string FormatIdList(const std::set<int>& ids) {
  std::string s;
  for (int id : ids) s += (s.empty() ? "" : ",") + std::to_string(id);
  return s;
}

struct MarkerDetector::Impl {
  cv::Ptr<cv::aruco::Dictionary> dictionary;
  int cells = 6;
};

MarkerDetector::MarkerDetector(const DetectorConfig& config)
    : config_(config), impl_(std::make_unique<Impl>()) {
  int id = 0;
  try {
    id = ArucoDictionaryId(config.dictionary);
  } catch (const std::exception& e) {
    throw std::invalid_argument(e.what());
  }
  impl_->dictionary = cv::aruco::getPredefinedDictionary(id);
  impl_->cells = impl_->dictionary->markerSize + 2;
  if (config.threshold_window != 0 &&
      (config.threshold_window < 3 || config.threshold_window % 2 == 0))
    throw std::invalid_argument("threshold window must be odd and >= 3 px (or 0), got " +
                                std::to_string(config.threshold_window));
  if (!(config.min_marker_px == 0 || config.min_marker_px >= 8))
    throw std::invalid_argument("minimum marker size must be >= 8 px (or 0: automatic)");
  if (!(config.roi_margin_px >= 0)) throw std::invalid_argument("ROI margin must be >= 0 px");
}

MarkerDetector::~MarkerDetector() = default;

void MarkerDetector::ResetTracking() {
  have_last_ = false;
  fallback_wait_ = 0;
}

cv::Rect MarkerDetector::NextRoi(cv::Size image) const {
  if (!config_.tracking || !have_last_) return {};
  const cv::Point2d c = (last_box_.tl() + last_box_.br()) * 0.5 + last_shift_;
  const double grow = 0.5 * last_max_side_ + config_.roi_margin_px;
  const double hw = 0.5 * last_box_.width + grow + std::fabs(last_shift_.x);
  const double hh = 0.5 * last_box_.height + grow + std::fabs(last_shift_.y);
  cv::Rect r(
      cv::Point(static_cast<int>(std::floor(c.x - hw)), static_cast<int>(std::floor(c.y - hh))),
      cv::Point(static_cast<int>(std::ceil(c.x + hw)), static_cast<int>(std::ceil(c.y + hh))));
  return r & cv::Rect(cv::Point(0, 0), image);
}

double MarkerDetector::MinMarkerPx(cv::Size image) const {
  if (config_.min_marker_px > 0) return config_.min_marker_px;
  return std::max(8.0, kAutoMinMarkerFraction * std::max(image.width, image.height));
}

bool MarkerDetector::FastIsStandard() const {
  return !config_.aruco3 && config_.threshold_window == 0;
}

std::vector<MarkerDetector::Raw> MarkerDetector::Search(const cv::Mat& gray, cv::Rect rect,
                                                        double min_side_px, DetectionStats* st,
                                                        bool standard) {
  const auto t0 = Clock::now();
  const cv::Mat sub = gray(rect);
  // A fresh parameter object per call: OpenCV 4.6 writes into it during detection.
  cv::Ptr<cv::aruco::DetectorParameters> p = cv::aruco::DetectorParameters::create();
  const double maxdim = std::max(sub.cols, sub.rows);
  // OpenCV 4.6 applies CONTOUR and APRILTAG only on the classic path (with ArUco3 the corners
  // come out the same for every method), so these two comparison modes run without it.
  const bool classic_refiner = config_.refinement == CornerRefinement::kContour ||
                               config_.refinement == CornerRefinement::kAprilTag;
  p->useAruco3Detection = config_.aruco3 && !classic_refiner && !standard;
  if (!standard) {  // the standard search keeps OpenCV's sweep and size floor
    if (config_.threshold_window > 0) {
      p->adaptiveThreshWinSizeMin = p->adaptiveThreshWinSizeMax = config_.threshold_window;
      p->adaptiveThreshWinSizeStep = 10;
    }
    p->minMarkerPerimeterRate = std::clamp(4 * min_side_px / maxdim, 1e-3, 4.0);
    // Below 0.01 OpenCV 4.6 skips the corner refinement of the ArUco3 path.
    p->minMarkerLengthRatioOriginalImg =
        static_cast<float>(std::clamp(min_side_px / maxdim, 0.01, 1.0));
  }
  p->cornerRefinementMethod = OpenCvMethod(config_.refinement);
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  cv::aruco::detectMarkers(sub, impl_->dictionary, corners, ids, p);
  st->detect_ms += MsSince(t0);
  if (config_.refinement == CornerRefinement::kSubpix) {
    const auto t1 = Clock::now();
    // OpenCV's SUBPIX with its default parameters, on the full-resolution image (4.6's ArUco3
    // path would refine on a downscaled pyramid level or not at all).
    for (auto& c : corners)
      cv::cornerSubPix(
          sub, c, cv::Size(p->cornerRefinementWinSize, p->cornerRefinementWinSize),
          cv::Size(-1, -1),
          cv::TermCriteria(cv::TermCriteria::MAX_ITER | cv::TermCriteria::EPS,
                           p->cornerRefinementMaxIterations, p->cornerRefinementMinAccuracy));
    st->refine_ms += MsSince(t1);
  }
  std::vector<Raw> out;
  for (size_t i = 0; i < ids.size(); ++i) {
    Raw r;
    r.id = ids[i];
    for (int k = 0; k < 4; ++k)
      r.corners[k] = cv::Point2d(corners[i][k].x + rect.x, corners[i][k].y + rect.y);
    out.push_back(r);
  }
  return out;
}

std::vector<MarkerObservation> MarkerDetector::Accept(const cv::Mat& gray, std::vector<Raw> raw,
                                                      double min_side_px, DetectionStats* st) {
  std::map<int, int> count;
  for (const auto& r : raw) ++count[r.id];
  std::vector<MarkerObservation> out;
  const auto t0 = Clock::now();
  for (auto& r : raw) {
    if (!config_.ids.empty() && !config_.ids.count(r.id)) {
      ++st->rejected_ids;
      continue;
    }
    if (MinSide(r.corners) < min_side_px) {
      ++st->rejected_small;
      continue;
    }
    if (count[r.id] > 1) {  // cannot tell which copy is the real one
      ++st->rejected_duplicate;
      continue;
    }
    MarkerObservation m;
    m.id = r.id;
    if (config_.refinement == CornerRefinement::kEdge) {
      EdgeFitOptions opt;
      opt.cells = impl_->cells;
      const EdgeFitResult fit =
          RefineCornersEdgeLine(gray, &r.corners, config_.lens ? &*config_.lens : nullptr, opt);
      if (!fit.ok) {  // a real marker has four clean straight edges
        ++st->rejected_edges;
        continue;
      }
      m.sharpness = static_cast<float>(fit.min_contrast);
    }
    for (int k = 0; k < 4; ++k) m.corners[k] = Point2{r.corners[k].x, r.corners[k].y};
    out.push_back(m);
  }
  st->refine_ms += MsSince(t0);
  SortById(&out);
  return out;
}

std::vector<MarkerObservation> MarkerDetector::Detect(const cv::Mat& gray, DetectionStats* stats) {
  if (gray.empty() || gray.type() != CV_8UC1)
    throw std::invalid_argument("marker detection needs a non-empty 8-bit grey image");
  DetectionStats local;
  DetectionStats* st = stats ? stats : &local;
  const double floor = MinMarkerPx(gray.size());
  *st = DetectionStats{};
  std::vector<MarkerObservation> out;
  bool found = false;
  if (config_.tracking && have_last_) {
    const cv::Rect roi = NextRoi(gray.size());
    if (roi.area() > 0) {
      auto raw = Search(gray, roi, std::max(floor, 0.5 * last_min_side_), st);
      out = Accept(gray, std::move(raw), floor, st);
      found = !out.empty();
      st->tracked = found;
      st->fell_back = !found;
    }
  }
  const cv::Rect full(0, 0, gray.cols, gray.rows);
  if (!found) {
    auto raw = Search(gray, full, floor, st);
    out = Accept(gray, std::move(raw), floor, st);
  }
  // A full-frame search (nothing tracked) is done by both searches (see the header), unless
  // the fast one found every accepted id.
  if (fallback_wait_ > 0) --fallback_wait_;
  const bool all_ids = !config_.ids.empty() && out.size() >= config_.ids.size();
  if (!found && config_.fallback && !FastIsStandard() && !all_ids && fallback_wait_ == 0) {
    st->standard_search = true;
    DetectionStats fb;  // its rejections repeat the fast search's: not counted again
    std::vector<Raw> raw = Search(gray, full, floor, &fb, true);
    // Only ids the fast search did not find are refined and added.
    raw.erase(std::remove_if(raw.begin(), raw.end(),
                             [&](const Raw& r) {
                               return std::any_of(
                                   out.begin(), out.end(),
                                   [&](const MarkerObservation& o) { return o.id == r.id; });
                             }),
              raw.end());
    std::vector<MarkerObservation> more = Accept(gray, std::move(raw), floor, &fb);
    st->detect_ms += fb.detect_ms;
    st->refine_ms += fb.refine_ms;
    st->fallback_found = int(more.size());
    out.insert(out.end(), more.begin(), more.end());
    if (st->fallback_found == 0) fallback_wait_ = kFallbackIdleFrames;
    SortById(&out);
  }
  if (out.empty()) {
    have_last_ = false;
    return out;
  }
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18, smin = 1e18, smax = 0;
  for (const auto& m : out) {
    std::array<cv::Point2d, 4> c;
    for (int k = 0; k < 4; ++k) {
      c[k] = cv::Point2d(m.corners[k].x, m.corners[k].y);
      x0 = std::min(x0, c[k].x), y0 = std::min(y0, c[k].y);
      x1 = std::max(x1, c[k].x), y1 = std::max(y1, c[k].y);
    }
    smin = std::min(smin, MinSide(c));
    smax = std::max(smax, MaxSide(c));
  }
  const cv::Rect2d box(x0, y0, x1 - x0, y1 - y0);
  // Constant-velocity prediction of the ROI, only from two consecutive tracked frames.
  last_shift_ = st->tracked ? (box.tl() + box.br()) * 0.5 - (last_box_.tl() + last_box_.br()) * 0.5
                            : cv::Point2d(0, 0);
  last_box_ = box;
  last_min_side_ = smin;
  last_max_side_ = smax;
  have_last_ = true;
  return out;
}

}  // namespace sg
