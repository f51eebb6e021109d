// krc4-sim (the built tool) against small in-test UDP sensors on loopback: a correct one, a silent
// one and a late one (RSITimeout), malformed answers (protocol error), POSCORR clamping and
// POSCORRMON, HOLDON semantics in both modes, Delay, input scripting and every fault option.
// Checks are on behaviour and counts that timing cannot change, not on timing itself.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>
#include <vector>

#include "core/pose_csv.h"
#include "rsi/rsi_config.h"
#include "rsi/telegram.h"
#include "sgtest.h"

namespace {

const std::string kIpocStart = "1000";

sg::RsiConfig Shipped() { return sg::LoadRsiConfig(SgSourcePath("rsi/sensorguide.xml")); }

// What the sensor saw of one datagram.
struct Seen {
  sg::RsiReject code;
  uint64_t ipoc;
  double delay;
  double engage;
  double rist_x, rsol_x;
};

// A sensor on 127.0.0.1: parses each Rob telegram and answers what `policy` returns (nothing for
// std::nullopt), after `delay_ms`.
class Responder {
 public:
  using Policy = std::function<std::optional<std::string>(const sg::RsiTelegram &, size_t n)>;

  explicit Responder(Policy policy, int delay_ms = 0)
      : cfg_(Shipped()), rob_(sg::RobCodec(cfg_)), policy_(std::move(policy)), delay_ms_(delay_ms) {
    fd_ = socket(AF_INET, SOCK_DGRAM, 0);
    ck_assert(fd_ >= 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ck_assert(bind(fd_, reinterpret_cast<sockaddr *>(&a), sizeof a) == 0);
    socklen_t len = sizeof a;
    getsockname(fd_, reinterpret_cast<sockaddr *>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this] { Loop(); });
  }
  ~Responder() {
    stop_ = true;
    thread_.join();
    close(fd_);
  }
  uint16_t port() const { return port_; }
  std::vector<Seen> seen() {
    std::lock_guard<std::mutex> l(mu_);
    return seen_;
  }

 private:
  void Loop() {
    std::vector<char> buf(70000);
    sg::RsiTelegram t;
    const int engage = rob_.layout().Find("Engage"), delay = rob_.layout().Find("Delay.D");
    const int rist_x = rob_.layout().Find("RIst.X"), rsol_x = rob_.layout().Find("RSol.X");
    while (!stop_) {
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 20) <= 0) continue;
      sockaddr_in from{};
      socklen_t flen = sizeof from;
      ssize_t n =
          recvfrom(fd_, buf.data(), buf.size(), 0, reinterpret_cast<sockaddr *>(&from), &flen);
      if (n < 0) continue;
      sg::RsiReject r = rob_.Parse(std::string_view(buf.data(), n), &t);
      size_t index;
      {
        std::lock_guard<std::mutex> l(mu_);
        const bool ok = r == sg::RsiReject::kNone;
        seen_.push_back({r, t.ipoc, ok ? t.values.num[delay] : -1, ok ? t.values.num[engage] : -1,
                         ok ? t.values.num[rist_x] : -1, ok ? t.values.num[rsol_x] : -1});
        index = seen_.size() - 1;
      }
      if (r != sg::RsiReject::kNone) continue;  // a sensor never answers a rejected telegram
      std::optional<std::string> answer = policy_(t, index);
      if (!answer) continue;
      if (delay_ms_) std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms_));
      sendto(fd_, answer->data(), answer->size(), 0, reinterpret_cast<sockaddr *>(&from), flen);
    }
  }

  sg::RsiConfig cfg_;
  sg::RsiCodec rob_;
  Policy policy_;
  int delay_ms_;
  int fd_ = -1;
  uint16_t port_ = 0;
  std::atomic<bool> stop_{false};
  std::mutex mu_;
  std::vector<Seen> seen_;
  std::thread thread_;
};

// A correct answer with RKorr = xyzabc and DiO = 1.
std::string Answer(uint64_t ipoc, std::array<double, 6> rkorr) {
  static const sg::RsiConfig cfg = Shipped();
  static const sg::RsiCodec sen = sg::SenCodec(cfg);
  sg::RsiValues v;
  v.Reset(sen.layout());
  auto idx = sg::RequireRsiCartesian(sen.layout(), "RKorr", "RECEIVE");
  for (int a = 0; a < 6; ++a) v.num[idx[a]] = rkorr[a];
  v.num[sen.layout().Find("DiO")] = 1;
  std::string out;
  ck_assert(sen.Build(v, ipoc, &out));
  return out;
}

uint64_t CycleOf(uint64_t ipoc) { return (ipoc - std::stoull(kIpocStart)) / 4; }

struct Run {
  int status = -1;
  std::string out, err;
  std::map<std::string, std::string> summary;
  std::vector<sg::PoseRow> rows;
  double num(const std::string &k) const {
    auto it = summary.find(k);
    ck_assert_msg(it != summary.end(), "summary lacks %s", k.c_str());
    return std::stod(it->second);
  }
};

Run RunSim(uint16_t port, std::vector<std::string> args, bool csv = true) {
  std::string dir = SgTempDir();
  const char *root = g_getenv("SG_BUILD_ROOT");
  ck_assert_msg(root != nullptr, "SG_BUILD_ROOT not set");
  std::vector<std::string> argv = {std::string(root) + "/tools/krc4-sim/krc4-sim",
                                   "--config",
                                   SgSourcePath("rsi/sensorguide.xml"),
                                   "--sensor",
                                   "127.0.0.1:" + std::to_string(port),
                                   "--ipoc-start",
                                   kIpocStart,
                                   "--summary",
                                   dir + "/summary.txt"};
  if (csv) argv.insert(argv.end(), {"--csv", dir + "/sim.csv"});
  // Later options override earlier ones (e.g. a test's own --config).
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char *> cargv;
  for (auto &a : argv) cargv.push_back(a.data());
  cargv.push_back(nullptr);
  Run r;
  gchar *out = nullptr, *err = nullptr;
  gint status = 0;
  GError *e = nullptr;
  ck_assert_msg(g_spawn_sync(nullptr, cargv.data(), nullptr, G_SPAWN_DEFAULT, nullptr, nullptr,
                             &out, &err, &status, &e),
                "spawn: %s", e ? e->message : "?");
  r.out = out ? out : "";
  r.err = err ? err : "";
  g_free(out);
  g_free(err);
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128;
  std::ifstream in(dir + "/summary.txt");
  std::string line;
  while (std::getline(in, line)) {
    size_t eq = line.find('=');
    if (eq != std::string::npos) r.summary[line.substr(0, eq)] = line.substr(eq + 1);
  }
  if (csv && r.status != 1) r.rows = sg::ReadPoseCsv(dir + "/sim.csv");
  return r;
}

}  // namespace

GST_START_TEST(test_correct_sensor) {
  // Absolute correction ramping in X by 0.1 mm per telegram, up to 20 mm.
  Responder sensor([](const sg::RsiTelegram &t, size_t) {
    double x = std::min(0.1 * (CycleOf(t.ipoc) + 1), 20.0);
    return Answer(t.ipoc, {x, -0.5, 1.0, 0.5, 0, 0});
  });
  // Precision 9: fine enough to see the robot's first micrometre of motion (test_precision).
  Run r = RunSim(sensor.port(), {"--cycles", "300", "--timeout", "300", "--precision", "9"});
  ck_assert_msg(r.status == 0, "status %d\n%s%s", r.status, r.out.c_str(), r.err.c_str());
  ck_assert(r.out.find("result     : done") != std::string::npos);
  ck_assert_int_eq(r.num("cycles"), 300);
  ck_assert_int_eq(r.num("on_time") + r.num("late"), 300);
  ck_assert_int_gt(r.num("on_time"), 0);
  ck_assert_int_eq(r.num("protocol_errors"), 0);
  // The robot model is on by default: 3 cycles of dead time, 10 Hz, damping 1.
  ck_assert_int_eq(r.num("dead_time_cycles"), 3);
  SG_ASSERT_NEAR(r.num("follow_delay_ms"), 12 + 1000 / (10 * M_PI), 1e-3);
  ck_assert(r.out.find("robot      : dead time 3 cycles (12 ms), drive 10 Hz") !=
            std::string::npos);
  // The sensor saw every IPOC once, advancing by the cycle time.
  auto seen = sensor.seen();
  ck_assert_int_eq(seen.size(), 300);
  for (size_t i = 0; i < seen.size(); ++i) {
    ck_assert_int_eq((int)seen[i].code, 0);
    ck_assert_uint_eq(seen[i].ipoc, 1000 + 4 * i);
    if (i) ck_assert(seen[i].delay >= seen[i - 1].delay);  // late cycles so far: never less
  }
  ck_assert(seen.back().delay <= r.num("late"));
  // CSV: one row per cycle; on-time rows carry the answer as the total correction (#ABSOLUTE);
  // cmd_* is the RSol this answer sets (sent in the next telegram), x..c the actual pose of the
  // row's own telegram (RIst).
  ck_assert_int_eq(r.rows.size(), 300);
  for (size_t i = 1; i < seen.size(); ++i)
    SG_ASSERT_NEAR(seen[i].rsol_x, std::stod(r.rows[i - 1].extra.at("cmd_x")), 1e-6);
  // Both are the same actual pose written to 6 decimals by two formatters, which may round a
  // value halfway between two last digits apart (504.69911 / 504.699109 seen once in CI).
  for (size_t i = 0; i < seen.size(); ++i)
    SG_ASSERT_NEAR(seen[i].rist_x, r.rows[i].position_mm.x, 1e-6 + 1e-12);
  int ok = 0;
  for (const auto &row : r.rows) {
    double cx = std::stod(row.extra.at("corr_x"));
    SG_ASSERT_NEAR(std::stod(row.extra.at("cmd_x")), 500 + cx, 1e-6);
    SG_ASSERT_NEAR(std::stod(row.extra.at("cmd_y")), std::stod(row.extra.at("corr_y")), 1e-6);
    uint64_t cycle = std::stoull(row.extra.at("cycle"));
    ck_assert_uint_eq(std::stoull(row.extra.at("ipoc")), 1000 + 4 * cycle);
    if (row.extra.at("answer") == "ok") {
      ++ok;
      SG_ASSERT_NEAR(cx, std::min(0.1 * (cycle + 1), 20.0), 1e-6);
      ck_assert(!row.extra.at("answer_us").empty());
    }
  }
  ck_assert_int_eq(ok, r.num("on_time"));
  // RIst stays exactly at the start until 3 telegrams after RSol first moved, then follows.
  size_t moved = 0;
  while (moved < seen.size() && seen[moved].rsol_x == 500) ++moved;
  ck_assert_int_lt(moved, 100);
  for (size_t i = 0; i < moved + 3; ++i) ck_assert(seen[i].rist_x == 500);
  ck_assert(seen[moved + 3].rist_x > 500);
  // Behind the command while it ramps, never past it (damping 1: no overshoot).
  for (size_t i = moved + 3; i < seen.size(); ++i) {
    ck_assert(seen[i].rist_x <= seen[i].rsol_x + 1e-9);
    if (i < 150) ck_assert(seen[i].rist_x < seen[i].rsol_x);
  }
  SG_ASSERT_NEAR(r.num("corr_x"), 20, 1e-6);
  SG_ASSERT_NEAR(r.num("pose_z"), 801, 1e-6);
  // 0.4 s after the ramp's end the actual pose has settled on the command.
  SG_ASSERT_NEAR(r.num("rist_x"), 520, 1e-3);
  SG_ASSERT_NEAR(r.num("rist_z"), 801, 1e-3);

  // Without drive lag RIst is RSol of `lag` telegrams before: --ideal-robot the same telegram's.
  for (int lag : {0, 1}) {
    Responder s2([](const sg::RsiTelegram &t, size_t) {
      double x = std::min(0.1 * (CycleOf(t.ipoc) + 1), 20.0);
      return Answer(t.ipoc, {x, 0, 0, 0, 0, 0});
    });
    std::vector<std::string> args = {"--cycles", "100", "--timeout", "300"};
    if (lag == 0)
      args.push_back("--ideal-robot");
    else
      args.insert(args.end(), {"--dead-time-cycles", "1", "--drive-bandwidth-hz", "0"});
    Run ideal = RunSim(s2.port(), args);
    ck_assert_msg(ideal.status == 0, "%s%s", ideal.out.c_str(), ideal.err.c_str());
    auto sn = s2.seen();
    ck_assert_int_eq(sn.size(), 100);
    for (size_t i = lag; i < sn.size(); ++i) SG_ASSERT_NEAR(sn[i].rist_x, sn[i - lag].rsol_x, 1e-9);
  }
}
GST_END_TEST;

GST_START_TEST(test_ipo_cycle_and_seconds) {
  Responder sensor([](const sg::RsiTelegram &t, size_t) {
    return Answer(t.ipoc, {1, 0, 0, 0, 0, 0});
  });
  Run r = RunSim(sensor.port(), {"--cycle-ms", "12", "--seconds", "0.6", "--timeout", "100"});
  ck_assert_msg(r.status == 0, "%s", r.out.c_str());
  ck_assert_int_eq(r.num("cycles"), 50);
  ck_assert_int_eq(r.num("cycle_ms"), 12);
  auto seen = sensor.seen();
  ck_assert_int_eq(seen.size(), 50);
  for (size_t i = 0; i < seen.size(); ++i) ck_assert_uint_eq(seen[i].ipoc, 1000 + 12 * i);
  ck_assert_uint_eq(r.rows[49].t_ns, 49ull * 12000000);
}
GST_END_TEST;

GST_START_TEST(test_silent_sensor_rsitimeout) {
  Responder sensor([](const sg::RsiTelegram &, size_t) { return std::nullopt; });
  Run r = RunSim(sensor.port(), {"--cycles", "1000", "--timeout", "25"});
  ck_assert_int_eq(r.status, 2);
  ck_assert_str_eq(r.summary["result"].c_str(), "RSITimeout");
  // Cycles this host itself sent behind time are late but not the sensor's (late_host).
  ck_assert_int_eq(r.num("late") - r.num("late_host"), 25);
  ck_assert_int_eq(r.num("cycles"), r.num("late"));
  ck_assert(r.out.find("RSITimeout: 25 late cycles") != std::string::npos);
  // What the operator sees on the smartPAD (RSIPI's hardware findings, RSI 3.x).
  ck_assert_msg(r.out.find("KSS29002 \"Signal flow (running): Object ETHERNET1 returns error "
                           "RSIBad\"") != std::string::npos,
                "%s", r.out.c_str());
  auto seen = sensor.seen();
  ck_assert_int_eq(seen.size(), r.num("cycles"));
  for (size_t i = 0; i < seen.size(); ++i) SG_ASSERT_NEAR(seen[i].delay, i, 0);  // all late
  // Robot never moved: no correction without answers.
  SG_ASSERT_NEAR(r.num("pose_x"), 500, 0);
}
GST_END_TEST;

GST_START_TEST(test_late_sensor_rsitimeout) {
  // Every answer comes 10 ms after its telegram: always after the 4 ms window.
  Responder sensor(
      [](const sg::RsiTelegram &t, size_t) {
        return Answer(t.ipoc, {5, 0, 0, 0, 0, 0});
      },
      10);
  Run r = RunSim(sensor.port(), {"--cycles", "1000", "--timeout", "30"});
  ck_assert_int_eq(r.status, 2);
  ck_assert_int_eq(r.num("late") - r.num("late_host"), 30);
  ck_assert_int_eq(r.num("on_time"), 0);
  ck_assert_int_gt(r.num("wrong_ipoc"), 0);  // the late answers arrive with an old IPOC
  ck_assert_int_eq(r.num("stale_answers"), r.num("wrong_ipoc"));
  ck_assert_int_eq(r.num("unknown_ipoc"), 0);
  SG_ASSERT_NEAR(r.num("corr_x"), 0, 0);
  // A sensor that answers promptly but with an IPOC the controller never sent: all late.
  Responder liar([](const sg::RsiTelegram &t, size_t) {
    return Answer(t.ipoc + 2, {5, 0, 0, 0, 0, 0});
  });
  Run l = RunSim(liar.port(), {"--cycles", "1000", "--timeout", "30"});
  ck_assert_int_eq(l.status, 2);
  ck_assert_int_eq(l.num("on_time"), 0);
  ck_assert_int_gt(l.num("unknown_ipoc"), 0);
  SG_ASSERT_NEAR(l.num("corr_x"), 0, 0);
}
GST_END_TEST;

GST_START_TEST(test_timeout_modes) {
  // Answers only even cycles: half of all cycles are late, never two in a row.
  Responder sensor([](const sg::RsiTelegram &t, size_t) -> std::optional<std::string> {
    if (CycleOf(t.ipoc) % 2) return std::nullopt;
    return Answer(t.ipoc, {1, 0, 0, 0, 0, 0});
  });
  Run cum = RunSim(sensor.port(), {"--cycles", "400", "--timeout", "20"}, false);
  ck_assert_int_eq(cum.status, 2);
  ck_assert_int_eq(cum.num("late") - cum.num("late_host"), 20);
  ck_assert_int_le(cum.num("cycles"), 40 + 2 * cum.num("late_host"));
  Run con = RunSim(sensor.port(),
                   {"--cycles", "200", "--timeout", "50", "--timeout-mode", "consecutive"}, false);
  ck_assert_msg(con.status == 0, "%s", con.out.c_str());
  ck_assert_int_ge(con.num("late"), 100);
}
GST_END_TEST;

GST_START_TEST(test_own_stall_is_not_the_sensors) {
  // A prompt sensor; the emulator itself stalls 200 ms before cycle 100 (a loaded host). The 50
  // cycles it then sends behind time are late (HOLDON, Delay) but the host's: with Timeout 20 the
  // run still ends normally, and the sensor's own record stays clean.
  Responder sensor([](const sg::RsiTelegram &t, size_t) {
    return Answer(t.ipoc, {1, 0, 0, 0, 0, 0});
  });
  Run r =
      RunSim(sensor.port(),
             {"--cycles", "300", "--timeout", "20", "--stall", "100", "--stall-ms", "200"}, false);
  ck_assert_msg(r.status == 0, "%s", r.out.c_str());
  ck_assert_int_eq(r.num("stalls"), 1);
  ck_assert_int_ge(r.num("late_host"), 45);
  ck_assert_int_lt(r.num("late") - r.num("late_host"), 20);
  ck_assert_int_eq(r.num("cycles"), 300);
  ck_assert(r.out.find("sent behind time by this host") != std::string::npos);
  // The same run without the stall: fewer cycles behind time.
  Run quiet = RunSim(sensor.port(), {"--cycles", "300", "--timeout", "20"}, false);
  ck_assert_int_eq(quiet.status, 0);
  ck_assert_int_eq(quiet.num("stalls"), 0);
  ck_assert_int_lt(quiet.num("late_host"), r.num("late_host"));
}
GST_END_TEST;

GST_START_TEST(test_protocol_errors) {
  {
    Responder sensor([](const sg::RsiTelegram &t, size_t) {
      std::string a = Answer(t.ipoc, {0, 0, 0, 0, 0, 0});
      return a.replace(a.find("SensorGuide"), 11, "Other");
    });
    Run r = RunSim(sensor.port(), {"--cycles", "100"});
    ck_assert_int_eq(r.status, 3);
    ck_assert_msg(r.out.find("wrong-type") != std::string::npos, "%s", r.out.c_str());
    ck_assert_int_le(r.num("cycles"), 100);
  }
  {
    Responder sensor([](const sg::RsiTelegram &t, size_t) {
      std::string a = Answer(t.ipoc, {0, 0, 0, 0, 0, 0});
      return a.erase(a.find(" C="), 8);  // RKorr.C missing
    });
    Run r = RunSim(sensor.port(), {"--cycles", "100"});
    ck_assert_int_eq(r.status, 3);
    ck_assert_msg(r.out.find("RKorr.C missing") != std::string::npos, "%s", r.out.c_str());
    // Counted as late instead, it ends in RSITimeout.
    Run l =
        RunSim(sensor.port(), {"--cycles", "100", "--timeout", "10", "--protocol-errors", "late"});
    ck_assert_int_eq(l.status, 2);
    ck_assert_int_ge(l.num("protocol_errors"), 5);
  }
}
GST_END_TEST;

GST_START_TEST(test_poscorr_limits) {
  Responder far([](const sg::RsiTelegram &t, size_t) {
    return Answer(t.ipoc, {200, -300, 10, 40, 0, -5});
  });
  Run r = RunSim(far.port(), {"--cycles", "50", "--timeout", "50", "--poscorrmon-trans", "0",
                              "--poscorrmon-rot", "0"});
  ck_assert_msg(r.status == 0, "%s", r.out.c_str());
  SG_ASSERT_NEAR(r.num("corr_x"), 150, 1e-9);
  SG_ASSERT_NEAR(r.num("corr_y"), -250, 1e-9);
  SG_ASSERT_NEAR(r.num("corr_z"), 10, 1e-9);
  SG_ASSERT_NEAR(r.num("corr_a"), 35, 1e-9);
  SG_ASSERT_NEAR(r.num("corr_c"), -5, 1e-9);
  int clamped_rows = 0;
  for (const auto &row : r.rows) clamped_rows += row.extra.at("clamped") == "1";
  ck_assert_int_eq(r.num("clamped_cycles"), clamped_rows);
  ck_assert_int_ge(clamped_rows, r.num("on_time"));
  // Own limits.
  Run own = RunSim(far.port(), {"--cycles", "50", "--timeout", "50", "--poscorr-upper", "100,100,5",
                                "--poscorr-lower", "-100,-100,-5", "--poscorr-rot", "2",
                                "--poscorrmon-trans", "0", "--poscorrmon-rot", "0"});
  SG_ASSERT_NEAR(own.num("corr_x"), 100, 1e-9);
  SG_ASSERT_NEAR(own.num("corr_z"), 5, 1e-9);
  SG_ASSERT_NEAR(own.num("corr_a"), 2, 1e-9);
  // POSCORRMON (default 340 mm / 32 deg) watches what POSCORR lets through: 1000 mm along X
  // is clamped to 150 mm and never trips it; towards a corner POSCORR passes 354 mm, which does.
  Responder along([](const sg::RsiTelegram &t, size_t) {
    return Answer(t.ipoc, {1000, 0, 0, 0, 0, 0});
  });
  Run clamp = RunSim(along.port(), {"--cycles", "50", "--timeout", "500"});
  ck_assert_msg(clamp.status == 0, "%s", clamp.out.c_str());
  SG_ASSERT_NEAR(clamp.num("corr_x"), 150, 1e-9);
  Responder wild([](const sg::RsiTelegram &t, size_t) {
    return Answer(t.ipoc, {1000, 1000, 1000, 0, 0, 0});
  });
  Run mon = RunSim(wild.port(), {"--cycles", "500", "--timeout", "500"});
  ck_assert_int_eq(mon.status, 4);
  ck_assert(mon.out.find("POSCORRMON: overall correction 353.5") != std::string::npos);
  SG_ASSERT_NEAR(mon.num("corr_x"), 0, 0);  // stopped before applying it
  Responder twist([](const sg::RsiTelegram &t, size_t) {
    return Answer(t.ipoc, {0, 0, 0, 0, 33, 0});  // inside POSCORR's 35 deg, past 32
  });
  Run rot = RunSim(twist.port(), {"--cycles", "500", "--timeout", "500"});
  ck_assert_int_eq(rot.status, 4);
}
GST_END_TEST;

GST_START_TEST(test_holdon) {
  // Answers the first 40 telegrams, then falls silent (the sensor stalls).
  auto stall = [](double x) {
    return [x](const sg::RsiTelegram &t, size_t n) -> std::optional<std::string> {
      if (n >= 40) return std::nullopt;
      return Answer(t.ipoc, {x, 0, 0, 0, 0, 0});
    };
  };
  Responder abs_sensor(stall(20));
  // #ABSOLUTE with HOLDON=1 (shipped): the robot holds its offset.
  Run hold = RunSim(abs_sensor.port(), {"--cycles", "100", "--timeout", "1000"});
  ck_assert_int_eq(hold.status, 0);
  ck_assert_int_gt(hold.num("on_time"), 0);
  SG_ASSERT_NEAR(hold.num("corr_x"), 20, 1e-9);
  const std::string rel_cfg = SgSourcePath("rsi/sensorguide-relative.xml");
  // HOLDON=0 with #ABSOLUTE: late cycles reset the correction to 0 (the jump the shipped
  // #ABSOLUTE file avoids).
  Responder abs_sensor2(stall(20));
  Run reset =
      RunSim(abs_sensor2.port(), {"--cycles", "100", "--timeout", "1000", "--config", rel_cfg});
  SG_ASSERT_NEAR(reset.num("corr_x"), 0, 0);
  // #RELATIVE with HOLDON=0 (shipped relative file): increments stop with the sensor.
  Responder rel_sensor(stall(0.5));
  Run rel = RunSim(rel_sensor.port(), {"--cycles", "100", "--timeout", "1000", "--config", rel_cfg,
                                       "--mode", "relative"});
  ck_assert_int_eq(rel.status, 0);
  SG_ASSERT_NEAR(rel.num("corr_x"), 0.5 * rel.num("on_time"), 1e-6);
  // #RELATIVE with HOLDON=1: the stalled sensor's last increment is re-applied every late cycle.
  Responder rel_sensor2(stall(0.5));
  Run runaway =
      RunSim(rel_sensor2.port(), {"--cycles", "100", "--timeout", "1000", "--mode", "relative"});
  size_t before_first = 0;
  while (before_first < runaway.rows.size() &&
         runaway.rows[before_first].extra.at("answer") != "ok")
    ++before_first;
  ck_assert_int_lt(before_first, 40);
  SG_ASSERT_NEAR(runaway.num("corr_x"), 0.5 * (100 - before_first), 1e-6);
}
GST_END_TEST;

GST_START_TEST(test_inputs_and_notation) {
  Responder sensor([](const sg::RsiTelegram &t, size_t) {
    return Answer(t.ipoc, {0, 0, 0, 0, 0, 0});
  });
  Run r = RunSim(sensor.port(), {"--cycles", "80", "--timeout", "1000", "--engage-at-cycle", "20",
                                 "--disengage-at-cycle", "60", "--notation", "elements", "--config",
                                 SgSourcePath("rsi/sensorguide-elements.xml"), "--cycle-ms", "4"});
  ck_assert_msg(r.status == 0, "%s%s", r.out.c_str(), r.err.c_str());
  auto seen = sensor.seen();
  ck_assert_int_eq(seen.size(), 80);
  for (const auto &s : seen) {
    uint64_t c = CycleOf(s.ipoc);
    SG_ASSERT_NEAR(s.engage, (c >= 20 && c < 60) ? 1 : 0, 0);
  }
  ck_assert(r.rows[30].extra.at("send.Engage") == "1.0");
  Run g = RunSim(sensor.port(), {"--cycles", "10", "--timeout", "1000", "--input", "Engage=1@5"},
                 false);
  ck_assert_int_eq(g.status, 0);
  seen = sensor.seen();
  SG_ASSERT_NEAR(seen[80 + 4].engage, 0, 0);
  SG_ASSERT_NEAR(seen[80 + 5].engage, 1, 0);
}
GST_END_TEST;

GST_START_TEST(test_fault_injection) {
  Responder sensor([](const sg::RsiTelegram &t, size_t) {
    return Answer(t.ipoc, {1, 2, 3, 0, 0, 0});
  });
  Run r = RunSim(
      sensor.port(),
      {"--cycles",    "200", "--timeout",      "1000",  "--drop",  "%10", "--duplicate",  "5,6",
       "--reorder",   "55",  "--corrupt",      "31-35", "--burst", "72",  "--burst-size", "4",
       "--ipoc-jump", "100", "--ipoc-jump-ms", "1000"});
  ck_assert_msg(r.status == 0, "%s", r.out.c_str());
  ck_assert_int_eq(r.num("dropped"), 19);  // 10, 20, ..., 190
  ck_assert_int_eq(r.num("duplicated"), 2);
  ck_assert_int_eq(r.num("reordered"), 1);
  ck_assert_int_eq(r.num("corrupted"), 5);
  ck_assert_int_eq(r.num("burst_extra"), 3);
  ck_assert_int_eq(r.num("ipoc_jumps"), 1);
  // Dropped, corrupted and the held-back telegram's cycle can never be answered in time.
  ck_assert_int_ge(r.num("late"), 19 + 5 + 1);
  // Stale answers (burst, the reordered telegram) carry old IPOCs.
  ck_assert_int_ge(r.num("wrong_ipoc"), 3 + 1);
  auto seen = sensor.seen();
  int rejected = 0, back = 0, jumps = 0;
  uint64_t prev = 0;
  for (const auto &s : seen) {
    if (s.code != sg::RsiReject::kNone) {
      ++rejected;
      continue;
    }
    if (prev && s.ipoc < prev) ++back;
    if (prev && s.ipoc > prev + 500) ++jumps;
    prev = s.ipoc;
  }
  ck_assert_int_eq(rejected, 5);
  ck_assert_int_ge(back, 1 + 1);  // the reordered telegram, the burst
  ck_assert_int_eq(jumps, 1);
  ck_assert_int_eq(seen.size(), 200 - 19 + 2 + 3);
  ck_assert(r.rows[10].extra.at("fault") == "drop");
  ck_assert(r.rows[10].extra.at("answer") == "late");
  ck_assert(r.rows[100].extra.at("fault") == "ipoc-jump+drop");
  ck_assert_uint_eq(std::stoull(r.rows[101].extra.at("ipoc")), 1000 + 4 * 101 + 1000);
}
GST_END_TEST;

static uint16_t FreePort() {
  int fd = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr *>(&a), sizeof a);
  socklen_t len = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr *>(&a), &len);
  close(fd);
  return ntohs(a.sin_port);
}

GST_START_TEST(test_foreign_answers_ignored) {
  // Another host (here: another socket) forges answers with the right IPOC before the sensor's.
  const uint16_t sim_port = FreePort();
  int forger = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in sim{};
  sim.sin_family = AF_INET;
  sim.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  sim.sin_port = htons(sim_port);
  Responder sensor([&](const sg::RsiTelegram &t, size_t) {
    std::string forged = Answer(t.ipoc, {99, 0, 0, 0, 0, 0});
    sendto(forger, forged.data(), forged.size(), 0, reinterpret_cast<sockaddr *>(&sim), sizeof sim);
    return Answer(t.ipoc, {1, 0, 0, 0, 0, 0});
  });
  Run r = RunSim(sensor.port(), {"--cycles", "100", "--timeout", "100", "--bind",
                                 "127.0.0.1:" + std::to_string(sim_port)});
  close(forger);
  ck_assert_msg(r.status == 0, "%s%s", r.out.c_str(), r.err.c_str());
  ck_assert_int_ge(r.num("foreign"), 1);
  ck_assert_int_gt(r.num("on_time"), 0);
  SG_ASSERT_NEAR(r.num("corr_x"), 1, 0);
  for (const auto &row : r.rows) ck_assert(row.extra.at("corr_x") != "99.0");
}
GST_END_TEST;

GST_START_TEST(test_interrupted_run_summarises) {
  // No --cycles: runs until SIGTERM, then writes its summary and exits 0.
  Responder sensor([](const sg::RsiTelegram &t, size_t) {
    return Answer(t.ipoc, {2, 0, 0, 0, 0, 0});
  });
  std::string dir = SgTempDir();
  std::string exe = std::string(g_getenv("SG_BUILD_ROOT")) + "/tools/krc4-sim/krc4-sim";
  std::vector<std::string> argv = {exe,
                                   "--config",
                                   SgSourcePath("rsi/sensorguide.xml"),
                                   "--sensor",
                                   "127.0.0.1:" + std::to_string(sensor.port()),
                                   "--timeout",
                                   "100000",
                                   "--summary",
                                   dir + "/s.txt"};
  std::vector<char *> cargv;
  for (auto &a : argv) cargv.push_back(a.data());
  cargv.push_back(nullptr);
  GPid pid;
  GError *e = nullptr;
  ck_assert(g_spawn_async(nullptr, cargv.data(), nullptr, G_SPAWN_DO_NOT_REAP_CHILD, nullptr,
                          nullptr, &pid, &e));
  // Wait until it is exchanging telegrams, then stop it like a service manager would.
  for (int i = 0; i < 500 && sensor.seen().size() < 50; ++i) g_usleep(10000);
  ck_assert_int_ge(sensor.seen().size(), 50);
  kill(pid, SIGTERM);
  int status = 0;
  ck_assert_int_eq(waitpid(pid, &status, 0), pid);
  g_spawn_close_pid(pid);
  ck_assert(WIFEXITED(status));
  ck_assert_int_eq(WEXITSTATUS(status), 0);
  std::ifstream in(dir + "/s.txt");
  std::string text((std::istreambuf_iterator<char>(in)), {});
  ck_assert_msg(text.find("result=interrupted") != std::string::npos, "%s", text.c_str());
  ck_assert(text.find("corr_x=2.000") != std::string::npos);
}
GST_END_TEST;

GST_START_TEST(test_precision) {
  // RIst and RSol go out with Precision decimals: 1 by default (RSI's), 4 in the shipped context.
  Responder sensor([](const sg::RsiTelegram &t, size_t) {
    return Answer(t.ipoc, {0.123456, 0, 0, 0, 0, 0});
  });
  auto decimals_ok = [](double v, int n) {
    const double s = std::pow(10.0, n) * v;
    return std::fabs(s - std::round(s)) < 1e-6;
  };
  Run def = RunSim(sensor.port(), {"--cycles", "60", "--timeout", "1000"});
  ck_assert_msg(def.status == 0, "%s", def.out.c_str());
  ck_assert_int_eq(def.num("precision"), 1);
  auto seen = sensor.seen();
  ck_assert_int_eq(seen.size(), 60);
  for (const Seen &x : seen) ck_assert(decimals_ok(x.rist_x, 1) && decimals_ok(x.rsol_x, 1));
  SG_ASSERT_NEAR(seen.back().rsol_x, 500.1, 1e-9);  // 500.123456 to 0.1 mm
  // The CSV keeps the model's pose unrounded.
  SG_ASSERT_NEAR(std::stod(def.rows.back().extra.at("cmd_x")), 500.123456, 1e-9);
  Run four = RunSim(sensor.port(), {"--cycles", "60", "--timeout", "1000", "--precision", "4"});
  seen = sensor.seen();
  ck_assert_int_eq(seen.size(), 120);
  SG_ASSERT_NEAR(seen.back().rsol_x, 500.1235, 1e-9);
  for (size_t i = 60; i < 120; ++i) ck_assert(decimals_ok(seen[i].rist_x, 4));
  // From an RSI context as RSIVisual writes it (RSI 4.x .rsix; RSI 3.x .rsi.xml), options win.
  const std::string dir = SgTempDir();
  std::ofstream(dir + "/c.rsix")
      << "<?xml version=\"1.0\"?>\n<RsiContext xmlns=\"RsiContext\"><RsiObjects "
         "xmlns=\"RsiDriver\"><RsiObject ObjTypeId=\"64\" ObjType=\"Ethernet\" "
         "ObjId=\"Ethernet_1\"><Parameters><Parameter Name=\"Timeout\" ParamId=\"0\" "
         "ParamValue=\"7\" /><Parameter Name=\"Precision\" ParamId=\"7\" ParamValue=\"3\" "
         "/></Parameters></RsiObject></RsiObjects></RsiContext>\n";
  std::ofstream(dir + "/c.rsi.xml")
      << "<RSIObjects><RSIObject ObjType=\"ETHERNET\" ObjTypeID=\"64\" "
         "ObjID=\"ETHERNET1\"><Parameters><Parameter Name=\"Precision\" ParamID=\"8\" "
         "ParamValue=\"2\" /></Parameters></RSIObject></RSIObjects>\n";
  Run ctx = RunSim(sensor.port(), {"--cycles", "20", "--context", dir + "/c.rsix"});
  ck_assert_int_eq(ctx.num("precision"), 3);
  ck_assert_int_eq(ctx.status, 0);
  Run ctx3 = RunSim(sensor.port(),
                    {"--cycles", "20", "--context", dir + "/c.rsi.xml", "--timeout", "1000"});
  ck_assert_int_eq(ctx3.num("precision"), 2);
  Run over =
      RunSim(sensor.port(), {"--cycles", "20", "--context", dir + "/c.rsix", "--precision", "5"});
  ck_assert_int_eq(over.num("precision"), 5);
  // Timeout 7 from the context: a silent sensor stops the run after 7 late cycles (cycles this
  // host itself sent behind time are late but not the sensor's: a suite run read 8 late, 1 of
  // them late_host, under 16 % hypervisor steal).
  Responder silent([](const sg::RsiTelegram &, size_t) { return std::nullopt; });
  Run t7 = RunSim(silent.port(), {"--cycles", "100", "--context", dir + "/c.rsix"});
  ck_assert_int_eq(t7.status, 2);
  ck_assert_int_eq(t7.num("late") - t7.num("late_host"), 7);
  std::ofstream(dir + "/none.rsix") << "<RsiContext><RsiObjects/></RsiContext>\n";
  Run none = RunSim(sensor.port(), {"--cycles", "5", "--context", dir + "/none.rsix"}, false);
  ck_assert_int_eq(none.status, 1);
  ck_assert_msg(none.err.find("no ETHERNET object") != std::string::npos, "%s", none.err.c_str());
}
GST_END_TEST;

GST_START_TEST(test_stop_object) {
  Responder sensor([](const sg::RsiTelegram &t, size_t) {
    return Answer(t.ipoc, {1, 0, 0, 0, 0, 0});
  });
  // A rising edge at cycle 50 ends RSI_MOVECORR: a normal end (exit 0), after that cycle.
  Run r = RunSim(sensor.port(), {"--cycles", "200", "--timeout", "1000", "--stop-input", "1@50"});
  ck_assert_msg(r.status == 0, "%s%s", r.out.c_str(), r.err.c_str());
  ck_assert_str_eq(r.summary["result"].c_str(), "STOP");
  ck_assert_int_eq(r.num("cycles"), 51);
  ck_assert(r.out.find("rising edge of its input at cycle 50") != std::string::npos);
  // Already set at RSI_ON: no edge, nothing ends; only a new press (0, then 1) does.
  Run held = RunSim(sensor.port(), {"--cycles", "100", "--timeout", "1000", "--stop-input", "1@0"});
  ck_assert_str_eq(held.summary["result"].c_str(), "done");
  ck_assert_int_eq(held.num("cycles"), 100);
  Run again = RunSim(sensor.port(), {"--cycles", "100", "--timeout", "1000", "--stop-input", "1@0",
                                     "--stop-input", "0@20", "--stop-input", "1@30"});
  ck_assert_str_eq(again.summary["result"].c_str(), "STOP");
  ck_assert_int_eq(again.num("cycles"), 31);
  // A level that stays up is one edge, not a stop every cycle; a second value > 0 is no edge.
  Run level = RunSim(sensor.port(), {"--cycles", "100", "--timeout", "1000", "--stop-input", "1@0",
                                     "--stop-input", "2@10"});
  ck_assert_str_eq(level.summary["result"].c_str(), "done");
}
GST_END_TEST;

GST_START_TEST(test_usage) {
  Run help = RunSim(1, {"--help"}, false);
  ck_assert_int_eq(help.status, 0);
  for (const char *opt : {"--config",
                          "--sensor",
                          "--bind",
                          "--cycle-ms",
                          "--cycles",
                          "--seconds",
                          "--mode",
                          "--csv",
                          "--summary",
                          "--timeout",
                          "--timeout-mode",
                          "--poscorr-lower",
                          "--poscorr-upper",
                          "--poscorr-rot",
                          "--poscorrmon-trans",
                          "--poscorrmon-rot",
                          "--engage-at-cycle",
                          "--disengage-at-cycle",
                          "--input",
                          "--drop",
                          "--duplicate",
                          "--reorder",
                          "--corrupt",
                          "--burst",
                          "--ipoc-jump",
                          "--random-seed",
                          "--no-realtime",
                          "--notation",
                          "--dead-time-cycles",
                          "--drive-bandwidth-hz",
                          "--drive-damping",
                          "--ideal-robot",
                          "--precision",
                          "--context",
                          "--stop-input",
                          "RSIBad",
                          "Exit status"})
    ck_assert_msg(help.out.find(opt) != std::string::npos, "--help lacks %s", opt);
  for (std::vector<std::string> bad :
       std::vector<std::vector<std::string>>{{"--cycle-ms", "5"},
                                             {"--cycles", "3", "--seconds", "1"},
                                             {"--mode", "sideways"},
                                             {"--drop", "x"},
                                             {"--sensor", "example.com:1"},
                                             {"--input", "Nope=1@1", "--cycles", "1"},
                                             {"--drive-damping", "0"},
                                             {"--drive-bandwidth-hz", "-1"},
                                             {"--ideal-robot", "--dead-time-cycles", "2"},
                                             {"--precision", "0"},
                                             {"--precision", "33"},
                                             {"--stop-input", "1"},
                                             {"--context", "/nonexistent.rsix"},
                                             {"--bogus"}}) {
    Run r = RunSim(1, bad, false);
    ck_assert_msg(r.status == 1, "status %d for %s", r.status, bad[0].c_str());
    ck_assert(!r.err.empty());
  }
  std::string dir = SgTempDir();
  std::ofstream(dir + "/bad.xml") << "<ROOT>\n<CONFIG>\n</ROOT>\n";
  Run broken = RunSim(1, {"--config", dir + "/bad.xml"}, false);
  ck_assert_int_eq(broken.status, 1);
  ck_assert_msg(broken.err.find(dir + "/bad.xml:3: not well-formed") != std::string::npos, "%s",
                broken.err.c_str());
}
GST_END_TEST;

static Suite *krc4_sim_suite(void) {
  Suite *s = suite_create("krc4_sim");
  TCase *tc = tcase_create("general");
  tcase_set_timeout(tc, 120);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_correct_sensor);
  tcase_add_test(tc, test_ipo_cycle_and_seconds);
  tcase_add_test(tc, test_silent_sensor_rsitimeout);
  tcase_add_test(tc, test_late_sensor_rsitimeout);
  tcase_add_test(tc, test_timeout_modes);
  tcase_add_test(tc, test_own_stall_is_not_the_sensors);
  tcase_add_test(tc, test_protocol_errors);
  tcase_add_test(tc, test_poscorr_limits);
  tcase_add_test(tc, test_holdon);
  tcase_add_test(tc, test_inputs_and_notation);
  tcase_add_test(tc, test_fault_injection);
  tcase_add_test(tc, test_foreign_answers_ignored);
  tcase_add_test(tc, test_interrupted_run_summarises);
  tcase_add_test(tc, test_precision);
  tcase_add_test(tc, test_stop_object);
  tcase_add_test(tc, test_usage);
  return s;
}

GST_CHECK_MAIN(krc4_sim);
