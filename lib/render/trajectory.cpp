#include "render/trajectory.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <sstream>
#include <utility>
#include <vector>

#include "core/kuka_rotation.h"
#include "core/pose_csv.h"
#include "core/pose_eigen.h"
#include "geometry/body.h"
#include "geometry/calibration.h"

namespace sg {

Eigen::Isometry3d BodyPose::Isometry() const {
  Eigen::Isometry3d iso = Eigen::Isometry3d::Identity();
  iso.linear() = orientation.normalized().toRotationMatrix();
  iso.translation() = position_mm;
  return iso;
}

namespace {

Eigen::Vector3d ToEigen(const cv::Vec3d& v) { return {v[0], v[1], v[2]}; }

Eigen::Matrix3d ToEigen(const cv::Matx33d& m) {
  Eigen::Matrix3d e;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) e(r, c) = m(r, c);
  return e;
}

// Rotation matrix whose columns are (a, b, a x b) after orthonormalisation (b kept exactly).
Eigen::Matrix3d FrameOf(const Eigen::Vector3d& up, const Eigen::Vector3d& normal) {
  Eigen::Vector3d n = normal.normalized();
  Eigen::Vector3d u = (up - up.dot(n) * n).normalized();
  Eigen::Matrix3d m;
  m.col(0) = u;
  m.col(1) = n;
  m.col(2) = u.cross(n);
  return m;
}

Eigen::Quaterniond RotationVectorDeg(const Eigen::Vector3d& rv_deg) {
  const double angle = DegToRad(rv_deg.norm());
  if (angle < 1e-15) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, rv_deg.normalized()));
}

// 10 s^3 - 15 s^4 + 6 s^5: rest-to-rest minimum jerk; peak slope 1.875 at s = 0.5.
double MinJerk(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * s * (10.0 + s * (-15.0 + 6.0 * s));
}

constexpr double kMinJerkPeak = 1.875;

// Deterministic on every platform (std distributions are not).
class Rng {
 public:
  explicit Rng(uint64_t seed) : s_(seed * 0x9E3779B97F4A7C15ull + 0x2545F4914F6CDD1Dull) {}
  uint64_t Next() {  // splitmix64
    uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double Uniform(double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(Next() >> 11) * (1.0 / 9007199254740992.0);
  }

 private:
  uint64_t s_;
};

// Parameters of a spec "name:key=value,...": each key must be known and numeric.
class Params {
 public:
  // ALIASES: old key -> key, for specs written before a key was renamed.
  Params(const std::string& spec, const std::string& body, std::map<std::string, double> defaults,
         const std::map<std::string, std::string>& aliases = {})
      : spec_(spec), values_(std::move(defaults)) {
    std::stringstream ss(body);
    std::string item;
    while (std::getline(ss, item, ',')) {
      if (item.empty()) continue;
      auto eq = item.find('=');
      if (eq == std::string::npos)
        throw TrajectoryError("trajectory '" + spec + "': '" + item + "' is not key=value");
      std::string key = item.substr(0, eq), text = item.substr(eq + 1);
      if (auto alias = aliases.find(key); alias != aliases.end()) key = alias->second;
      auto it = values_.find(key);
      if (it == values_.end()) {
        std::string known;
        for (const auto& [k, v] : values_) known += (known.empty() ? "" : ", ") + k;
        throw TrajectoryError("trajectory '" + spec + "': unknown key '" + key +
                              "' (known: " + known + ")");
      }
      std::istringstream in(text);
      in.imbue(std::locale::classic());
      double v;
      if (!(in >> v) || !in.eof() || !std::isfinite(v))
        throw TrajectoryError("trajectory '" + spec + "': '" + key + "=" + text +
                              "' is not a number");
      it->second = v;
      given_.push_back(key);
    }
  }
  double operator[](const std::string& k) const { return values_.at(k); }
  bool Given(const std::string& k) const {
    return std::find(given_.begin(), given_.end(), k) != given_.end();
  }
  void Require(bool ok, const std::string& what) const {
    if (!ok) throw TrajectoryError("trajectory '" + spec_ + "': " + what);
  }
  std::string Describe(const std::string& name) const {
    std::ostringstream o;
    o.imbue(std::locale::classic());
    o << name;
    char sep = ':';
    for (const auto& [k, v] : values_) {
      o << sep << k << '=' << v;
      sep = ',';
    }
    return o.str();
  }

 private:
  std::string spec_;
  std::map<std::string, double> values_;
  std::vector<std::string> given_;
};

// Orientation from a rotation vector (deg) about the workspace axes, applied to the
// presentation orientation.
Eigen::Quaterniond WorkspaceRotation(const TrajectoryFrame& f, const Eigen::Vector3d& rv_deg) {
  return (f.workspace * RotationVectorDeg(rv_deg) * f.workspace.conjugate() * f.presentation)
      .normalized();
}

class StaticTrajectory : public Trajectory {
 public:
  StaticTrajectory(BodyPose pose, std::string desc) : pose_(std::move(pose)), desc_(desc) {}
  BodyPose At(int64_t) const override { return pose_; }
  std::string Describe() const override { return desc_; }
  int64_t period_ns() const override { return 1000000000; }  // any: it never changes

 private:
  BodyPose pose_;
  std::string desc_;
};

class Figure8Trajectory : public Trajectory {
 public:
  Figure8Trajectory(const Params& p, const TrajectoryFrame& f)
      : f_(f),
        period_s_(p["period"]),
        ax_(p["ax"]),
        ay_(p["ay"]),
        az_(p["az"]),
        rot_(p["rot"]),
        desc_(p.Describe("figure8")) {}
  BodyPose At(int64_t t_ns) const override {
    const double s = 2.0 * kPi * (static_cast<double>(t_ns) * 1e-9) / period_s_;
    Eigen::Vector3d w(ax_ * std::sin(s), ay_ * std::sin(2.0 * s), az_ * std::cos(s));
    Eigen::Vector3d rv(0.6 * rot_ * std::sin(2.0 * s + 0.5), 0.8 * rot_ * std::sin(s + 1.0),
                       0.5 * rot_ * std::sin(s));
    BodyPose out;
    out.position_mm = f_.centre_mm + f_.workspace * w;
    out.orientation = WorkspaceRotation(f_, rv);
    return out;
  }
  std::string Describe() const override { return desc_; }
  int64_t period_ns() const override { return std::llround(period_s_ * 1e9); }

 private:
  TrajectoryFrame f_;
  double period_s_, ax_, ay_, az_, rot_;
  std::string desc_;
};

class CsvTrajectory : public Trajectory {
 public:
  explicit CsvTrajectory(const std::string& path) : path_(path) {
    std::vector<PoseRow> rows;
    try {
      rows = ReadPoseCsv(path);
    } catch (const PoseCsvError& e) {
      throw TrajectoryError(std::string("trajectory csv: ") + e.what(), e.category(), e.os_error());
    }
    for (const auto& r : rows) {
      if (!r.valid) continue;
      if (!t_.empty() && static_cast<int64_t>(r.t_ns) <= t_.back())
        throw TrajectoryError("trajectory csv '" + path +
                              "': t_ns not increasing at t_ns=" + std::to_string(r.t_ns));
      t_.push_back(static_cast<int64_t>(r.t_ns));
      BodyPose p;
      p.position_mm = {r.position_mm.x, r.position_mm.y, r.position_mm.z};
      p.orientation = ToEigen(r.orientation);
      poses_.push_back(p);
    }
    if (t_.empty()) throw TrajectoryError("trajectory csv '" + path + "': no valid pose rows");
  }
  BodyPose At(int64_t t_ns) const override {
    if (t_ns <= t_.front()) return poses_.front();
    if (t_ns >= t_.back()) return poses_.back();
    size_t i = std::upper_bound(t_.begin(), t_.end(), t_ns) - t_.begin();  // t_[i-1] <= t < t_[i]
    const double a = static_cast<double>(t_ns - t_[i - 1]) / static_cast<double>(t_[i] - t_[i - 1]);
    BodyPose out;
    out.position_mm = (1.0 - a) * poses_[i - 1].position_mm + a * poses_[i].position_mm;
    out.orientation = poses_[i - 1].orientation.slerp(a, poses_[i].orientation).normalized();
    return out;
  }
  std::string Describe() const override { return "csv:" + path_; }

 private:
  std::string path_;
  std::vector<int64_t> t_;
  std::vector<BodyPose> poses_;
};

// Rest-to-rest minimum-jerk moves between random targets, with stops.
class HandTrajectory : public Trajectory {
 public:
  HandTrajectory(const Params& p, const TrajectoryFrame& f) : f_(f), desc_(p.Describe("hand")) {
    const double vmin = p["vmin"], vmax = p["vmax"], wmax = p["wmax"], length = p["length"];
    Rng rng(static_cast<uint64_t>(p["random-seed"]));
    const Eigen::Vector3d box(150, 80, 50);  // workspace half-extent (mm)
    const double rot = 25;                   // deg per workspace axis
    Eigen::Vector3d pos = Eigen::Vector3d::Zero();
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  // relative to presentation
    double t = 0.5;                                         // rest at the start
    bool last = false;
    while (!last) {
      Segment s;
      s.t0 = t;
      s.p0 = pos;
      s.q0 = q;
      last = t >= length && pos.norm() >= 80.0;
      if (last) {
        s.p1 = Eigen::Vector3d::Zero();
        s.q1 = Eigen::Quaterniond::Identity();
      } else {
        do {
          for (int k = 0; k < 3; ++k) s.p1[k] = rng.Uniform(-box[k], box[k]);
        } while ((s.p1 - pos).norm() < 60.0);
        Eigen::Vector3d rv(rng.Uniform(-rot, rot), rng.Uniform(-rot, rot),
                           rng.Uniform(-rot * 0.6, rot * 0.6));
        s.q1 = RotationVectorDeg(rv);
      }
      const double dist = (s.p1 - s.p0).norm();
      const double v = rng.Uniform(vmin, vmax);
      s.T = std::max(kMinJerkPeak * dist / v, 0.2);
      // Keep the peak angular rate under wmax (5 % margin): shorten the turn, or, on the final
      // move home, take longer.
      const double wlim = 0.95 * wmax;
      double theta = RadToDeg(s.q0.angularDistance(s.q1));
      if (kMinJerkPeak * theta / s.T > wlim) {
        if (last) {
          s.T = kMinJerkPeak * theta / wlim;
        } else {
          s.q1 = s.q0.slerp(wlim * s.T / (kMinJerkPeak * theta), s.q1);
        }
      }
      const double u = rng.Uniform(0, 1);
      s.dwell = u < 0.35 ? 0.0 : (u < 0.6 ? rng.Uniform(0.05, 0.2) : rng.Uniform(0.3, 1.5));
      if (last) s.dwell = 0.5;
      t += s.T + s.dwell;
      pos = s.p1;
      q = s.q1;
      segs_.push_back(s);
    }
    total_s_ = t;  // the last move ends at rest at the start pose: repeating is continuous
  }

  BodyPose At(int64_t t_ns) const override {
    double t = std::fmod(static_cast<double>(t_ns) * 1e-9, total_s_);
    if (t < 0) t += total_s_;
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    auto it = std::upper_bound(segs_.begin(), segs_.end(), t,
                               [](double x, const Segment& s) { return x < s.t0; });
    if (it != segs_.begin()) {
      const Segment& s = *(it - 1);
      const double a = MinJerk((t - s.t0) / s.T);
      p = s.p0 + a * (s.p1 - s.p0);
      q = s.q0.slerp(a, s.q1);
    }
    BodyPose out;
    out.position_mm = f_.centre_mm + f_.workspace * p;
    out.orientation = (f_.workspace * q * f_.workspace.conjugate() * f_.presentation).normalized();
    return out;
  }
  std::string Describe() const override { return desc_; }
  int64_t period_ns() const override { return std::llround(total_s_ * 1e9); }

 private:
  struct Segment {
    double t0 = 0, T = 1, dwell = 0;  // s
    Eigen::Vector3d p0, p1;           // workspace mm
    Eigen::Quaterniond q0, q1;        // workspace rotation relative to the presentation
  };
  TrajectoryFrame f_;
  std::vector<Segment> segs_;
  double total_s_ = 0;
  std::string desc_;
};

}  // namespace

TrajectoryFrame MakeTrajectoryFrame(const StereoCalibration& calib, const Eigen::Vector3d& normal,
                                    const Eigen::Vector3d& up_in) {
  TrajectoryFrame f;
  const Eigen::Matrix3d R = ToEigen(calib.R);
  const Eigen::Vector3d T = ToEigen(calib.T);
  const Eigen::Vector3d cl = Eigen::Vector3d::Zero(), dl(0, 0, 1);
  const Eigen::Vector3d cr = -R.transpose() * T, dr = R.transpose() * Eigen::Vector3d(0, 0, 1);
  // Closest approach of the two optical axes; parallel axes: a point 780 mm ahead.
  const Eigen::Vector3d w0 = cl - cr;
  const double a = dl.dot(dl), b = dl.dot(dr), c = dr.dot(dr), d = dl.dot(w0), e = dr.dot(w0);
  const double den = a * c - b * b;
  if (den > 1e-9) {
    const double sl = (b * e - c * d) / den, sr = (a * e - b * d) / den;
    if (sl > 100 && sr > 100) f.centre_mm = 0.5 * ((cl + sl * dl) + (cr + sr * dr));
  } else {
    f.centre_mm = 0.5 * (cl + cr) + Eigen::Vector3d(0, 0, 780);
  }
  const Eigen::Vector3d toward_rig =
      ((cl - f.centre_mm).normalized() + (cr - f.centre_mm).normalized()).normalized();
  Eigen::Matrix3d W;
  W.col(2) = -toward_rig;
  W.col(1) =
      (Eigen::Vector3d(0, 1, 0) - W.col(2).dot(Eigen::Vector3d(0, 1, 0)) * W.col(2)).normalized();
  W.col(0) = W.col(1).cross(W.col(2));
  f.workspace = Eigen::Quaterniond(W).normalized();
  Eigen::Vector3d n = normal.normalized(), up = up_in;
  if ((up - up.dot(n) * n).norm() < 1e-6) up = n.unitOrthogonal();
  // Body normal -> toward the rig, body up -> workspace up (-y).
  const Eigen::Matrix3d rot = FrameOf(-W.col(1), toward_rig) * FrameOf(up, n).transpose();
  f.presentation = Eigen::Quaterniond(rot).normalized();
  return f;
}

TrajectoryFrame MakeTrajectoryFrame(const StereoCalibration& calib, const Body& body) {
  if (body.markers.empty())
    return MakeTrajectoryFrame(calib, Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY());
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  for (const auto& m : body.markers) n += m.body_from_marker.linear().col(2);
  const Eigen::Matrix3d first = body.markers.front().body_from_marker.linear();
  if (n.norm() < 1e-6) n = first.col(2);
  Eigen::Vector3d up = first.col(1);
  if ((up - up.dot(n.normalized()) * n.normalized()).norm() < 1e-6) up = first.col(0);
  return MakeTrajectoryFrame(calib, n, up);
}

std::unique_ptr<Trajectory> MakeTrajectory(const std::string& spec, const TrajectoryFrame& f) {
  const auto colon = spec.find(':');
  const std::string name = spec.substr(0, colon);
  const std::string rest = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (name == "figure8") {
    Params p(spec, rest, {{"period", 8}, {"ax", 150}, {"ay", 80}, {"az", 40}, {"rot", 25}});
    p.Require(p["period"] > 0, "period must be > 0 (s)");
    p.Require(std::fabs(p["rot"]) <= 60, "rot must be within +-60 (deg)");
    return std::make_unique<Figure8Trajectory>(p, f);
  }
  if (name == "static") {
    Params p(spec, rest,
             {{"x", f.centre_mm.x()},
              {"y", f.centre_mm.y()},
              {"z", f.centre_mm.z()},
              {"a", 0},
              {"b", 0},
              {"c", 0},
              {"abs", 0}});
    BodyPose pose;
    pose.position_mm = {p["x"], p["y"], p["z"]};
    const Eigen::Quaterniond q = QuaternionFromAbc({p["a"], p["b"], p["c"]});
    pose.orientation = p["abs"] != 0 ? q : (q * f.presentation).normalized();
    return std::make_unique<StaticTrajectory>(pose, p.Describe("static"));
  }
  if (name == "csv") {
    if (rest.empty()) throw TrajectoryError("trajectory '" + spec + "': expected csv:PATH");
    return std::make_unique<CsvTrajectory>(rest);
  }
  if (name == "hand") {
    Params p(spec, rest,
             {{"random-seed", 1}, {"vmin", 100}, {"vmax", 500}, {"wmax", 90}, {"length", 600}},
             {{"seed", "random-seed"}});  // "seed" alone names the seed project's baseline
    p.Require(p["vmin"] > 0 && p["vmax"] >= p["vmin"], "need 0 < vmin <= vmax (mm/s)");
    p.Require(p["wmax"] > 0, "wmax must be > 0 (deg/s)");
    p.Require(p["length"] > 0 && p["length"] <= 86400, "length must be in (0, 86400] (s)");
    p.Require(p["random-seed"] >= 0 && p["random-seed"] == std::floor(p["random-seed"]),
              "random-seed must be a non-negative integer");
    return std::make_unique<HandTrajectory>(p, f);
  }
  throw TrajectoryError("unknown trajectory '" + spec +
                        "' (expected figure8[:period=S,...], static[:x=..,...], csv:PATH or "
                        "hand[:random-seed=N,...])");
}

}  // namespace sg
