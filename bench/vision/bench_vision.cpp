// Detection speed and corner accuracy at 1920x1200 on rendered figure-eight frames (virtual cell,
// 50 mm marker): the seed's detector (default detectMarkers) against ArUco3 with one threshold
// window, full frame and tracking (ROI); corner refinement SUBPIX against the edge-line fit;
// the stereo pair through the two per-camera workers. Prints figures; never fails on time.
//
// bench_vision [frames]   (default 100); single-image figures pinned to one core.
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <opencv2/aruco.hpp>
#include <string>
#include <vector>

#include "core/kuka_rotation.h"
#include "geometry/stereo_tracker.h"
#include "vision/marker_detector.h"
#include "vision/stereo_detector.h"
#include "vision_fixtures.h"

namespace {

using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}
// CPU time of the calling thread (ms): what the work costs, without the waits of a busy host.
double ThreadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}
double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}
double Pct(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * v.size()))];
}

struct Scene {
  std::vector<cv::Mat> left, right;
  std::vector<std::map<int, std::array<cv::Point2d, 4>>> truth_left;
  std::vector<sg::BodyPose> poses;
};

Scene MakeScene(const sg::StereoCalibration &calib, const sg::Body &body, bool clutter, int n,
                double blur, double noise) {
  sg::RenderOptions opt;
  opt.clutter = clutter;
  opt.random_seed = 7;
  opt.blur_sigma_px = blur;
  opt.noise_sigma = noise;
  sg::CameraRenderer rl(calib, sg::CameraSide::kLeft, body, opt);
  sg::CameraRenderer rr(calib, sg::CameraSide::kRight, body, opt);
  auto traj = sg::MakeTrajectory("figure8", sg::MakeTrajectoryFrame(calib, body));
  Scene s;
  for (int i = 0; i < n; ++i) {
    const sg::BodyPose pose = traj->At(static_cast<int64_t>(i) * 20000000);
    s.left.push_back(rl.Render(pose, i));
    s.right.push_back(rr.Render(pose, i));
    s.truth_left.push_back(sgtest::TruthCorners(rl, body, pose));
    s.poses.push_back(pose);
  }
  return s;
}

struct Row {
  std::vector<double> ms, refine_ms;
  sgtest::CornerStats corners;
  size_t found = 0, false_markers = 0, frames = 0;
};

void Account(Row *row, const std::vector<sg::MarkerObservation> &markers,
             const std::map<int, std::array<cv::Point2d, 4>> &truth) {
  row->frames++;
  for (const auto &m : markers) {
    auto it = truth.find(m.id);
    if (it == truth.end()) {
      row->false_markers++;
      continue;
    }
    row->found++;
    row->corners.Add(m, it->second);
  }
}

// The seed: cv::aruco::detectMarkers with default parameters (+ its refinement method).
Row RunSeed(const Scene &s, int method) {
  Row row;
  auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  for (size_t i = 0; i < s.left.size(); ++i) {
    auto p = cv::aruco::DetectorParameters::create();
    p->cornerRefinementMethod = method;
    std::vector<std::vector<cv::Point2f>> corners;
    std::vector<int> ids;
    const double c0 = ThreadCpuMs();
    cv::aruco::detectMarkers(s.left[i], dict, corners, ids, p);
    row.ms.push_back(ThreadCpuMs() - c0);
    std::vector<sg::MarkerObservation> obs;
    for (size_t k = 0; k < ids.size(); ++k) {
      sg::MarkerObservation m;
      m.id = ids[k];
      for (int c = 0; c < 4; ++c) m.corners[c] = {corners[k][c].x, corners[k][c].y};
      obs.push_back(m);
    }
    Account(&row, obs, s.truth_left[i]);
  }
  return row;
}

Row RunOurs(const Scene &s, sg::DetectorConfig cfg, bool detect_only_time) {
  Row row;
  sg::MarkerDetector det(cfg);
  for (size_t i = 0; i < s.left.size(); ++i) {
    sg::DetectionStats st;
    const double c0 = ThreadCpuMs();
    auto obs = det.Detect(s.left[i], &st);
    const double ms = ThreadCpuMs() - c0;
    row.ms.push_back(detect_only_time ? ms - st.refine_ms : ms);
    row.refine_ms.push_back(st.refine_ms);
    Account(&row, obs, s.truth_left[i]);
  }
  return row;
}

void Print(const char *name, const Row &r, double ref_ms) {
  const double med = Median(r.ms);
  std::printf("  %-44s %7.2f ms  p90 %6.2f  x%-6.2f found %3zu/%zu false %zu", name, med,
              Pct(r.ms, 0.9), ref_ms / med, r.found, r.frames, r.false_markers);
  if (r.corners.corners)
    std::printf("  rms %.4f px bias %+.4f px max %.3f", r.corners.rms(), r.corners.bias(),
                r.corners.max_err);
  if (!r.refine_ms.empty() && Median(r.refine_ms) > 0.001)  // CONTOUR: inside OpenCV
    std::printf("  (refinement alone %.3f ms)", Median(r.refine_ms));
  std::printf("\n");
}

std::vector<sg::MarkerObservation> SeedDetect(const cv::Mat &img) {
  auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  auto p = cv::aruco::DetectorParameters::create();
  p->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  cv::aruco::detectMarkers(img, dict, corners, ids, p);
  std::vector<sg::MarkerObservation> out;
  for (size_t k = 0; k < ids.size(); ++k) {
    sg::MarkerObservation m;
    m.id = ids[k];
    for (int c = 0; c < 4; ++c) m.corners[c] = {corners[k][c].x, corners[k][c].y};
    out.push_back(m);
  }
  return out;
}

// Pose from the stereo pair's corners (lib/geometry StereoTracker) against the ground truth:
// the seed (SUBPIX corners + midpoint + 3-point axes) and ours (edge corners + Kabsch + LM).
void PoseAccuracy(const Scene &s, const sg::StereoCalibration &calib, const sg::Body &body,
                  const sg::StereoCamera &cam) {
  sg::TrackerParams seed_params, our_params;
  seed_params.method = sg::PoseMethod::kSeed;
  our_params.method = sg::PoseMethod::kKabsch;
  const sg::StereoTracker seed_tracker(calib, body, seed_params),
      our_tracker(calib, body, our_params);
  sg::DetectorConfig l, r;
  l.lens = cam.left();
  r.lens = cam.right();
  sg::StereoDetector sd(l, r);
  struct Acc {
    double sq_pos = 0, sq_rot = 0;
    Eigen::Vector3d sum{0, 0, 0};
    size_t n = 0, invalid = 0;
  } acc[2];
  for (size_t i = 0; i < s.left.size(); ++i) {
    sg::StereoObservation obs[2];
    for (auto &o : obs) {
      o.left.present = o.right.present = true;
      o.width = s.left[i].cols;
      o.height = s.left[i].rows;
    }
    obs[0].left.markers = SeedDetect(s.left[i]);
    obs[0].right.markers = SeedDetect(s.right[i]);
    sg::GrayView gl{s.left[i].data, s.left[i].cols, s.left[i].rows, s.left[i].step};
    sg::GrayView gr{s.right[i].data, s.right[i].cols, s.right[i].rows, s.right[i].step};
    sg::ViewResult a, b;
    sd.Process(&gl, &gr, &a, &b);
    obs[1].left.markers = a.markers;
    obs[1].right.markers = b.markers;
    for (int k = 0; k < 2; ++k) {
      const sg::MarkerPose p = (k == 0 ? seed_tracker : our_tracker).Process(obs[k]);
      if (!p.valid) {
        acc[k].invalid++;
        continue;
      }
      const Eigen::Vector3d e = Eigen::Vector3d(p.position_mm.x, p.position_mm.y, p.position_mm.z) -
                                s.poses[i].position_mm;
      const Eigen::Quaterniond q(p.orientation.w, p.orientation.x, p.orientation.y,
                                 p.orientation.z);
      const double rot = sg::AngleBetweenDeg(q, s.poses[i].orientation);
      acc[k].sq_pos += e.squaredNorm();
      acc[k].sq_rot += rot * rot;
      acc[k].sum += e;
      acc[k].n++;
    }
  }
  double rms_pos[2], rms_rot[2];
  for (int k = 0; k < 2; ++k) {
    const Acc &a = acc[k];
    rms_pos[k] = a.n ? std::sqrt(a.sq_pos / a.n) : NAN;
    rms_rot[k] = a.n ? std::sqrt(a.sq_rot / a.n) : NAN;
    const Eigen::Vector3d bias = a.n ? Eigen::Vector3d(a.sum / a.n) : Eigen::Vector3d::Zero();
    std::printf(
        "  pose, %-46s position RMS %.4f mm (mean error %.4f mm), rotation RMS %.4f deg, "
        "%zu valid, %zu rejected\n",
        k == 0 ? "seed (SUBPIX + midpoint + 3-point axes):"
               : "ours (edge corners + Kabsch + refinement):",
        rms_pos[k], bias.norm(), rms_rot[k], a.n, a.invalid);
  }
  std::printf("  pose, seed / ours: position x%.1f, rotation x%.1f\n", rms_pos[0] / rms_pos[1],
              rms_rot[0] / rms_rot[1]);
}

void PinToOneCore() {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(sched_getcpu(), &set);
  sched_setaffinity(0, sizeof(set), &set);
}
void Unpin() {
  cpu_set_t set;
  CPU_ZERO(&set);
  for (int i = 0; i < CPU_SETSIZE; ++i) CPU_SET(i, &set);
  sched_setaffinity(0, sizeof(set), &set);
}

}  // namespace

int main(int argc, char **argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 100;
  const char *root = std::getenv("SG_SOURCE_ROOT");
  const sg::StereoCalibration calib = sgtest::VirtualCellCalibration(root ? root : ".");
  const sg::Body body = sg::SingleMarkerBody(0, 50.0);
  const sg::StereoCamera cam(calib);
  cv::setNumThreads(1);  // OpenCV's own parallel_for would blur the one-core figures

  struct Variant {
    const char *name;
    bool clutter;
    double blur, noise;
  } variants[] = {{"clean", false, 0, 0},
                  {"cluttered", true, 0, 0},
                  {"clean, blur 0.7 px + noise 2 DN", false, 0.7, 2.0}};
  std::printf("bench_vision: %d frames of figure8, 1920x1200, 50 mm marker, left camera\n", n);
  for (const auto &v : variants) {
    const Scene s = MakeScene(calib, body, v.clutter, n, v.blur, v.noise);
    std::printf("\n[%s] one core, CPU ms per image (median, p90), ratio = seed / this\n", v.name);
    PinToOneCore();
    const Row seed = RunSeed(s, cv::aruco::CORNER_REFINE_NONE);
    const double ref = Median(seed.ms);
    Print("seed: default detectMarkers (no refinement)", seed, ref);
    sg::DetectorConfig base;
    base.refinement = sg::CornerRefinement::kNone;
    base.tracking = false;
    sg::DetectorConfig a3 = base;
    a3.aruco3 = true;
    a3.threshold_window = 0;
    Print("ArUco3, OpenCV window sweep, full frame", RunOurs(s, a3, true), ref);
    a3.threshold_window = 13;
    for (int w : {7, 13, 23}) {
      a3.threshold_window = w;
      const std::string name = "ArUco3, one window (" + std::to_string(w) + "), full frame";
      Print(name.c_str(), RunOurs(s, a3, true), ref);
    }
    a3.threshold_window = 13;
    for (double m : {24.0, 64.0}) {
      sg::DetectorConfig c = a3;
      c.min_marker_px = m;
      const std::string name = "  same, min-marker-size " + std::to_string(int(m)) + " px";
      Print(name.c_str(), RunOurs(s, c, true), ref);
    }
    sg::DetectorConfig roi = a3;
    roi.tracking = true;
    Print("ArUco3, one window, tracking (ROI)", RunOurs(s, roi, true), ref);

    std::printf("  corner refinement (ms = refinement + detection, tracking):\n");
    const Row seed_sub = RunSeed(s, cv::aruco::CORNER_REFINE_SUBPIX);
    Print("seed: default detectMarkers + SUBPIX", seed_sub, ref);
    for (auto r : {sg::CornerRefinement::kSubpix, sg::CornerRefinement::kContour,
                   sg::CornerRefinement::kEdge}) {
      sg::DetectorConfig c = roi;
      c.refinement = r;
      std::string name = std::string("ours: ") + sg::CornerRefinementName(r);
      Print(name.c_str(), RunOurs(s, c, false), ref);
      c.tracking = false;
      name += ", full frame";
      Print(name.c_str(), RunOurs(s, c, false), ref);
      c.tracking = true;
      if (r == sg::CornerRefinement::kEdge) {
        c.lens = cam.left();
        Print("ours: edge, undistorted line fit", RunOurs(s, c, false), ref);
      }
    }
    Unpin();
    PoseAccuracy(s, calib, body, cam);
    // The stereo pair through the element's two persistent workers (two cores).
    for (bool tracking : {true, false}) {
      sg::DetectorConfig l = roi, r = roi;
      l.refinement = r.refinement = sg::CornerRefinement::kEdge;
      l.tracking = r.tracking = tracking;
      l.lens = cam.left();
      r.lens = cam.right();
      sg::StereoDetector sd(l, r);
      std::vector<double> ms, cpu, cpu_max;
      for (size_t i = 0; i < s.left.size(); ++i) {
        sg::GrayView gl{s.left[i].data, s.left[i].cols, s.left[i].rows, s.left[i].step};
        sg::GrayView gr{s.right[i].data, s.right[i].cols, s.right[i].rows, s.right[i].step};
        sg::ViewResult a, b;
        const auto t0 = Clock::now();
        sd.Process(&gl, &gr, &a, &b);
        ms.push_back(Ms(t0, Clock::now()));
        cpu.push_back(a.cpu_ms + b.cpu_ms);
        cpu_max.push_back(std::max(a.cpu_ms, b.cpu_ms));
      }
      std::printf(
          "  stereo pair, 2 workers, edge corners, %-11s wall median %.2f ms (p90 %.2f), "
          "CPU both views %.2f ms, slower view %.2f ms (goal < %s ms)\n",
          tracking ? "tracking:" : "full frame:", Median(ms), Pct(ms, 0.9), Median(cpu),
          Median(cpu_max), tracking ? "5" : "15");
    }
  }
  return 0;
}
