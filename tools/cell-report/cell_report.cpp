#include "cell_report.h"

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "core/data_path.h"
#include "core/kuka_rotation.h"
#include "core/latency_log.h"
#include "core/pose_csv.h"
#include "core/wire.h"
#include "robot/guidance.h"
#include "robot/registration.h"

namespace sg {

std::map<std::string, std::string> ReadKeyValues(const std::string& path) {
  std::map<std::string, std::string> m;
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  for (std::string line; std::getline(in, line);) {
    const size_t eq = line.find('=');
    if (eq != std::string::npos) m[line.substr(0, eq)] = line.substr(eq + 1);
  }
  return m;
}

namespace {

int64_t ToInt(const std::string& s, const std::string& what) {
  char* end = nullptr;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (s.empty() || *end) throw std::runtime_error("bad " + what + " '" + s + "'");
  return v;
}

double ToDouble(const std::string& s) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  return (s.empty() || *end) ? std::numeric_limits<double>::quiet_NaN() : v;
}

Eigen::Vector3d P(const PoseRow& r) { return {r.position_mm.x, r.position_mm.y, r.position_mm.z}; }
Eigen::Quaterniond Q(const PoseRow& r) {
  return Eigen::Quaterniond(r.orientation.w, r.orientation.x, r.orientation.y, r.orientation.z);
}

struct Truth {
  std::vector<int64_t> t;  // mono ns, increasing
  std::vector<PoseRow> rows;
  std::map<int64_t, size_t> by_exposure;  // t_ns (frame stamp clock) -> row
  // Linear interpolation of the position at mono time t (clamped at the ends).
  Eigen::Vector3d At(int64_t tq) const {
    auto it = std::lower_bound(t.begin(), t.end(), tq);
    if (it == t.begin()) return P(rows.front());
    if (it == t.end()) return P(rows.back());
    const size_t i = it - t.begin();
    const double w = double(tq - t[i - 1]) / double(t[i] - t[i - 1]);
    return (1 - w) * P(rows[i - 1]) + w * P(rows[i]);
  }
  size_t Nearest(int64_t tq) const {
    auto it = std::lower_bound(t.begin(), t.end(), tq);
    if (it == t.end()) return t.size() - 1;
    if (it == t.begin()) return 0;
    const size_t i = it - t.begin();
    return (tq - t[i - 1] < t[i] - tq) ? i - 1 : i;
  }
};

// A CSV with a header line: calls fn with the named columns of each row, in `columns` order.
// Throws naming the file if it cannot be read or lacks a column.
void ForEachCsvRow(const std::string& path, const std::vector<std::string>& columns,
                   const std::function<void(const std::vector<std::string>&)>& fn) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  auto split = [](const std::string& line) {
    std::vector<std::string> out;
    std::stringstream ss(line);
    for (std::string f; std::getline(ss, f, ',');) out.push_back(f);
    return out;
  };
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(path + ": empty (no header)");
  const std::vector<std::string> header = split(line);
  std::vector<size_t> idx;
  for (const auto& c : columns) {
    const auto it = std::find(header.begin(), header.end(), c);
    if (it == header.end()) throw std::runtime_error(path + ": no column '" + c + "'");
    idx.push_back(size_t(it - header.begin()));
  }
  std::vector<std::string> v(columns.size());
  for (int n = 2; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    const std::vector<std::string> fields = split(line);
    for (size_t k = 0; k < idx.size(); ++k) {
      if (idx[k] >= fields.size())
        throw std::runtime_error(path + ":" + std::to_string(n) + ": too few columns");
      v[k] = fields[idx[k]];
    }
    fn(v);
  }
}

bool InHidden(const CellReport& r, int64_t t, int64_t after_ns) {
  for (auto& h : r.hidden)
    if (t >= h.first && t < h.second + after_ns) return true;
  return false;
}

// A cycle counted in the following error: from 0.5 s after engage and after each re-anchor,
// outside hidden windows and the 1.5 s after them.
bool Counted(const CellReport& r, int64_t t) {
  if (r.engage_ns < 0 || t < r.engage_ns + 500000000 || InHidden(r, t, 1500000000)) return false;
  for (int64_t a : r.reanchors)
    if (t >= a && t < a + 500000000) return false;
  for (const auto& h : r.holds)
    if (t >= h.first && t < h.second + 500000000) return false;
  return true;
}

}  // namespace

Percentiles Summarise(std::vector<double> v) {
  Percentiles p;
  p.n = v.size();
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  double ss = 0;
  for (double x : v) ss += x * x;
  p.rms = std::sqrt(ss / v.size());
  auto q = [&](double f) { return v[std::min(v.size() - 1, size_t(f * (v.size() - 1) + 0.5))]; };
  p.p50 = q(0.5);
  p.p95 = q(0.95);
  p.p99 = q(0.99);
  p.p999 = q(0.999);
  p.max = v.back();
  return p;
}

CellReport AnalyseCellRun(const CellRunFiles& f) {
  CellReport r;
  if (!f.stats.empty()) r.stats = ReadKeyValues(f.stats);

  // Ground truth on CLOCK_MONOTONIC (mono_ns) and on the frame stamp's clock (t_ns).
  Truth truth;
  for (PoseRow& row : ReadPoseCsv(f.truth)) {
    auto it = row.extra.find("mono_ns");
    if (it == row.extra.end()) throw std::runtime_error(f.truth + ": no mono_ns column");
    truth.t.push_back(ToInt(it->second, f.truth + " mono_ns"));
    truth.by_exposure.emplace(int64_t(row.t_ns), truth.rows.size());
    truth.rows.push_back(std::move(row));
  }
  r.truth_rows = truth.rows.size();
  if (truth.rows.size() < 2) throw std::runtime_error(f.truth + ": fewer than two rows");
  for (size_t i = 0; i < truth.rows.size(); ++i) {  // hidden windows = runs of invalid rows
    if (truth.rows[i].valid) continue;
    const int64_t start = truth.t[i];
    while (i + 1 < truth.rows.size() && !truth.rows[i + 1].valid) ++i;
    const int64_t end = i + 1 < truth.rows.size() ? truth.t[i + 1] : truth.t[i];
    r.hidden.push_back({start, end});
  }

  const auto base_it = r.stats.find("base_time_ns");
  const int64_t base = base_it == r.stats.end() ? -1 : ToInt(base_it->second, "base_time_ns");

  // sg-run --latency's stamped frames, read once: the arrival figure and the pose accuracy below
  // both use them.
  struct StampedFrame {
    long long camera, pts, exposure, arrival;
  };
  std::vector<StampedFrame> frames;
  if (!f.latency.empty())
    ForEachLatencyRow(f.latency, [&](const std::string& kind, const std::vector<long long>& v) {
      if (kind == "frame") frames.push_back({v[0], v[1], v[2], v[3]});
    });

  // Frame arrival after exposure, both on CLOCK_REALTIME.
  {
    std::vector<double> arrival[2];
    for (const StampedFrame& fr : frames)
      if (fr.camera == 0 || fr.camera == 1)
        arrival[fr.camera].push_back((fr.arrival - fr.exposure) / 1e6);
    for (int c = 0; c < 2; ++c) r.arrival_ms[c] = Summarise(arrival[c]);
  }
  // The stamp after the exposure. PTS + base is the pipeline clock: CLOCK_MONOTONIC, put on the
  // frame stamp's CLOCK_REALTIME by the truth's offset between the two (median over the rows:
  // fake-rig reads both clocks for each), or CLOCK_REALTIME itself (sg-run --realtime-clock).
  if (!f.latency.empty() && base >= 0) {
    int64_t mono_to_real = 0;
    const auto clock_it = r.stats.find("clock");
    if (clock_it == r.stats.end() || clock_it->second != "realtime") {
      std::vector<int64_t> d;
      for (size_t i = 0; i < truth.rows.size(); ++i)
        d.push_back(int64_t(truth.rows[i].t_ns) - truth.t[i]);
      std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
      mono_to_real = d[d.size() / 2];
    }
    std::vector<double> stamp[2];
    for (const StampedFrame& fr : frames)
      if (fr.camera == 0 || fr.camera == 1)
        stamp[fr.camera].push_back((fr.pts + base + mono_to_real - fr.exposure) / 1e6);
    for (int c = 0; c < 2; ++c) r.stamp_ms[c] = Summarise(stamp[c]);
  }

  // Pose accuracy. A pose's PTS is its left frame's arrival (right's if the left is missing);
  // sg-run --latency maps it to that frame's exposure, the truth row's t_ns.
  if (!f.poses.empty()) {
    std::map<int64_t, int64_t> exposure_by_pts;
    if (!f.latency.empty()) {
      for (const StampedFrame& fr : frames)
        if (fr.camera == 0 || !exposure_by_pts.count(fr.pts)) exposure_by_pts[fr.pts] = fr.exposure;
      if (exposure_by_pts.empty())
        r.notes.push_back("pose accuracy: no stamped frames in " + f.latency);
    } else {
      r.notes.push_back(
          "pose accuracy: no sg-run --latency file, so poses are matched to the truth by arrival "
          "time minus a best-fit offset (a pose that arrived late counts as an error)");
    }
    // Half the frame period: the smallest step between truth rows (a row is missing where no
    // camera fired, so the first step may be two periods; the match would then slip a frame).
    int64_t period = 0;
    for (auto it = truth.by_exposure.begin(); std::next(it) != truth.by_exposure.end(); ++it) {
      const int64_t d = std::next(it)->first - it->first;
      if (d > 0 && (period == 0 || d < period)) period = d;
    }
    const int64_t half_period = period > 0 ? period / 2 : 10000000;
    std::vector<PoseRow> poses = ReadPoseCsv(f.poses);
    r.poses = poses.size();
    // The truth row of each pose by exposure, or -1.
    std::vector<long> row_of(poses.size(), -1);
    size_t unmapped_valid = 0;
    for (size_t i = 0; i < poses.size(); ++i) {
      r.poses_valid += poses[i].valid;
      const auto fl = poses[i].extra.find("flags");
      if (fl != poses[i].extra.end() &&
          (std::strtoul(fl->second.c_str(), nullptr, 10) & kPoseViewsDisagree))
        ++r.poses_views_disagree;
      const auto e = exposure_by_pts.find(int64_t(poses[i].t_ns));
      if (e != exposure_by_pts.end()) {
        auto it = truth.by_exposure.lower_bound(e->second - half_period);
        if (it != truth.by_exposure.end() && it->first < e->second + half_period)
          row_of[i] = long(it->second);
      }
      if (row_of[i] < 0 && poses[i].valid) ++unmapped_valid;
    }
    // The fallback for poses without an exposure: the arrival offset that fits best (median
    // error), 0..60 ms in 1 ms steps.
    int64_t best_d = 0;
    if (unmapped_valid && base < 0) {
      r.notes.push_back("pose accuracy: no base_time_ns in the sg-run stats for " +
                        std::to_string(unmapped_valid) + " poses without an exposure");
    } else if (unmapped_valid) {
      double best = 1e300;
      for (int64_t d = 0; d <= 60000000; d += 1000000) {
        std::vector<double> e;
        for (size_t i = 0; i < poses.size(); ++i)
          if (row_of[i] < 0 && poses[i].valid)
            e.push_back(
                (P(poses[i]) - P(truth.rows[truth.Nearest(int64_t(poses[i].t_ns) + base - d)]))
                    .norm());
        std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
        if (e[e.size() / 2] < best) {
          best = e[e.size() / 2];
          best_d = d;
        }
      }
      r.exposure_to_pts_ms = best_d / 1e6;
      if (!f.latency.empty())
        r.notes.push_back(std::to_string(unmapped_valid) +
                          " valid poses have no stamped frame in the latency file: matched by "
                          "arrival minus a best-fit offset");
    }
    std::vector<double> pe, re;
    for (size_t i = 0; i < poses.size(); ++i) {
      const PoseRow& p = poses[i];
      long k = row_of[i];
      if (k < 0) {
        if (base < 0) continue;
        k = long(truth.Nearest(int64_t(p.t_ns) + base - best_d));
        r.poses_by_arrival += p.valid;
      } else {
        r.poses_by_exposure += p.valid;
      }
      const PoseRow& t = truth.rows[size_t(k)];
      if (!t.valid) continue;
      ++r.poses_visible;
      r.poses_visible_valid += p.valid;
      if (!p.valid) continue;
      pe.push_back((P(p) - P(t)).norm());
      re.push_back(RadToDeg(Q(p).angularDistance(Q(t))));
      r.poses_over_limit += pe.back() > r.pose_error_limit_mm;
    }
    r.pos_err_mm = Summarise(pe);
    r.rot_err_deg = Summarise(re);
  }

  // Robot: krc4-sim's cycles (IPOC = CLOCK_MONOTONIC ms).
  if (!f.robot.empty()) {
    const Registration reg = LoadRegistration(f.registration);
    std::vector<PoseRow> cyc = ReadPoseCsv(f.robot);
    r.cycles = cyc.size();
    std::vector<TimedPoint> robot;
    size_t late_run = 0;
    for (const PoseRow& c : cyc) {
      const auto get = [&](const char* k) {
        auto it = c.extra.find(k);
        return it == c.extra.end() ? std::string() : it->second;
      };
      const std::string ans = get("answer");
      if (ans == "ok") {
        ++r.answers_ok;
        late_run = 0;
      } else {
        ++r.answers_late;
        r.max_late_run = std::max(r.max_late_run, ++late_run);
      }
      const double us = ToDouble(get("answer_us"));
      if (std::isfinite(us) && us >= 0) r.answer_us_all.push_back(us);  // < 0: no answer
      const int64_t t = ToInt(get("ipoc"), f.robot + " ipoc") * 1000000;
      if (r.engage_ns < 0 && ToDouble(get("send.Engage")) > 0.5) r.engage_ns = t;
      robot.push_back({t, P(c)});  // the pose columns: the robot's actual pose (RIst)
    }
    r.answer_us = Summarise(r.answer_us_all);
    for (size_t i = 1; i < robot.size(); ++i) {
      const double step = (robot[i].p - robot[i - 1].p).norm();
      r.max_step_mm = std::max(r.max_step_mm, step);
      for (auto& h : r.hidden)
        if (robot[i].t_ns >= h.second && robot[i].t_ns < h.second + 1000000000)
          r.max_step_after_hide_mm = std::max(r.max_step_after_hide_mm, step);
    }
    for (auto& h : r.hidden) {  // speed while holding: the last 200 ms before the marker returns
      const TimedPoint *a = nullptr, *b = nullptr;
      for (auto& p : robot) {
        if (!a && p.t_ns >= h.second - 200000000) a = &p;
        if (p.t_ns < h.second) b = &p;
      }
      if (a && b && b->t_ns > a->t_ns)
        r.hold_speed_mm_s =
            std::max(r.hold_speed_mm_s, (b->p - a->p).norm() / ((b->t_ns - a->t_ns) / 1e9));
    }
    // rsisink's cycle log, read once: the limits of each cycle, the spans the robot held after
    // engage and its returns to tracking (re-anchors), the halts while the marker showed.
    std::vector<std::pair<int64_t, uint32_t>> cycle_limits;  // mono ns, sg::LimitFlags
    if (!f.cycle_log.empty()) {
      std::string prev;
      int64_t left_tracking = -1;
      ForEachCsvRow(f.cycle_log, {"ipoc", "limits", "state"},
                    [&](const std::vector<std::string>& v) {
                      const int64_t t = ToInt(v[0], f.cycle_log + " ipoc") * 1000000;
                      cycle_limits.push_back({t, uint32_t(ToInt(v[1], f.cycle_log + " limits"))});
                      const bool engaged = r.engage_ns >= 0 && t > r.engage_ns;
                      if (engaged && prev == "tracking" && v[2] != "tracking") left_tracking = t;
                      if (engaged && v[2] == "halted" && prev != "halted")
                        r.reanchors_visible += !InHidden(r, t, 500000000);
                      if (engaged && v[2] == "tracking" && left_tracking >= 0) {
                        r.reanchors.push_back(t);
                        r.holds.push_back({left_tracking, t});
                        left_tracking = -1;
                      }
                      prev = v[2];
                    });
    }
    auto counts = [&](int64_t t) { return Counted(r, t); };
    if (r.engage_ns < 0) {
      r.notes.push_back("following: the robot was never engaged");
    } else {
      const PoseRow& at = truth.rows[truth.Nearest(r.engage_ns)];
      const auto tt = at.extra.find("t_traj_ns");
      if (tt != at.extra.end())
        r.engage_traj_s = (double(ToInt(tt->second, f.truth + " t_traj_ns")) +
                           double(r.engage_ns - truth.t[truth.Nearest(r.engage_ns)])) /
                          1e9;
      // Segments: engage, each hidden window's end and each re-anchor in the cycle log (the
      // robot halts, then re-anchors without a jump when a usable pose returns): each has its
      // own constant offset.
      auto segment = [&](int64_t t) {
        int seg = 0;
        for (auto& h : r.hidden) seg += t >= h.second;
        for (int64_t a : r.reanchors) seg += t >= a;
        return seg;
      };
      struct Follow {
        std::vector<size_t> at;              // robot cycle index
        std::vector<Eigen::Vector3d> error;  // robot - hand, offsets removed
        Percentiles counted;
      };
      // The robot against the hand `lag` earlier (base frame).
      auto follow = [&](int64_t lag) {
        Follow fo;
        std::map<int, std::vector<Eigen::Vector3d>> diffs, diffs_counted;
        std::vector<int> segs;
        for (size_t i = 0; i < robot.size(); ++i) {
          const int64_t t = robot[i].t_ns;
          if (t < r.engage_ns || t - lag > truth.t.back() || t - lag < truth.t.front()) continue;
          fo.at.push_back(i);
          fo.error.push_back(robot[i].p - reg.rotation * truth.At(t - lag));
          segs.push_back(segment(t));
          diffs[segs.back()].push_back(fo.error.back());
          if (counts(t)) diffs_counted[segs.back()].push_back(fo.error.back());
        }
        std::map<int, Eigen::Vector3d> offset;
        for (auto& kv : diffs) {
          auto& d = diffs_counted[kv.first].empty() ? kv.second : diffs_counted[kv.first];
          for (int k = 0; k < 3; ++k) {
            std::vector<double> v;
            for (auto& e : d) v.push_back(e[k]);
            std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
            offset[kv.first][k] = v[v.size() / 2];
          }
        }
        std::vector<double> err;
        for (size_t j = 0; j < fo.at.size(); ++j) {
          fo.error[j] -= offset[segs[j]];
          if (counts(robot[fo.at[j]].t_ns)) err.push_back(fo.error[j].norm());
        }
        fo.counted = Summarise(err);
        return fo;
      };
      const Follow zero = follow(0);
      r.follow_zero_mm = zero.counted;
      int64_t best_lag = 0;
      double best = zero.counted.n ? zero.counted.rms : 1e300;
      for (int64_t lag = -200000000; lag <= 400000000; lag += 4000000) {
        const Follow fo = follow(lag);
        if (fo.counted.n && fo.counted.rms < best) {
          best = fo.counted.rms;
          best_lag = lag;
        }
      }
      r.lag_ms = best_lag / 1e6;
      const Follow at_best = follow(best_lag);
      r.follow_err_mm = at_best.counted;
      if (f.also_lag_ms >= 0) {
        r.also_lag_ms = f.also_lag_ms;
        r.follow_also_mm = follow(int64_t(f.also_lag_ms * 1e6)).counted;
      }
      const Eigen::Vector3d r0 = robot[zero.at.empty() ? 0 : zero.at.front()].p;
      for (size_t j = 0; j < zero.at.size(); ++j) {
        const TimedPoint& p = robot[zero.at[j]];
        r.robot_disp.push_back({p.t_ns, p.p - r0});
        r.marker_disp.push_back({p.t_ns, p.p - r0 - zero.error[j]});
        r.follow_zero_t.push_back({p.t_ns, zero.error[j].norm()});
      }
      for (size_t j = 0; j < at_best.at.size(); ++j)
        r.follow_err_t.push_back({robot[at_best.at[j]].t_ns, at_best.error[j].norm()});
    }
    for (const TimedPoint& p : robot) r.counted_cycles += counts(p.t_ns);

    // rsisink's cycle log: which limit acted in which cycle.
    if (f.cycle_log.empty()) {
      r.notes.push_back(
          "limits: no rsisink cycle-log, so the cycles in which a limit acted are "
          "not known");
    } else {
      r.have_cycle_log = true;
      int64_t span_start = -1, span_end = -1;
      for (const auto& [t, limits] : cycle_limits) {
        if (!limits || t < r.engage_ns || r.engage_ns < 0) continue;
        for (int i = 0; i < kLimitFlagCount; ++i)
          if (limits & (1u << i)) ++r.limit_by_kind[LimitFlagNames(1u << i)];
        if (limits >> kLimitFlagCount) ++r.limit_by_kind["other"];
        if (!(limits & kLimitBoundFlags)) {
          r.shaped_cycles_counted += counts(t);
          continue;
        }
        ++r.limit_cycles;
        r.limit_cycles_counted += counts(t);
        if (span_start >= 0 && t <= span_end + 8000000) {
          span_end = t + 4000000;
        } else {
          if (span_start >= 0) r.limit_spans.push_back({span_start, span_end});
          span_start = t;
          span_end = t + 4000000;
        }
      }
      if (span_start >= 0) r.limit_spans.push_back({span_start, span_end});
    }
  }
  return r;
}

std::string FormatCellReport(const CellReport& r) {
  std::ostringstream o;
  char b[320];
  auto stat = [&](const char* k) {
    auto it = r.stats.find(k);
    return it == r.stats.end() ? std::string("-") : it->second;
  };
  auto line = [&](const char* name, const char* fmt, auto... args) {
    const int n = std::snprintf(b, sizeof b, "  %-36s ", name);
    std::snprintf(b + n, sizeof b - n, fmt, args...);
    o << b << "\n";
  };
  auto pct = [](size_t a, size_t n) { return n ? 100.0 * a / n : 0.0; };
  o << "virtual cell summary (" << stat("seconds") << " s)\n";
  o << " the robot following the hand (robot actual pose vs the hand, base frame):\n";
  line("following error at zero lag", "RMS %.2f mm, max %.2f mm (%zu cycles)", r.follow_zero_mm.rms,
       r.follow_zero_mm.max, r.follow_zero_mm.n);
  line("... at the best-fit lag", "RMS %.2f mm, max %.2f mm at %+.0f ms (> 0: robot behind)",
       r.follow_err_mm.rms, r.follow_err_mm.max, r.lag_ms);
  if (r.also_lag_ms >= 0)
    line("... at the link's one-way delay", "RMS %.2f mm, max %.2f mm at %+.0f ms",
         r.follow_also_mm.rms, r.follow_also_mm.max, r.also_lag_ms);
  if (r.have_cycle_log) {
    std::string kinds;
    for (const auto& kv : r.limit_by_kind)
      kinds += (kinds.empty() ? "" : ", ") + kv.first + " " + std::to_string(kv.second);
    line("cycles a limit cut the motion", "%zu of %zu counted (%.1f %%): box, rotation, speed",
         r.limit_cycles_counted, r.counted_cycles, pct(r.limit_cycles_counted, r.counted_cycles));
    line("cycles shaped by accel / jerk only", "%zu of %zu counted (%.1f %%): the motion profile",
         r.shaped_cycles_counted, r.counted_cycles, pct(r.shaped_cycles_counted, r.counted_cycles));
    if (!kinds.empty()) line("flags in all engaged cycles", "%s", kinds.c_str());
  } else {
    line("cycles a limit cut the motion", "%s", "unknown (no rsisink cycle-log)");
  }
  if (r.engage_traj_s >= 0) line("engaged at trajectory time", "%.3f s", r.engage_traj_s);
  line("RSI answers", "%zu cycles: %zu on time, %zu late (%zu in a row at most)", r.cycles,
       r.answers_ok, r.answers_late, r.max_late_run);
  line("answer time", "p50 %.0f, p99 %.0f, p99.9 %.0f, max %.0f us", r.answer_us.p50,
       r.answer_us.p99, r.answer_us.p999, r.answer_us.max);
  o << " tracking (triangulated poses vs the fake rig's ground truth):\n";
  const char* how = r.poses_by_arrival == 0    ? "pose error, by exposure"
                    : r.poses_by_exposure == 0 ? "pose error, by arrival"
                                               : "pose error, by exposure (+arrival)";
  line(how, "RMS %.3f, p95 %.3f, max %.3f mm; rotation RMS %.3f deg", r.pos_err_mm.rms,
       r.pos_err_mm.p95, r.pos_err_mm.max, r.rot_err_deg.rms);
  line("accepted poses over 0.1 mm", "%zu of %zu", r.poses_over_limit, r.pos_err_mm.n);
  if (r.poses_by_arrival)
    line("... matched by arrival", "%zu poses, best offset %.0f ms (whole frames)",
         r.poses_by_arrival, r.exposure_to_pts_ms);
  line("rejected: the two views disagree", "%zu pairs (stereotriangulate's consistency gate)",
       r.poses_views_disagree);
  line("tracked while the marker showed", "%zu of %zu pairs (%.1f %%)", r.poses_visible_valid,
       r.poses_visible, pct(r.poses_visible_valid, r.poses_visible));
  line("frames into the tracker", "left %s, right %s; %s pairs (unpaired left %s, right %s)",
       stat("frames_left").c_str(), stat("frames_right").c_str(), stat("pairs").c_str(),
       stat("unpaired_left").c_str(), stat("unpaired_right").c_str());
  if (r.arrival_ms[0].n || r.arrival_ms[1].n)
    line("frame arrival after exposure", "left p50 %.2f, p99 %.2f ms; right p50 %.2f, p99 %.2f ms",
         r.arrival_ms[0].p50, r.arrival_ms[0].p99, r.arrival_ms[1].p50, r.arrival_ms[1].p99);
  if (r.stamp_ms[0].n || r.stamp_ms[1].n)
    line("frame PTS after exposure", "left p50 %.3f, max %.3f ms; right p50 %.3f, max %.3f ms",
         r.stamp_ms[0].p50, r.stamp_ms[0].max, r.stamp_ms[1].p50, r.stamp_ms[1].max);
  o << " the hidden marker:\n";
  line("hidden windows", "%zu; robot speed before the marker returns %.2f mm/s", r.hidden.size(),
       r.hold_speed_mm_s);
  if (r.have_cycle_log)
    line("halts on a stale pose", "%zu while the marker showed (each re-anchors: a new segment)",
         r.reanchors_visible);
  line("largest robot step in one cycle", "%.3f mm (%.3f mm in the second after a window)",
       r.max_step_mm, r.max_step_after_hide_mm);
  for (const auto& n : r.notes) o << "  note: " << n << "\n";
  return o.str();
}

namespace {

// Runs argv (no shell); true on exit status 0.
bool RunProgram(const std::vector<std::string>& argv, std::string* error) {
  const pid_t pid = fork();
  if (pid < 0) {
    *error = std::string("fork: ") + std::strerror(errno);
    return false;
  }
  if (pid == 0) {
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    std::fprintf(stderr, "cannot run %s: %s\n", args[0], std::strerror(errno));
    _exit(127);
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return true;
  *error = argv[0] + " " + argv[1] + " failed (exit status " +
           std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) +
           "; the plot needs Debian's python3-matplotlib)";
  return false;
}

}  // namespace

bool PlotCellReport(const CellReport& r, const std::string& png, std::string* error) {
  std::string unused;
  if (!error) error = &unused;
  const size_t slash = png.rfind('/');
  const size_t dot = png.rfind('.');
  const bool has_ext = dot != std::string::npos && (slash == std::string::npos || dot > slash);
  const std::string dir = (has_ext ? png.substr(0, dot) : png) + "-series";
  if (mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST) {
    *error = "cannot create " + dir + ": " + std::strerror(errno);
    return false;
  }
  const int64_t t0 = r.engage_ns >= 0          ? r.engage_ns
                     : r.follow_zero_t.empty() ? 0
                                               : r.follow_zero_t.front().first;
  auto sec = [&](int64_t t) { return (t - t0) / 1e9; };
  FILE* f = nullptr;
  auto open = [&](const char* name, const char* header) {
    f = std::fopen((dir + "/" + name).c_str(), "w");
    if (!f) {
      *error = "cannot write " + dir + "/" + name;
      return false;
    }
    std::fprintf(f, "%s\n", header);
    return true;
  };
  // Paths (base frame, mm, since engage) and the following error at zero lag.
  if (!open("follow.csv", "t_s,robot_x,robot_y,robot_z,hand_x,hand_y,hand_z,err_mm,counted"))
    return false;
  for (size_t i = 0; i < r.robot_disp.size(); ++i) {
    const Eigen::Vector3d &a = r.robot_disp[i].p, &m = r.marker_disp[i].p;
    const int64_t t = r.robot_disp[i].t_ns;
    const bool counted = Counted(r, t);
    std::fprintf(f, "%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%d\n", sec(t), a.x(), a.y(), a.z(),
                 m.x(), m.y(), m.z(), r.follow_zero_t[i].second, counted ? 1 : 0);
  }
  std::fclose(f);
  if (!open("follow_lag.csv", "t_s,err_mm")) return false;
  for (const auto& e : r.follow_err_t) std::fprintf(f, "%.4f,%.4f\n", sec(e.first), e.second);
  std::fclose(f);
  if (!open("spans.csv", "kind,start_s,end_s")) return false;
  for (const auto& h : r.hidden) std::fprintf(f, "hidden,%.4f,%.4f\n", sec(h.first), sec(h.second));
  for (const auto& h : r.limit_spans)
    std::fprintf(f, "limit,%.4f,%.4f\n", sec(h.first), sec(h.second));
  std::fclose(f);
  if (!open("answers.csv", "answer_us")) return false;
  for (double us : r.answer_us_all) std::fprintf(f, "%.1f\n", us);
  std::fclose(f);
  if (!open("figures.csv", "name,value")) return false;
  std::fprintf(f, "zero_lag_rms_mm,%.3f\nzero_lag_max_mm,%.3f\n", r.follow_zero_mm.rms,
               r.follow_zero_mm.max);
  std::fprintf(f, "best_lag_ms,%.0f\nbest_lag_rms_mm,%.3f\nbest_lag_max_mm,%.3f\n", r.lag_ms,
               r.follow_err_mm.rms, r.follow_err_mm.max);
  std::fprintf(f, "pose_rms_mm,%.4f\npose_max_mm,%.4f\nposes,%zu\nposes_over_limit,%zu\n",
               r.pos_err_mm.rms, r.pos_err_mm.max, r.pos_err_mm.n, r.poses_over_limit);
  std::fprintf(f, "pose_match,%s\n", r.poses_by_arrival ? "arrival" : "exposure");
  std::fprintf(f, "answers_late,%zu\ncycles,%zu\n", r.answers_late, r.cycles);
  if (r.have_cycle_log) std::fprintf(f, "shaped_cycles,%zu\n", r.shaped_cycles_counted);
  std::fprintf(f, "limit_cycles,%zu\ncounted_cycles,%zu\n", r.limit_cycles_counted,
               r.counted_cycles);
  std::fclose(f);
  const char* py = std::getenv("SG_PLOT_PYTHON");
  return RunProgram({py && *py ? py : "/usr/bin/python3",
                     DataFile("tools/cell-report/plot_cell_report.py"), dir, png},
                    error);
}

LatencyReport AnalyseLatency(const std::string& path) {
  struct Frame {
    int64_t exposure = -1, arrival = -1;
  };
  std::map<int64_t, Frame> left_by_pts;
  std::map<int64_t, int64_t> right_arrival_by_exposure;
  std::map<int64_t, int64_t> state_by_pts, answer_by_pts;
  LatencyReport r;
  ForEachLatencyRow(path, [&](const std::string& kind, const std::vector<long long>& v) {
    if (kind == "frame") {
      ++r.frames;
      if (v[0] == 0)
        left_by_pts[v[1]] = {v[2], v[3]};
      else
        right_arrival_by_exposure[v[2]] = v[3];
    } else if (kind == "state") {
      state_by_pts.emplace(v[0], v[1]);
    } else {
      answer_by_pts.emplace(v[0], v[1]);
    }
  });
  r.states = state_by_pts.size();
  if (r.states > 1) {
    int64_t first = std::numeric_limits<int64_t>::max(), last = 0;
    for (const auto& kv : state_by_pts) {
      first = std::min(first, kv.second);
      last = std::max(last, kv.second);
    }
    if (last > first) r.states_per_s = (r.states - 1) / ((last - first) / 1e9);
  }
  r.answered = answer_by_pts.size();
  std::vector<double> transfer, state, answer, beyond, processing, wait;
  for (const auto& [pts, lf] : left_by_pts) {
    const auto rf = right_arrival_by_exposure.find(lf.exposure);
    const auto st = state_by_pts.find(pts);
    if (rf == right_arrival_by_exposure.end() || st == state_by_pts.end()) continue;
    ++r.pairs;
    const int64_t arrived = std::max(lf.arrival, rf->second);
    transfer.push_back((arrived - lf.exposure) / 1e6);
    state.push_back((st->second - lf.exposure) / 1e6);
    processing.push_back((st->second - arrived) / 1e6);
    const auto an = answer_by_pts.find(pts);
    if (an == answer_by_pts.end()) continue;
    answer.push_back((an->second - lf.exposure) / 1e6);
    beyond.push_back((an->second - arrived) / 1e6);
    wait.push_back((an->second - st->second) / 1e6);
  }
  r.transfer_ms = Summarise(transfer);
  r.state_ms = Summarise(state);
  r.answer_ms = Summarise(answer);
  r.beyond_ms = Summarise(beyond);
  r.processing_ms = Summarise(processing);
  r.wait_ms = Summarise(wait);
  return r;
}

std::string FormatLatencyReport(const LatencyReport& r) {
  std::ostringstream o;
  char buf[160];
  std::snprintf(buf, sizeof buf,
                "latency (ms; %zu stamped frames, %zu pairs with both frames and a state, "
                "%zu answered)\n",
                r.frames, r.pairs, r.answer_ms.n);
  o << buf;
  if (r.pairs == 0) {  // an operator station of the remote set-up: the filter is on the gateway
    o << "  no pair reached a filtered state in this pipeline: no exposure-to-answer figures\n";
    return o.str();
  }
  std::snprintf(buf, sizeof buf, "  sustained rate: %.2f filtered states (pairs) per second\n",
                r.states_per_s);
  o << buf;
  std::snprintf(buf, sizeof buf, "  %-48s %8s %8s %8s\n", "", "median", "p99", "max");
  o << buf;
  auto row = [&](const char* name, const Percentiles& p) {
    std::snprintf(buf, sizeof buf, "  %-48s %8.2f %8.2f %8.2f\n", name, p.p50, p.p99, p.max);
    o << buf;
  };
  row("exposure -> both frames at arucostereo", r.transfer_ms);
  row("exposure -> filtered state (posefilter out)", r.state_ms);
  row("exposure -> first RSI answer using the pair", r.answer_ms);
  row("frames in -> filtered state (processing)", r.processing_ms);
  row("state out -> first RSI answer (next cycle)", r.wait_ms);
  row("frames in -> first RSI answer (beyond transfer)", r.beyond_ms);
  return o.str();
}

}  // namespace sg
