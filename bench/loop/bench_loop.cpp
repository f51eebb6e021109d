// Closed-loop benchmark: how well the robot follows the hand, the project's motion generation
// against the seed's approach, in the same run.
//
// The loop (lighter than the virtual cell: no rendering, no vision): scripted hand poses from
// lib/render/trajectory.h with stereo-like noise (x, y 0.02 mm, depth 0.05 mm, 0.03 deg), one
// per 20 ms exposure, PTS = the exposure, pushed 20-40 ms later (the measured exposure ->
// pose latency) -> posefilter -> rsisink <-> krc4-sim's emulator (lib/rsi/krc4_sim.h) over
// loopback UDP, 4 ms cycles, engaged at a fixed phase of the trajectory. The figures come from
// tools/cell-report's analysis of the run's files (the same as the demo's): following error of
// the robot's actual pose against the hand at the same instant (zero lag) and at the best-fit
// lag, and the cycles in which a limit cut the motion (rsisink's cycle-log, where it has one).
//
// Approaches:
//   project  posefilter's default model, rsisink's defaults (lead time, limits).
//   seed     the seed's: posefilter model=seed (nine 1-D Kalman filters) feeding the correction
//            directly: rsisink lead-time 0 and its limits opened as wide as they go (speed
//            2000 mm/s, acceleration 50000 mm/s^2, rotation 720 deg/s and 36000 deg/s^2, box
//            +-1000 mm), so that only the filter stands between the hand and the robot.
// Trajectories: figure8 (period set for the peak speed) and hand (vmin = vmax = the peak),
// at about 50, 150 and 250 mm/s peak.
//
// bench_loop [--seconds S] [--speeds 50,150,250] [--trajectories figure8,hand] [--project-only]
//            [--sink PROPERTY=VALUE]... [--filter PROPERTY=VALUE]...
// --sink / --filter set rsisink / posefilter properties of the project's arm (e.g. limits sized
// for a trajectory, or a filter setting against the default, in one run each).
#include <gst/gst.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cell_report.h"
#include "core/data_path.h"
#include "core/kuka_rotation.h"
#include "core/pose_csv.h"
#include "core/pose_eigen.h"
#include "core/wire.h"
#include "filter/eskf.h"
#include "geometry/body.h"
#include "geometry/calibration.h"
#include "render/trajectory.h"
#include "rsi/krc4_sim.h"

namespace {

constexpr int64_t kMs = 1000000;

int64_t MonoNs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

struct Case {
  std::string trajectory;  // figure8 / hand
  double peak_mm_s = 0;
  bool seed_baseline = false;
  std::vector<std::pair<std::string, std::string>> sink_props;    // the project arm's --sink
  std::vector<std::pair<std::string, std::string>> filter_props;  // and --filter
};

struct Outcome {
  bool ok = false;
  std::string error;
  double measured_peak_mm_s = 0;
  sg::CellReport report;
};

// The trajectory spec for a peak speed, and the trajectory time at which the robot engages (a
// fixed phase: the figure-eight's centre crossing, the hand at rest at the centre).
std::string Spec(const Case& c, double* engage_s) {
  char b[160];
  if (c.trajectory == "figure8") {
    // At its centre crossing the figure-eight moves at 2 pi / period * sqrt(ax^2 + (2 ay)^2).
    const double ax = 150, ay = 80;
    const double period = 2 * M_PI * std::hypot(ax, 2 * ay) / c.peak_mm_s;
    std::snprintf(b, sizeof b, "figure8:period=%.3f,ax=%g,ay=%g,az=40,rot=20", period, ax, ay);
    *engage_s = period / 2;  // the crossing at phase 180 deg
  } else {
    std::snprintf(b, sizeof b, "hand:random-seed=3,vmin=%g,vmax=%g", c.peak_mm_s, c.peak_mm_s);
    *engage_s = 0;  // at rest at the centre
  }
  return b;
}

bool SetIfExists(GstElement* e, const char* prop, double v) {
  GParamSpec* ps = g_object_class_find_property(G_OBJECT_GET_CLASS(e), prop);
  if (!ps) return false;
  GValue val = G_VALUE_INIT;
  g_value_init(&val, G_TYPE_DOUBLE);
  g_value_set_double(&val, v);
  GValue conv = G_VALUE_INIT;
  g_value_init(&conv, ps->value_type);
  g_value_transform(&val, &conv);
  g_object_set_property(G_OBJECT(e), prop, &conv);
  g_value_unset(&val);
  g_value_unset(&conv);
  return true;
}

Outcome RunCase(const Case& c, double seconds, const std::string& dir) {
  Outcome out;
  const std::string config = sg::DataFile("rsi/sensorguide.xml");
  const std::string registration = sg::DataFile("data/virtual-cell/registration.yml");
  const sg::StereoCalibration calib =
      sg::LoadStereoCalibration(sg::DataFile("data/virtual-cell/calibration.yml"));
  const sg::Body body = sg::LoadBody(sg::DataFile("data/virtual-cell/body.yml"));
  double engage_traj_s = 0;
  const auto traj =
      sg::MakeTrajectory(Spec(c, &engage_traj_s), sg::MakeTrajectoryFrame(calib, body));

  GError* perr = nullptr;
  const std::string desc = std::string(
                               "appsrc name=src is-live=true format=time do-timestamp=false "
                               "caps=application/x-marker-pose ! posefilter name=filter model=") +
                           (c.seed_baseline ? "seed" : "eskf") +
                           " ! rsisink name=sink port=0 engage-input=Engage";
  GstElement* pipeline = gst_parse_launch(desc.c_str(), &perr);
  if (!pipeline || perr) {
    out.error = std::string("pipeline: ") + (perr ? perr->message : "?");
    if (perr) g_error_free(perr);
    if (pipeline) gst_object_unref(pipeline);
    return out;
  }
  GstElement* src = gst_bin_get_by_name(GST_BIN(pipeline), "src");
  GstElement* sink = gst_bin_get_by_name(GST_BIN(pipeline), "sink");
  g_object_set(sink, "config", config.c_str(), "registration", registration.c_str(), NULL);
  const std::string cycle_log = dir + "/cycles.csv";
  unlink(cycle_log.c_str());
  const bool have_cycle_log = g_object_class_find_property(G_OBJECT_GET_CLASS(sink), "cycle-log");
  if (have_cycle_log) g_object_set(sink, "cycle-log", cycle_log.c_str(), NULL);
  for (const auto& [k, v] : c.sink_props)
    gst_util_set_object_arg(G_OBJECT(sink), k.c_str(), v.c_str());
  if (!c.filter_props.empty()) {
    GstElement* filter = gst_bin_get_by_name(GST_BIN(pipeline), "filter");
    for (const auto& [k, v] : c.filter_props)
      gst_util_set_object_arg(G_OBJECT(filter), k.c_str(), v.c_str());
    gst_object_unref(filter);
  }
  if (c.seed_baseline) {
    SetIfExists(sink, "lead-time", 0);
    SetIfExists(sink, "max-speed", 2000);
    SetIfExists(sink, "max-accel", 50000);
    // The properties' maxima (1e6 mm/s^3, deg/s^3: full acceleration within 50 ms); the seed's
    // guidance had no jerk limit, and 1e7 was out of range (a GLib warning, the default kept).
    SetIfExists(sink, "max-jerk", 1e6);
    SetIfExists(sink, "max-angular-speed", 720);
    SetIfExists(sink, "max-angular-accel", 36000);
    SetIfExists(sink, "max-angular-jerk", 1e6);
    for (const char* p : {"workspace-x-min", "workspace-y-min", "workspace-z-min"})
      SetIfExists(sink, p, -1000);
    for (const char* p : {"workspace-x-max", "workspace-y-max", "workspace-z-max"})
      SetIfExists(sink, p, 1000);
  }
  if (gst_element_set_state(pipeline, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE) {
    out.error = "pipeline does not start";
    gst_element_set_state(pipeline, GST_STATE_NULL);
    gst_object_unref(src);
    gst_object_unref(sink);
    gst_object_unref(pipeline);
    return out;
  }
  gst_element_get_state(pipeline, nullptr, nullptr, 5 * GST_SECOND);
  const int64_t base = int64_t(gst_element_get_base_time(pipeline));  // system clock = monotonic
  int port = 0;
  g_object_get(sink, "bound-port", &port, NULL);

  sg::Krc4SimOptions so;
  so.config = sg::LoadRsiConfig(config);
  so.sensor_host = "127.0.0.1";
  so.sensor_port = uint16_t(port);
  so.bind_host = "127.0.0.1";
  so.cycles = uint64_t(std::llround(seconds * 1000.0 / so.cycle_ms));
  so.csv_path = dir + "/robot.csv";
  const uint64_t engage_cycle = 500;  // 2 s: the filter has settled
  so.inputs.push_back({engage_cycle, "Engage", 1});

  // Trajectory time tau = engage_traj_s at the engage cycle: the hand is at the same phase
  // whenever the robot engages.
  const int64_t t_engage = MonoNs() + int64_t(engage_cycle) * so.cycle_ms * kMs;
  auto tau_ns = [&](int64_t mono) {
    const int64_t tau = mono - t_engage + int64_t(engage_traj_s * 1e9);
    return c.trajectory == "hand" ? std::max<int64_t>(0, tau) : tau;  // hand: at rest before
  };
  std::vector<std::pair<int64_t, sg::BodyPose>> truth;  // mono exposure, pose (camera frame)
  std::atomic<bool> stop{false};
  std::thread feeder([&]() {
    std::mt19937_64 rng(12345);
    std::normal_distribution<double> n01(0, 1);
    std::uniform_real_distribution<double> u01(0, 1);
    const double sp[3] = {0.02, 0.02, 0.05};
    const double sr = sg::DegToRad(0.03);
    int64_t exposure = (MonoNs() / (20 * kMs) + 1) * 20 * kMs, last_arrival = 0;
    uint64_t seq = 0;
    while (!stop) {
      const sg::BodyPose b = traj->At(tau_ns(exposure));
      truth.push_back({exposure, b});
      sg::MarkerPose m;
      m.valid = true;
      m.sequence = seq++;
      m.pts_ns = uint64_t(exposure - base);
      Eigen::Vector3d p = b.position_mm, rv;
      for (int k = 0; k < 3; ++k) {
        p[k] += sp[k] * n01(rng);
        rv[k] = sr * n01(rng);
        m.covariance[k * 7] = sp[k] * sp[k];
        m.covariance[(3 + k) * 7] = std::pow(sg::RadToDeg(sr), 2);
      }
      const Eigen::Quaterniond q = (sg::ExpRotation(rv) * b.orientation).normalized();
      m.position_mm = {p.x(), p.y(), p.z()};
      m.orientation = {q.w(), q.x(), q.y(), q.z()};
      const int64_t arrival =
          std::max(exposure + 20 * kMs + int64_t(20 * kMs * u01(rng)), last_arrival + kMs);
      last_arrival = arrival;
      std::this_thread::sleep_for(
          std::chrono::nanoseconds(std::max<int64_t>(0, arrival - MonoNs())));
      std::vector<uint8_t> bytes = sg::Encode(m);
      GstBuffer* buf = gst_buffer_new_memdup(bytes.data(), bytes.size());
      GST_BUFFER_PTS(buf) = m.pts_ns;
      GST_BUFFER_OFFSET(buf) = m.sequence;
      GstFlowReturn ret = GST_FLOW_OK;
      g_signal_emit_by_name(src, "push-buffer", buf, &ret);
      gst_buffer_unref(buf);
      exposure += 20 * kMs;
    }
  });
  sg::Krc4Sim sim(so);
  const sg::Krc4SimResult res = sim.Run();
  stop = true;
  feeder.join();
  gst_element_set_state(pipeline, GST_STATE_NULL);
  gst_object_unref(src);
  gst_object_unref(sink);
  gst_object_unref(pipeline);
  if (res.stop != sg::Krc4SimStop::kDone) {
    out.error = "krc4-sim: " + res.message;
    return out;
  }

  // The truth as the fake rig writes it (mono_ns), and the peak speed actually run.
  {
    sg::PoseCsvWriter w(dir + "/truth.csv", {"mono_ns"});
    for (size_t i = 0; i < truth.size(); ++i) {
      sg::PoseRow row;
      row.t_ns = uint64_t(truth[i].first);
      row.valid = true;
      const sg::BodyPose& b = truth[i].second;
      row.position_mm = {b.position_mm.x(), b.position_mm.y(), b.position_mm.z()};
      row.orientation = {b.orientation.w(), b.orientation.x(), b.orientation.y(),
                         b.orientation.z()};
      w.Write(row, {std::to_string(truth[i].first)});
      if (i)
        out.measured_peak_mm_s =
            std::max(out.measured_peak_mm_s,
                     (b.position_mm - truth[i - 1].second.position_mm).norm() / 0.02);
    }
  }
  sg::CellRunFiles f;
  f.truth = dir + "/truth.csv";
  f.robot = so.csv_path;
  f.registration = registration;
  if (have_cycle_log) f.cycle_log = cycle_log;
  try {
    out.report = sg::AnalyseCellRun(f);
    out.ok = true;
  } catch (const std::exception& e) {
    out.error = e.what();
  }
  return out;
}

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> v;
  std::stringstream ss(s);
  for (std::string x; std::getline(ss, x, ',');) v.push_back(x);
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  gst_init(&argc, &argv);
  double seconds = 16;
  std::vector<std::string> trajectories = {"figure8", "hand"};
  std::vector<double> speeds = {50, 150, 250};
  std::vector<std::pair<std::string, std::string>> sink_props, filter_props;
  bool with_seed = true;
  for (int i = 1; i < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--project-only") {  // no seed arm: comparing settings of the project's approach
      with_seed = false;
      --i;
      continue;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "bench_loop: %s wants a value\n", a.c_str());
      return 2;
    }
    const std::string v = argv[i + 1];
    if (a == "--seconds") {
      seconds = std::atof(v.c_str());
    } else if (a == "--trajectories") {
      trajectories = Split(v);
    } else if (a == "--sink" || a == "--filter") {
      const size_t eq = v.find('=');
      if (eq == std::string::npos) {
        std::fprintf(stderr, "bench_loop: %s wants PROPERTY=VALUE, not %s\n", a.c_str(), v.c_str());
        return 2;
      }
      (a == "--sink" ? sink_props : filter_props).push_back({v.substr(0, eq), v.substr(eq + 1)});
    } else if (a == "--speeds") {
      speeds.clear();
      for (const auto& s : Split(v)) speeds.push_back(std::atof(s.c_str()));
    } else {
      std::fprintf(stderr, "bench_loop: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  char tmpl[] = "/tmp/bench-loop-XXXXXX";
  const char* dir = mkdtemp(tmpl);
  if (!dir) return 1;
  std::printf(
      "closed loop: scripted hand (stereo-like noise, 20-40 ms latency) -> posefilter -> "
      "rsisink <-> krc4-sim, %.0f s per run, engaged after 2 s at a fixed phase; files in %s\n"
      "following error = robot actual pose vs the hand at the same instant (zero lag), base "
      "frame, from 0.5 s after engage\n\n",
      seconds, dir);
  std::printf("%-8s %6s %6s | %-8s %9s %9s %9s %8s %12s | %s\n", "traj", "peak", "(run)",
              "approach", "zero RMS", "zero max", "lag RMS", "lag ms", "limit cyc", "late");
  int failures = 0;
  for (const auto& t : trajectories) {
    for (double v : speeds) {
      Outcome o[2];
      for (int s = 0; s < (with_seed ? 2 : 1); ++s) {
        Case c;
        c.trajectory = t;
        c.peak_mm_s = v;
        c.seed_baseline = s == 1;
        if (s == 0) c.sink_props = sink_props, c.filter_props = filter_props;
        const std::string sub = std::string(dir) + "/" + t + "-" + std::to_string(int(v)) +
                                (c.seed_baseline ? "-seed" : "-project");
        mkdir(sub.c_str(), 0755);
        o[s] = RunCase(c, seconds, sub);
        const sg::CellReport& r = o[s].report;
        if (!o[s].ok) {
          std::printf("%-8s %6.0f %6s | %-8s failed: %s\n", t.c_str(), v, "",
                      s ? "seed" : "project", o[s].error.c_str());
          ++failures;
          continue;
        }
        char lim[32];
        if (r.have_cycle_log)
          std::snprintf(lim, sizeof lim, "%zu/%zu", r.limit_cycles_counted, r.counted_cycles);
        else
          std::snprintf(lim, sizeof lim, "n/a");
        std::printf("%-8s %6.0f %6.0f | %-8s %9.3f %9.3f %9.3f %8.0f %12s | %zu\n", t.c_str(), v,
                    o[s].measured_peak_mm_s, s ? "seed" : "project", r.follow_zero_mm.rms,
                    r.follow_zero_mm.max, r.follow_err_mm.rms, r.lag_ms, lim, r.answers_late);
        std::fflush(stdout);
      }
      if (with_seed && o[0].ok && o[1].ok && o[0].report.follow_zero_mm.rms > 0)
        std::printf(
            "%-8s %6.0f %6s | seed/project zero-lag RMS x%.2f, max x%.2f\n", t.c_str(), v, "",
            o[1].report.follow_zero_mm.rms / o[0].report.follow_zero_mm.rms,
            o[1].report.follow_zero_mm.max / std::max(1e-9, o[0].report.follow_zero_mm.max));
    }
  }
  std::printf(
      "\nlimit cyc: cycles in which an rsisink limit (box, rotation, speed) cut the motion, of "
      "those counted; the acceleration / jerk profile is not counted (n/a: this rsisink has no "
      "cycle-log)\n");
  return failures ? 1 : 0;
}
