// Pose CSV (DESIGN.md): a header line, then one row per pose with at least
//   t_ns,valid,x,y,z,a,b,c,qw,qx,qy,qz
// (t_ns = PTS in ns; x..z mm; a..c KUKA degrees). Writers may append extra columns; the reader
// finds the required ones by name and keeps the extras as text.
#pragma once

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/csv.h"
#include "core/error.h"
#include "core/wire.h"

namespace sg {

struct PoseRow {
  uint64_t t_ns = 0;
  bool valid = false;
  Vec3 position_mm;
  Quat orientation;
  std::map<std::string, std::string> extra;  // further columns, by header name
};

class PoseCsvError : public Error {
 public:
  explicit PoseCsvError(const std::string& what, ErrorCategory category = ErrorCategory::kData,
                        int os_error = 0)
      : Error(category, what, os_error) {}
};

// Writes rows with fixed, locale-independent formatting so that identical poses give identical
// bytes (replay determinism). Flushes after each row unless told otherwise.
class PoseCsvWriter {
 public:
  // Throws PoseCsvError if the file cannot be created.
  PoseCsvWriter(const std::string& path, std::vector<std::string> extra_columns = {});

  // `extra` values in the order of extra_columns (missing ones are left empty).
  // Returns false (and keeps the error) on a write error such as a full disk.
  bool Write(const PoseRow& row, const std::vector<std::string>& extra = {});
  bool Flush();
  const std::string& error() const { return file_.error(); }
  void set_flush_every_row(bool on) { flush_every_row_ = on; }

 private:
  CsvFile file_;
  size_t n_extra_;
  bool flush_every_row_ = true;
};

// Reads a whole pose CSV; throws PoseCsvError naming the file and line on malformed input.
std::vector<PoseRow> ReadPoseCsv(const std::string& path);

// The fixed header of the required columns.
const std::vector<std::string>& PoseCsvColumns();

}  // namespace sg
