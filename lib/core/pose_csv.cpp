#include "core/pose_csv.h"

#include "core/kuka_rotation.h"
#include "core/pose_eigen.h"

namespace sg {
namespace {

double ParseDouble(const std::string& s, const std::string& where) {
  double v;
  if (!ParseFinite(s, &v)) throw PoseCsvError(where + ": not a finite number: '" + s + "'");
  return v;
}

std::vector<std::string> WithExtra(const std::vector<std::string>& extra) {
  std::vector<std::string> columns = PoseCsvColumns();
  columns.insert(columns.end(), extra.begin(), extra.end());
  return columns;
}

}  // namespace

const std::vector<std::string>& PoseCsvColumns() {
  static const std::vector<std::string> cols = {"t_ns", "valid", "x",  "y",  "z",  "a",
                                                "b",    "c",     "qw", "qx", "qy", "qz"};
  return cols;
}

PoseCsvWriter::PoseCsvWriter(const std::string& path, std::vector<std::string> extra_columns) try
    : file_(path, WithExtra(extra_columns)), n_extra_(extra_columns.size()) {
} catch (const CsvError& e) {
  throw PoseCsvError(e.what(), e.category(), e.os_error());
}

bool PoseCsvWriter::Write(const PoseRow& row, const std::vector<std::string>& extra) {
  const Quat& q = row.orientation;
  KukaAbc abc = AbcFromQuaternion(ToEigen(q));
  // 6 decimals = nm for mm and 1e-6 deg; 9 for quaternion components.
  std::string line = std::to_string(row.t_ns) + (row.valid ? ",1" : ",0");
  for (double v :
       {row.position_mm.x, row.position_mm.y, row.position_mm.z, abc.a_deg, abc.b_deg, abc.c_deg})
    AppendFixed(&line, v, 6);
  for (double v : {q.w, q.x, q.y, q.z}) AppendFixed(&line, v, 9);
  for (size_t i = 0; i < n_extra_; ++i) line += "," + (i < extra.size() ? extra[i] : std::string());
  return file_.WriteLine(line, flush_every_row_);
}

bool PoseCsvWriter::Flush() { return file_.Flush(); }

std::vector<PoseRow> ReadPoseCsv(const std::string& path) {
  std::vector<PoseRow> rows;
  try {
    CsvReader in(path, PoseCsvColumns());
    const std::vector<std::string>& header = in.header();
    std::vector<std::string> cells;
    while (in.Next(&cells)) {
      const std::string where = in.where();
      auto cell = [&](const char* name) -> const std::string& { return cells[in.Column(name)]; };
      PoseRow r;
      if (!ParseUint64(cell("t_ns"), &r.t_ns))
        throw PoseCsvError(where + ": bad t_ns '" + cell("t_ns") + "'");
      r.valid = cell("valid") == "1";
      r.position_mm = {ParseDouble(cell("x"), where), ParseDouble(cell("y"), where),
                       ParseDouble(cell("z"), where)};
      r.orientation = {ParseDouble(cell("qw"), where), ParseDouble(cell("qx"), where),
                       ParseDouble(cell("qy"), where), ParseDouble(cell("qz"), where)};
      for (size_t i = 0; i < header.size(); ++i) {
        bool required = false;
        for (const auto& c : PoseCsvColumns()) required |= (c == header[i]);
        if (!required) r.extra[header[i]] = cells[i];
      }
      rows.push_back(std::move(r));
    }
  } catch (const CsvError& e) {
    throw PoseCsvError(e.what(), e.category(), e.os_error());
  }
  return rows;
}

}  // namespace sg
