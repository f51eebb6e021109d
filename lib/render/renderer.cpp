#include "render/renderer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <mutex>
#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "core/kuka_rotation.h"

namespace sg {

namespace {

uint64_t Mix(uint64_t z) {  // splitmix64 finaliser
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// The lens model of one camera: OpenCV's rational + thin-prism distortion (up to 12
// coefficients; the tilted-sensor terms are not supported).
struct Lens {
  double fx, fy, cx, cy, skew;
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0, k4 = 0, k5 = 0, k6 = 0;
  double s1 = 0, s2 = 0, s3 = 0, s4 = 0;

  void Distort(double x, double y, double* xd, double* yd) const {
    const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
    const double radial = (1 + k1 * r2 + k2 * r4 + k3 * r6) / (1 + k4 * r2 + k5 * r4 + k6 * r6);
    *xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) + s1 * r2 + s2 * r4;
    *yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y + s3 * r2 + s4 * r4;
  }
  // Distort and its Jacobian.
  void DistortJ(double x, double y, double* xd, double* yd, double j[4]) const {
    const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
    const double n = 1 + k1 * r2 + k2 * r4 + k3 * r6, d = 1 + k4 * r2 + k5 * r4 + k6 * r6;
    const double dn = k1 + 2 * k2 * r2 + 3 * k3 * r4, dd = k4 + 2 * k5 * r2 + 3 * k6 * r4;
    const double rad = n / d, drad = (dn * d - n * dd) / (d * d);  // d radial / d r2
    *xd = x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) + s1 * r2 + s2 * r4;
    *yd = y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y + s3 * r2 + s4 * r4;
    j[0] = rad + 2 * x * x * drad + 2 * p1 * y + 6 * p2 * x + 2 * s1 * x + 4 * s2 * r2 * x;
    j[1] = 2 * x * y * drad + 2 * p1 * x + 2 * p2 * y + 2 * s1 * y + 4 * s2 * r2 * y;
    j[2] = 2 * x * y * drad + 2 * p1 * x + 2 * p2 * y + 2 * s3 * x + 4 * s4 * r2 * x;
    j[3] = rad + 2 * y * y * drad + 6 * p1 * y + 2 * p2 * x + 2 * s3 * y + 4 * s4 * r2 * y;
  }
  // Newton on Distort(x, y) = (xd, yd) from the guess (x, y); false if it does not converge.
  bool Undistort(double xd, double yd, double* x, double* y) const {
    double ux = *x, uy = *y;
    for (int it = 0; it < 40; ++it) {
      double fx0, fy0, j[4];
      DistortJ(ux, uy, &fx0, &fy0, j);
      const double ex = fx0 - xd, ey = fy0 - yd;
      if (std::fabs(ex) < 1e-15 && std::fabs(ey) < 1e-15) break;
      const double det = j[0] * j[3] - j[1] * j[2];
      if (!(det > 1e-9)) return false;  // folded or degenerate lens model here
      ux -= (j[3] * ex - j[1] * ey) / det;
      uy -= (-j[2] * ex + j[0] * ey) / det;
      if (!std::isfinite(ux) || !std::isfinite(uy)) return false;
    }
    double fx0, fy0;
    Distort(ux, uy, &fx0, &fy0);
    if (std::hypot(fx0 - xd, fy0 - yd) > 1e-11) return false;
    *x = ux;
    *y = uy;
    return true;
  }
  cv::Point2d ToPixel(double x, double y) const {
    double xd, yd;
    Distort(x, y, &xd, &yd);
    return {fx * xd + skew * yd + cx, fy * yd + cy};
  }
};

Lens MakeLens(const cv::Matx33d& K, const cv::Mat& D) {
  Lens l;
  l.fx = K(0, 0);
  l.fy = K(1, 1);
  l.cx = K(0, 2);
  l.cy = K(1, 2);
  l.skew = K(0, 1);
  cv::Mat d;
  D.convertTo(d, CV_64F);
  d = d.reshape(1, 1);
  double c[14] = {0};
  for (int i = 0; i < std::min<int>(14, static_cast<int>(d.total())); ++i) c[i] = d.at<double>(i);
  if (c[12] != 0 || c[13] != 0)
    throw RenderError("the tilted-sensor distortion terms (tau x, tau y) are not supported");
  l.k1 = c[0];
  l.k2 = c[1];
  l.p1 = c[2];
  l.p2 = c[3];
  l.k3 = c[4];
  l.k4 = c[5];
  l.k5 = c[6];
  l.k6 = c[7];
  l.s1 = c[8];
  l.s2 = c[9];
  l.s3 = c[10];
  l.s4 = c[11];
  return l;
}

// A textured planar rectangle: a hierarchy of axis-aligned grids in plate coordinates (u, v) in
// mm; every leaf cell is convex and has one grey value. The printed face is the +z side.
struct Grid {
  std::vector<double> us, vs;  // cell boundaries, increasing
  std::vector<int> cell;       // row-major (row = v index): >= 0 leaf, < 0 child grid -(k + 1)
  // Cells 1..n-2 equally spaced (the usual case): direct index instead of a search.
  struct Axis {
    double first = 0, last = 0, inv = 0;
    int n = 0;
    bool uniform = false;
  } au, av;
  int Col(double u) const { return Index(us, au, u); }
  int Row(double v) const { return Index(vs, av, v); }
  void Prepare() {
    au = MakeAxis(us);
    av = MakeAxis(vs);
  }
  static Axis MakeAxis(const std::vector<double>& b) {
    Axis a;
    a.n = static_cast<int>(b.size()) - 1;
    if (a.n < 3) return a;
    a.first = b[1];
    a.last = b[a.n - 1];
    const double step = (a.last - a.first) / (a.n - 2);
    a.uniform = step > 0;
    for (int i = 1; i < a.n; ++i)
      a.uniform = a.uniform && std::fabs(b[i] - (a.first + (i - 1) * step)) < 1e-9 * step;
    a.inv = 1.0 / step;
    return a;
  }
  // The cell [b[i], b[i+1]) holding x, for x within [b.front(), b.back()]. Cells are intervals
  // (convex), whichever way a value on a boundary falls.
  static int Index(const std::vector<double>& b, const Axis& a, double x) {
    if (a.uniform) {
      if (x < a.first) return 0;
      if (x >= a.last) return a.n - 1;
      return std::min(1 + static_cast<int>((x - a.first) * a.inv), a.n - 2);
    }
    int lo = 0, hi = static_cast<int>(b.size()) - 2;
    while (lo < hi) {
      const int mid = (lo + hi + 1) / 2;
      if (x >= b[mid])
        lo = mid;
      else
        hi = mid - 1;
    }
    return lo;
  }
};

struct Plate {
  Eigen::Isometry3d body_from_plate = Eigen::Isometry3d::Identity();
  double u0 = 0, u1 = 0, v0 = 0, v1 = 0;  // extent (mm)
  std::vector<Grid> grids;                // grids[0] spans the extent
  std::vector<uint8_t> leaf_value;
  int id_base = 0;       // region id of leaf 0; id_base + leaves = the back
  bool on_hull = false;  // lies in a face of the body's hull: nothing of the body covers its front
  __attribute__((always_inline)) inline int Leaf(double u, double v) const {
    const Grid* g = &grids[0];
    for (;;) {
      const int c = g->cell[g->Row(v) * (static_cast<int>(g->us.size()) - 1) + g->Col(u)];
      if (c >= 0) return c;
      g = &grids[-(c + 1)];
    }
  }
};

// Gives the grid's leaf cells (value >= 0; -1 keeps a child reference) leaf ids, one per
// maximal rectangle of equal value (greedy): a rectangle of cells is convex, so the exact
// uniform-pixel test of the fast path holds, and boundaries between equal cells vanish.
void AssignLeaves(Grid* g, const std::vector<int>& value, Plate* plate) {
  const int nu = static_cast<int>(g->us.size()) - 1, nv = static_cast<int>(g->vs.size()) - 1;
  g->cell.resize(static_cast<size_t>(nu) * nv, 0);
  std::vector<char> done(value.size(), 0);
  for (int r = 0; r < nv; ++r)
    for (int c = 0; c < nu; ++c) {
      const int v = value[r * nu + c];
      if (done[r * nu + c] || v < 0) continue;
      auto same = [&](int rr, int cc) { return !done[rr * nu + cc] && value[rr * nu + cc] == v; };
      int w = 1, h = 1;
      while (c + w < nu && same(r, c + w)) ++w;
      for (bool ok = true; ok && r + h < nv;) {
        for (int k = 0; k < w && ok; ++k) ok = same(r + h, c + k);
        if (ok) ++h;
      }
      const int leaf = static_cast<int>(plate->leaf_value.size());
      plate->leaf_value.push_back(static_cast<uint8_t>(v));
      for (int rr = r; rr < r + h; ++rr)
        for (int cc = c; cc < c + w; ++cc) {
          done[rr * nu + cc] = 1;
          g->cell[rr * nu + cc] = leaf;
        }
    }
}

// A marker plate: rim ring (neutral), quiet-zone ring (white), black border, bits. Leaves get
// ids from plate.leaf_value; `grid` is appended to plate.grids and its index returned.
int AddMarkerGrid(Plate* plate, const cv::Mat& bitmap, double cx, double cy, double size,
                  double rim, int black, int white, int neutral) {
  const int cells = bitmap.rows;  // bits + 2 (border)
  const double cell = size / cells;
  Grid g;
  const double h = 0.5 * size + cell + rim;
  auto bounds = [&](double c0) {
    std::vector<double> b;
    if (rim > 0) b.push_back(c0 - h);
    for (int i = 0; i <= cells + 2; ++i) b.push_back(c0 - 0.5 * size - cell + i * cell);
    if (rim > 0) b.push_back(c0 + h);
    return b;
  };
  g.us = bounds(cx);
  g.vs = bounds(cy);
  const int nu = static_cast<int>(g.us.size()) - 1, off = rim > 0 ? 1 : 0;
  std::vector<int> values;
  for (int r = 0; r < nu; ++r)
    for (int c = 0; c < nu; ++c) {
      // grid row r counts from v = low (bottom); the bitmap's row 0 is the top
      const int br = (nu - 1 - r) - off - 1, bc = c - off - 1;
      int value;
      if (r < off || c < off || r >= nu - off || c >= nu - off)
        value = neutral;
      else if (br < 0 || bc < 0 || br >= cells || bc >= cells)
        value = white;
      else
        value = bitmap.at<uint8_t>(br, bc) > 127 ? white : black;
      values.push_back(value);
    }
  AssignLeaves(&g, values, plate);
  g.Prepare();
  plate->grids.push_back(std::move(g));
  return static_cast<int>(plate->grids.size()) - 1;
}

// A face of the body's convex hull (body frame): n . X <= d inside.
struct HullFace {
  Eigen::Vector3d n;
  double d;
  std::vector<Eigen::Vector3d> poly;  // vertices in order
};

// The current frame's view of a plate: (u h3, v h3, h3) = m * (x, y, 1) for the undistorted ray
// (x, y, 1), h3 = 1 / depth; a hull face: a = n_c . (x, y, 1), inside when depth * a <= d_c.
struct PlateView {
  double m[9];
  bool front;
};

// Undistorted normalised rays of one camera's pixel corners.
struct RayGrid {
  std::vector<float> gx, gy;
  double r_valid = 0;
};

// Separable Gaussian blur of rect (of src) into dst (same size as src), replicating the image
// border. Our own, so that a rectangle gives exactly the pixels a full-frame blur gives (OpenCV
// may pick a different implementation by image size).
void BlurRect(const cv::Mat& src, const std::vector<float>& kernel, const cv::Rect& rect,
              cv::Mat* dst, std::vector<float>* tmp) {
  const int r = static_cast<int>(kernel.size()) / 2, W = src.cols, H = src.rows;
  const int rows = rect.height + 2 * r;
  tmp->resize(static_cast<size_t>(rows) * rect.width);
  for (int j = 0; j < rows; ++j) {
    const uint8_t* in = src.ptr<uint8_t>(std::clamp(rect.y - r + j, 0, H - 1));
    float* out = tmp->data() + static_cast<size_t>(j) * rect.width;
    for (int i = 0; i < rect.width; ++i) {
      const int x = rect.x + i;
      float acc = 0;
      if (x - r >= 0 && x + r < W) {
        for (int k = -r; k <= r; ++k) acc += kernel[k + r] * in[x + k];
      } else {
        for (int k = -r; k <= r; ++k) acc += kernel[k + r] * in[std::clamp(x + k, 0, W - 1)];
      }
      out[i] = acc;
    }
  }
  for (int j = 0; j < rect.height; ++j) {
    uint8_t* out = dst->ptr<uint8_t>(rect.y + j) + rect.x;
    for (int i = 0; i < rect.width; ++i) {
      float acc = 0;
      for (int k = 0; k <= 2 * r; ++k)
        acc += kernel[k] * (*tmp)[static_cast<size_t>(j + k) * rect.width + i];
      out[i] = static_cast<uint8_t>(std::clamp(std::nearbyint(acc), 0.0f, 255.0f));
    }
  }
}

constexpr int kBackground = -1;
constexpr int kMaxFunctionals = 256;  // 3 per plate + 1 per hull face, for the fast path

}  // namespace

struct CameraRenderer::Impl {
  int W = 0, H = 0;
  Lens lens;
  Eigen::Isometry3d cam_from_left = Eigen::Isometry3d::Identity();
  RenderOptions opt;
  int side = 0;
  double r_valid = 0;  // normalised radius beyond which nothing is in the image

  // Undistorted normalised rays of the pixel corners: corner (i, j) is the point (i - 0.5,
  // j - 0.5) of the raw image, i in [0, W], j in [0, H].
  // Shared between renderers of the same camera (process-wide cache, see SharedRays).
  std::shared_ptr<const RayGrid> rays;
  const float* gx = nullptr;
  const float* gy = nullptr;

  std::vector<Plate> plates;
  std::vector<HullFace> hull;  // empty: no solid (a single plate, or coplanar plates)
  int hull_base = 0;           // region id of hull face 0

  cv::Mat bg_radiance;  // background as the samples see it (DN, before vignetting)
  cv::Mat bg_clean;     // background after vignetting, before blur
  cv::Mat bg_final;     // ... after blur
  cv::Mat clean;        // work: bg_clean, with the current region drawn during a frame
  std::vector<float> blur_kernel, blur_tmp;
  std::vector<uint8_t> noise_pos, noise_neg;  // |noise| split by sign (saturating SIMD adds)
  size_t noise_extra = 0;

  // per frame
  std::vector<PlateView> views;
  std::vector<Eigen::Isometry3d> plate_pose;  // plate -> this camera
  std::vector<Eigen::Vector3d> hull_n;        // hull normals, this camera
  std::vector<double> hull_d;
  double hull_box[4] = {0, 0, 0, 0};  // projected hull, normalised x0 y0 x1 y1
  bool hull_box_valid = false;
  std::vector<int> corner_region, corner_value;
  std::vector<uint8_t> flags;
  cv::Rect last_region;
  size_t last_supersampled = 0;
  bool every_sample = false;  // reference mode: no culling, every sample of every pixel

  int P() const { return static_cast<int>(plates.size()); }
  int K() const { return static_cast<int>(hull.size()); }

  double Gain(int x, int y) const {
    if (opt.vignetting == 0) return 1.0;
    const double ox = x - 0.5 * (W - 1), oy = y - 0.5 * (H - 1);
    const double rc2 = 0.25 * ((W - 1.0) * (W - 1.0) + (H - 1.0) * (H - 1.0));
    return 1.0 - opt.vignetting * (ox * ox + oy * oy) / rc2;
  }
  uint8_t Quantise(double mean, int x, int y) const {
    const double v = std::nearbyint(mean * Gain(x, y));
    return static_cast<uint8_t>(std::clamp(v, 0.0, 255.0));
  }

  void Init(const StereoCalibration& calib, CameraSide camera, const RenderOptions& o);
  void Finalise();
  void BuildRays();
  void BuildBodyPlates(const Body& body);
  void BuildBoardPlate(const BoardSpec& board);
  void BuildHull();
  void BuildBackground();
  void BuildNoise();
  void PrepareViews(const BodyPose& pose);

  // The functionals (3 per plate, then 1 per hull face) at the ray (x, y, 1).
  void Functionals(double x, double y, double* f) const {
    for (int p = 0; p < P(); ++p) {
      const double* m = views[p].m;
      f[3 * p] = m[0] * x + m[1] * y + m[2];
      f[3 * p + 1] = m[3] * x + m[4] * y + m[5];
      f[3 * p + 2] = m[6] * x + m[7] * y + m[8];
    }
    for (int k = 0; k < K(); ++k) {
      const Eigen::Vector3d& n = hull_n[k];
      f[3 * P() + k] = n.x() * x + n.y() * y + n.z();
    }
  }

  // What the ray with functionals f sees: the nearest of the hull (if `with_hull`) and the
  // listed plates. Returns the region id, *value its grey level (bg for the background).
  int Classify(const double* f, const int* act, int nact, bool with_hull, int bg,
               int* value) const {
    // The nearest plate first: a printed face on the hull cannot be covered by the body.
    int best = kBackground, best_p = -1, pv = bg;
    double best_h = 0;
    for (int i = 0; i < nact; ++i) {
      const int p = act[i];
      const double h3 = f[3 * p + 2];
      if (!(h3 > best_h)) continue;  // behind the camera, or farther
      int v;
      const int r = HitPlate(p, f[3 * p], f[3 * p + 1], h3, &v);
      if (r == kBackground) continue;
      best_h = h3;
      best = r;
      best_p = p;
      pv = v;
    }
    *value = pv;
    if (!with_hull || (best_p >= 0 && views[best_p].front && plates[best_p].on_hull)) return best;
    // Ray against the hull: entry t_lo = max d/a over a < 0, exit t_hi = min d/a over a > 0,
    // compared as fractions (no divisions).
    double dlo = 0, alo = -1, dhi = 0, ahi = 0;
    int entry = -1;
    bool has_hi = false;
    const double* a = f + 3 * P();
    for (int k = 0; k < K(); ++k) {
      const double ak = a[k], dk = hull_d[k];
      if (ak < 0) {
        if (dk * alo > dlo * ak) {  // dk / ak > dlo / alo
          dlo = dk;
          alo = ak;
          entry = k;
        }
      } else if (ak > 0) {
        if (!has_hi || dk * ahi < dhi * ak) {  // dk / ak < dhi / ahi
          dhi = dk;
          ahi = ak;
          has_hi = true;
        }
      } else if (dk < 0) {
        return best;  // parallel to a face, outside it: misses the hull
      }
    }
    if (entry < 0 || (has_hi && !(dlo * ahi >= dhi * alo))) return best;  // t_lo > t_hi: miss
    // Plates on the hull's surface win the tie with it.
    const double hull_h = alo / dlo;
    if (best_p >= 0 && best_h > hull_h * (1.0 - 1e-9)) return best;
    *value = opt.neutral;
    return hull_base + entry;
  }

  // Plate p along a ray with functionals (h1, h2, h3), h3 > 0: region id and value, or
  // kBackground if the ray passes beside the plate.
  __attribute__((always_inline)) inline int HitPlate(int p, double h1, double h2, double h3,
                                                     int* value) const {
    const Plate& pl = plates[p];
    const double ih = 1.0 / h3;
    const double u = h1 * ih, v = h2 * ih;
    if (!(u >= pl.u0 && u <= pl.u1 && v >= pl.v0 && v <= pl.v1)) return kBackground;
    if (!views[p].front) {
      *value = opt.neutral;
      return pl.id_base + static_cast<int>(pl.leaf_value.size());
    }
    const int leaf = pl.Leaf(u, v);
    *value = pl.leaf_value[leaf];
    return pl.id_base + leaf;
  }

  // Mean of the supersamples of pixel (px, py). `near_outline`: the pixel may hold a vertex or a
  // thin sliver of an outline, so the hull cannot be ruled out from the corners alone.
  // corner_ids: the region ids of the pixel's four corners (00 10 01 11) if known.
  double Supersample(int px, int py, int bg, bool near_outline,
                     const int* corner_ids = nullptr) const;

  // Renders the region into `clean` and returns it (empty if nothing is visible).
  cv::Rect RenderRegion(bool naive);
  // Background, region (blurred if asked) into dst: the image before the noise.
  void Finish(const cv::Rect& region, uint8_t* dst, size_t stride);
  void AddNoise(uint64_t frame_index, uint8_t* dst, size_t stride) const;
};

namespace {

std::shared_ptr<const RayGrid> ComputeRays(const Lens& lens, int W, int H) {
  auto grid = std::make_shared<RayGrid>();
  const size_t stride = static_cast<size_t>(W) + 1;
  grid->gx.assign(stride * (H + 1), 0.f);
  grid->gy.assign(stride * (H + 1), 0.f);
  double r_max = 0;
  for (int j = 0; j <= H; ++j) {
    double px = 0, py = 0;
    for (int i = 0; i <= W; ++i) {
      const double u = i - 0.5, v = j - 0.5;
      const double yd = (v - lens.cy) / lens.fy;
      const double xd = (u - lens.cx - lens.skew * yd) / lens.fx;
      // Warm start from the neighbour; the distorted point itself if that fails.
      double x = i ? px : xd, y = i ? py : yd;
      if (!lens.Undistort(xd, yd, &x, &y)) {
        x = xd;
        y = yd;
        if (!lens.Undistort(xd, yd, &x, &y))
          throw RenderError("the calibration's distortion cannot be inverted at pixel (" +
                            std::to_string(u) + ", " + std::to_string(v) +
                            "): the lens model folds inside the image");
      }
      px = x;
      py = y;
      grid->gx[j * stride + i] = static_cast<float>(x);
      grid->gy[j * stride + i] = static_cast<float>(y);
      if (i == 0 || j == 0 || i == W || j == H) r_max = std::max(r_max, std::sqrt(x * x + y * y));
    }
  }
  // The image lies inside the disc of its border's largest radius (the radius is convex).
  grid->r_valid = 1.05 * r_max + 1e-6;
  return grid;
}

// One ray grid per distinct camera (lens and size) alive in the process: renderers of the same
// camera share it (read-only), the grid is freed with the last of them.
std::shared_ptr<const RayGrid> SharedRays(const Lens& lens, int W, int H) {
  const double key_values[] = {lens.fx,
                               lens.fy,
                               lens.cx,
                               lens.cy,
                               lens.skew,
                               lens.k1,
                               lens.k2,
                               lens.p1,
                               lens.p2,
                               lens.k3,
                               lens.k4,
                               lens.k5,
                               lens.k6,
                               lens.s1,
                               lens.s2,
                               lens.s3,
                               lens.s4,
                               static_cast<double>(W),
                               static_cast<double>(H)};
  const std::string key(reinterpret_cast<const char*>(key_values), sizeof(key_values));
  static std::mutex mutex;
  static std::map<std::string, std::weak_ptr<const RayGrid>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(key);
  if (it != cache.end())
    if (auto grid = it->second.lock()) return grid;
  for (auto i = cache.begin(); i != cache.end();)  // drop expired entries
    i = i->second.expired() ? cache.erase(i) : std::next(i);
  auto grid = ComputeRays(lens, W, H);
  cache[key] = grid;
  return grid;
}

}  // namespace

void CameraRenderer::Impl::BuildRays() {
  rays = SharedRays(lens, W, H);
  gx = rays->gx.data();
  gy = rays->gy.data();
  r_valid = rays->r_valid;
}

void CameraRenderer::Impl::BuildBackground() {
  bg_radiance = cv::Mat(H, W, CV_8U, cv::Scalar(opt.background));
  if (opt.clutter) {
    // Seeded clutter: a soft gradient, rectangles, discs, bars and checker patches of random
    // grey, slightly blurred (a scene out of focus behind the marker).
    uint64_t s = Mix(opt.random_seed * 2 + static_cast<uint64_t>(side) + 0x5EEDull);
    auto uni = [&s](double lo, double hi) {
      s = Mix(s);
      return lo + (hi - lo) * static_cast<double>(s >> 11) * (1.0 / 9007199254740992.0);
    };
    cv::Mat& r = bg_radiance;
    for (int y = 0; y < H; ++y) {
      uint8_t* row = r.ptr<uint8_t>(y);
      for (int x = 0; x < W; ++x) row[x] = static_cast<uint8_t>(60 + (50 * x) / W + (30 * y) / H);
    }
    const double scale = std::max(W, H) / 1920.0;
    const int n = 60 + static_cast<int>(uni(0, 40));
    for (int k = 0; k < n; ++k) {
      const cv::Scalar grey(std::floor(uni(15, 240)));
      const cv::Point c(static_cast<int>(uni(-50, W + 50)), static_cast<int>(uni(-50, H + 50)));
      const double kind = uni(0, 1), size = scale * uni(10, 260);
      if (kind < 0.35) {
        cv::RotatedRect rr(
            c, cv::Size2f(static_cast<float>(size), static_cast<float>(scale * uni(10, 260))),
            static_cast<float>(uni(0, 180)));
        cv::Point2f pts[4];
        rr.points(pts);
        std::vector<cv::Point> poly;
        for (auto& q : pts) poly.emplace_back(cvRound(q.x), cvRound(q.y));
        cv::fillConvexPoly(r, poly, grey, cv::LINE_AA);
      } else if (kind < 0.6) {
        cv::circle(r, c, std::max(1, static_cast<int>(size / 2)), grey, -1, cv::LINE_AA);
      } else if (kind < 0.85) {
        const cv::Point d(static_cast<int>(scale * uni(-300, 300)),
                          static_cast<int>(scale * uni(-300, 300)));
        cv::line(r, c, c + d, grey, 1 + static_cast<int>(scale * uni(0, 12)), cv::LINE_AA);
      } else {
        const int cell = std::max(2, static_cast<int>(scale * uni(6, 26)));
        const int cells = 3 + static_cast<int>(uni(0, 6));
        const cv::Scalar other(std::floor(uni(15, 240)));
        for (int a = 0; a < cells; ++a)
          for (int b = 0; b < cells; ++b)
            cv::rectangle(r, cv::Rect(c.x + a * cell, c.y + b * cell, cell, cell),
                          (a + b) % 2 ? grey : other, -1);
      }
    }
    cv::GaussianBlur(r, r, cv::Size(5, 5), 1.0, 1.0, cv::BORDER_REPLICATE);
  }
  bg_clean.create(H, W, CV_8U);
  for (int y = 0; y < H; ++y) {
    const uint8_t* in = bg_radiance.ptr<uint8_t>(y);
    uint8_t* out = bg_clean.ptr<uint8_t>(y);
    for (int x = 0; x < W; ++x) out[x] = Quantise(in[x], x, y);
  }
  bg_clean.copyTo(clean);
  if (opt.blur_sigma_px > 0) {
    const int k = 2 * static_cast<int>(std::ceil(3 * opt.blur_sigma_px)) + 1;
    const cv::Mat g = cv::getGaussianKernel(k, opt.blur_sigma_px, CV_64F);
    for (int i = 0; i < k; ++i) blur_kernel.push_back(static_cast<float>(g.at<double>(i)));
    bg_final.create(H, W, CV_8U);
    BlurRect(bg_clean, blur_kernel, cv::Rect(0, 0, W, H), &bg_final, &blur_tmp);
  } else {
    bg_final = bg_clean;
  }
}

void CameraRenderer::Impl::BuildBodyPlates(const Body& body) {
  if (body.markers.empty()) throw RenderError("the body has no markers");
  auto dict = cv::aruco::getPredefinedDictionary(
      static_cast<cv::aruco::PREDEFINED_DICTIONARY_NAME>(ArucoDictionaryId(body.dictionary)));
  const int bits = dict->markerSize;
  int id_base = 0;
  for (const auto& m : body.markers) {
    if (m.id < 0 || m.id >= dict->bytesList.rows)
      throw RenderError("marker id " + std::to_string(m.id) + " is not in " + body.dictionary +
                        " (ids 0.." + std::to_string(dict->bytesList.rows - 1) + ")");
    if (!(m.size_mm > 0)) throw RenderError("marker size must be positive (mm)");
    cv::Mat bitmap;
    cv::aruco::drawMarker(dict, m.id, bits + 2, bitmap, 1);  // one pixel per cell
    Plate p;
    p.body_from_plate = m.body_from_marker;
    const double cell = m.size_mm / (bits + 2);
    const double rim = opt.rim_mm < 0 ? 0.5 * cell : opt.rim_mm;
    const double h = 0.5 * m.size_mm + cell + rim;
    p.u0 = p.v0 = -h;
    p.u1 = p.v1 = h;
    AddMarkerGrid(&p, bitmap, 0, 0, m.size_mm, rim, opt.black, opt.white, opt.neutral);
    p.id_base = id_base;
    id_base += static_cast<int>(p.leaf_value.size()) + 1;  // + the back
    plates.push_back(std::move(p));
  }
  hull_base = id_base;
}

void CameraRenderer::Impl::BuildBoardPlate(const BoardSpec& b) {
  ValidateBoard(b);
  const double sq = b.square_mm;
  // squares in the board frame (x right, y down, printed face toward -z), OpenCV's conventions
  const int nx = b.kind == BoardSpec::Kind::kChessboard ? b.cols + 1 : b.cols;
  const int ny = b.kind == BoardSpec::Kind::kChessboard ? b.rows + 1 : b.rows;
  const double x0 = b.kind == BoardSpec::Kind::kChessboard ? -sq : 0.0, y0 = x0;
  const double m = b.margin_mm < 0 ? sq : b.margin_mm;
  Plate p;
  // plate u = board x, plate v = -board y, plate z (printed face) = -board z
  p.body_from_plate.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  p.u0 = x0 - m;
  p.u1 = x0 + nx * sq + m;
  p.v0 = -(y0 + ny * sq + m);
  p.v1 = -(y0 - m);
  Grid top;
  auto bounds = [&](double lo, int n, double step, double margin, bool flip) {
    std::vector<double> v;
    if (margin > 0) v.push_back(lo - margin);
    for (int i = 0; i <= n; ++i) v.push_back(lo + i * step);
    if (margin > 0) v.push_back(lo + n * step + margin);
    if (flip) {
      for (auto& x : v) x = -x;
      std::reverse(v.begin(), v.end());
    }
    return v;
  };
  top.us = bounds(x0, nx, sq, m, false);
  top.vs = bounds(y0, ny, sq, m, true);
  // ChArUco: OpenCV's own board puts the markers (ids, corners) into the white squares.
  std::vector<std::pair<int, int>> marker_square;
  std::vector<cv::Mat> marker_bitmap;
  std::vector<std::array<double, 4>> marker_rect;  // x0, y0, x1, y1 (board frame)
  if (b.kind == BoardSpec::Kind::kCharuco) {
    auto dict = cv::aruco::getPredefinedDictionary(
        static_cast<cv::aruco::PREDEFINED_DICTIONARY_NAME>(ArucoDictionaryId(b.dictionary)));
    auto board = cv::aruco::CharucoBoard::create(b.cols, b.rows, static_cast<float>(sq),
                                                 static_cast<float>(b.marker_mm), dict);
    for (size_t i = 0; i < board->ids.size(); ++i) {
      const auto& c = board->objPoints[i];
      double mx0 = 1e300, my0 = 1e300, mx1 = -1e300, my1 = -1e300;
      for (const auto& q : c) {
        mx0 = std::min<double>(mx0, q.x);
        my0 = std::min<double>(my0, q.y);
        mx1 = std::max<double>(mx1, q.x);
        my1 = std::max<double>(my1, q.y);
      }
      // exact values (the board stores float): centre of the square, marker_mm wide
      const int sx = static_cast<int>(std::floor(0.5 * (mx0 + mx1) / sq));
      const int sy = static_cast<int>(std::floor(0.5 * (my0 + my1) / sq));
      const double h = 0.5 * b.marker_mm;
      marker_square.emplace_back(sx, sy);
      marker_rect.push_back(
          {(sx + 0.5) * sq - h, (sy + 0.5) * sq - h, (sx + 0.5) * sq + h, (sy + 0.5) * sq + h});
      cv::Mat bits;
      cv::aruco::drawMarker(dict, board->ids[i], dict->markerSize + 2, bits, 1);
      marker_bitmap.push_back(bits);
    }
  }
  const int nu = static_cast<int>(top.us.size()) - 1, nv = static_cast<int>(top.vs.size()) - 1;
  std::vector<int> top_values;
  for (int r = 0; r < nv; ++r)
    for (int c = 0; c < nu; ++c) {
      const double xc = 0.5 * (top.us[c] + top.us[c + 1]);
      const double yc = -0.5 * (top.vs[r] + top.vs[r + 1]);
      const int sx = static_cast<int>(std::floor((xc - x0) / sq));
      const int sy = static_cast<int>(std::floor((yc - y0) / sq));
      const bool square = sx >= 0 && sy >= 0 && sx < nx && sy < ny;
      int marker = -1;
      for (size_t k = 0; k < marker_square.size() && marker < 0; ++k)
        if (marker_square[k] == std::make_pair(sx, sy)) marker = static_cast<int>(k);
      if (square && marker >= 0) {
        // white square with its marker: a child grid, rows from v low (board y high)
        const auto& mr = marker_rect[marker];
        const cv::Mat& bits = marker_bitmap[marker];
        const int cells = bits.rows;
        const double cell = b.marker_mm / cells;
        Grid g;
        g.us.push_back(x0 + sx * sq);
        for (int i = 0; i <= cells; ++i) g.us.push_back(i == cells ? mr[2] : mr[0] + i * cell);
        g.us.push_back(x0 + (sx + 1) * sq);
        std::vector<double> ys;  // board y ascending, then flipped into v
        ys.push_back(y0 + sy * sq);
        for (int i = 0; i <= cells; ++i) ys.push_back(i == cells ? mr[3] : mr[1] + i * cell);
        ys.push_back(y0 + (sy + 1) * sq);
        for (auto it = ys.rbegin(); it != ys.rend(); ++it) g.vs.push_back(-*it);
        std::vector<int> values;
        for (int gr = 0; gr < cells + 2; ++gr)               // v ascending = board y descending
          for (int gc = 0; gc < cells + 2; ++gc) {           // x ascending
            const int by = cells + 1 - gr - 1, bx = gc - 1;  // bitmap row from the top
            const bool in = bx >= 0 && by >= 0 && bx < cells && by < cells;
            const bool white = !in || bits.at<uint8_t>(by, bx) > 127;
            values.push_back(white ? opt.white : opt.black);
          }
        AssignLeaves(&g, values, &p);
        g.Prepare();
        p.grids.push_back(std::move(g));
        top.cell.push_back(-static_cast<int>(p.grids.size()));  // child index + 1, negated
        top_values.push_back(-1);
        continue;
      }
      const bool black =
          square && marker < 0 && (b.kind == BoardSpec::Kind::kCharuco || (sx + sy) % 2 == 0);
      top.cell.push_back(0);
      top_values.push_back(black ? opt.black : opt.white);
    }
  AssignLeaves(&top, top_values, &p);
  top.Prepare();
  // grids[0] must be the top grid: children were appended first, so insert it at the front
  // and shift the child references.
  for (auto& g : p.grids)
    for (auto& c : g.cell)
      if (c < 0) c -= 1;
  for (auto& c : top.cell)
    if (c < 0) c -= 1;
  p.grids.insert(p.grids.begin(), std::move(top));
  p.id_base = 0;
  plates.push_back(std::move(p));
  hull_base = static_cast<int>(plates[0].leaf_value.size()) + 1;
}

void CameraRenderer::Impl::BuildHull() {
  // Brute force over the plate corners (a few dozen points): every plane through three of them
  // with all points on one side is a face.
  std::vector<Eigen::Vector3d> pts;
  double scale = 1;
  for (const auto& p : plates)
    for (double u : {p.u0, p.u1})
      for (double v : {p.v0, p.v1}) {
        const Eigen::Vector3d q = p.body_from_plate * Eigen::Vector3d(u, v, 0);
        scale = std::max(scale, q.cwiseAbs().maxCoeff());
        bool dup = false;
        for (const auto& o : pts) dup = dup || (o - q).norm() < 1e-6 * scale;
        if (!dup) pts.push_back(q);
      }
  if (plates.size() < 2 || pts.size() > 200) return;
  const double eps = 1e-6 * scale;
  const size_t n = pts.size();
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j)
      for (size_t k = j + 1; k < n; ++k) {
        Eigen::Vector3d nn = (pts[j] - pts[i]).cross(pts[k] - pts[i]);
        if (nn.norm() < 1e-9 * scale * scale) continue;
        nn.normalize();
        double d = nn.dot(pts[i]);
        int above = 0, below = 0;
        for (const auto& q : pts) {
          const double s = nn.dot(q) - d;
          above += s > eps;
          below += s < -eps;
        }
        if (above && below) continue;
        if (!above && !below) return;  // all coplanar: no solid
        if (above) {
          nn = -nn;
          d = -d;
        }
        bool dup = false;
        for (const auto& f : hull)
          dup = dup || (f.n.dot(nn) > 1 - 1e-9 && std::fabs(f.d - d) < eps);
        if (dup) continue;
        HullFace f{nn, d, {}};
        for (const auto& q : pts)
          if (std::fabs(nn.dot(q) - d) <= eps) f.poly.push_back(q);
        // order the face's vertices around their centroid
        Eigen::Vector3d c = Eigen::Vector3d::Zero();
        for (const auto& q : f.poly) c += q;
        c /= static_cast<double>(f.poly.size());
        const Eigen::Vector3d e1 = (f.poly[0] - c).normalized(), e2 = nn.cross(e1);
        std::sort(f.poly.begin(), f.poly.end(),
                  [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
                    return std::atan2((a - c).dot(e2), (a - c).dot(e1)) <
                           std::atan2((b - c).dot(e2), (b - c).dot(e1));
                  });
        hull.push_back(std::move(f));
      }
  if (3 * P() + K() > kMaxFunctionals) hull.clear();
  for (auto& p : plates)
    for (const auto& f : hull) {
      bool all = true;
      for (double u : {p.u0, p.u1})
        for (double v : {p.v0, p.v1})
          all =
              all && std::fabs(f.n.dot(p.body_from_plate * Eigen::Vector3d(u, v, 0)) - f.d) <= eps;
      p.on_hull = p.on_hull || all;
    }
}

void CameraRenderer::Impl::BuildNoise() {
  if (!(opt.noise_sigma > 0)) return;
  // A pool of Gaussian noise a little larger than a frame, added from a seeded offset per
  // frame: cheap, deterministic, and different from frame to frame.
  noise_extra = 1u << 17;
  const size_t n = static_cast<size_t>(W) * H + noise_extra;
  noise_pos.assign(n, 0);
  noise_neg.assign(n, 0);
  uint64_t s = Mix(opt.random_seed * 2 + static_cast<uint64_t>(side) + 0x401eull);
  auto uni = [&s]() {
    s = Mix(s);
    return (static_cast<double>(s >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  };
  for (size_t i = 0; i < n; i += 2) {
    const double r = std::sqrt(-2.0 * std::log(uni())), a = 2.0 * kPi * uni();
    const double g[2] = {r * std::cos(a), r * std::sin(a)};
    for (size_t k = 0; k < 2 && i + k < n; ++k) {
      const double v = std::clamp(std::nearbyint(opt.noise_sigma * g[k]), -255.0, 255.0);
      (v >= 0 ? noise_pos : noise_neg)[i + k] = static_cast<uint8_t>(std::fabs(v));
    }
  }
}

void CameraRenderer::Impl::PrepareViews(const BodyPose& pose) {
  const Eigen::Quaterniond& q = pose.orientation;
  if (!pose.position_mm.allFinite() || !q.coeffs().allFinite() || !(q.norm() > 1e-9))
    throw RenderError("pose is not finite (or the quaternion is zero)");
  views.assign(plates.size(), PlateView{});
  plate_pose.resize(plates.size());
  const Eigen::Isometry3d cam_from_body = cam_from_left * pose.Isometry();
  for (size_t p = 0; p < plates.size(); ++p) {
    const Eigen::Isometry3d cp = cam_from_body * plates[p].body_from_plate;
    plate_pose[p] = cp;
    Eigen::Matrix3d m;
    m.col(0) = cp.linear().col(0);
    m.col(1) = cp.linear().col(1);
    m.col(2) = cp.translation();
    PlateView& v = views[p];
    std::fill(std::begin(v.m), std::end(v.m), 0.0);  // h3 = 0: never hit
    v.front = cp.linear().col(2).dot(cp.translation()) < 0;
    // det = signed distance of the plate's plane from the camera centre (mm); 0: edge-on
    if (std::fabs(m.determinant()) < 1e-9) continue;
    const Eigen::Matrix3d inv = m.inverse();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) v.m[r * 3 + c] = inv(r, c);
  }
  hull_n.resize(hull.size());
  hull_d.resize(hull.size());
  for (size_t k = 0; k < hull.size(); ++k) {
    hull_n[k] = cam_from_body.linear() * hull[k].n;
    hull_d[k] = hull[k].d + hull_n[k].dot(cam_from_body.translation());
  }
  hull_box_valid = !hull.empty();
  hull_box[0] = hull_box[1] = 1e300;
  hull_box[2] = hull_box[3] = -1e300;
  for (const auto& f : hull)
    for (const auto& v : f.poly) {
      const Eigen::Vector3d q = cam_from_body * v;
      if (!(q.z() > 1e-6)) hull_box_valid = false;
      const double x = q.x() / q.z(), y = q.y() / q.z();
      hull_box[0] = std::min(hull_box[0], x);
      hull_box[1] = std::min(hull_box[1], y);
      hull_box[2] = std::max(hull_box[2], x);
      hull_box[3] = std::max(hull_box[3], y);
    }
}

double CameraRenderer::Impl::Supersample(int px, int py, int bg, bool near_outline,
                                         const int* corner_ids) const {
  const size_t stride = static_cast<size_t>(W) + 1;
  const size_t i00 = static_cast<size_t>(py) * stride + px;
  const size_t idx[4] = {i00, i00 + 1, i00 + stride, i00 + stride + 1};  // 00 10 01 11
  double fc[4][kMaxFunctionals];
  for (int c = 0; c < 4; ++c) Functionals(gx[idx[c]], gy[idx[c]], fc[c]);
  // Plates that no sample can hit: in front of the camera at all four corners and all four
  // corners beyond one side of the plate (samples are convex combinations of the corners).
  int act[kMaxFunctionals / 3] = {};
  int nact = 0;
  for (int p = 0; p < P(); ++p) {
    const Plate& pl = plates[p];
    bool all_front = true;
    int lu = 0, hu = 0, lv = 0, hv = 0;
    for (int c = 0; c < 4; ++c) {
      const double h3 = fc[c][3 * p + 2];
      if (!(h3 > 0)) {
        all_front = false;
        break;
      }
      const double u = fc[c][3 * p] / h3, v = fc[c][3 * p + 1] / h3;
      lu += u < pl.u0;
      hu += u > pl.u1;
      lv += v < pl.v0;
      hv += v > pl.v1;
    }
    if (!every_sample && all_front && (lu == 4 || hu == 4 || lv == 4 || hv == 4)) continue;
    act[nact++] = p;
  }
  bool only_plate = false;
  if (K() > 0 && !every_sample) {
    // All four corners on the printed face of one plate that lies on the hull: the samples see
    // only that plate (convex, and nothing of the body is in front of it).
    int plate = -1;
    bool same = true;
    for (int c = 0; c < 4 && same; ++c) {
      int v;
      const int r = corner_ids ? corner_ids[c] : Classify(fc[c], act, nact, true, bg, &v);
      int p = -1;
      for (int q = 0; q < P() && p < 0; ++q)
        if (r >= plates[q].id_base &&
            r < plates[q].id_base + static_cast<int>(plates[q].leaf_value.size()))
          p = q;
      same = p >= 0 && plates[p].on_hull && (plate < 0 || plate == p);
      plate = p;
    }
    if (same) {
      act[0] = plate;
      nact = 1;
      only_plate = true;
    }
  }
  bool with_hull = !only_plate && K() > 0 && near_outline;
  if (with_hull && hull_box_valid && !every_sample) {
    // The pixel's samples are convex combinations of its corner rays: all corners beyond one
    // side of the hull's projected box rules the hull out.
    int lx = 0, hx = 0, ly = 0, hy = 0;
    for (int c = 0; c < 4; ++c) {
      lx += gx[idx[c]] < hull_box[0];
      hx += gx[idx[c]] > hull_box[2];
      ly += gy[idx[c]] < hull_box[1];
      hy += gy[idx[c]] > hull_box[3];
    }
    if (lx == 4 || hx == 4 || ly == 4 || hy == 4) with_hull = false;
  }
  if (!only_plate && K() > 0 && !with_hull && !near_outline) {
    int dummy;
    for (int c = 0; c < 4 && !with_hull; ++c)
      with_hull = Classify(fc[c], nullptr, 0, true, bg, &dummy) != kBackground;
  }
  if (nact == 0 && !with_hull && !every_sample) return bg;
  // Bilinear blend of the functionals (linear in the ray, the ray bilinear in the pixel).
  int use[kMaxFunctionals];
  int nuse = 0;
  for (int i = 0; i < nact; ++i)
    for (int k = 0; k < 3; ++k) use[nuse++] = 3 * act[i] + k;
  if (with_hull)
    for (int k = 0; k < K(); ++k) use[nuse++] = 3 * P() + k;
  double a0[kMaxFunctionals], b0[kMaxFunctionals], a1[kMaxFunctionals], b1[kMaxFunctionals];
  for (int i = 0; i < nuse; ++i) {
    const int q = use[i];
    a0[q] = fc[0][q];
    a1[q] = fc[2][q] - fc[0][q];
    b0[q] = fc[1][q] - fc[0][q];
    b1[q] = (fc[3][q] - fc[2][q]) - b0[q];
  }
  const int S = opt.supersample;
  const double inv = 1.0 / S;
  int sum = 0;
  if (nact == 1 && !with_hull) {
    // The common case: one plate and the background (the same arithmetic as Classify).
    const int p = act[0];
    const int q = 3 * p;
    for (int j = 0; j < S; ++j) {
      const double fy = (j + 0.5) * inv;
      const double A1 = a0[q] + fy * a1[q], B1 = b0[q] + fy * b1[q];
      const double A2 = a0[q + 1] + fy * a1[q + 1], B2 = b0[q + 1] + fy * b1[q + 1];
      const double A3 = a0[q + 2] + fy * a1[q + 2], B3 = b0[q + 2] + fy * b1[q + 2];
      for (int i = 0; i < S; ++i) {
        const double fx = (i + 0.5) * inv;
        const double h3 = A3 + fx * B3;
        int value = bg;
        if (h3 > 0) HitPlate(p, A1 + fx * B1, A2 + fx * B2, h3, &value);
        sum += value;
      }
    }
    return static_cast<double>(sum) / (S * S);
  }
  double f[kMaxFunctionals], A[kMaxFunctionals], B[kMaxFunctionals];
  for (int j = 0; j < S; ++j) {
    const double fy = (j + 0.5) * inv;
    for (int i = 0; i < nuse; ++i) {
      const int q = use[i];
      A[q] = a0[q] + fy * a1[q];
      B[q] = b0[q] + fy * b1[q];
    }
    for (int i = 0; i < S; ++i) {
      const double fx = (i + 0.5) * inv;
      for (int k = 0; k < nuse; ++k) {
        const int q = use[k];
        f[q] = A[q] + fx * B[q];
      }
      int value;
      Classify(f, act, nact, with_hull, bg, &value);
      sum += value;
    }
  }
  return static_cast<double>(sum) / (S * S);
}

cv::Rect CameraRenderer::Impl::RenderRegion(bool naive) {
  const cv::Rect image(0, 0, W, H);
  cv::Rect box = image;
  bool everything = naive;
  // Pixels that may hold an outline's vertex, or a thin sliver (a plate or face seen nearly
  // edge-on): the corner test cannot see those, they are always supersampled.
  std::vector<cv::Point2d> marks;
  if (!naive) {
    const double f = std::max(std::fabs(lens.fx), std::fabs(lens.fy));
    const double rv2 = r_valid * r_valid;
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    bool unbounded = false, any = false;
    // Walks a convex 3-D polygon's outline (camera frame): bounds, vertex marks, and the whole
    // outline marked if it is thin in the image.
    auto outline = [&](const std::vector<Eigen::Vector3d>& poly) {
      int behind = 0;
      for (const auto& q : poly) behind += q.z() <= 1e-3;
      if (behind == static_cast<int>(poly.size())) return;
      if (behind > 0) {
        unbounded = true;  // crosses the camera plane
        return;
      }
      any = true;
      // thin: twice the (pinhole) area over the perimeter, in px
      double area = 0, perim = 0;
      for (size_t e = 0; e < poly.size(); ++e) {
        const Eigen::Vector3d& a = poly[e];
        const Eigen::Vector3d& b = poly[(e + 1) % poly.size()];
        const double ax = a.x() / a.z(), ay = a.y() / a.z(), bx = b.x() / b.z(), by = b.y() / b.z();
        area += ax * by - bx * ay;
        perim += std::hypot(bx - ax, by - ay);
      }
      const bool thin = std::fabs(area) * f / std::max(perim, 1e-12) < 3.0;
      // Near an acute vertex the wedge is a sliver too: mark the outline densely there, out to
      // where the wedge is 1.5 px wide (plus a margin).
      const size_t nv = poly.size();
      std::vector<double> reach(nv);
      for (size_t i = 0; i < nv; ++i) {
        const Eigen::Vector3d& p0 = poly[(i + nv - 1) % nv];
        const Eigen::Vector3d& p1 = poly[i];
        const Eigen::Vector3d& p2 = poly[(i + 1) % nv];
        const Eigen::Vector2d v1(p1.x() / p1.z(), p1.y() / p1.z());
        const Eigen::Vector2d e0 = Eigen::Vector2d(p0.x() / p0.z(), p0.y() / p0.z()) - v1;
        const Eigen::Vector2d e2 = Eigen::Vector2d(p2.x() / p2.z(), p2.y() / p2.z()) - v1;
        const double c = e0.normalized().dot(e2.normalized());
        const double half = 0.5 * std::acos(std::clamp(c, -1.0, 1.0));
        reach[i] = 0.75 / std::max(std::tan(half), 1e-6) + 1.5;
      }
      for (size_t e = 0; e < nv && !unbounded; ++e) {
        const Eigen::Vector3d& a = poly[e];
        const Eigen::Vector3d& b = poly[(e + 1) % nv];
        const double len =
            f * std::hypot(a.x() / a.z() - b.x() / b.z(), a.y() / a.z() - b.y() / b.z());
        const double dense = 0.1, coarse = 1.0;
        const int n = static_cast<int>(std::clamp(std::ceil(2.0 * len / dense), 2.0, 1e7));
        const int stride_coarse = std::max(1, static_cast<int>(coarse / dense));
        for (int k = 0; k < n; ++k) {
          const double along = len * k / n;
          const bool mark = thin || along < reach[e] || len - along < reach[(e + 1) % nv];
          if (!mark && k % stride_coarse != 0) continue;
          const Eigen::Vector3d q = a + (b - a) * (static_cast<double>(k) / n);
          const double x = q.x() / q.z(), y = q.y() / q.z();
          if (x * x + y * y > rv2) {
            unbounded = true;  // beyond the lens model's valid range: no reliable outline
            return;
          }
          const cv::Point2d px = lens.ToPixel(x, y);
          x0 = std::min(x0, px.x);
          y0 = std::min(y0, px.y);
          x1 = std::max(x1, px.x);
          y1 = std::max(y1, px.y);
          if (mark) marks.push_back(px);
        }
      }
    };
    std::vector<Eigen::Vector3d> poly(4);
    for (int p = 0; p < P() && !unbounded; ++p) {
      const Plate& pl = plates[p];
      poly[0] = plate_pose[p] * Eigen::Vector3d(pl.u0, pl.v0, 0);
      poly[1] = plate_pose[p] * Eigen::Vector3d(pl.u1, pl.v0, 0);
      poly[2] = plate_pose[p] * Eigen::Vector3d(pl.u1, pl.v1, 0);
      poly[3] = plate_pose[p] * Eigen::Vector3d(pl.u0, pl.v1, 0);
      outline(poly);
    }
    if (!hull.empty()) {
      const Eigen::Isometry3d cb = plate_pose[0] * plates[0].body_from_plate.inverse();
      for (size_t k = 0; k < hull.size() && !unbounded; ++k) {
        std::vector<Eigen::Vector3d> q;
        for (const auto& v : hull[k].poly) q.push_back(cb * v);
        outline(q);
      }
    }
    if (unbounded) {
      everything = true;
    } else {
      if (!any || x1 < -2 || y1 < -2 || x0 > W + 1 || y0 > H + 1) return {};
      const int ix0 = static_cast<int>(std::floor(x0)) - 2;
      const int iy0 = static_cast<int>(std::floor(y0)) - 2;
      const int ix1 = static_cast<int>(std::ceil(x1)) + 2;
      const int iy1 = static_cast<int>(std::ceil(y1)) + 2;
      box = cv::Rect(cv::Point(ix0, iy0), cv::Point(ix1 + 1, iy1 + 1)) & image;
      if (box.empty()) return {};
    }
  }
  const int bw = box.width, bh = box.height;
  if (everything) {
    for (int y = box.y; y < box.y + bh; ++y) {
      uint8_t* out = clean.ptr<uint8_t>(y);
      const uint8_t* bg = bg_radiance.ptr<uint8_t>(y);
      for (int x = box.x; x < box.x + bw; ++x)
        out[x] = Quantise(Supersample(x, y, bg[x], true), x, y);
    }
    last_supersampled = static_cast<size_t>(bw) * bh;
    return box;
  }
  flags.assign(static_cast<size_t>(bw) * bh, 0);
  for (const auto& q : marks) {
    const int cx = static_cast<int>(std::lround(q.x)) - box.x;
    const int cy = static_cast<int>(std::lround(q.y)) - box.y;
    for (int dy = -1; dy <= 1; ++dy) {
      const int yy = cy + dy;
      if (yy < 0 || yy >= bh) continue;
      for (int dx = -1; dx <= 1; ++dx) {
        const int xx = cx + dx;
        if (xx >= 0 && xx < bw) flags[static_cast<size_t>(yy) * bw + xx] = 1;
      }
    }
  }
  const size_t cstride = static_cast<size_t>(bw) + 1, gstride = static_cast<size_t>(W) + 1;
  corner_region.resize(cstride * (bh + 1));
  corner_value.resize(cstride * (bh + 1));
  std::vector<int> all(plates.size());
  for (int p = 0; p < P(); ++p) all[p] = p;
  double fv[kMaxFunctionals];
  for (int j = 0; j <= bh; ++j)
    for (int i = 0; i <= bw; ++i) {
      const size_t g = static_cast<size_t>(box.y + j) * gstride + box.x + i;
      Functionals(gx[g], gy[g], fv);
      int value;
      corner_region[j * cstride + i] = Classify(fv, all.data(), P(), K() > 0, -1, &value);
      corner_value[j * cstride + i] = value;
    }
  size_t n_super = 0;
  for (int j = 0; j < bh; ++j) {
    const int y = box.y + j;
    uint8_t* out = clean.ptr<uint8_t>(y);
    const uint8_t* bg = bg_radiance.ptr<uint8_t>(y);
    const int* cr = &corner_region[j * cstride];
    const uint8_t* fl = &flags[static_cast<size_t>(j) * bw];
    for (int i = 0; i < bw; ++i) {
      const int x = box.x + i;
      const int r = cr[i];
      if (!fl[i] && cr[i + 1] == r && cr[i + cstride] == r && cr[i + cstride + 1] == r) {
        // The footprint lies in one convex region (or off everything): every sample would see
        // this value.
        out[x] = Quantise(r == kBackground ? bg[x] : corner_value[j * cstride + i], x, y);
      } else {
        const int ids[4] = {r, cr[i + 1], cr[i + cstride], cr[i + cstride + 1]};
        out[x] = Quantise(Supersample(x, y, bg[x], fl[i] != 0, ids), x, y);
        ++n_super;
      }
    }
  }
  last_supersampled = n_super;
  return box;
}

void CameraRenderer::Impl::Finish(const cv::Rect& region, uint8_t* dst, size_t stride) {
  for (int y = 0; y < H; ++y) std::memcpy(dst + y * stride, bg_final.ptr<uint8_t>(y), W);
  if (!region.empty()) {
    if (opt.blur_sigma_px > 0) {
      // Blur the region and its surround in place of the cached blurred background.
      const int r = static_cast<int>(blur_kernel.size()) / 2;
      const cv::Rect outer =
          cv::Rect(region.x - r, region.y - r, region.width + 2 * r, region.height + 2 * r) &
          cv::Rect(0, 0, W, H);
      cv::Mat out(H, W, CV_8U, dst, stride);
      BlurRect(clean, blur_kernel, outer, &out, &blur_tmp);
    } else {
      for (int y = region.y; y < region.y + region.height; ++y)
        std::memcpy(dst + y * stride + region.x, clean.ptr<uint8_t>(y) + region.x, region.width);
    }
    bg_clean(region).copyTo(clean(region));  // clean == bg_clean between frames
  }
}

void CameraRenderer::Impl::AddNoise(uint64_t frame_index, uint8_t* dst, size_t stride) const {
  if (!noise_pos.empty()) {
    const size_t off =
        Mix(Mix(opt.random_seed * 2 + static_cast<uint64_t>(side)) ^ frame_index) % noise_extra;
    cv::Mat img(H, W, CV_8U, dst, stride);
    // cv::Mat wraps without copying and needs non-const data; the pool is only read.
    const cv::Mat pos(H, W, CV_8U, const_cast<uint8_t*>(noise_pos.data()) + off);
    const cv::Mat neg(H, W, CV_8U, const_cast<uint8_t*>(noise_neg.data()) + off);
    cv::add(img, pos, img);  // saturating: clamp(img + n) exactly, n split by sign
    cv::subtract(img, neg, img);
  }
}

void CameraRenderer::Impl::Init(const StereoCalibration& calib, CameraSide camera,
                                const RenderOptions& o) {
  opt = o;
  if (o.supersample < 1 || o.supersample > 16)
    throw RenderError("supersample must be 1..16, got " + std::to_string(o.supersample));
  for (int v : {o.black, o.white, o.neutral, o.background})
    if (v < 0 || v > 255) throw RenderError("grey levels must be 0..255 (DN)");
  if (!(o.vignetting >= 0 && o.vignetting <= 0.9)) throw RenderError("vignetting must be 0..0.9");
  if (!(o.blur_sigma_px >= 0 && o.blur_sigma_px <= 20))
    throw RenderError("blur sigma must be 0..20 (px)");
  if (!(o.noise_sigma >= 0 && o.noise_sigma <= 50))
    throw RenderError("noise sigma must be 0..50 (DN)");
  ValidateStereoCalibration(calib, "renderer");
  W = calib.image_width;
  H = calib.image_height;
  side = static_cast<int>(camera);
  const bool left = camera == CameraSide::kLeft;
  lens = MakeLens(left ? calib.M1 : calib.M2, left ? calib.D1 : calib.D2);
  if (!left) {
    Eigen::Matrix3d R;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R(r, c) = calib.R(r, c);
    cam_from_left.linear() = R;
    cam_from_left.translation() = Eigen::Vector3d(calib.T[0], calib.T[1], calib.T[2]);
  }
}

void CameraRenderer::Impl::Finalise() {
  BuildHull();
  BuildRays();
  BuildBackground();
  BuildNoise();
}

CameraRenderer::CameraRenderer(const StereoCalibration& calib, CameraSide side, const Body& body,
                               const RenderOptions& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->Init(calib, side, options);
  impl_->BuildBodyPlates(body);
  impl_->Finalise();
}

CameraRenderer::CameraRenderer(const StereoCalibration& calib, CameraSide side,
                               const BoardSpec& board, const RenderOptions& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->Init(calib, side, options);
  impl_->BuildBoardPlate(board);
  impl_->Finalise();
}

CameraRenderer::~CameraRenderer() = default;

int CameraRenderer::width() const { return impl_->W; }
int CameraRenderer::height() const { return impl_->H; }
cv::Rect CameraRenderer::last_region() const { return impl_->last_region; }
size_t CameraRenderer::last_supersampled() const { return impl_->last_supersampled; }

void CameraRenderer::Render(const BodyPose* pose, uint64_t frame_index, uint8_t* dst,
                            size_t stride) {
  RenderClean(pose, dst, stride);
  impl_->AddNoise(frame_index, dst, stride);
}

void CameraRenderer::RenderClean(const BodyPose* pose, uint8_t* dst, size_t stride) {
  Impl& m = *impl_;
  cv::Rect region;
  m.last_supersampled = 0;
  if (pose) {
    m.PrepareViews(*pose);
    region = m.RenderRegion(false);
  }
  m.last_region = region;
  m.Finish(region, dst, stride);
}

void CameraRenderer::AddNoise(uint64_t frame_index, uint8_t* dst, size_t stride) const {
  impl_->AddNoise(frame_index, dst, stride);
}

cv::Mat CameraRenderer::Render(const BodyPose& pose, uint64_t frame_index) {
  cv::Mat out(impl_->H, impl_->W, CV_8U);
  Render(&pose, frame_index, out.data, out.step);
  return out;
}

cv::Mat CameraRenderer::RenderNaive(const BodyPose& pose, uint64_t frame_index, bool every_sample) {
  Impl& m = *impl_;
  m.every_sample = every_sample;
  cv::Mat out(m.H, m.W, CV_8U);
  m.PrepareViews(pose);
  const cv::Rect region = m.RenderRegion(true);
  m.every_sample = false;
  m.last_region = region;
  m.Finish(region, out.data, out.step);
  m.AddNoise(frame_index, out.data, out.step);
  return out;
}

cv::Point2d CameraRenderer::Project(const Eigen::Vector3d& p_left_mm) const {
  const Eigen::Vector3d q = impl_->cam_from_left * p_left_mm;
  return impl_->lens.ToPixel(q.x() / q.z(), q.y() / q.z());
}

}  // namespace sg
