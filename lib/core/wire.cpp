#include "core/wire.h"

#include <cmath>
#include <cstring>

namespace sg {
namespace {

constexpr size_t kHeaderSize = 12;
constexpr uint32_t kMaxMarkers = 1024;  // per view; far above any real scene

class Writer {
 public:
  explicit Writer(const char magic[4], uint16_t version = kWireVersion) {
    buf_.insert(buf_.end(), magic, magic + 4);
    U16(version);
    U16(0);
    U32(0);  // body length, patched in Finish()
  }
  void U8(uint8_t v) { buf_.push_back(v); }
  void U16(uint16_t v) { Raw(v, 2); }
  void U32(uint32_t v) { Raw(v, 4); }
  void I32(int32_t v) { Raw(static_cast<uint32_t>(v), 4); }
  void U64(uint64_t v) { Raw(v, 8); }
  void F32(float v) {
    uint32_t u;
    std::memcpy(&u, &v, 4);
    U32(u);
  }
  void F64(double v) {
    uint64_t u;
    std::memcpy(&u, &v, 8);
    U64(u);
  }
  void V3(const Vec3& v) {
    F64(v.x);
    F64(v.y);
    F64(v.z);
  }
  void Q(const Quat& q) {
    F64(q.w);
    F64(q.x);
    F64(q.y);
    F64(q.z);
  }
  std::vector<uint8_t> Finish() {
    const uint32_t body = static_cast<uint32_t>(buf_.size() - kHeaderSize);
    for (int i = 0; i < 4; ++i) buf_[8 + i] = static_cast<uint8_t>(body >> (8 * i));
    return std::move(buf_);
  }

 private:
  void Raw(uint64_t v, int n) {
    for (int i = 0; i < n; ++i) buf_.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  std::vector<uint8_t> buf_;
};

class Reader {
 public:
  Reader(const uint8_t* d, size_t n, std::string* err) : d_(d), n_(n), err_(err) {}

  // Accepts versions 1..max_version; version() tells which.
  bool Header(const char magic[4], const char* what, uint16_t max_version = kWireVersion) {
    if (!d_ || n_ < kHeaderSize) return Fail(std::string(what) + ": buffer shorter than header");
    if (std::memcmp(d_, magic, 4) != 0) return Fail(std::string(what) + ": wrong magic");
    pos_ = 4;
    uint16_t version = U16(), reserved = U16();
    (void)reserved;
    uint32_t body = U32();
    if (version < 1 || version > max_version)
      return Fail(std::string(what) + ": unsupported version " + std::to_string(version));
    version_ = version;
    if (body != n_ - kHeaderSize)
      return Fail(std::string(what) + ": body length " + std::to_string(body) +
                  " does not match buffer size " + std::to_string(n_));
    return true;
  }
  uint16_t version() const { return version_; }
  uint8_t U8() { return static_cast<uint8_t>(Raw(1)); }
  uint16_t U16() { return static_cast<uint16_t>(Raw(2)); }
  uint32_t U32() { return static_cast<uint32_t>(Raw(4)); }
  int32_t I32() { return static_cast<int32_t>(U32()); }
  uint64_t U64() { return Raw(8); }
  float F32() {
    uint32_t u = U32();
    float v;
    std::memcpy(&v, &u, 4);
    if (!std::isfinite(v)) nonfinite_ = true;
    return v;
  }
  double F64() {
    uint64_t u = U64();
    double v;
    std::memcpy(&v, &u, 8);
    if (!std::isfinite(v)) nonfinite_ = true;
    return v;
  }
  Vec3 V3() {
    Vec3 v;
    v.x = F64();
    v.y = F64();
    v.z = F64();
    return v;
  }
  Quat Q() {
    Quat q;
    q.w = F64();
    q.x = F64();
    q.y = F64();
    q.z = F64();
    return q;
  }
  // Checks that the whole body was read, nothing overran and every number is finite.
  bool Done(const char* what) {
    if (overrun_) return Fail(std::string(what) + ": truncated body");
    if (pos_ != n_) return Fail(std::string(what) + ": trailing bytes");
    if (nonfinite_) return Fail(std::string(what) + ": non-finite number");
    return true;
  }
  bool Fail(const std::string& msg) {
    if (err_) *err_ = msg;
    return false;
  }
  bool overrun() const { return overrun_; }

 private:
  uint64_t Raw(int n) {
    if (pos_ + n > n_) {
      overrun_ = true;
      pos_ = n_;
      return 0;
    }
    uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= static_cast<uint64_t>(d_[pos_ + i]) << (8 * i);
    pos_ += n;
    return v;
  }
  const uint8_t* d_;
  size_t n_;
  size_t pos_ = 0;
  uint16_t version_ = 0;
  std::string* err_;
  bool overrun_ = false;
  bool nonfinite_ = false;
};

void WriteView(Writer& w, const ViewObservation& v) {
  w.U64(v.pts_ns);
  w.U8(v.present ? 1 : 0);
  w.U32(static_cast<uint32_t>(v.markers.size()));
  for (const auto& m : v.markers) {
    w.I32(m.id);
    for (const auto& c : m.corners) {
      w.F64(c.x);
      w.F64(c.y);
    }
    w.F32(m.sharpness);
  }
}

bool ReadView(Reader& r, ViewObservation* v) {
  v->pts_ns = r.U64();
  v->present = r.U8() != 0;
  uint32_t n = r.U32();
  if (r.overrun() || n > kMaxMarkers) return r.Fail("x-aruco-stereo: bad marker count");
  v->markers.resize(n);
  for (auto& m : v->markers) {
    m.id = r.I32();
    for (auto& c : m.corners) {
      c.x = r.F64();
      c.y = r.F64();
    }
    m.sharpness = r.F32();
    if (r.overrun()) return r.Fail("x-aruco-stereo: truncated body");
  }
  return true;
}

void WriteCov(Writer& w, const std::array<double, 36>& c) {
  for (double v : c) w.F64(v);
}
void ReadCov(Reader& r, std::array<double, 36>* c) {
  for (double& v : *c) v = r.F64();
}

}  // namespace

std::vector<uint8_t> Encode(const StereoObservation& v) {
  Writer w("SGAS");
  w.U64(v.pts_ns);
  w.U64(v.sequence);
  w.U32(v.width);
  w.U32(v.height);
  WriteView(w, v.left);
  WriteView(w, v.right);
  return w.Finish();
}

bool Decode(const uint8_t* data, size_t size, StereoObservation* out, std::string* error) {
  Reader r(data, size, error);
  const char* what = "x-aruco-stereo";
  if (!r.Header("SGAS", what)) return false;
  StereoObservation v;
  v.pts_ns = r.U64();
  v.sequence = r.U64();
  v.width = r.U32();
  v.height = r.U32();
  if (!ReadView(r, &v.left) || !ReadView(r, &v.right)) return false;
  if (!r.Done(what)) return false;
  *out = std::move(v);
  return true;
}

std::vector<uint8_t> Encode(const MarkerPose& v) {
  Writer w("SGMP");
  w.U64(v.pts_ns);
  w.U64(v.sequence);
  w.U8(v.valid ? 1 : 0);
  w.U32(v.flags);
  w.V3(v.position_mm);
  w.Q(v.orientation);
  WriteCov(w, v.covariance);
  w.F64(v.residual_mm);
  w.F64(v.reproj_px);
  w.U32(static_cast<uint32_t>(v.ids.size()));
  for (int32_t id : v.ids) w.I32(id);
  return w.Finish();
}

bool Decode(const uint8_t* data, size_t size, MarkerPose* out, std::string* error) {
  Reader r(data, size, error);
  const char* what = "x-marker-pose";
  if (!r.Header("SGMP", what)) return false;
  MarkerPose v;
  v.pts_ns = r.U64();
  v.sequence = r.U64();
  v.valid = r.U8() != 0;
  v.flags = r.U32();
  v.position_mm = r.V3();
  v.orientation = r.Q();
  ReadCov(r, &v.covariance);
  v.residual_mm = r.F64();
  v.reproj_px = r.F64();
  uint32_t n = r.U32();
  if (r.overrun() || n > kMaxMarkers) return r.Fail("x-marker-pose: bad id count");
  v.ids.resize(n);
  for (auto& id : v.ids) id = r.I32();
  if (!r.Done(what)) return false;
  *out = std::move(v);
  return true;
}

std::vector<uint8_t> Encode(const PoseState& v) {
  Writer w("SGPS", kPoseStateWireVersion);
  w.U64(v.t_ns);
  w.U64(v.measurement_ns);
  w.U64(v.sequence);
  w.U32(static_cast<uint32_t>(v.status));
  w.U32(v.flags);
  w.V3(v.position_mm);
  w.Q(v.orientation);
  w.V3(v.velocity_mm_s);
  w.V3(v.angular_velocity_deg_s);
  WriteCov(w, v.covariance);
  w.V3(v.acceleration_mm_s2);
  w.V3(v.angular_acceleration_deg_s2);
  return w.Finish();
}

bool Decode(const uint8_t* data, size_t size, PoseState* out, std::string* error) {
  Reader r(data, size, error);
  const char* what = "x-pose-state";
  if (!r.Header("SGPS", what, kPoseStateWireVersion)) return false;
  PoseState v;
  v.t_ns = r.U64();
  v.measurement_ns = r.U64();
  v.sequence = r.U64();
  uint32_t status = r.U32();
  if (status > static_cast<uint32_t>(PoseStatus::kStale))
    return r.Fail("x-pose-state: unknown status " + std::to_string(status));
  v.status = static_cast<PoseStatus>(status);
  v.flags = r.U32();
  v.position_mm = r.V3();
  v.orientation = r.Q();
  v.velocity_mm_s = r.V3();
  v.angular_velocity_deg_s = r.V3();
  ReadCov(r, &v.covariance);
  if (r.version() >= 2) {
    v.acceleration_mm_s2 = r.V3();
    v.angular_acceleration_deg_s2 = r.V3();
  }
  if (!r.Done(what)) return false;
  *out = std::move(v);
  return true;
}

const char* MarkerPoseFlagName(int bit) {
  static const char* const kNames[kMarkerPoseFlagCount] = {
      "no marker",  "too few points", "residual",      "reprojection",
      "degenerate", "one view",       "views disagree"};
  return bit >= 0 && bit < kMarkerPoseFlagCount ? kNames[bit] : "unknown";
}

const char* PoseStatusName(PoseStatus s) {
  switch (s) {
    case PoseStatus::kInvalid:
      return "invalid";
    case PoseStatus::kFresh:
      return "fresh";
    case PoseStatus::kPredicted:
      return "predicted";
    case PoseStatus::kStale:
      return "stale";
  }
  return "unknown";
}

}  // namespace sg
