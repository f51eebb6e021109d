#include "core/latency_log.h"

#include <cerrno>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace sg {

std::string LatencyFrameRow(int camera, long long pts, long long exposure, long long arrival) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "frame,%d,%lld,%lld,%lld", camera, pts, exposure, arrival);
  return buf;
}

std::string LatencyStateRow(long long pts, long long pushed) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "state,%lld,%lld", pts, pushed);
  return buf;
}

std::string LatencyAnswerRow(long long pts, long long answered) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "answer,%lld,%lld", pts, answered);
  return buf;
}

void ForEachLatencyRow(
    const std::string& path,
    const std::function<void(const std::string&, const std::vector<long long>&)>& fn) {
  std::ifstream in(path);
  if (!in)
    throw LatencyLogError("cannot open latency file " + path, ErrorCategory::kResource, errno);
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    std::stringstream ss(line);
    std::string kind, f;
    std::vector<long long> v;
    std::getline(ss, kind, ',');
    try {
      while (std::getline(ss, f, ',')) v.push_back(std::stoll(f));
    } catch (const std::exception&) {
      v.clear();
    }
    const bool ok = (kind == "frame" && v.size() == 4) ||
                    ((kind == "state" || kind == "answer") && v.size() == 2);
    if (!ok) throw LatencyLogError(path + ":" + std::to_string(n) + ": not a latency row: " + line);
    fn(kind, v);
  }
}

}  // namespace sg
