#include "vision/preview.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "geometry/calibration.h"

namespace sg {
namespace {

// Projects points given in the left camera frame into view `v`.
std::vector<cv::Point2d> Project(const StereoCalibration& c, int v,
                                 const std::vector<cv::Point3d>& pts) {
  cv::Vec3d rvec(0, 0, 0), tvec(0, 0, 0);
  if (v == 1) {
    cv::Rodrigues(cv::Mat(c.R), rvec);
    tvec = c.T;
  }
  std::vector<cv::Point2d> out;
  cv::projectPoints(pts, rvec, tvec, v ? cv::Mat(c.M2) : cv::Mat(c.M1), v ? c.D2 : c.D1, out);
  return out;
}

}  // namespace

constexpr int kBand = 44;  // status band below the views (px)

void PreviewSize(int view_width, int view_height, int out_width, int* width, int* height) {
  const int vw = out_width / 2;
  *width = 2 * vw;
  *height = int(std::lround(view_height * (double(vw) / view_width))) + kBand;
}

bool RenderPreview(const PreviewInput& in, int out_width, cv::Mat* out, std::string* error) {
  const PreviewFrame& sized = in.view[0].width > 0 ? in.view[0] : in.view[1];
  const int w = sized.width, h = sized.height;
  if (w <= 0 || h <= 0 || out_width < 2) {
    *error = w <= 0 || h <= 0 ? "no frame" : "output width below 2 px";
    return false;
  }
  int cw, ch;
  PreviewSize(w, h, out_width, &cw, &ch);
  const int vw = cw / 2, vh = ch - kBand;
  const double s = double(vw) / w;
  out->create(ch, cw, CV_8UC3);
  out->setTo(cv::Scalar(30, 30, 30));
  cv::Mat& canvas = *out;
  const cv::Scalar green(60, 220, 60), yellow(0, 220, 255), red(60, 60, 255), blue(255, 120, 0),
      white(240, 240, 240);
  for (int v = 0; v < 2; ++v) {
    const PreviewFrame& f = in.view[v];
    cv::Mat roi = canvas(cv::Rect(v * vw, 0, vw, vh));
    if (f.width == w && f.height == h && f.pixels.size() >= size_t(w) * h) {
      cv::Mat gray(f.height, f.width, CV_8UC1, const_cast<uint8_t*>(f.pixels.data()));
      cv::Mat small, bgr;
      cv::resize(gray, small, cv::Size(vw, vh), 0, 0, cv::INTER_AREA);
      cv::cvtColor(small, bgr, cv::COLOR_GRAY2BGR);
      bgr.copyTo(roi);
    }
    auto P = [&](double x, double y) { return cv::Point(int(x * s) + v * vw, int(y * s)); };
    if (in.have_obs) {
      const ViewObservation& view = v ? in.obs.right : in.obs.left;
      double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9, side = 0;
      for (const MarkerObservation& m : view.markers) {
        std::vector<cv::Point> poly;
        for (const Point2& c : m.corners) {
          poly.push_back(P(c.x, c.y));
          x0 = std::min(x0, c.x), y0 = std::min(y0, c.y), x1 = std::max(x1, c.x),
          y1 = std::max(y1, c.y);
        }
        side = std::max(
            side, std::hypot(m.corners[1].x - m.corners[0].x, m.corners[1].y - m.corners[0].y));
        cv::polylines(canvas, poly, true, green, 2, cv::LINE_AA);
        cv::circle(canvas, poly[0], 3, red, cv::FILLED);  // first corner: orientation
        cv::putText(canvas, std::to_string(m.id), poly[0] + cv::Point(4, -4),
                    cv::FONT_HERSHEY_SIMPLEX, 0.5, yellow, 1, cv::LINE_AA);
      }
      if (!view.markers.empty()) {  // arucostereo's next search region
        const double m = side / 2 + in.roi_margin_px;
        cv::rectangle(canvas, P(std::max(0.0, x0 - m), std::max(0.0, y0 - m)),
                      P(std::min(double(w - 1), x1 + m), std::min(double(h - 1), y1 + m)), blue, 1,
                      cv::LINE_AA);
      }
      if (!view.present)
        cv::putText(canvas, "no frame in this pair", cv::Point(v * vw + 10, 24),
                    cv::FONT_HERSHEY_SIMPLEX, 0.6, red, 2, cv::LINE_AA);
    }
    if (in.have_pose && in.pose.valid && in.calib) {
      const Vec3& t = in.pose.position_mm;
      const Quat& q = in.pose.orientation;
      const cv::Matx33d Rq(1 - 2 * (q.y * q.y + q.z * q.z), 2 * (q.x * q.y - q.w * q.z),
                           2 * (q.x * q.z + q.w * q.y), 2 * (q.x * q.y + q.w * q.z),
                           1 - 2 * (q.x * q.x + q.z * q.z), 2 * (q.y * q.z - q.w * q.x),
                           2 * (q.x * q.z - q.w * q.y), 2 * (q.y * q.z + q.w * q.x),
                           1 - 2 * (q.x * q.x + q.y * q.y));
      const double L = 50;  // mm
      std::vector<cv::Point3d> pts = {{t.x, t.y, t.z}};
      for (int k = 0; k < 3; ++k) {
        const cv::Vec3d a = Rq * cv::Vec3d(k == 0 ? L : 0, k == 1 ? L : 0, k == 2 ? L : 0);
        pts.push_back({t.x + a[0], t.y + a[1], t.z + a[2]});
      }
      const auto px = Project(*in.calib, v, pts);
      const cv::Scalar col[3] = {red, green, blue};  // x red, y green, z blue
      for (int k = 0; k < 3; ++k)
        cv::arrowedLine(canvas, P(px[0].x, px[0].y), P(px[k + 1].x, px[k + 1].y), col[k], 2,
                        cv::LINE_AA, 0, 0.15);
    }
    cv::putText(canvas, v ? "right" : "left", cv::Point(v * vw + 8, vh - 10),
                cv::FONT_HERSHEY_SIMPLEX, 0.6, white, 1, cv::LINE_AA);
  }
  char pose[160] = "pose: none";
  if (in.have_pose && in.pose.valid)
    std::snprintf(pose, sizeof pose,
                  "pose: x %.1f y %.1f z %.1f mm, residual %.2f mm, reproj %.2f px",
                  in.pose.position_mm.x, in.pose.position_mm.y, in.pose.position_mm.z,
                  in.pose.residual_mm, in.pose.reproj_px);
  cv::putText(canvas, pose, cv::Point(8, vh + 17), cv::FONT_HERSHEY_SIMPLEX, 0.45, white, 1,
              cv::LINE_AA);
  cv::putText(canvas, in.status.substr(0, 2 * vw / 7), cv::Point(8, vh + 37),
              cv::FONT_HERSHEY_SIMPLEX, 0.4, white, 1, cv::LINE_AA);
  return true;
}

}  // namespace sg
