#include "status_board.h"

#include <algorithm>
#include <cstdio>

namespace sg {

bool NumField(const GstStructure* s, const char* name, double* out) {
  const GValue* v = gst_structure_get_value(s, name);
  if (!v) return false;
  GValue d = G_VALUE_INIT;
  g_value_init(&d, G_TYPE_DOUBLE);
  bool ok = g_value_transform(v, &d);
  if (ok) *out = g_value_get_double(&d);
  g_value_unset(&d);
  return ok;
}

StatusBoard::~StatusBoard() {
  for (auto& kv : last_msg_) gst_structure_free(kv.second);
}

void StatusBoard::TakeMessage(const std::string& element, const GstStructure* s) {
  std::lock_guard<std::mutex> lock(mutex_);
  double pairs;
  // Run-long means of arucostereo's per-interval timing figures.
  if (gst_structure_has_name(s, "arucostereo-stats") && NumField(s, "pairs", &pairs)) {
    const double n = pairs - det_last_pairs_;
    det_last_pairs_ = pairs;
    if (n > 0) {
      det_pairs_ += n;
      for (const char* k : {"left-ms", "right-ms", "pair-ms", "pair-cpu-ms"}) {
        double v;
        if (NumField(s, k, &v)) det_sum_[k] += v * n;
      }
    }
  }
  GstStructure*& slot = last_msg_[element];
  if (slot) gst_structure_free(slot);
  slot = gst_structure_copy(s);
}

const GstStructure* StatusBoard::Latest(const char* prefix) const {
  const GstStructure* s = nullptr;
  for (const auto& kv : last_msg_)
    if (g_str_has_prefix(gst_structure_get_name(kv.second), prefix)) s = kv.second;
  return s;
}

// The detector's figures from its latest arucostereo-stats message (if any).
std::string StatusBoard::DetectorPart(std::map<std::string, std::string>* stats) {
  std::lock_guard<std::mutex> lock(mutex_);
  const GstStructure* s = Latest("arucostereo");
  if (!s) return "";
  std::string out;
  char buf[96];
  double v, l = 0, rr = 0;
  if (NumField(s, "pair-ms", &v)) {
    std::snprintf(buf, sizeof buf, "detect %.1f ms", v);
    out += buf;
  }
  if (NumField(s, "dropped-left", &l) | NumField(s, "dropped-right", &rr)) {
    std::snprintf(buf, sizeof buf, "%sunpaired %.0f/%.0f", out.empty() ? "" : ", ", l, rr);
    out += buf;
    if (stats) {
      (*stats)["unpaired_left"] = std::to_string(static_cast<uint64_t>(l));
      (*stats)["unpaired_right"] = std::to_string(static_cast<uint64_t>(rr));
    }
  }
  if (stats && det_pairs_ > 0) {  // detect_pair_cpu_ms: both workers' CPU per pair
    for (const auto& kv : det_sum_) {
      std::string key = "detect_" + kv.first;
      std::replace(key.begin(), key.end(), '-', '_');
      std::snprintf(buf, sizeof buf, "%.3f", kv.second / det_pairs_);
      (*stats)[key] = buf;
    }
  }
  if (NumField(s, "timeouts", &v) && v > 0) {
    std::snprintf(buf, sizeof buf, ", %.0f camera timeouts", v);
    out += buf;
  }
  return out;
}

// The robot part, from rsisink's latest element message.
std::string StatusBoard::RobotPart(std::map<std::string, std::string>* stats) {
  std::lock_guard<std::mutex> lock(mutex_);
  const GstStructure* s = Latest("rsisink");
  if (!s) return "";
  std::string out = "robot";
  if (const gchar* st = gst_structure_get_string(s, "state")) {
    out += std::string(" ") + st;
    if (stats) (*stats)["robot_state"] = st;
  }
  double v;
  char buf[96];
  if (NumField(s, "answered", &v)) {
    std::snprintf(buf, sizeof buf, " | RSI %.0f answered", v);
    out += buf;
    if (stats) (*stats)["rsi_answered"] = std::to_string(static_cast<uint64_t>(v));
  }
  if (NumField(s, "late", &v)) {
    std::snprintf(buf, sizeof buf, ", %.0f late", v);
    out += buf;
    if (stats) (*stats)["rsi_late"] = std::to_string(static_cast<uint64_t>(v));
  }
  if (NumField(s, "answer-p999-us", &v)) {
    std::snprintf(buf, sizeof buf, ", p99.9 %.0f us", v);
    out += buf;
    if (stats) (*stats)["rsi_answer_p999_us"] = buf + 9;
  }
  return out;
}

// poselinksrc's latest counters: what the link dropped, and what SRTP refused.
std::string StatusBoard::LinkPart(std::map<std::string, std::string>* stats) {
  std::lock_guard<std::mutex> lock(mutex_);
  const GstStructure* s = Latest("poselinksrc");
  if (!s) return "";
  std::string out;
  char buf[96];
  for (const char* f : {"lost", "rejected"}) {
    double v;
    if (!NumField(s, f, &v)) continue;
    std::snprintf(buf, sizeof buf, ", %.0f %s", v, f);
    out += buf;
    if (stats) (*stats)[std::string("link_") + f] = std::to_string(static_cast<uint64_t>(v));
  }
  return out;
}

std::string StatusBoard::Line(double elapsed_s, double dt, const RecordingStatus& rec,
                              std::map<std::string, std::string>* stats) {
  std::string line;
  char buf[160];
  auto rate = [dt, elapsed_s](Counter& c) {
    const uint64_t n = c.n.load();
    const double v = dt < 0 ? (elapsed_s > 0 ? n / elapsed_s : 0) : dt > 0 ? (n - c.last) / dt : 0;
    c.last = n;
    return v;
  };
  std::snprintf(buf, sizeof buf, "[%7.1f s]", elapsed_s);
  line += buf;
  if (!cams.empty()) {
    line += " cam";
    for (auto& c : cams) {
      std::snprintf(buf, sizeof buf, " %s %.1f", c->label.c_str(), rate(*c));
      line += buf;
      if (stats) (*stats)["frames_" + c->label] = std::to_string(c->n.load());
    }
    line += " fps";
  }
  if (have_link) {
    std::snprintf(buf, sizeof buf, " link %.1f poses/s", rate(link));
    line += buf + LinkPart(stats);
    if (stats) (*stats)["link_poses"] = std::to_string(link.n.load());
  }
  if (have_pairs) {
    std::snprintf(buf, sizeof buf, " | pairs %.1f/s (%llu)", rate(pairs),
                  static_cast<unsigned long long>(pairs.n.load()));
    line += buf;
    if (stats) (*stats)["pairs"] = std::to_string(pairs.n.load());
  }
  const std::string detector = DetectorPart(stats);
  if (!detector.empty()) line += " | " + detector;
  if (have_poses) {
    const uint64_t all = poses_in.n.load(), valid = poses_valid.n.load();
    rate(poses_in);
    std::snprintf(buf, sizeof buf, " | tracked %.1f %% (%llu)", all ? 100.0 * valid / all : 0.0,
                  static_cast<unsigned long long>(valid));
    line += buf;
    // The most frequent reason for invalid poses, so a low figure explains itself.
    int top = -1;
    for (int b = 0; b < kMarkerPoseFlagCount; ++b)
      if (invalid_reason[b].n > 0 && (top < 0 || invalid_reason[b].n > invalid_reason[top].n))
        top = b;
    if (top >= 0 && valid < all) {
      std::snprintf(buf, sizeof buf, ", lost mostly: %s", MarkerPoseFlagName(top));
      line += buf;
    }
    if (stats) {
      (*stats)["poses"] = std::to_string(all);
      (*stats)["poses_valid"] = std::to_string(valid);
      for (int b = 0; b < kMarkerPoseFlagCount; ++b) {
        std::string key = std::string("invalid_") + MarkerPoseFlagName(b);
        std::replace(key.begin(), key.end(), ' ', '_');
        (*stats)[key] = std::to_string(invalid_reason[b].n.load());
      }
    }
  }
  if (have_states) {
    std::snprintf(buf, sizeof buf, " | poses %.1f/s", rate(states));
    line += buf;
    if (stats) (*stats)["states"] = std::to_string(states.n.load());
  }
  const std::string robot = RobotPart(stats);
  if (!robot.empty()) line += " | " + robot;
  if (rec.present) {
    const uint64_t level = rec.failed ? 0 : rec.queued;
    const uint64_t in = rec_in.n.load(), out = rec_out.n.load();
    const uint64_t dropped = in > out + level ? in - out - level : 0;
    std::snprintf(buf, sizeof buf, " | rec %llu frames, %llu dropped%s",
                  static_cast<unsigned long long>(out), static_cast<unsigned long long>(dropped),
                  rec.failed ? " (STOPPED)" : "");
    line += buf;
    if (stats) {
      (*stats)["rec_frames"] = std::to_string(out);
      (*stats)["rec_dropped"] = std::to_string(dropped);
      (*stats)["rec_failed"] = rec.failed ? "1" : "0";
    }
  }
  return line;
}

std::vector<std::string> StatusBoard::WatchCameras(gint64 now_us, bool ending) {
  std::vector<std::string> said;
  bool any_moving = false;
  for (auto& c : cams) any_moving |= c->n.load() != c->seen;
  char buf[256];
  for (auto& c : cams) {
    const uint64_t n = c->n.load();
    if (n != c->seen || !c->moved_us) {
      if (c->reported && n != c->seen)
        said.push_back("camera " + c->label + " delivers frames again");
      c->seen = n;
      c->moved_us = now_us;
      c->reported = false;
    } else if (!c->reported && any_moving && !ending && now_us - c->moved_us > 1000000) {
      c->reported = true;
      std::snprintf(buf, sizeof buf,
                    "camera %s: no frames for %.1f s while the other camera runs (camera "
                    "stopped, cable or network?); tracking halts, the robot holds",
                    c->label.c_str(), (now_us - c->moved_us) / 1e6);
      said.push_back(buf);
    }
  }
  return said;
}

}  // namespace sg
