#include "rsi/krc4_sim.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sched.h>
#include <strings.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <memory>
#include <sstream>
#include <stdexcept>

#include <pugixml.hpp>

#include "core/cpu_affinity.h"
#include "core/kuka_rotation.h"
#include "core/pose_csv.h"
#include "core/udp_recv.h"

namespace sg {
namespace {

int64_t NowNs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

int64_t RealNs() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);  // the clock of SO_TIMESTAMPNS
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

timespec ToTimespec(int64_t ns) {
  timespec ts;
  ts.tv_sec = static_cast<time_t>(ns / 1000000000);
  ts.tv_nsec = static_cast<long>(ns % 1000000000);
  return ts;
}

uint64_t ParseU64(const std::string& s, const std::string& item) {
  size_t pos = 0;
  unsigned long long v = 0;
  try {
    if (s.empty() || s[0] == '-') throw std::invalid_argument(s);
    v = std::stoull(s, &pos);
  } catch (const std::exception&) {
    pos = std::string::npos;
  }
  if (pos != s.size()) throw std::invalid_argument("bad cycle set item '" + item + "'");
  return v;
}

// Damages a telegram in one of five ways (rotating), each one a telegram RSI never sends.
std::string Corrupt(const std::string& wire, uint64_t n, std::mt19937_64& rng) {
  std::string out = wire;
  switch (n % 5) {
    case 0:  // truncated
      out.resize(out.size() / 2);
      break;
    case 1: {  // wrong Type
      size_t at = out.find("KUKA");
      if (at != std::string::npos) out.replace(at, 4, "KUKX");
      break;
    }
    case 2: {  // a non-numeric value
      size_t at = out.find_first_of("0123456789", out.find('>'));
      if (at != std::string::npos) out[at] = 'x';
      break;
    }
    case 3: {  // no IPOC
      size_t b = out.find("<IPOC>"), e = out.find("</IPOC>");
      if (b != std::string::npos && e != std::string::npos) out.erase(b, e + 7 - b);
      break;
    }
    default:  // random bytes
      for (char& c : out) c = static_cast<char>(rng());
  }
  return out;
}

// Puts the calling thread's scheduling and memory locking back when Run() returns (the emulator
// may run inside a test program).
struct RealtimeScope {
  bool sched_changed = false, locked = false, pinned = false;
  int policy = SCHED_OTHER;
  sched_param param{};
  cpu_set_t cpus{};
  ~RealtimeScope() {
    if (sched_changed) sched_setscheduler(0, policy, &param);
    if (locked) munlockall();
    if (pinned) sched_setaffinity(0, sizeof(cpus), &cpus);
  }
};

const char* const kFaultNames[] = {"drop", "duplicate", "reorder", "corrupt", "burst", "ipoc-jump"};

}  // namespace

CycleSet CycleSet::Parse(const std::string& spec) {
  CycleSet s;
  std::stringstream ss(spec);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    if (item[0] == '%') {
      uint64_t n = ParseU64(item.substr(1), item);
      if (n == 0) throw std::invalid_argument("'" + item + "': every 0th cycle");
      s.every_.push_back(n);
    } else if (item[0] == 'p') {
      size_t pos = 0;
      double p = -1;
      try {
        p = std::stod(item.substr(1), &pos);
      } catch (const std::exception&) {
        pos = 0;
      }
      if (pos != item.size() - 1 || !(p >= 0 && p <= 1))
        throw std::invalid_argument("'" + item + "': a probability is p0..p1");
      s.prob_ = p;
    } else {
      size_t dash = item.find('-');
      uint64_t a = ParseU64(item.substr(0, dash), item);
      uint64_t b = dash == std::string::npos ? a : ParseU64(item.substr(dash + 1), item);
      if (b < a) throw std::invalid_argument("'" + item + "': range ends before it starts");
      s.ranges_.push_back({a, b});
    }
  }
  return s;
}

bool CycleSet::Contains(uint64_t cycle, std::mt19937_64& rng) const {
  for (const auto& r : ranges_)
    if (cycle >= r.first && cycle <= r.second) return true;
  for (uint64_t n : every_)
    if (cycle > 0 && cycle % n == 0) return true;
  if (prob_ > 0) return std::uniform_real_distribution<double>(0, 1)(rng) < prob_;
  return false;
}

const char* Krc4SimStopName(Krc4SimStop s) {
  switch (s) {
    case Krc4SimStop::kDone:
      return "done";
    case Krc4SimStop::kInterrupted:
      return "interrupted";
    case Krc4SimStop::kRsiTimeout:
      return "RSITimeout";
    case Krc4SimStop::kProtocolError:
      return "protocol-error";
    case Krc4SimStop::kPoscorrMon:
      return "POSCORRMON";
    case Krc4SimStop::kStopObject:
      return "STOP";
    case Krc4SimStop::kError:
      return "error";
  }
  return "?";
}

Krc4Sim::Krc4Sim(Krc4SimOptions options) : opt_(std::move(options)) {}
Krc4Sim::~Krc4Sim() = default;

std::array<double, 6> Krc4Sim::ApplyCorrection(const std::array<double, 6>& start,
                                               const std::array<double, 6>& corr) {
  Eigen::Matrix3d r = RotationFromAbc({corr[3], corr[4], corr[5]}) *
                      RotationFromAbc({start[3], start[4], start[5]});
  KukaAbc abc = AbcFromRotation(r);
  return {start[0] + corr[0], start[1] + corr[1], start[2] + corr[2],
          abc.a_deg + 0.0,    abc.b_deg + 0.0,    abc.c_deg + 0.0};  // + 0.0: no "-0"
}

Krc4SimResult Krc4Sim::Run() {
  Krc4SimResult res;
  auto fail = [&res](Krc4SimStop why, std::string msg) {
    res.stop = why;
    res.message = std::move(msg);
    return res;
  };
  const RsiConfig& cfg = opt_.config;
  if (opt_.cycle_ms != 4 && opt_.cycle_ms != 12)
    return fail(Krc4SimStop::kError, "cycle must be 4 ms (#IPO_FAST) or 12 ms (#IPO)");
  if (opt_.timeout < 1) return fail(Krc4SimStop::kError, "Timeout must be at least 1");
  if (opt_.precision < 1 || opt_.precision > 32)
    return fail(Krc4SimStop::kError, "Precision must be 1..32 (the ETHERNET object's range)");
  // Rounding to Precision decimals (beyond 15 a double has nothing left to round).
  const double scale = std::pow(10.0, std::min(opt_.precision, 15));
  auto round_sent = [scale](double v) { return std::round(v * scale) / scale + 0.0; };
  std::vector<std::pair<uint64_t, double>> stop_script = opt_.stop_input;
  std::stable_sort(stop_script.begin(), stop_script.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  size_t next_stop = 0;
  double stop_level = 0;
  const RsiCodec rob = RobCodec(cfg);
  const RsiCodec sen = SenCodec(cfg);
  const RsiLayout& sl = rob.layout();
  const RsiLayout& rl = sen.layout();
  const auto rist = RsiCartesianFields(sl, "RIst");
  const auto rsol = RsiCartesianFields(sl, "RSol");
  const auto rkorr = RsiCartesianFields(rl, "RKorr");
  const int delay_field = sl.Find("Delay.D");

  struct Change {
    uint64_t cycle;
    int field;
    double value;
  };
  std::vector<Change> changes;
  for (const auto& in : opt_.inputs) {
    int f = sl.Find(in.key);
    if (f < 0 || sl.fields[f].internal || sl.fields[f].type == RsiType::kString)
      return fail(Krc4SimStop::kError,
                  "input '" + in.key + "' is not a numeric SEND element of " + cfg.path);
    changes.push_back({in.cycle, f, in.value});
  }
  std::stable_sort(changes.begin(), changes.end(),
                   [](const Change& a, const Change& b) { return a.cycle < b.cycle; });

  // Socket: bound locally, sends only to the sensor.
  sockaddr_in dest{}, local{};
  dest.sin_family = local.sin_family = AF_INET;
  dest.sin_port = htons(opt_.sensor_port);
  local.sin_port = htons(opt_.bind_port);
  if (inet_pton(AF_INET, opt_.sensor_host.c_str(), &dest.sin_addr) != 1)
    return fail(Krc4SimStop::kError, "sensor address '" + opt_.sensor_host + "' is not IPv4");
  if (inet_pton(AF_INET, opt_.bind_host.c_str(), &local.sin_addr) != 1)
    return fail(Krc4SimStop::kError, "bind address '" + opt_.bind_host + "' is not IPv4");
  int fd = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return fail(Krc4SimStop::kError, std::string("socket: ") + std::strerror(errno));
  std::unique_ptr<int, void (*)(int*)> fd_guard(&fd, [](int* p) { close(*p); });
  if (bind(fd, reinterpret_cast<sockaddr*>(&local), sizeof local) != 0)
    return fail(Krc4SimStop::kError, "bind " + opt_.bind_host + ":" +
                                         std::to_string(opt_.bind_port) + ": " +
                                         std::strerror(errno));

  EnableReceiveTimestamps(fd);  // else: time of reading

  std::unique_ptr<PoseCsvWriter> csv;
  // Pose columns: the actual pose (RIst) at the row's IPOC; cmd_*: the commanded pose (RSol)
  // this cycle's answer sets, start + corr_* (sent in the next telegram).
  std::vector<std::string> extra_cols = {"cycle",  "ipoc",   "answer",  "answer_us", "delay",
                                         "corr_x", "corr_y", "corr_z",  "corr_a",    "corr_b",
                                         "corr_c", "cmd_x",  "cmd_y",   "cmd_z",     "cmd_a",
                                         "cmd_b",  "cmd_c",  "clamped", "fault"};
  std::vector<int> csv_inputs, csv_outputs;
  for (size_t i = 0; i < sl.size(); ++i)
    if (!sl.fields[i].internal && sl.fields[i].type != RsiType::kString) {
      csv_inputs.push_back(static_cast<int>(i));
      extra_cols.push_back("send." + sl.fields[i].key);
    }
  for (size_t i = 0; i < rl.size(); ++i)
    if (rl.fields[i].type != RsiType::kString) {
      csv_outputs.push_back(static_cast<int>(i));
      extra_cols.push_back("recv." + rl.fields[i].key);
    }
  if (!opt_.csv_path.empty()) {
    try {
      csv = std::make_unique<PoseCsvWriter>(opt_.csv_path, extra_cols);
    } catch (const std::exception& e) {
      return fail(Krc4SimStop::kError, e.what());
    }
    csv->set_flush_every_row(false);
  }

  std::unique_ptr<RobotModel> robot;
  try {
    robot = std::make_unique<RobotModel>(opt_.robot, opt_.cycle_ms / 1000.0, opt_.start_pose);
  } catch (const std::invalid_argument& e) {
    return fail(Krc4SimStop::kError, e.what());
  }

  std::mt19937_64 rng(opt_.random_seed);
  const int64_t period_ns = static_cast<int64_t>(opt_.cycle_ms) * 1000000;
  const uint64_t reserve = opt_.cycles ? std::min<uint64_t>(opt_.cycles, 1u << 22) : 1u << 16;
  res.answer_us.reserve(reserve);
  res.send_late_us.reserve(reserve);

  // Real time last, after the buffers above are allocated: MCL_CURRENT locks what the loop uses
  // (MCL_FUTURE could make later allocations fail under a small RLIMIT_MEMLOCK).
  RealtimeScope rt;
  if (opt_.realtime) {
    rt.policy = sched_getscheduler(0);
    sched_getparam(0, &rt.param);
    sched_param sp{};
    sp.sched_priority = opt_.rt_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) {
      rt.sched_changed = true;
      res.realtime_note = "SCHED_FIFO priority " + std::to_string(opt_.rt_priority);
    } else {
      res.realtime_note = std::string("normal scheduling (SCHED_FIFO refused: ") +
                          std::strerror(errno) + "; run as root or with CAP_SYS_NICE / rtprio)";
    }
    if (opt_.cpu >= 0) {
      const int err =
          sched_getaffinity(0, sizeof(rt.cpus), &rt.cpus) == 0 ? PinThisThread(opt_.cpu) : errno;
      rt.pinned = err == 0;
      res.realtime_note += rt.pinned ? ", on CPU " + std::to_string(opt_.cpu)
                                     : ", CPU " + std::to_string(opt_.cpu) + " refused (" +
                                           std::string(std::strerror(err)) + ")";
    }
    if (mlockall(MCL_CURRENT) == 0)
      rt.locked = true;
    else
      res.realtime_note += ", memory not locked (" + std::string(std::strerror(errno)) + ")";
  } else {
    res.realtime_note = "normal scheduling (real time not requested)";
  }

  RsiValues send_values, effective, last_ok;
  send_values.Reset(sl);
  effective.Reset(rl);
  last_ok.Reset(rl);
  RsiTelegram answer;
  answer.values.Reset(rl);
  RsiTelegram parsed;
  std::string wire, damaged, held, reason;
  // The last burst_size - 1 telegrams, a ring indexed by cycle, for bursts.
  std::vector<std::string> history(static_cast<size_t>(std::max(opt_.burst_size - 1, 1)));
  bool have_held = false;
  std::vector<char> buf(65536);
  std::array<double, 6> corr{}, pose = opt_.start_pose;  // pose: RSol of the next telegram
  uint64_t late_consec = 0, late_consec_sensor = 0;      // all late cycles in a row; not late_host
  uint64_t ipoc_offset = 0;
  size_t next_change = 0;
  const int64_t t0 = NowNs() + 2 * period_ns;
  // IPOC = the CLOCK_MONOTONIC millisecond at which the telegram is due (cell-report matches
  // robot poses to camera instants by it).
  const uint64_t ipoc0 = opt_.ipoc_start ? opt_.ipoc_start : static_cast<uint64_t>(t0 / 1000000);

  for (uint64_t k = 0; opt_.cycles == 0 || k < opt_.cycles; ++k) {
    if (stop_.load()) {
      res.stop = Krc4SimStop::kInterrupted;
      break;
    }
    const int64_t t_send = t0 + static_cast<int64_t>(k) * period_ns;
    int64_t wake = t_send;  // a stall of this emulator (--stall) wakes it that much later
    if (!opt_.stall.empty() && opt_.stall.Contains(k, rng)) {
      ++res.stalls;
      wake += int64_t{opt_.stall_ms} * 1000000;
    }
    const timespec ts = ToTimespec(wake);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR && !stop_.load())
      ;
    if (stop_.load()) {
      res.stop = Krc4SimStop::kInterrupted;
      break;
    }
    int64_t now = NowNs();
    res.send_late_us.push_back(static_cast<double>(now - t_send) / 1000.0);
    const bool host_behind = now - t_send >= period_ns / 2;
    res.cycles = k + 1;

    // The Rob telegram: pose, Delay (late answers so far), scripted inputs.
    std::string fault;
    if (opt_.ipoc_jump.Contains(k, rng)) {
      ipoc_offset += opt_.ipoc_jump_ms;
      ++res.ipoc_jumps;
      fault = "ipoc-jump";
    }
    const uint64_t ipoc = ipoc0 + k * static_cast<uint64_t>(opt_.cycle_ms) + ipoc_offset;
    while (next_change < changes.size() && changes[next_change].cycle <= k) {
      send_values.num[changes[next_change].field] = changes[next_change].value;
      ++next_change;
    }
    const std::array<double, 6> actual = robot->Step(pose);  // where the robot is now
    for (int a = 0; a < 6; ++a) {
      if (rist[a] >= 0) send_values.num[rist[a]] = round_sent(actual[a]);
      if (rsol[a] >= 0) send_values.num[rsol[a]] = round_sent(pose[a]);
    }
    if (delay_field >= 0) send_values.num[delay_field] = static_cast<double>(res.late);
    if (!rob.Build(send_values, ipoc, &wire, opt_.notation, &reason))
      return fail(Krc4SimStop::kError, "cannot build the Rob telegram: " + reason);

    auto send = [&](const std::string& bytes) {
      if (sendto(fd, bytes.data(), bytes.size(), 0, reinterpret_cast<sockaddr*>(&dest),
                 sizeof dest) >= 0)
        ++res.sent;
    };
    bool sent_current = false;
    int64_t t_sent = 0;
    auto add_fault = [&fault](const char* f) {
      if (!fault.empty()) fault += '+';
      fault += f;
    };
    if (opt_.drop.Contains(k, rng)) {
      ++res.dropped;
      add_fault(kFaultNames[0]);
    } else {
      if (opt_.burst.Contains(k, rng) && k > 0) {
        // The previous telegrams, oldest first (re-sent as they were built).
        uint64_t n = std::min<uint64_t>(k, static_cast<uint64_t>(std::max(opt_.burst_size - 1, 0)));
        for (uint64_t i = k - n; i < k; ++i) send(history[i % history.size()]);
        res.burst_extra += n;
        add_fault(kFaultNames[4]);
      }
      const std::string* out = &wire;
      if (opt_.corrupt.Contains(k, rng)) {
        damaged = Corrupt(wire, res.corrupted, rng);
        out = &damaged;
        ++res.corrupted;
        add_fault(kFaultNames[3]);
      }
      if (opt_.reorder.Contains(k, rng) && !have_held) {
        held = *out;  // sent after the next cycle's telegram
        have_held = true;
        ++res.reordered;
        add_fault(kFaultNames[2]);
      } else {
        send(*out);
        t_sent = NowNs();
        sent_current = true;
        if (opt_.duplicate.Contains(k, rng)) {
          send(*out);
          ++res.duplicated;
          add_fault(kFaultNames[1]);
        }
        if (have_held) {
          send(held);
          have_held = false;
        }
      }
    }
    history[k % history.size()] = wire;  // assign: reuses the slot's buffer

    // Answers until the next cycle starts. Arrival is the kernel's receive time stamp, so an
    // answer that arrived in time counts as on time even if this process ran late.
    const int64_t t_end = t_send + period_ns;
    const int64_t real_minus_mono = RealNs() - NowNs();
    bool got = false;
    double answer_us = -1;
    const bool lose = !opt_.lose_answer.empty() && opt_.lose_answer.Contains(k, rng);
    for (;;) {
      for (;;) {  // everything queued, without blocking
        sockaddr_in from{};
        int64_t rx_real = 0;
        ssize_t n = ReceiveWithTimestamp(fd, buf.data(), buf.size(), 0, &from, &rx_real);
        if (n < 0) break;
        int64_t t_recv = rx_real ? rx_real - real_minus_mono : 0;
        if (t_recv == 0) t_recv = NowNs();
        if (from.sin_addr.s_addr != dest.sin_addr.s_addr || from.sin_port != dest.sin_port) {
          ++res.foreign;
          continue;
        }
        RsiReject rj = sen.Parse(std::string_view(buf.data(), static_cast<size_t>(n)), &parsed,
                                 &reason, RsiParseOptions{true});
        if (rj != RsiReject::kNone) {
          ++res.protocol_errors;
          if (!opt_.protocol_errors_are_late) {
            res.stop = Krc4SimStop::kProtocolError;
            res.message = "protocol error in the answer during cycle " + std::to_string(k) +
                          " (IPOC " + std::to_string(ipoc) + "): " + RsiRejectName(rj) + ": " +
                          reason;
          }
          continue;
        }
        if (parsed.ipoc != ipoc || !sent_current || t_recv >= t_end) {
          ++res.wrong_ipoc;
          if (parsed.ipoc >= ipoc0 && parsed.ipoc <= ipoc)
            ++res.stale_answers;  // late, or the answer to a stale or held-back copy
          else
            ++res.unknown_ipoc;
        } else if (got) {
          ++res.extra_answers;
        } else if (lose) {
          ++res.lost_answers;  // as if it never arrived: the cycle is late
        } else {
          got = true;
          answer_us = static_cast<double>(t_recv - t_sent) / 1000.0;
          std::swap(answer, parsed);
        }
      }
      if (res.stop == Krc4SimStop::kProtocolError) break;
      now = NowNs();
      if (now >= t_end || stop_.load()) break;
      pollfd p{fd, POLLIN, 0};
      timespec wait = ToTimespec(t_end - now);
      ppoll(&p, 1, &wait, nullptr);  // timeout, data or EINTR: drain, then re-check the clock
    }
    if (stop_.load() && !got) {  // interrupted mid-cycle: not RSI's late cycle
      res.stop = Krc4SimStop::kInterrupted;
      break;
    }

    // RSI's view of the cycle: on time, or late with HOLDON per RECEIVE element.
    if (cfg.only_send) {
      got = false;
    } else if (got) {
      ++res.on_time;
      res.answer_us.push_back(answer_us);
      late_consec = 0;
      late_consec_sensor = 0;
      last_ok.num = answer.values.num;
      last_ok.text = answer.values.text;
      effective.num = answer.values.num;
    } else {
      ++res.late;
      ++late_consec;
      res.max_consecutive_late = std::max(res.max_consecutive_late, late_consec);
      if (host_behind)
        ++res.late_host;
      else
        ++late_consec_sensor;
      for (size_t i = 0; i < rl.size(); ++i)
        effective.num[i] = rl.fields[i].holdon ? last_ok.num[i] : 0.0;
    }

    // POSCORR clamps the total correction silently; POSCORRMON watches what POSCORR lets through
    // (the overall correction) and stops RSI beyond its limit, before the robot moves there.
    std::array<double, 6> req{}, applied{};
    bool clamped = false;
    for (int a = 0; a < 6; ++a) {
      double v = rkorr[a] >= 0 ? effective.num[rkorr[a]] : 0.0;
      req[a] = opt_.relative ? corr[a] + v : v;
      double lo = a < 3 ? opt_.poscorr_lower_mm[a] : -opt_.poscorr_max_rot_deg;
      double hi = a < 3 ? opt_.poscorr_upper_mm[a] : opt_.poscorr_max_rot_deg;
      applied[a] = std::clamp(req[a], lo, hi);
      if (applied[a] != req[a]) clamped = true;
    }
    bool mon_stop = false;
    if (!cfg.only_send) {
      double trans =
          std::sqrt(applied[0] * applied[0] + applied[1] * applied[1] + applied[2] * applied[2]);
      double rot = std::max({std::fabs(applied[3]), std::fabs(applied[4]), std::fabs(applied[5])});
      if ((opt_.poscorrmon_trans_mm > 0 && trans > opt_.poscorrmon_trans_mm) ||
          (opt_.poscorrmon_rot_deg > 0 && rot > opt_.poscorrmon_rot_deg)) {
        mon_stop = true;
        std::ostringstream m;
        m << "POSCORRMON: overall correction " << trans << " mm / " << rot
          << " deg exceeds the limit " << opt_.poscorrmon_trans_mm << " mm / "
          << opt_.poscorrmon_rot_deg << " deg at cycle " << k << " (IPOC " << ipoc
          << "); the smartPAD shows a POSCORRMON message and the robot stops";
        res.stop = Krc4SimStop::kPoscorrMon;
        res.message = m.str();
      }
    }
    if (!mon_stop && !cfg.only_send) {
      corr = applied;
      if (clamped) ++res.clamped_cycles;
      pose = ApplyCorrection(opt_.start_pose, corr);
    } else {
      clamped = false;
    }

    if (csv) {
      PoseRow row;
      row.t_ns = k * static_cast<uint64_t>(period_ns);
      row.valid = true;
      row.position_mm = {actual[0], actual[1], actual[2]};
      Eigen::Quaterniond q = QuaternionFromAbc({actual[3], actual[4], actual[5]});
      row.orientation = {q.w(), q.x(), q.y(), q.z()};
      std::vector<std::string> ex;
      ex.reserve(extra_cols.size());
      char num[40];
      auto fmt = [&num](double v) {
        size_t n = FormatRsiDouble(v, num, sizeof num);
        return std::string(num, n);
      };
      ex.push_back(std::to_string(k));
      ex.push_back(std::to_string(ipoc));
      ex.push_back(cfg.only_send ? "none" : got ? "ok" : "late");
      ex.push_back(got ? fmt(answer_us) : std::string());
      ex.push_back(std::to_string(res.late));
      for (double c : corr) ex.push_back(fmt(c));
      for (double c : pose) ex.push_back(fmt(c));
      ex.push_back(clamped ? "1" : "0");
      ex.push_back(fault);
      for (int i : csv_inputs) ex.push_back(fmt(send_values.num[i]));
      for (int i : csv_outputs) ex.push_back(fmt(effective.num[i]));
      if (!csv->Write(row, ex)) return fail(Krc4SimStop::kError, csv->error());
    }

    if (res.stop == Krc4SimStop::kProtocolError || mon_stop) break;
    // The STOP object, evaluated with this cycle's signal flow: a rising edge ends RSI_MOVECORR.
    bool edge = false;
    while (next_stop < stop_script.size() && stop_script[next_stop].first <= k) {
      const double v = stop_script[next_stop++].second;
      if (v != 0 && stop_level == 0 && k > 0) edge = true;
      stop_level = v;
    }
    if (edge) {
      res.stop = Krc4SimStop::kStopObject;
      res.message =
          "RSI_MOVECORR ended by the STOP object (ExitMoveCorr): rising edge of its "
          "input at cycle " +
          std::to_string(k) + " (IPOC " + std::to_string(ipoc) + ")";
      break;
    }
    const uint64_t counter =
        opt_.timeout_consecutive ? late_consec_sensor : res.late - res.late_host;
    if (!cfg.only_send && counter >= static_cast<uint64_t>(opt_.timeout)) {
      res.stop = Krc4SimStop::kRsiTimeout;
      res.message = "RSITimeout: " + std::to_string(counter) +
                    (opt_.timeout_consecutive ? " consecutive" : "") +
                    " late cycles (ETHERNET Timeout " + std::to_string(opt_.timeout) +
                    ") at cycle " + std::to_string(k) + ", IPOC " + std::to_string(ipoc) +
                    ". The smartPAD shows KSS29002 \"Signal flow (running): Object ETHERNET1 "
                    "returns error RSIBad\" (RSI 3.x; RSI 4.x may say RSITimeout instead of "
                    "RSIBad) and the robot stops";
      break;
    }
  }
  if (csv && !csv->Flush()) return fail(Krc4SimStop::kError, csv->error());
  if (res.stop == Krc4SimStop::kDone && stop_.load()) res.stop = Krc4SimStop::kInterrupted;
  res.correction = corr;
  res.final_pose = pose;
  res.final_actual = robot->actual();
  res.last_answer = last_ok.num;
  return res;
}

void ReadRsiContextEthernet(const std::string& path, int* precision, int* timeout) {
  pugi::xml_document doc;
  const pugi::xml_parse_result ok = doc.load_file(path.c_str());
  if (!ok) throw std::runtime_error(path + ": not an RSI context: " + ok.description());
  auto same = [](const char* a, const char* b) { return strcasecmp(a, b) == 0; };
  // RSI 4.x: <RsiObject ObjType="Ethernet">; RSI 3.x: <RSIObject ObjType="ETHERNET">.
  pugi::xml_node eth = doc.find_node([&](const pugi::xml_node& n) {
    return same(n.name(), "RsiObject") && same(n.attribute("ObjType").value(), "Ethernet");
  });
  if (!eth) throw std::runtime_error(path + ": no ETHERNET object in this RSI context");
  for (pugi::xml_node p : eth.child("Parameters").children("Parameter")) {
    const char* name = p.attribute("Name").value();
    int* out = same(name, "Precision") ? precision : same(name, "Timeout") ? timeout : nullptr;
    if (!out) continue;
    char* end = nullptr;
    const long v = std::strtol(p.attribute("ParamValue").value(), &end, 10);
    if (end == p.attribute("ParamValue").value() || *end != '\0' || v < 1 || v > 1000000)
      throw std::runtime_error(path + ": ETHERNET " + name + " = '" +
                               p.attribute("ParamValue").value() + "' is not a usable value");
    *out = static_cast<int>(v);
  }
}

std::string FormatKrc4SimSummary(const Krc4SimOptions& o, const Krc4SimResult& r, bool machine) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(3);
  const double p50 = Percentile(r.answer_us, 50), p99 = Percentile(r.answer_us, 99),
               p999 = Percentile(r.answer_us, 99.9), pmax = Percentile(r.answer_us, 100);
  const double j99 = Percentile(r.send_late_us, 99), jmax = Percentile(r.send_late_us, 100);
  if (machine) {
    auto kv = [&s](const char* k, auto v) { s << k << '=' << v << '\n'; };
    kv("result", Krc4SimStopName(r.stop));
    kv("cycles", r.cycles);
    kv("cycle_ms", o.cycle_ms);
    kv("mode", o.relative ? "relative" : "absolute");
    kv("dead_time_cycles", o.robot.dead_time_cycles);
    kv("drive_bandwidth_hz", o.robot.bandwidth_hz);
    kv("drive_damping", o.robot.damping);
    kv("follow_delay_ms", RobotFollowDelayS(o.robot, o.cycle_ms / 1000.0) * 1e3);
    kv("precision", o.precision);
    kv("sent", r.sent);
    kv("on_time", r.on_time);
    kv("late", r.late);
    kv("late_host", r.late_host);
    kv("max_consecutive_late", r.max_consecutive_late);
    kv("wrong_ipoc", r.wrong_ipoc);
    kv("stale_answers", r.stale_answers);
    kv("unknown_ipoc", r.unknown_ipoc);
    kv("extra_answers", r.extra_answers);
    kv("foreign", r.foreign);
    kv("protocol_errors", r.protocol_errors);
    kv("dropped", r.dropped);
    kv("lost_answers", r.lost_answers);
    kv("duplicated", r.duplicated);
    kv("reordered", r.reordered);
    kv("corrupted", r.corrupted);
    kv("burst_extra", r.burst_extra);
    kv("ipoc_jumps", r.ipoc_jumps);
    kv("stalls", r.stalls);
    kv("clamped_cycles", r.clamped_cycles);
    kv("answer_us_p50", p50);
    kv("answer_us_p99", p99);
    kv("answer_us_p999", p999);
    kv("answer_us_max", pmax);
    kv("send_late_us_p99", j99);
    kv("send_late_us_max", jmax);
    static const char* const ax[6] = {"x", "y", "z", "a", "b", "c"};
    for (int a = 0; a < 6; ++a) s << "corr_" << ax[a] << '=' << r.correction[a] << '\n';
    for (int a = 0; a < 6; ++a) s << "pose_" << ax[a] << '=' << r.final_pose[a] << '\n';
    for (int a = 0; a < 6; ++a) s << "rist_" << ax[a] << '=' << r.final_actual[a] << '\n';
    return s.str();
  }
  s << "krc4-sim: " << r.cycles << " cycles at " << o.cycle_ms << " ms ("
    << static_cast<double>(r.cycles) * o.cycle_ms / 1000.0 << " s), RSI_ON("
    << (o.relative ? "#RELATIVE" : "#ABSOLUTE") << "), config " << o.config.path << ", sensor "
    << o.sensor_host << ":" << o.sensor_port << "\n";
  s << "  robot      : " << RobotModel::Describe(o.robot, o.cycle_ms / 1000.0)
    << "; RIst / RSol sent to " << o.precision << " decimal" << (o.precision > 1 ? "s" : "")
    << " (ETHERNET Precision)\n";
  s << "  timing     : " << r.realtime_note << "; own send lateness p99 " << j99 << " us, max "
    << jmax << " us\n";
  s << "  telegrams  : " << r.sent << " sent; faults injected: " << r.dropped << " dropped, "
    << r.duplicated << " duplicated, " << r.reordered << " reordered, " << r.corrupted
    << " corrupted, " << r.burst_extra << " extra in bursts, " << r.ipoc_jumps << " IPOC jumps, "
    << r.stalls << " stalls of this emulator, " << r.lost_answers << " answers lost\n";
  if (o.config.only_send) {
    s << "  answers    : ONLYSEND=TRUE, none expected\n";
  } else {
    s << "  answers    : " << r.on_time << " on time, " << r.late << " late (" << r.late_host
      << " sent behind time by this host, not counted towards RSITimeout; max "
      << r.max_consecutive_late << " in a row; ETHERNET Timeout " << o.timeout
      << (o.timeout_consecutive ? " consecutive" : " cumulative") << "), " << r.wrong_ipoc
      << " with a wrong IPOC (" << r.stale_answers << " of earlier telegrams, " << r.unknown_ipoc
      << " never sent), " << r.extra_answers << " extra, " << r.foreign << " foreign, "
      << r.protocol_errors << " malformed\n";
    s << "  answer time: p50 " << p50 << " us, p99 " << p99 << " us, p99.9 " << p999 << " us, max "
      << pmax << " us\n";
  }
  s << "  correction : X " << r.correction[0] << " Y " << r.correction[1] << " Z "
    << r.correction[2] << " mm, A " << r.correction[3] << " B " << r.correction[4] << " C "
    << r.correction[5] << " deg; clamped by POSCORR in " << r.clamped_cycles << " cycles\n";
  s << "  final RSol : X " << r.final_pose[0] << " Y " << r.final_pose[1] << " Z "
    << r.final_pose[2] << " mm, A " << r.final_pose[3] << " B " << r.final_pose[4] << " C "
    << r.final_pose[5] << " deg\n";
  s << "  final RIst : X " << r.final_actual[0] << " Y " << r.final_actual[1] << " Z "
    << r.final_actual[2] << " mm, A " << r.final_actual[3] << " B " << r.final_actual[4] << " C "
    << r.final_actual[5] << " deg (actual)\n";
  s << "  result     : " << Krc4SimStopName(r.stop);
  if (!r.message.empty()) s << " — " << r.message;
  s << "\n";
  return s.str();
}

}  // namespace sg
