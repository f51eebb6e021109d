// The remote set-up end to end: scripts/remote-demo.sh (operator station, cell gateway and
// krc4-sim in three network namespaces, the fake GigE rig, netsim's wan profile, an attacker
// sending forged pose packets, a 1 s link cut and a fresh engage after it), held to the goals of
// the remote-operation issue with margin:
// - following error at the best lag <= 1.2 mm RMS (goal 2; measured 0.33-0.44), the lag within
//   the one-way delay (17-33 ms) + 10 ms;
// - no forged pose reaches the filter: every pose the gateway received is one the station sent,
//   at the same exposure instant (shared clock), and SRTP rejected at least every forged packet;
// - after the link cut the robot halts within what the prediction horizon and the limits allow,
//   holds, and follows again only after the fresh engage (no tracking cycle before it);
// - the two hosts' clocks agree within 0.5 ms; every telegram answered (krc4-sim: no RSITimeout).
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include "cell_report.h"
#include "cell_test_util.h"
#include "core/csv.h"
#include "core/pose_csv.h"
#include "sgtest.h"

namespace {

std::map<std::string, std::string> KeyValues(const std::string &path) {
  std::map<std::string, std::string> kv;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    const size_t eq = line.find('=');
    if (eq != std::string::npos) kv[line.substr(0, eq)] = line.substr(eq + 1);
  }
  return kv;
}

int64_t Int(const std::map<std::string, std::string> &kv, const std::string &key) {
  const auto it = kv.find(key);
  ck_assert_msg(it != kv.end(), "no %s", key.c_str());
  return std::stoll(it->second);
}

}  // namespace

GST_START_TEST(test_remote_demo_over_wan) {
  ck_assert_msg(geteuid() == 0, "the remote demo needs root (network namespaces)");
  const std::string out = SgTempDir();
  sgtest::Child demo = sgtest::Spawn(
      {"/usr/bin/env", "WAN=wan", "OUT=" + out, "BUILD=" + std::string(g_getenv("SG_BUILD_ROOT")),
       "bash", SgSourcePath("scripts/remote-demo.sh")},
      out + ".log", "", SgSourcePath(""));
  const int rc = sgtest::WaitChild(&demo, 240);
  const std::string log = sgtest::Slurp(out + ".log");
  std::printf("%s\n", log.c_str());
  ck_assert_msg(sgtest::Slurp(out + "/krc4-sim.rc").rfind("0", 0) == 0,
                "krc4-sim failed (RSITimeout?): %s", sgtest::Slurp(out + "/krc4-sim.log").c_str());
  ck_assert_msg(sgtest::Slurp(out + "/gateway.rc").rfind("0", 0) == 0, "the gateway failed");
  (void)rc;  // the operator's own exit status is in the log; the cell's is what matters here

  // Following, through the registration, from the operator's poses and the robot's log.
  sg::CellRunFiles f;
  f.truth = out + "/truth.csv";
  f.poses = out + "/poses.csv";
  f.robot = out + "/robot.csv";
  f.stats = out + "/stats.txt";
  f.latency = out + "/latency.csv";
  f.cycle_log = out + "/cycles.csv";
  f.registration = SgSourcePath("data/virtual-cell/registration.yml");
  const sg::CellReport r = sg::AnalyseCellRun(f);
  ck_assert_uint_gt(r.follow_err_mm.n, 1000);
  ck_assert_msg(r.follow_err_mm.rms <= 1.2, "best-lag RMS %.2f mm", r.follow_err_mm.rms);
  ck_assert_msg(r.lag_ms >= -20 && r.lag_ms <= 43, "best lag %.0f ms", r.lag_ms);
  ck_assert_uint_ge(r.reanchors_visible, 1);  // the halt on the cut link

  // No forged pose: each received pose is a sent one, at the same instant of the shared clock.
  const auto op = KeyValues(out + "/stats.txt"), gw = KeyValues(out + "/gateway/stats.txt");
  const int64_t base_op = Int(op, "base_time_ns"), base_gw = Int(gw, "base_time_ns");
  std::map<int64_t, sg::PoseRow> sent;
  for (sg::PoseRow &p : sg::ReadPoseCsv(out + "/poses.csv")) sent[p.t_ns + base_op] = p;
  const std::vector<sg::PoseRow> received = sg::ReadPoseCsv(out + "/gateway/received.csv");
  ck_assert_uint_gt(received.size(), sent.size() * 9 / 10);
  for (const sg::PoseRow &p : received) {
    const auto it = sent.find(int64_t(p.t_ns) + base_gw);
    ck_assert_msg(it != sent.end(), "a received pose at %" G_GUINT64_FORMAT " was never sent",
                  p.t_ns);
    ck_assert(it->second.valid == p.valid);
    if (p.valid) SG_ASSERT_NEAR(it->second.position_mm.x, p.position_mm.x, 1e-6);
  }
  int64_t forged = 0;
  std::istringstream(sgtest::Slurp(out + "/forger.log").substr(15)) >> forged;
  ck_assert_int_gt(forged, 1000);
  ck_assert_int_ge(Int(gw, "poselinksrc-stats.rejected"), forged);
  ck_assert_int_eq(Int(gw, "poselinksrc-stats.outages"), 1);

  // The clocks.
  const int64_t clock_error = Int(op, "poselinksink-stats.clock-offset-max");
  ck_assert_msg(clock_error < 500000, "clock error %" G_GINT64_FORMAT " ns", clock_error);

  // The cut: from the cycle log, the robot halted, held, and did not follow before the re-engage.
  double cut = 0, re = 0;
  std::istringstream(sgtest::Slurp(out + "/outage.txt")) >> cut >> re;
  ck_assert(re > cut + 1);
  int64_t t0 = -1;
  int tracking_before_reengage = 0, held = 0;
  // The halt: the correction's speed as the link went silent, and the path it covered from then
  // until it stood still (the end of the cut).
  std::vector<std::pair<double, std::array<double, 3>>> around_cut;
  double x_halt = NAN, y_halt = NAN, z_halt = NAN, x_end = 0, y_end = 0, z_end = 0;
  sg::CsvReader cycles(f.cycle_log, {"mono_ns", "state", "x", "y", "z"});
  const size_t c_t = cycles.Column("mono_ns"), c_state = cycles.Column("state"),
               c_x = cycles.Column("x");
  for (std::vector<std::string> v; cycles.Next(&v);) {
    const int64_t t = std::stoll(v[c_t]);
    if (t0 < 0 && v[c_state] != "disengaged") t0 = t;
    if (t0 < 0) continue;
    const double s = (t - t0) / 1e9;
    if (s >= cut - 0.1 && s < cut + 1)
      around_cut.push_back({s, {std::stod(v[c_x]), std::stod(v[c_x + 1]), std::stod(v[c_x + 2])}});
    if (s < cut + 1 || s >= re - 0.5) continue;
    tracking_before_reengage += v[c_state] == "tracking";
    held += v[c_state] != "tracking";
    x_end = std::stod(v[c_x]);
    y_end = std::stod(v[c_x + 1]);
    z_end = std::stod(v[c_x + 2]);
    if (std::isnan(x_halt)) {
      x_halt = x_end;
      y_halt = y_end;
      z_halt = z_end;
    }
  }
  ck_assert_int_eq(tracking_before_reengage, 0);
  ck_assert_uint_gt(around_cut.size(), 200);
  auto dist = [](const std::array<double, 3> &a, const std::array<double, 3> &b) {
    return std::hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
  };
  size_t at_cut = 0;
  while (at_cut < around_cut.size() && around_cut[at_cut].first < cut) ++at_cut;
  ck_assert(at_cut > 10 && at_cut < around_cut.size());
  const double v_cut = dist(around_cut[at_cut].second, around_cut[at_cut - 10].second) /
                       (around_cut[at_cut].first - around_cut[at_cut - 10].first);
  double path = 0;
  for (size_t i = at_cut + 1; i < around_cut.size(); ++i)
    path += dist(around_cut[i].second, around_cut[i - 1].second);
  // What the limits allow: on the prediction until it is stale (posefilter max-age 250 ms at
  // the gateway, plus a cycle and a frame), then braking at rsisink's max-accel 1000 mm/s^2 with
  // its jerk limit (the ramp adds at most speed x accel / jerk = v x 0.1 s), 2 mm for rounding.
  const double bound = v_cut * (0.25 + 0.03 + 0.1) + v_cut * v_cut / (2 * 1000) + 2;
  std::printf("halt after the cut: %.1f mm at %.0f mm/s (bound %.1f mm)\n", path, v_cut, bound);
  ck_assert_msg(path <= bound, "the robot ran %.1f mm after the link went silent (bound %.1f)",
                path, bound);
  ck_assert_int_gt(held, 1000);
  // Standing still while held: the correction did not move from the end of the cut on.
  const double drift = std::hypot(x_end - x_halt, y_end - y_halt, z_end - z_halt);
  ck_assert_msg(drift < 0.01, "the held robot moved %.3f mm", drift);
}
GST_END_TEST;

static Suite *remote_suite(void) {
  Suite *s = suite_create("remote");
  TCase *tc = tcase_create("demo");
  tcase_set_timeout(tc, 300);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_remote_demo_over_wan);
  return s;
}

GST_CHECK_MAIN(remote);
