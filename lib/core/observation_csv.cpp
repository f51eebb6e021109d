#include "core/observation_csv.h"

#include <charconv>
#include <cmath>

namespace sg {
namespace {

// The view's rows: one per marker, or one with an empty id when it has none.
void AppendView(std::string* out, const StereoObservation& pair, const ViewObservation& v,
                const char* name) {
  const std::string tail = "," + std::to_string(pair.sequence) + "," + std::to_string(v.pts_ns) +
                           "," + std::to_string(pair.width) + "," + std::to_string(pair.height);
  const std::string head =
      std::to_string(pair.pts_ns) + "," + name + (v.present ? ",1" : ",0") + ",";
  if (v.markers.empty()) *out += head + ",,,,,,,,," + tail + "\n";
  for (const auto& m : v.markers) {
    std::string line = head + std::to_string(m.id);
    for (const auto& c : m.corners) {
      AppendFixed(&line, c.x, 6);
      AppendFixed(&line, c.y, 6);
    }
    // The shortest text that reads back as the same float.
    char buf[32];
    auto res = std::to_chars(buf, buf + sizeof buf, m.sharpness);
    line += ',';
    line.append(buf, res.ptr);
    *out += line + tail + "\n";
  }
}

// What one row says, before it is put into its pair.
struct Row {
  uint64_t t_ns = 0, sequence = 0, view_t_ns = 0, width = 0, height = 0;
  int view = 0;  // 0 left, 1 right
  bool present = false;
  bool has_marker = false;
  MarkerObservation marker;
};

const char* const kCornerColumns[8] = {"x0", "y0", "x1", "y1", "x2", "y2", "x3", "y3"};

Row ParseRow(const CsvReader& in, const std::vector<std::string>& cells) {
  const std::string where = in.where();
  auto cell = [&](const char* name) -> const std::string& { return cells[in.Column(name)]; };
  auto fail = [&](const std::string& what) { throw ObservationCsvError(where + ": " + what); };
  auto uint = [&](const char* name) {
    uint64_t v = 0;
    if (!ParseUint64(cell(name), &v)) fail(std::string("bad ") + name + " '" + cell(name) + "'");
    return v;
  };
  Row r;
  r.t_ns = uint("t_ns");
  r.sequence = uint("sequence");
  r.view_t_ns = uint("view_t_ns");
  r.width = uint("width");
  r.height = uint("height");
  if (r.width > UINT32_MAX || r.height > UINT32_MAX) fail("image size out of range");
  const std::string& view = cell("view");
  if (view != "left" && view != "right") fail("view is '" + view + "', expected left or right");
  r.view = view == "right" ? 1 : 0;
  const std::string& present = cell("present");
  if (present != "0" && present != "1") fail("present is '" + present + "', expected 0 or 1");
  r.present = present == "1";
  const std::string& id = cell("id");
  if (id.empty()) {
    for (const char* c : kCornerColumns)
      if (!cell(c).empty()) fail(std::string(c) + " without a marker id");
    if (!cell("sharpness").empty()) fail("sharpness without a marker id");
    return r;
  }
  if (!r.present) fail("marker " + id + " in an absent view");
  r.has_marker = true;
  const char* end = id.data() + id.size();
  auto res = std::from_chars(id.data(), end, r.marker.id);
  if (res.ec != std::errc() || res.ptr != end) fail("bad id '" + id + "'");
  double xy[8];
  for (int i = 0; i < 8; ++i)
    if (!ParseFinite(cell(kCornerColumns[i]), &xy[i]))
      fail(std::string("bad ") + kCornerColumns[i] + " '" + cell(kCornerColumns[i]) + "'");
  for (int k = 0; k < 4; ++k) r.marker.corners[k] = {xy[2 * k], xy[2 * k + 1]};
  double sharpness = 0;
  if (!ParseFinite(cell("sharpness"), &sharpness) || std::fabs(sharpness) > 3.4e38)
    fail("bad sharpness '" + cell("sharpness") + "'");
  r.marker.sharpness = static_cast<float>(sharpness);
  return r;
}

// Builds pairs from rows, checking that each pair has both views, left first, and that the rows
// of one view agree.
class PairBuilder {
 public:
  void Add(const Row& r, const std::string& where) {
    const bool same_pair =
        open_ && r.t_ns == cur_.pts_ns && r.sequence == cur_.sequence && r.view >= last_view_;
    if (!same_pair) {
      Close(where);
      cur_ = StereoObservation();
      cur_.pts_ns = r.t_ns;
      cur_.sequence = r.sequence;
      cur_.width = static_cast<uint32_t>(r.width);
      cur_.height = static_cast<uint32_t>(r.height);
      seen_[0] = seen_[1] = empty_[0] = empty_[1] = false;
      open_ = true;
    } else if (r.width != cur_.width || r.height != cur_.height) {
      Fail(where, "image size differs within the pair");
    }
    ViewObservation& v = r.view ? cur_.right : cur_.left;
    if (!seen_[r.view]) {
      v.present = r.present;
      v.pts_ns = r.view_t_ns;
      seen_[r.view] = true;
    } else if (v.present != r.present || v.pts_ns != r.view_t_ns) {
      Fail(where, "present or view_t_ns differs within the view");
    }
    if (empty_[r.view] || (!r.has_marker && !v.markers.empty()))
      Fail(where, "a view's row without a marker id must be its only row");
    if (r.has_marker)
      v.markers.push_back(r.marker);
    else
      empty_[r.view] = true;
    last_view_ = r.view;
  }

  // Ends the open pair; WHERE is the line after it.
  void Close(const std::string& where) {
    if (!open_) return;
    if (!seen_[0] || !seen_[1])
      Fail(where, "the pair with t_ns " + std::to_string(cur_.pts_ns) + " lacks its " +
                      (seen_[0] ? "right" : "left") + " view");
    pairs_.push_back(std::move(cur_));
    open_ = false;
    last_view_ = 0;
  }

  std::vector<StereoObservation> Take() { return std::move(pairs_); }

 private:
  [[noreturn]] static void Fail(const std::string& where, const std::string& what) {
    throw ObservationCsvError(where + ": " + what);
  }
  std::vector<StereoObservation> pairs_;
  StereoObservation cur_;
  bool open_ = false;
  int last_view_ = 0;
  bool seen_[2] = {false, false};
  bool empty_[2] = {false, false};
};

}  // namespace

const std::vector<std::string>& ObservationCsvColumns() {
  static const std::vector<std::string> cols = {
      "t_ns", "view", "present", "id",        "x0",       "y0",        "x1",    "y1",    "x2",
      "y2",   "x3",   "y3",      "sharpness", "sequence", "view_t_ns", "width", "height"};
  return cols;
}

ObservationCsvWriter::ObservationCsvWriter(const std::string& path) try
    : file_(path, ObservationCsvColumns()) {
} catch (const CsvError& e) {
  throw ObservationCsvError(e.what(), e.category(), e.os_error());
}

bool ObservationCsvWriter::Write(const StereoObservation& pair) {
  std::string text;
  AppendView(&text, pair, pair.left, "left");
  AppendView(&text, pair, pair.right, "right");
  text.pop_back();  // WriteLine adds the last newline
  return file_.WriteLine(text, true);
}

bool ObservationCsvWriter::Flush() { return file_.Flush(); }

std::vector<StereoObservation> ReadObservationCsv(const std::string& path) {
  try {
    CsvReader in(path, ObservationCsvColumns());
    PairBuilder pairs;
    std::vector<std::string> cells;
    while (in.Next(&cells)) pairs.Add(ParseRow(in, cells), in.where());
    pairs.Close(path + ": at the end");
    return pairs.Take();
  } catch (const CsvError& e) {
    throw ObservationCsvError(e.what(), e.category(), e.os_error());
  }
}

}  // namespace sg
