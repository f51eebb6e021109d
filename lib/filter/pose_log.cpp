#include "filter/pose_log.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace sg {
namespace {

std::string Num(double v) {
  char buf[64];
  auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, 6);
  return std::string(buf, res.ptr);
}

// 1-sigma of the position (mm, RMS over axes) and rotation (deg) blocks of a 6x6 covariance.
std::string Sigma(const std::array<double, 36>& c, int first) {
  const double tr = c[first * 7] + c[(first + 1) * 7] + c[(first + 2) * 7];
  return tr > 0 ? Num(std::sqrt(tr / 3.0)) : std::string();
}

}  // namespace

std::string FormatCovariance(const std::array<double, 36>& c) {
  bool any = false;
  for (double v : c) any = any || v != 0;
  if (!any) return std::string();
  std::string out;
  char buf[32];
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) {
      const int n = std::snprintf(buf, sizeof buf, "%s%.6g", out.empty() ? "" : " ", c[i * 6 + j]);
      out.append(buf, n > 0 ? size_t(n) : 0);
    }
  return out;
}

bool ParseCovariance(const std::string& text, std::array<double, 36>* c) {
  std::array<double, 36> m{};
  const char* p = text.c_str();
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) {
      char* end = nullptr;
      const double v = std::strtod(p, &end);
      if (end == p || !std::isfinite(v)) return false;
      m[i * 6 + j] = m[j * 6 + i] = v;
      p = end;
    }
  while (*p == ' ') ++p;
  if (*p) return false;
  *c = m;
  return true;
}

const std::vector<std::string>& PoseLog::ExtraColumns() {
  static const std::vector<std::string> cols = {
      "kind",        "sequence",  "status", "flags",        "measurement_ns",
      "residual_mm", "reproj_px", "vx",     "vy",           "vz",
      "wx",          "wy",        "wz",     "sigma_pos_mm", "sigma_rot_deg",
      "covariance"};
  return cols;
}

PoseLog::PoseLog(const std::string& path) : writer_(path, ExtraColumns()) {}

bool PoseLog::Write(const MarkerPose& m) {
  PoseRow row;
  row.t_ns = m.pts_ns;
  row.valid = m.valid;
  row.position_mm = m.position_mm;
  row.orientation = m.orientation;
  const std::vector<std::string> extra = {"pose",
                                          std::to_string(m.sequence),
                                          m.valid ? "valid" : "invalid",
                                          std::to_string(m.flags),
                                          std::to_string(m.pts_ns),
                                          Num(m.residual_mm),
                                          Num(m.reproj_px),
                                          "",
                                          "",
                                          "",
                                          "",
                                          "",
                                          "",
                                          Sigma(m.covariance, 0),
                                          Sigma(m.covariance, 3),
                                          FormatCovariance(m.covariance)};
  std::lock_guard<std::mutex> lock(mu_);
  return writer_.Write(row, extra);
}

bool PoseLog::Write(const PoseState& s, const char* kind) {
  PoseRow row;
  row.t_ns = s.t_ns;
  row.valid = s.usable();
  row.position_mm = s.position_mm;
  row.orientation = s.orientation;
  const std::vector<std::string> extra = {kind,
                                          std::to_string(s.sequence),
                                          PoseStatusName(s.status),
                                          std::to_string(s.flags),
                                          std::to_string(s.measurement_ns),
                                          "",
                                          "",
                                          Num(s.velocity_mm_s.x),
                                          Num(s.velocity_mm_s.y),
                                          Num(s.velocity_mm_s.z),
                                          Num(s.angular_velocity_deg_s.x),
                                          Num(s.angular_velocity_deg_s.y),
                                          Num(s.angular_velocity_deg_s.z),
                                          Sigma(s.covariance, 0),
                                          Sigma(s.covariance, 3),
                                          FormatCovariance(s.covariance)};
  std::lock_guard<std::mutex> lock(mu_);
  return writer_.Write(row, extra);
}

bool PoseLog::Flush() {
  std::lock_guard<std::mutex> lock(mu_);
  return writer_.Flush();
}

std::string PoseLog::error() const {
  std::lock_guard<std::mutex> lock(mu_);
  return writer_.error();
}

}  // namespace sg
