// What the project's CSV formats (pose_csv.h, observation_csv.h) share: a file written line by line
// with fixed, locale-independent numbers, and a reader that finds columns by header name and says
// which file and line is wrong. Plain comma-separated cells, no quoting (no format writes a comma
// inside a cell).
#pragma once

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "core/error.h"

namespace sg {

// Thrown by CsvFile and CsvReader; each format rethrows it as its own error type.
class CsvError : public Error {
 public:
  explicit CsvError(const std::string& what, ErrorCategory category = ErrorCategory::kData,
                    int os_error = 0)
      : Error(category, what, os_error) {}
};

// The cells of one line ("a,,b," is four cells, the last two empty).
std::vector<std::string> SplitCsvLine(const std::string& line);

// Appends ",V" with DECIMALS fixed decimals (std::to_chars: the same bytes on every machine).
void AppendFixed(std::string* line, double v, int decimals);

// A finite number in the C locale; false for anything else (empty, text, inf, nan).
bool ParseFinite(const std::string& s, double* v);
// A decimal unsigned 64-bit integer, all of S; false otherwise.
bool ParseUint64(const std::string& s, uint64_t* v);

// A CSV file being written: created with its header, then one line at a time. Keeps the last
// write error (a full disk) instead of throwing, so that a streaming thread can report it.
class CsvFile {
 public:
  // Throws CsvError (resource, errno) if PATH cannot be created.
  CsvFile(const std::string& path, const std::vector<std::string>& columns);
  ~CsvFile();
  CsvFile(const CsvFile&) = delete;
  CsvFile& operator=(const CsvFile&) = delete;

  // LINE without its newline. False (see error()) when the write or the flush fails.
  bool WriteLine(const std::string& line, bool flush);
  bool Flush();
  const std::string& error() const { return error_; }

 private:
  bool Failed();
  std::FILE* f_ = nullptr;
  std::string path_;
  std::string error_;
};

// Reads a CSV file with a header line. Throws CsvError naming the file (and line).
class CsvReader {
 public:
  // Throws if PATH cannot be opened, is empty, or its header lacks one of REQUIRED.
  CsvReader(const std::string& path, const std::vector<std::string>& required);
  const std::vector<std::string>& header() const { return header_; }
  // The index of column NAME (one of the required ones, or any other the header has; throws if
  // there is none).
  size_t Column(const std::string& name) const;
  bool HasColumn(const std::string& name) const { return col_.count(name) != 0; }
  // The next non-empty line's cells (at least as many as the header has, or it throws); false at
  // the end of the file.
  bool Next(std::vector<std::string>* cells);
  // "PATH:LINE" of the line Next returned last, for error messages.
  std::string where() const;

 private:
  std::ifstream in_;
  std::string path_;
  std::vector<std::string> header_;
  std::map<std::string, size_t> col_;
  size_t line_ = 0;
};

}  // namespace sg
