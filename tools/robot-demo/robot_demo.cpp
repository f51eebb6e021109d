#include "robot_demo.h"

#include <gst/gst.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <thread>

#include "core/kuka_rotation.h"
#include "core/pose_csv.h"
#include "core/wire.h"
#include "robot/registration.h"

namespace sg {
namespace {

// Smooth 0 -> 1 between a and b (zero velocity at both ends).
double Ease(double t, double a, double b) {
  if (t <= a) return 0;
  if (t >= b) return 1;
  return 0.5 - 0.5 * std::cos(kPi * (t - a) / (b - a));
}

MarkerPose ScriptPose(const RobotDemoOptions& o, double t) {
  const double s = Ease(t, o.move_start_s, o.move_end_s);
  MarkerPose p;
  p.valid = true;
  p.position_mm = {o.p0_mm[0] + s * o.move_mm[0], o.p0_mm[1] + s * o.move_mm[1],
                   o.p0_mm[2] + s * o.move_mm[2]};
  Eigen::Quaterniond q(Eigen::AngleAxisd(DegToRad(s * o.turn_deg), Eigen::Vector3d::UnitY()));
  p.orientation = {q.w(), q.x(), q.y(), q.z()};
  return p;
}

std::string PopError(GstElement* pipeline) {
  GstBus* bus = gst_element_get_bus(pipeline);
  std::string out;
  while (GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR)) {
    GError* err = nullptr;
    gst_message_parse_error(m, &err, nullptr);
    if (!out.empty()) out += "; ";
    out += err->message;
    g_error_free(err);
    gst_message_unref(m);
  }
  gst_object_unref(bus);
  return out;
}

}  // namespace

RobotDemoReport RunRobotDemo(const RobotDemoOptions& o) {
  RobotDemoReport r;
  gst_init(nullptr, nullptr);
  Registration reg;
  try {
    if (!o.registration.empty()) reg = LoadRegistration(o.registration);
    r.sim_options.config = LoadRsiConfig(o.config);
  } catch (const std::exception& e) {
    r.error = e.what();
    return r;
  }

  GError* perr = nullptr;
  GstElement* pipeline = gst_parse_launch(
      "appsrc name=src is-live=true format=time do-timestamp=true "
      "caps=application/x-marker-pose ! rsisink name=sink port=0 engaged=true",
      &perr);
  if (!pipeline) {
    r.error = std::string("pipeline: ") + (perr ? perr->message : "?");
    if (perr) g_error_free(perr);
    return r;
  }
  GstElement* src = gst_bin_get_by_name(GST_BIN(pipeline), "src");
  GstElement* sink = gst_bin_get_by_name(GST_BIN(pipeline), "sink");
  g_object_set(sink, "config", o.config.c_str(), "registration", o.registration.c_str(), "mode",
               o.relative ? 1 : 0, "max-speed", o.max_speed_mm_s, "stale-timeout",
               o.stale_timeout_ms, "realtime", o.realtime, NULL);
  if (gst_element_set_state(pipeline, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE) {
    r.error = "pipeline does not start: " + PopError(pipeline);
    gst_element_set_state(pipeline, GST_STATE_NULL);
    gst_object_unref(src);
    gst_object_unref(sink);
    gst_object_unref(pipeline);
    return r;
  }
  int port = 0;
  g_object_get(sink, "bound-port", &port, NULL);

  Krc4SimOptions& so = r.sim_options;
  so.sensor_host = "127.0.0.1";
  so.sensor_port = uint16_t(port);
  so.bind_host = "127.0.0.1";
  so.cycle_ms = o.cycle_ms;
  so.cycles = uint64_t(std::llround(o.seconds * 1000.0 / o.cycle_ms));
  so.relative = o.relative;
  so.realtime = o.realtime;
  std::string csv = o.csv;
  if (csv.empty()) {
    char tmpl[] = "/tmp/robot-demo-XXXXXX";
    const int fd = mkstemp(tmpl);
    if (fd >= 0) close(fd);
    csv = tmpl;
  }
  so.csv_path = csv;
  if (o.sim_setup) o.sim_setup(&so);

  // The hand: a pose every 20 ms (50 fps cameras), until the stream is stopped.
  std::atomic<bool> stop{false};
  std::thread feeder([&]() {
    const auto t0 = std::chrono::steady_clock::now();
    auto next = t0;
    while (!stop) {
      const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (o.stop_stream_s < 0 || t < o.stop_stream_s) {
        std::vector<uint8_t> bytes = Encode(ScriptPose(o, t));
        GstBuffer* buf = gst_buffer_new_memdup(bytes.data(), bytes.size());
        GstFlowReturn ret = GST_FLOW_OK;
        g_signal_emit_by_name(src, "push-buffer", buf, &ret);
        gst_buffer_unref(buf);
      }
      next += std::chrono::milliseconds(20);
      std::this_thread::sleep_until(next);
    }
  });

  Krc4Sim sim(so);
  r.sim = sim.Run();
  stop = true;
  feeder.join();

  GstStructure* st = nullptr;
  g_object_get(sink, "stats", &st, NULL);
  if (st) {
    gst_structure_get_uint64(st, "telegrams", &r.telegrams);
    gst_structure_get_uint64(st, "answered", &r.answered);
    gst_structure_get_uint64(st, "late", &r.late);
    gst_structure_get_uint64(st, "rejected", &r.rejected);
    gst_structure_get_uint64(st, "superseded", &r.superseded);
    gst_structure_get_uint64(st, "controller-late", &r.controller_late);
    gst_structure_get_uint64(st, "ipoc-gaps", &r.ipoc_gaps);
    gst_structure_get_double(st, "answer-p50-us", &r.p50_us);
    gst_structure_get_double(st, "answer-p99-us", &r.p99_us);
    gst_structure_get_double(st, "answer-p999-us", &r.p999_us);
    gst_structure_get_double(st, "answer-max-us", &r.max_us);
    gst_structure_get_double(st, "pose-fetch-max-us", &r.pose_fetch_max_us);
    gst_structure_get_double(st, "wake-max-us", &r.wake_max_us);
    gst_structure_get_uint64(st, "pose-fetch-slow", &r.pose_fetch_slow);
    gboolean rt = FALSE;
    gst_structure_get_boolean(st, "realtime", &rt);
    r.rsisink_realtime = rt;
    if (const char* s = gst_structure_get_string(st, "state")) r.state = s;
    gst_structure_free(st);
  }
  const std::string perror = PopError(pipeline);
  gst_element_set_state(pipeline, GST_STATE_NULL);
  gst_object_unref(src);
  gst_object_unref(sink);
  gst_object_unref(pipeline);

  // What the script commands at its end (or at the stop), through the registration.
  const double t_end = o.stop_stream_s >= 0 ? o.stop_stream_s : o.seconds;
  const MarkerPose last = ScriptPose(o, t_end);
  const Eigen::Vector3d d_cam(last.position_mm.x - o.p0_mm[0], last.position_mm.y - o.p0_mm[1],
                              last.position_mm.z - o.p0_mm[2]);
  const Eigen::Vector3d d_base = reg.rotation * d_cam;
  const Eigen::Matrix3d rot_cam = Eigen::Quaterniond(last.orientation.w, last.orientation.x,
                                                     last.orientation.y, last.orientation.z)
                                      .toRotationMatrix();
  const KukaAbc abc = AbcFromRotation(reg.rotation * rot_cam * reg.rotation.transpose());
  r.commanded = {d_base.x() + 0.0, d_base.y() + 0.0, d_base.z() + 0.0,
                 abc.a_deg + 0.0,  abc.b_deg + 0.0,  abc.c_deg + 0.0};  // + 0.0: no "-0"
  r.expected_pose = Krc4Sim::ApplyCorrection(so.start_pose, r.commanded);

  try {
    const std::vector<PoseRow> rows = ReadPoseCsv(csv);
    const size_t stop_row =
        o.stop_stream_s >= 0 ? size_t(o.stop_stream_s * 1000.0 / o.cycle_ms) : rows.size();
    for (size_t i = 0; i < rows.size(); ++i) {
      const Vec3& p = rows[i].position_mm;
      r.positions.push_back({p.x, p.y, p.z});
      if (i > 0) {
        const auto& a = r.positions[i - 1];
        const double step = std::sqrt((p.x - a[0]) * (p.x - a[0]) + (p.y - a[1]) * (p.y - a[1]) +
                                      (p.z - a[2]) * (p.z - a[2]));
        r.max_step_mm = std::max(r.max_step_mm, step);
      }
      if (i >= stop_row) {
        auto it = rows[i].extra.find("answer");
        if (it != rows[i].extra.end() && it->second == "ok") ++r.answers_after_stop;
      }
    }
    if (stop_row < r.positions.size()) {
      const auto& a = r.positions[stop_row];
      const auto& b = r.positions.back();
      r.travel_after_stop_mm =
          std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                    (a[2] - b[2]) * (a[2] - b[2]));
    }
    for (size_t i = r.positions.size(); i-- > 1;) {
      const auto& a = r.positions[i];
      const auto& b = r.positions[i - 1];
      if (std::fabs(a[0] - b[0]) + std::fabs(a[1] - b[1]) + std::fabs(a[2] - b[2]) > 1e-9) break;
      ++r.still_cycles_at_end;
    }
  } catch (const std::exception& e) {
    r.error = e.what();
  }
  if (o.csv.empty()) unlink(csv.c_str());

  if (!perror.empty()) r.error = perror;
  if (r.error.empty() && r.sim.stop != Krc4SimStop::kDone) r.error = r.sim.message;
  // Every answer carries an IPOC the controller sent; one that arrives after its cycle (a late
  // cycle) is a stale answer for the emulator, never more of those than late cycles.
  r.ok = r.error.empty() && r.sim.protocol_errors == 0 && r.sim.unknown_ipoc == 0 &&
         r.sim.stale_answers <= r.sim.late && r.sim.extra_answers <= r.sim.duplicated;
  return r;
}

std::string FormatRobotDemoReport(const RobotDemoOptions& o, const RobotDemoReport& r) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(3);
  s << FormatKrc4SimSummary(r.sim_options, r.sim, false);
  s << "rsisink: " << r.telegrams << " telegrams, " << r.answered << " answered, " << r.late
    << " late by its own clock, " << r.superseded << " superseded, " << r.controller_late
    << " reported late by the controller, " << r.rejected << " rejected, " << r.ipoc_gaps
    << " IPOC gaps; answer time (receive -> sent) p50 " << r.p50_us << " us, p99 " << r.p99_us
    << " us, p99.9 " << r.p999_us << " us, max " << r.max_us
    << " us (of which kernel receive -> read max " << r.wake_max_us << " us); pose fetch max "
    << r.pose_fetch_max_us << " us (" << r.pose_fetch_slow << " over 1 ms); "
    << (r.rsisink_realtime ? "SCHED_FIFO" : "not real-time") << "; state " << r.state << "\n";
  const auto& c = r.commanded;
  const auto& f = r.sim.final_pose;
  const auto& e = r.expected_pose;
  s << "commanded correction: X " << c[0] << " Y " << c[1] << " Z " << c[2] << " mm, A " << c[3]
    << " B " << c[4] << " C " << c[5] << " deg\n";
  if (o.stop_stream_s < 0) {
    const double err = std::sqrt((f[0] - e[0]) * (f[0] - e[0]) + (f[1] - e[1]) * (f[1] - e[1]) +
                                 (f[2] - e[2]) * (f[2] - e[2]));
    s << "robot final pose vs commanded: X " << f[0] << " / " << e[0] << ", Y " << f[1] << " / "
      << e[1] << ", Z " << f[2] << " / " << e[2] << " mm (error " << err << " mm), A " << f[3]
      << " / " << e[3] << " deg\n";
  } else {
    s << "pose stream stopped at " << o.stop_stream_s << " s: robot travelled "
      << r.travel_after_stop_mm << " mm after the stop, then stood still for the last "
      << r.still_cycles_at_end << " cycles; " << r.answers_after_stop
      << " answers on time after the stop\n";
  }
  s << "largest robot step per cycle: " << r.max_step_mm << " mm (max-speed " << o.max_speed_mm_s
    << " mm/s = " << o.max_speed_mm_s * o.cycle_ms / 1000.0 << " mm per cycle)\n";
  s << "result: " << (r.ok ? "OK" : "FAILED");
  if (!r.error.empty()) s << " — " << r.error;
  s << "\n";
  return s.str();
}

}  // namespace sg
