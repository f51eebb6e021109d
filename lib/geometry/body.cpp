#include "geometry/body.h"

#include <fstream>
#include <opencv2/aruco.hpp>
#include <opencv2/core.hpp>
#include <set>
#include <utility>

#include "core/kuka_rotation.h"
#include "geometry/yaml_io.h"

namespace sg {

std::array<Eigen::Vector3d, 4> MarkerCorners(double s) {
  const double h = s / 2;
  return {Eigen::Vector3d(-h, h, 0), Eigen::Vector3d(h, h, 0), Eigen::Vector3d(h, -h, 0),
          Eigen::Vector3d(-h, -h, 0)};
}

std::array<Eigen::Vector3d, 4> BodyMarker::CornersInBody() const {
  auto c = MarkerCorners(size_mm);
  for (auto& p : c) p = body_from_marker * p;
  return c;
}

const BodyMarker* Body::Find(int id) const {
  for (const auto& m : markers)
    if (m.id == id) return &m;
  return nullptr;
}

Body SingleMarkerBody(int id, double size_mm, const std::string& dictionary) {
  if (!(size_mm > 0)) throw BodyError("marker size must be positive (mm)");
  Body b;
  b.dictionary = dictionary;
  BodyMarker m;
  m.id = id;
  m.size_mm = size_mm;
  b.markers.push_back(m);
  return b;
}

int ArucoDictionaryId(const std::string& name) {
  static const std::pair<const char*, int> kNames[] = {
      {"DICT_4X4_50", cv::aruco::DICT_4X4_50},
      {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
      {"DICT_4X4_250", cv::aruco::DICT_4X4_250},
      {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000},
      {"DICT_5X5_50", cv::aruco::DICT_5X5_50},
      {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
      {"DICT_5X5_250", cv::aruco::DICT_5X5_250},
      {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000},
      {"DICT_6X6_50", cv::aruco::DICT_6X6_50},
      {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
      {"DICT_6X6_250", cv::aruco::DICT_6X6_250},
      {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000},
      {"DICT_7X7_50", cv::aruco::DICT_7X7_50},
      {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
      {"DICT_7X7_250", cv::aruco::DICT_7X7_250},
      {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000},
      {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL},
      {"DICT_APRILTAG_16h5", cv::aruco::DICT_APRILTAG_16h5},
      {"DICT_APRILTAG_25h9", cv::aruco::DICT_APRILTAG_25h9},
      {"DICT_APRILTAG_36h10", cv::aruco::DICT_APRILTAG_36h10},
      {"DICT_APRILTAG_36h11", cv::aruco::DICT_APRILTAG_36h11},
  };
  for (const auto& [n, id] : kNames)
    if (name == n) return id;
  throw BodyError("unknown ArUco dictionary '" + name + "' (expected e.g. DICT_4X4_50)");
}

namespace {

[[noreturn]] void FailBody(const std::string& source, const std::string& what,
                           ErrorCategory category = ErrorCategory::kConfiguration,
                           int os_error = 0) {
  throw BodyError(source + ": " + what, category, os_error);
}

// A body is hand-held: offsets beyond 10 m, angles beyond two turns or markers larger than 10 m
// are typing errors, and far larger ones overflow on the way to radians or corners (a fuzz_yaml
// finding: abc 1e308 made a NaN rotation).
constexpr double kMaxBodyMm = 10000, kMaxAngleDeg = 720;

Eigen::Vector3d ReadTriple(const cv::FileNode& n, const char* key, double limit,
                           const std::string& where) {
  cv::FileNode v = n[key];
  if (v.empty()) return Eigen::Vector3d::Zero();
  if (!v.isSeq() || v.size() != 3) throw BodyError(where + ": '" + key + "' must be [a, b, c]");
  Eigen::Vector3d out;
  for (int i = 0; i < 3; ++i) {
    if (!v[i].isReal() && !v[i].isInt()) throw BodyError(where + ": '" + key + "' not numeric");
    out[i] = static_cast<double>(v[i]);
    if (!(std::fabs(out[i]) <= limit))
      throw BodyError(where + ": '" + key + "' must be finite and within +-" +
                      std::to_string(int(limit)) + (key[0] == 'a' ? " deg" : " mm"));
  }
  return out;
}

Body BodyFrom(const cv::FileStorage& fs, const std::string& path) {
  Body b;
  if (!fs["dictionary"].empty()) {
    if (!fs["dictionary"].isString()) throw BodyError(path + ": 'dictionary' must be a name");
    b.dictionary = static_cast<std::string>(fs["dictionary"]);
  }
  try {
    ArucoDictionaryId(b.dictionary);  // validate early
  } catch (const BodyError& e) {
    throw BodyError(path + ": " + e.what());  // name the file (a fuzz_yaml finding)
  }
  cv::FileNode list = fs["markers"];
  if (list.empty() || !list.isSeq() || list.size() == 0)
    throw BodyError(path + ": 'markers' must be a non-empty list");
  std::set<int> ids;
  for (size_t i = 0; i < list.size(); ++i) {
    cv::FileNode n = list[static_cast<int>(i)];
    const std::string where = path + ": markers[" + std::to_string(i) + "]";
    if (!n.isMap()) throw BodyError(where + ": must be a map {id, size, xyz, abc}");
    if (n["id"].empty() || !n["id"].isInt()) throw BodyError(where + ": missing integer 'id'");
    if (n["size"].empty() || !(n["size"].isReal() || n["size"].isInt()))
      throw BodyError(where + ": missing 'size' (mm)");
    BodyMarker m;
    m.id = static_cast<int>(n["id"]);
    m.size_mm = static_cast<double>(n["size"]);
    if (!(m.size_mm > 0) || !(m.size_mm <= kMaxBodyMm))
      throw BodyError(where + ": 'size' must be positive and at most 10000 (mm)");
    if (!ids.insert(m.id).second)
      throw BodyError(where + ": duplicate marker id " + std::to_string(m.id));
    const Eigen::Vector3d xyz = ReadTriple(n, "xyz", kMaxBodyMm, where),
                          abc = ReadTriple(n, "abc", kMaxAngleDeg, where);
    m.body_from_marker.linear() = RotationFromAbc({abc[0], abc[1], abc[2]});
    m.body_from_marker.translation() = xyz;
    b.markers.push_back(m);
  }
  return b;
}

}  // namespace

Body LoadBody(const std::string& path) {
  return ReadYaml(OpenYamlFile(path, "body", FailBody), path, FailBody, BodyFrom);
}

Body ParseBody(const std::string& yaml, const std::string& name) {
  return ReadYaml(OpenYamlText(yaml, name, "body", FailBody), name, FailBody, BodyFrom);
}

}  // namespace sg
