#include "core/csv.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <locale>
#include <sstream>

namespace sg {

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream is(line);
  while (std::getline(is, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

void AppendFixed(std::string* line, double v, int decimals) {
  char buf[64];
  auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
  *line += ',';
  line->append(buf, res.ptr);
}

bool ParseFinite(const std::string& s, double* v) {
  // strtod is locale-dependent; the classic locale reads what AppendFixed writes everywhere.
  std::istringstream is(s);
  is.imbue(std::locale::classic());
  double x;
  if (!(is >> x) || !std::isfinite(x)) return false;
  is >> std::ws;
  if (!is.eof()) return false;
  *v = x;
  return true;
}

bool ParseUint64(const std::string& s, uint64_t* v) {
  uint64_t x = 0;
  const char* end = s.data() + s.size();
  auto res = std::from_chars(s.data(), end, x);
  if (s.empty() || res.ec != std::errc() || res.ptr != end) return false;
  *v = x;
  return true;
}

CsvFile::CsvFile(const std::string& path, const std::vector<std::string>& columns) : path_(path) {
  f_ = std::fopen(path.c_str(), "w");
  if (!f_) {
    const int os_error = errno;
    throw CsvError(path + ": cannot create: " + std::strerror(os_error), ErrorCategory::kResource,
                   os_error);
  }
  std::string header;
  for (const auto& c : columns) header += (header.empty() ? "" : ",") + c;
  WriteLine(header, true);
}

CsvFile::~CsvFile() {
  if (f_) std::fclose(f_);
}

bool CsvFile::Failed() {
  error_ = path_ + ": write failed: " + std::strerror(errno);
  return false;
}

bool CsvFile::WriteLine(const std::string& line, bool flush) {
  if (!f_) return false;
  if (std::fwrite(line.data(), 1, line.size(), f_) != line.size() || std::fputc('\n', f_) == EOF)
    return Failed();
  return flush ? Flush() : true;
}

bool CsvFile::Flush() {
  if (!f_) return false;
  return std::fflush(f_) == 0 || Failed();
}

CsvReader::CsvReader(const std::string& path, const std::vector<std::string>& required)
    : in_(path), path_(path) {
  if (!in_) {
    const int os_error = errno;
    throw CsvError(path + ": cannot open", ErrorCategory::kResource, os_error);
  }
  std::string line;
  if (!std::getline(in_, line)) throw CsvError(path + ": empty file, expected a header");
  line_ = 1;
  header_ = SplitCsvLine(line);
  for (size_t i = 0; i < header_.size(); ++i) col_[header_[i]] = i;
  for (const auto& need : required)
    if (!col_.count(need)) throw CsvError(path + ": header lacks column '" + need + "'");
}

size_t CsvReader::Column(const std::string& name) const {
  auto it = col_.find(name);
  if (it == col_.end()) throw CsvError(path_ + ": header lacks column '" + name + "'");
  return it->second;
}

bool CsvReader::Next(std::vector<std::string>* cells) {
  std::string line;
  while (std::getline(in_, line)) {
    ++line_;
    if (line.empty()) continue;
    *cells = SplitCsvLine(line);
    if (cells->size() < header_.size())
      throw CsvError(where() + ": " + std::to_string(cells->size()) + " columns, expected " +
                     std::to_string(header_.size()));
    return true;
  }
  return false;
}

std::string CsvReader::where() const { return path_ + ":" + std::to_string(line_); }

}  // namespace sg
