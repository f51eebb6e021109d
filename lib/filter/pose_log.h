// What posesink writes: the pose CSV of DESIGN.md (lib/core/pose_csv.h) with extra columns, for
// measured poses (x-marker-pose), filter states (x-pose-state) and "pose-at" answers. Thread-safe:
// the streaming thread and posesink's query thread write rows into the same file.
#pragma once

#include <array>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/pose_csv.h"
#include "core/wire.h"

namespace sg {

// The "covariance" column: the 21 values of the 6x6 covariance's upper triangle, row by row
// ([x y z] mm^2, [rx ry rz] deg^2, as wire.h), space-separated, %.6g; "" when it is all zero.
// With it a log replays through the filter as it ran (bench/loop/loop_replay).
std::string FormatCovariance(const std::array<double, 36>& c);
// The inverse; false (and *c untouched) unless the text holds exactly 21 finite numbers.
bool ParseCovariance(const std::string& text, std::array<double, 36>* c);

class PoseLog {
 public:
  // Throws PoseCsvError if the file cannot be created.
  explicit PoseLog(const std::string& path);
  // Each returns false on a write error (see error()); every row is flushed to the OS.
  bool Write(const MarkerPose& m);
  bool Write(const PoseState& s, const char* kind);  // kind: "state" or "query"
  bool Flush();
  std::string error() const;

  // Extra columns after the required ones, in order.
  static const std::vector<std::string>& ExtraColumns();

 private:
  mutable std::mutex mu_;
  PoseCsvWriter writer_;
};

}  // namespace sg
