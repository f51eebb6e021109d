/**
 * SECTION:element-rsisink
 * @title: rsisink
 *
 * Answers the RSI telegrams of a KUKA KRC4 (RSI Ethernet, every 4 or 12 ms) with hand-guidance
 * corrections: the tracked body's displacement since engage, expressed in the robot base frame
 * through a camera-to-base registration. The correction comes from online motion generation
 * (lib/robot/motion.h) that tracks the filter's predicted pose, velocity and acceleration under
 * speed, acceleration and jerk limits, never leaves the workspace box or the rotation limit (at a
 * face only the motion towards it stops) and halts jerk-limited on a stale pose or disengage.
 * Engine: lib/robot/answerer.h over lib/robot/guidance.h; tests: tests/elements/test_rsisink.cpp,
 * tests/robot (the engine), tests/cell/test_krc4_loop.cpp (against the controller emulator).
 *
 * The element owns a UDP socket bound to the address/port of the RSI configuration (`config`,
 * the same XML file the controller loads; `address`/`port` override it) and a dedicated
 * answering thread (SCHED_FIFO when allowed). It answers from NULL→READY on (GstBaseSink::start),
 * before the first pose arrives, with a zero / hold correction: the robot may start RSI before the
 * cameras do. Each cycle it sends the "pose-at" query upstream for the running time at which the
 * robot will actually be where the next answer sends it: the controller applies that answer with
 * the telegram after the next, so that telegram's due time plus `lead-time` (by default the
 * robot model's dead time and drive lag); posefilter answers with its
 * prediction. When nothing answers it uses the newest pose buffer. It never follows before it is
 * engaged (`engaged`, the `engage` / `disengage` action signals, or the controller's digital input
 * named by `engage-input`). After an outage of the remote pose link (the
 * `sensorguide/link-restored` event from poselinksrc, plugins/common/sglinkevent.h) it stops
 * following and warns: the robot, halted on the stale pose meanwhile, follows again only after a
 * fresh engage (a new rising edge of the input, or `engaged` set again).
 *
 * ## Messages
 * `rsisink-stats`, an element message posted once a second; the `stats` property returns the
 * same structure. Counters since start: telegrams, answered, late (answered more than one cycle
 * after the telegram's kernel receive time), ipoc-gaps, rejected (not answered: malformed,
 * oversized, wrong Type...), foreign (from an address other than `controller`), superseded (a
 * newer telegram was already waiting), controller-late (answers the controller counted late in
 * its `<Delay>`: it held its previous correction, so the next answer steps on from that one,
 * never two cycles' worth; needs DEF_Delay in SEND), sessions, send-errors, pose-fetch-slow,
 * limited (cycles in which a limit acted), cycle-log-dropped. rejected-REASON per reason
 * (oversized, malformed, wrong-root, wrong-type, no-ipoc, bad-ipoc, bad-value, duplicate, missing,
 * unexpected) and limit-NAME per limit (box, rotation, speed, accel, angular-speed, angular-accel,
 * non-finite, jerk, angular-jerk, unsafe). Answer time, kernel receive to sent (us): answer-p50-us,
 * answer-p99-us, answer-p999-us, answer-p9999-us, answer-max-us; its parts: wake-max-us (kernel
 * receive to read by the thread), pose-fetch-max-us. Also cycle-ms (the controller's cycle),
 * last-ipoc, realtime (SCHED_FIFO granted), memory-locked, cpu (the CPU the thread is pinned to,
 * -1 = any), state (as the `state` property) and the last correction x, y, z (mm), a, b, c (deg);
 * with `actual-input`, the robot's actual pose from the latest telegram: actual-x, actual-y,
 * actual-z (mm), actual-a, actual-b, actual-c (deg).
 * `cycle-log` writes every answered cycle to CSV.
 *
 * Each late answer is counted once more by cause: late-host when most of its time passed before
 * the answering thread read the telegram (the thread woke late: load, another real-time task),
 * late-sink when most of it was the sink's own work (read -> sent, or still busy with its
 * previous cycle's pose fetch). The sink's own time read -> sent alone: sink-p99-us,
 * sink-p9999-us, sink-max-us; the same span in the thread's CPU time: sink-cpu-p99-us,
 * sink-cpu-p9999-us, sink-cpu-max-us; late-sink-preempted counts the late-sink answers whose
 * read -> sent span was mostly time the thread was preempted, not working.
 *
 * Real-time set-up of the answering thread, before the first telegram: SCHED_FIFO (`realtime`,
 * `rt-priority`), the process's memory locked (mlockall, when permitted), 256 KiB of its stack
 * prefaulted, and optionally pinned to one CPU (`cpu-affinity`). After that the answer path
 * allocates nothing (tests/robot/test_answer_alloc.cpp counts it).
 *
 * ## Example launch lines
 * |[
 * # The virtual cell: follow the filtered pose, the controller emulator on loopback
 * gst-launch-1.0 ... ! stereotriangulate calibration=data/virtual-cell/calibration.yml \
 *     ! posefilter ! rsisink config=rsi/sensorguide.xml \
 *     registration=data/virtual-cell/registration.yml engaged=true
 * # A real cell: the robot controller at 192.168.1.10, engage from its digital input
 * gst-launch-1.0 ... ! posefilter ! rsisink config=/etc/sensorguide/sensorguide.xml \
 *     address=192.168.1.20 controller=192.168.1.10 engage-input=Engage \
 *     registration=/etc/sensorguide/registration.yml max-speed=100
 * # Replay a recorded pose stream against krc4-sim (run: krc4-sim --config rsi/sensorguide.xml)
 * gst-launch-1.0 filesrc location=poses.gdp ! gdpdepay ! rsisink engaged=true
 * ]|
 */
#ifdef HAVE_CONFIG_H
#include "config.h"
#endif

#include "gstrsisink.h"

#include <sched.h>

#include <cmath>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <string>

#include "core/data_path.h"
#include "core/pose_eigen.h"
#include "core/wire.h"
#include "robot/answerer.h"
#include "rsi/robot_model.h"
#include "sgerror.h"
#include "sglinkevent.h"
#include "sgposequery.h"

GST_DEBUG_CATEGORY_STATIC(gst_rsi_sink_debug);
#define GST_CAT_DEFAULT gst_rsi_sink_debug

namespace {

// Everything C++ of the element, behind the one pointer of the GObject.
struct RsiSinkImpl {
  sg::RsiAnswerer answerer;
  std::string registration_path;
  bool pose_state_input = false;  // caps: x-pose-state (else x-marker-pose)

  std::mutex pose_mu;  // the newest usable pose from a buffer
  bool have_pose = false;
  sg::BodyPose pose;
  int64_t pose_ns = 0;
  uint64_t buffers = 0, invalid_buffers = 0, decode_errors = 0, queries_answered = 0;
};

}  // namespace

struct _GstRsiSink {
  GstBaseSink parent;
  RsiSinkImpl *impl;
};

enum {
  PROP_0,
  PROP_CONFIG,
  PROP_ADDRESS,
  PROP_PORT,
  PROP_CONTROLLER,
  PROP_MODE,
  PROP_REGISTRATION,
  PROP_SCALE,
  PROP_WS_X_MIN,
  PROP_WS_X_MAX,
  PROP_WS_Y_MIN,
  PROP_WS_Y_MAX,
  PROP_WS_Z_MIN,
  PROP_WS_Z_MAX,
  PROP_MAX_ROTATION,
  PROP_MAX_SPEED,
  PROP_MAX_ACCEL,
  PROP_MAX_ANGULAR_SPEED,
  PROP_MAX_ANGULAR_ACCEL,
  PROP_MAX_JERK,
  PROP_MAX_ANGULAR_JERK,
  PROP_TRACKING_BANDWIDTH,
  PROP_CYCLE_LOG,
  PROP_ACTUAL_INPUT,
  PROP_STALE_TIMEOUT,
  PROP_LEAD_TIME,
  PROP_ENGAGED,
  PROP_ENGAGE_INPUT,
  PROP_STATUS_OUTPUT,
  PROP_REALTIME,
  PROP_RT_PRIORITY,
  PROP_CPU_AFFINITY,
  PROP_BOUND_PORT,
  PROP_STATE,
  PROP_TELEGRAMS,
  PROP_ANSWERED,
  PROP_LATE,
  PROP_LATE_HOST,
  PROP_LATE_SINK,
  PROP_IPOC_GAPS,
  PROP_REJECTED,
  PROP_FOREIGN,
  PROP_SUPERSEDED,
  PROP_CONTROLLER_LATE,
  PROP_LIMITED,
  PROP_ANSWER_P50,
  PROP_ANSWER_P99,
  PROP_ANSWER_P999,
  PROP_ANSWER_MAX,
  PROP_ANSWER_P9999,
  PROP_SINK_P9999,
  PROP_SINK_MAX,
  PROP_STATS,
  PROP_BAD_BUFFERS,
};

enum { SIGNAL_ENGAGE, SIGNAL_DISENGAGE, LAST_SIGNAL };
static guint signals[LAST_SIGNAL];

#define DEFAULT_CONFIG (sg::DataFile("rsi/sensorguide.xml").c_str())
#define DEFAULT_CPU_AFFINITY (sg::AnswererSettings().cpu_affinity)

static GstStaticPadTemplate sink_template =
    GST_STATIC_PAD_TEMPLATE("sink", GST_PAD_SINK, GST_PAD_ALWAYS,
                            GST_STATIC_CAPS("application/x-marker-pose; application/x-pose-state"));

#define gst_rsi_sink_parent_class parent_class
G_DEFINE_TYPE(GstRsiSink, gst_rsi_sink, GST_TYPE_BASE_SINK);
GST_ELEMENT_REGISTER_DEFINE(rsisink, "rsisink", GST_RANK_NONE, GST_TYPE_RSI_SINK);

#define GST_TYPE_RSI_SINK_MODE (gst_rsi_sink_mode_get_type())
static GType gst_rsi_sink_mode_get_type(void) {
  static GType type = 0;
  static const GEnumValue values[] = {
      {int(sg::CorrectionMode::kAbsolute), "#ABSOLUTE: total correction since RSI_ON", "absolute"},
      {int(sg::CorrectionMode::kRelative), "#RELATIVE: per-cycle increment", "relative"},
      {0, NULL, NULL}};
  if (g_once_init_enter(&type)) {
    GType t = g_enum_register_static("GstRsiSinkMode", values);
    g_once_init_leave(&type, t);
  }
  return type;
}

// The limit properties: one table maps each to its LimiterParams field.
struct LimitProp {
  int id;
  const char *name, *blurb;
  double min, max;
  double sg::LimiterParams::*field;
  int axis;  // for the box: 0..2 of box_min_mm / box_max_mm (field unused), -1 otherwise
  bool is_max;
};
static const LimitProp kLimitProps[] = {
    {PROP_WS_X_MIN, "workspace-x-min", "Workspace box, lower x of the correction (mm, base frame)",
     -10000, 0, nullptr, 0, false},
    {PROP_WS_X_MAX, "workspace-x-max", "Workspace box, upper x of the correction (mm, base frame)",
     0, 10000, nullptr, 0, true},
    {PROP_WS_Y_MIN, "workspace-y-min", "Workspace box, lower y of the correction (mm, base frame)",
     -10000, 0, nullptr, 1, false},
    {PROP_WS_Y_MAX, "workspace-y-max", "Workspace box, upper y of the correction (mm, base frame)",
     0, 10000, nullptr, 1, true},
    {PROP_WS_Z_MIN, "workspace-z-min", "Workspace box, lower z of the correction (mm, base frame)",
     -10000, 0, nullptr, 2, false},
    {PROP_WS_Z_MAX, "workspace-z-max", "Workspace box, upper z of the correction (mm, base frame)",
     0, 10000, nullptr, 2, true},
    {PROP_MAX_ROTATION, "max-rotation", "Largest rotation correction, angle about any axis (deg)",
     0, 180, &sg::LimiterParams::max_rotation_deg, -1, false},
    {PROP_MAX_SPEED, "max-speed",
     "Largest correction speed of the TCP, along each base axis and as a vector (mm/s)", 0, 2000,
     &sg::LimiterParams::max_speed_mm_s, -1, false},
    {PROP_MAX_ACCEL, "max-accel", "Largest correction acceleration along each base axis (mm/s^2)",
     1, 50000, &sg::LimiterParams::max_accel_mm_s2, -1, false},
    {PROP_MAX_JERK, "max-jerk", "Largest correction jerk along each base axis (mm/s^3)", 10,
     1000000, &sg::LimiterParams::max_jerk_mm_s3, -1, false},
    {PROP_MAX_ANGULAR_SPEED, "max-angular-speed",
     "Largest rotation correction speed, per axis and as a vector (deg/s)", 0, 720,
     &sg::LimiterParams::max_angular_speed_deg_s, -1, false},
    {PROP_MAX_ANGULAR_ACCEL, "max-angular-accel",
     "Largest rotation correction acceleration per axis (deg/s^2)", 1, 36000,
     &sg::LimiterParams::max_angular_accel_deg_s2, -1, false},
    {PROP_MAX_ANGULAR_JERK, "max-angular-jerk",
     "Largest rotation correction jerk per axis (deg/s^3)", 10, 1000000,
     &sg::LimiterParams::max_angular_jerk_deg_s3, -1, false},
    {PROP_TRACKING_BANDWIDTH, "tracking-bandwidth",
     "How fast a tracking error is closed beyond the target's own motion: the feedback's "
     "critically damped poles (Hz)",
     0.1, 50, &sg::LimiterParams::tracking_bandwidth_hz, -1, false},
    {PROP_STALE_TIMEOUT, "stale-timeout",
     "No usable pose for this long: decelerate smoothly and hold (ms)", 1, 10000,
     &sg::LimiterParams::stale_timeout_ms, -1, false},
    {PROP_SCALE, "scale", "Motion scale: robot displacement per hand displacement (factor)", 0, 10,
     &sg::LimiterParams::scale, -1, false},
};

// The string settings of the answerer.
struct StringProp {
  int id;
  std::string sg::AnswererSettings::*field;
};
static const StringProp kStringProps[] = {
    {PROP_CONFIG, &sg::AnswererSettings::config_path},
    {PROP_ADDRESS, &sg::AnswererSettings::address},
    {PROP_CONTROLLER, &sg::AnswererSettings::controller},
    {PROP_ENGAGE_INPUT, &sg::AnswererSettings::engage_input},
    {PROP_STATUS_OUTPUT, &sg::AnswererSettings::status_output},
    {PROP_CYCLE_LOG, &sg::AnswererSettings::cycle_log},
    {PROP_ACTUAL_INPUT, &sg::AnswererSettings::capture_send},
};

// Read-only statistics: counters and answer-time figures.
template <typename T>
struct StatProp {
  int id;
  const char *name, *blurb;
  T sg::AnswerStats::*field;
};
using CounterProp = StatProp<uint64_t>;
using FigureProp = StatProp<double>;
static const CounterProp kCounterProps[] = {
    {PROP_TELEGRAMS, "telegrams", "Valid <Rob> telegrams from the controller (count)",
     &sg::AnswerStats::telegrams},
    {PROP_ANSWERED, "answered", "Answers sent (count)", &sg::AnswerStats::answered},
    {PROP_LATE, "late", "Answers sent more than one cycle after their telegram arrived (count)",
     &sg::AnswerStats::late},
    {PROP_LATE_HOST, "late-host",
     "Late answers whose thread woke late: kernel receive -> read took most of the time (count)",
     &sg::AnswerStats::late_host},
    {PROP_LATE_SINK, "late-sink",
     "Late answers caused by the sink's own work: read -> sent, or a backlog of it (count)",
     &sg::AnswerStats::late_sink},
    {PROP_IPOC_GAPS, "ipoc-gaps", "IPOC advanced by more than one cycle, or repeated (count)",
     &sg::AnswerStats::ipoc_gaps},
    {PROP_REJECTED, "rejected",
     "Malformed, oversized or wrong-Type datagrams from the controller (count)",
     &sg::AnswerStats::rejected},
    {PROP_FOREIGN, "foreign", "Datagrams from other addresses, ignored (count)",
     &sg::AnswerStats::foreign},
    {PROP_SUPERSEDED, "superseded",
     "Telegrams not answered because a newer one was queued or already answered (count)",
     &sg::AnswerStats::superseded},
    {PROP_CONTROLLER_LATE, "controller-late",
     "Answers the controller counted late (its Delay grew beyond the cycles left unanswered); "
     "the next answer stepped on from the correction it held (count)",
     &sg::AnswerStats::controller_late},
    {PROP_LIMITED, "limited",
     "Answered cycles in which a limit (box, rotation, speed, acceleration, jerk) acted (count)",
     &sg::AnswerStats::limited},
};
static const FigureProp kFigureProps[] = {
    {PROP_ANSWER_P50, "answer-p50", "Answer time, median: telegram received -> answer sent (us)",
     &sg::AnswerStats::p50_us},
    {PROP_ANSWER_P99, "answer-p99", "Answer time, 99th percentile (us)", &sg::AnswerStats::p99_us},
    {PROP_ANSWER_P999, "answer-p999", "Answer time, 99.9th percentile (us)",
     &sg::AnswerStats::p999_us},
    {PROP_ANSWER_MAX, "answer-max", "Answer time, largest (us)", &sg::AnswerStats::max_us},
    {PROP_ANSWER_P9999, "answer-p9999", "Answer time, 99.99th percentile (us)",
     &sg::AnswerStats::p9999_us},
    {PROP_SINK_P9999, "sink-p9999",
     "The sink's own time, 99.99th percentile: newest telegram read -> answer sent (us)",
     &sg::AnswerStats::sink_p9999_us},
    {PROP_SINK_MAX, "sink-max", "The sink's own time, largest (us)", &sg::AnswerStats::sink_max_us},
};

static double &LimitField(sg::LimiterParams &p, const LimitProp &lp) {
  if (lp.axis >= 0) return lp.is_max ? p.box_max_mm[lp.axis] : p.box_min_mm[lp.axis];
  return p.*(lp.field);
}

static void gst_rsi_sink_engage(GstRsiSink *self) {
  GST_INFO_OBJECT(self, "engage");
  self->impl->answerer.SetEngaged(true);
}

static void gst_rsi_sink_disengage(GstRsiSink *self) {
  GST_INFO_OBJECT(self, "disengage");
  self->impl->answerer.SetEngaged(false);
}

// The pose link was silent (sglinkevent.h): the robot halted on the stale pose; it must not
// follow the poses that come back by itself. Stop following: a fresh engage is needed.
static gboolean gst_rsi_sink_event(GstBaseSink *sink, GstEvent *event) {
  GstRsiSink *self = GST_RSI_SINK(sink);
  double silence_ms = 0;
  if (sg_link_restored_event_parse(event, &silence_ms) && self->impl->answerer.engaged()) {
    self->impl->answerer.SetEngaged(false);
    GST_ELEMENT_WARNING(self, RESOURCE, READ,
                        ("the pose link was silent for %.0f ms: the robot stopped and holds; "
                         "engage again to follow",
                         silence_ms),
                        ("a fresh rising edge of the engage input, or engaged=true"));
  }
  return GST_BASE_SINK_CLASS(gst_rsi_sink_parent_class)->event(sink, event);
}

static void gst_rsi_sink_set_property(GObject *object, guint prop_id, const GValue *value,
                                      GParamSpec *pspec) {
  GstRsiSink *self = GST_RSI_SINK(object);
  RsiSinkImpl &impl = *self->impl;
  for (const LimitProp &lp : kLimitProps) {
    if (int(prop_id) != lp.id) continue;
    sg::LimiterParams p = impl.answerer.limits();
    LimitField(p, lp) = g_value_get_double(value);
    try {
      impl.answerer.SetLimits(p);
    } catch (const std::exception &e) {
      GST_ELEMENT_WARNING(
          self, RESOURCE, SETTINGS,
          ("%s: value %g rejected: %s", lp.name, g_value_get_double(value), e.what()), (NULL));
    }
    return;
  }
  sg::AnswererSettings s = impl.answerer.settings();
  for (const StringProp &sp : kStringProps) {
    if (int(prop_id) != sp.id) continue;
    s.*(sp.field) = g_value_get_string(value) ? g_value_get_string(value) : "";
    impl.answerer.SetSettings(s);
    return;
  }
  switch (prop_id) {
    case PROP_PORT:
      s.port = g_value_get_int(value);
      break;
    case PROP_MODE:
      s.mode = sg::CorrectionMode(g_value_get_enum(value));
      break;
    case PROP_REALTIME:
      s.realtime = g_value_get_boolean(value);
      break;
    case PROP_RT_PRIORITY:
      s.rt_priority = g_value_get_int(value);
      break;
    case PROP_CPU_AFFINITY:
      s.cpu_affinity = g_value_get_int(value);
      break;
    case PROP_REGISTRATION: {
      impl.registration_path = g_value_get_string(value) ? g_value_get_string(value) : "";
      if (impl.answerer.running()) {  // else loaded at start
        try {
          impl.answerer.SetRegistration(impl.registration_path.empty()
                                            ? sg::Registration()
                                            : sg::LoadRegistration(impl.registration_path));
        } catch (const std::exception &e) {
          GST_ELEMENT_WARNING(self, RESOURCE, SETTINGS, ("registration not changed: %s", e.what()),
                              (NULL));
        }
      }
      return;
    }
    case PROP_LEAD_TIME:
      impl.answerer.SetLeadTime(g_value_get_double(value));
      return;
    case PROP_ENGAGED:
      impl.answerer.SetEngaged(g_value_get_boolean(value));
      return;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec);
      return;
  }
  impl.answerer.SetSettings(s);
}

static GstStructure *gst_rsi_sink_stats_structure(const sg::AnswerStats &st) {
  GstStructure *s = gst_structure_new(
      "rsisink-stats", "telegrams", G_TYPE_UINT64, st.telegrams, "answered", G_TYPE_UINT64,
      st.answered, "late", G_TYPE_UINT64, st.late, "ipoc-gaps", G_TYPE_UINT64, st.ipoc_gaps,
      "rejected", G_TYPE_UINT64, st.rejected, "foreign", G_TYPE_UINT64, st.foreign, "superseded",
      G_TYPE_UINT64, st.superseded, "controller-late", G_TYPE_UINT64, st.controller_late,
      "sessions", G_TYPE_UINT64, st.sessions, "send-errors", G_TYPE_UINT64, st.send_errors,
      "answer-p50-us", G_TYPE_DOUBLE, st.p50_us, "answer-p99-us", G_TYPE_DOUBLE, st.p99_us,
      "answer-p999-us", G_TYPE_DOUBLE, st.p999_us, "answer-max-us", G_TYPE_DOUBLE, st.max_us,
      "cycle-ms", G_TYPE_DOUBLE, st.cycle_ms, "wake-max-us", G_TYPE_DOUBLE, st.wake_max_us,
      "pose-fetch-max-us", G_TYPE_DOUBLE, st.pose_fetch_max_us, "pose-fetch-slow", G_TYPE_UINT64,
      st.pose_fetch_slow, "last-ipoc", G_TYPE_UINT64, st.last_ipoc, "realtime", G_TYPE_BOOLEAN,
      st.realtime, "state", G_TYPE_STRING, sg::GuidanceStateName(st.state), "x", G_TYPE_DOUBLE,
      st.correction.x, "y", G_TYPE_DOUBLE, st.correction.y, "z", G_TYPE_DOUBLE, st.correction.z,
      "a", G_TYPE_DOUBLE, st.correction.a, "b", G_TYPE_DOUBLE, st.correction.b, "c", G_TYPE_DOUBLE,
      st.correction.c, "limited", G_TYPE_UINT64, st.limited, "cycle-log-dropped", G_TYPE_UINT64,
      st.cycle_log_dropped, NULL);
  // Late answers by cause, the sink's own time, the thread's real-time set-up.
  gst_structure_set(s, "late-host", G_TYPE_UINT64, st.late_host, "late-sink", G_TYPE_UINT64,
                    st.late_sink, "late-sink-preempted", G_TYPE_UINT64, st.late_sink_preempted,
                    "sink-cpu-p99-us", G_TYPE_DOUBLE, st.sink_cpu_p99_us, "sink-cpu-p9999-us",
                    G_TYPE_DOUBLE, st.sink_cpu_p9999_us, "sink-cpu-max-us", G_TYPE_DOUBLE,
                    st.sink_cpu_max_us, "answer-p9999-us", G_TYPE_DOUBLE, st.p9999_us,
                    "sink-p99-us", G_TYPE_DOUBLE, st.sink_p99_us, "sink-p9999-us", G_TYPE_DOUBLE,
                    st.sink_p9999_us, "sink-max-us", G_TYPE_DOUBLE, st.sink_max_us, "memory-locked",
                    G_TYPE_BOOLEAN, st.memory_locked, "cpu", G_TYPE_INT, st.cpu, NULL);
  if (st.has_actual) {
    static const char *const kActual[6] = {"actual-x", "actual-y", "actual-z",
                                           "actual-a", "actual-b", "actual-c"};
    for (int i = 0; i < 6; ++i) gst_structure_set(s, kActual[i], G_TYPE_DOUBLE, st.actual[i], NULL);
  }
  for (int r = 1; r < sg::kRsiRejectCount; ++r) {
    std::string key = std::string("rejected-") + sg::RsiRejectName(sg::RsiReject(r));
    gst_structure_set(s, key.c_str(), G_TYPE_UINT64, st.rejected_by[r], NULL);
  }
  for (int b = 0; b < sg::kLimitFlagCount; ++b) {
    std::string key = "limit-" + sg::LimitFlagNames(1u << b);
    gst_structure_set(s, key.c_str(), G_TYPE_UINT64, st.limited_by[b], NULL);
  }
  return s;
}

static void gst_rsi_sink_get_property(GObject *object, guint prop_id, GValue *value,
                                      GParamSpec *pspec) {
  GstRsiSink *self = GST_RSI_SINK(object);
  RsiSinkImpl &impl = *self->impl;
  if (prop_id == PROP_BAD_BUFFERS) {
    GST_OBJECT_LOCK(self);
    g_value_set_uint64(value, impl.decode_errors);
    GST_OBJECT_UNLOCK(self);
    return;
  }
  for (const LimitProp &lp : kLimitProps) {
    if (int(prop_id) != lp.id) continue;
    sg::LimiterParams p = impl.answerer.limits();
    g_value_set_double(value, LimitField(p, lp));
    return;
  }
  const sg::AnswererSettings s = impl.answerer.settings();
  for (const StringProp &sp : kStringProps) {
    if (int(prop_id) != sp.id) continue;
    g_value_set_string(value, (s.*(sp.field)).c_str());
    return;
  }
  if (prop_id >= PROP_STATE) {
    const sg::AnswerStats st = impl.answerer.stats();
    for (const CounterProp &c : kCounterProps)
      if (int(prop_id) == c.id) return g_value_set_uint64(value, st.*(c.field));
    for (const FigureProp &f : kFigureProps)
      if (int(prop_id) == f.id) return g_value_set_double(value, st.*(f.field));
    if (prop_id == PROP_STATE) return g_value_set_string(value, sg::GuidanceStateName(st.state));
    if (prop_id == PROP_STATS) return g_value_take_boxed(value, gst_rsi_sink_stats_structure(st));
  }
  switch (prop_id) {
    case PROP_PORT:
      g_value_set_int(value, s.port);
      break;
    case PROP_MODE:
      g_value_set_enum(value, int(s.mode));
      break;
    case PROP_REALTIME:
      g_value_set_boolean(value, s.realtime);
      break;
    case PROP_RT_PRIORITY:
      g_value_set_int(value, s.rt_priority);
      break;
    case PROP_CPU_AFFINITY:
      g_value_set_int(value, s.cpu_affinity);
      break;
    case PROP_REGISTRATION:
      g_value_set_string(value, impl.registration_path.c_str());
      break;
    case PROP_LEAD_TIME:
      g_value_set_double(value, impl.answerer.lead_time());
      break;
    case PROP_ENGAGED:
      g_value_set_boolean(value, impl.answerer.engaged());
      break;
    case PROP_BOUND_PORT:
      g_value_set_int(value, impl.answerer.running() ? impl.answerer.bound_port() : 0);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec);
      break;
  }
}

// On the answering thread, after each answer: the pose for now + ahead_ns (two cycles +
// lead-time).
static bool gst_rsi_sink_pose_at(GstRsiSink *self, int64_t now_ns, int64_t ahead_ns,
                                 sg::BodyPose *pose, int64_t *pose_ns) {
  RsiSinkImpl &impl = *self->impl;
  GstClock *clock = gst_element_get_clock(GST_ELEMENT(self));
  if (clock && GST_STATE(self) == GST_STATE_PLAYING) {
    const GstClockTime base = gst_element_get_base_time(GST_ELEMENT(self));
    const GstClockTime now = gst_clock_get_time(clock);
    if (now >= base) {
      const GstClockTime rt_now = now - base;
      const int64_t ahead = ahead_ns;
      const GstClockTime rt =
          ahead >= 0 || GstClockTime(-ahead) <= rt_now ? GstClockTime(int64_t(rt_now) + ahead) : 0;
      GstQuery *q = sg_pose_at_query_new(rt);
      sg::PoseState st;
      const bool answered =
          gst_pad_peer_query(GST_BASE_SINK_PAD(self), q) && sg_pose_at_query_parse_answer(q, &st);
      gst_query_unref(q);
      if (answered) {
        gst_object_unref(clock);
        ++impl.queries_answered;
        if (!sg::BodyPoseFromState(st, pose)) return false;  // upstream says: no usable pose now
        const int64_t age =
            st.measurement_ns <= rt_now ? int64_t(rt_now - st.measurement_ns) : int64_t(0);
        *pose_ns = now_ns - age;
        return true;
      }
    }
  }
  if (clock) gst_object_unref(clock);
  std::lock_guard<std::mutex> lock(impl.pose_mu);
  if (!impl.have_pose) return false;
  *pose = impl.pose;
  *pose_ns = impl.pose_ns;
  return true;
}

static gboolean gst_rsi_sink_start(GstBaseSink *sink) {
  GstRsiSink *self = GST_RSI_SINK(sink);
  RsiSinkImpl &impl = *self->impl;
  {
    std::lock_guard<std::mutex> lock(impl.pose_mu);
    impl.have_pose = false;
  }
  GST_OBJECT_LOCK(self);
  impl.decode_errors = 0;
  GST_OBJECT_UNLOCK(self);
  try {
    impl.answerer.SetRegistration(impl.registration_path.empty()
                                      ? sg::Registration()
                                      : sg::LoadRegistration(impl.registration_path));
  } catch (const std::exception &e) {
    GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("Bad registration file: %s", e.what()),
                      ("property 'registration' names the camera->base registration YAML"));
    return FALSE;
  }
  if (impl.registration_path.empty())
    GST_WARNING_OBJECT(self, "no registration set: the camera frame is taken as the base frame");
  try {
    impl.answerer.Start();
  } catch (const sg::AnswererError &e) {
    if (e.kind == sg::AnswererError::kSocket)
      GST_ELEMENT_ERROR(self, RESOURCE, OPEN_READ_WRITE, ("%s", e.what()), (NULL));
    else
      GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("%s", e.what()), (NULL));
    return FALSE;
  } catch (const std::exception &e) {
    GST_ELEMENT_ERROR(self, LIBRARY, FAILED, ("%s", e.what()), (NULL));
    return FALSE;
  }
  return TRUE;
}

static gboolean gst_rsi_sink_stop(GstBaseSink *sink) {
  GstRsiSink *self = GST_RSI_SINK(sink);
  return SG_TRY_ELEMENT(self, self->impl->answerer.Stop());
}

static gboolean gst_rsi_sink_set_caps(GstBaseSink *sink, GstCaps *caps) {
  GstRsiSink *self = GST_RSI_SINK(sink);
  const GstStructure *s = gst_caps_get_structure(caps, 0);
  self->impl->pose_state_input = gst_structure_has_name(s, sg::kPoseStateCaps);
  GST_INFO_OBJECT(self, "pose input: %s", gst_structure_get_name(s));
  return TRUE;
}

static GstFlowReturn gst_rsi_sink_render(GstBaseSink *sink, GstBuffer *buf) {
  GstRsiSink *self = GST_RSI_SINK(sink);
  RsiSinkImpl &impl = *self->impl;
  GstMapInfo map;
  if (!gst_buffer_map(buf, &map, GST_MAP_READ)) return GST_FLOW_OK;
  std::string error;
  sg::BodyPose pose;
  bool ok = false, usable = false;
  if (impl.pose_state_input) {
    sg::PoseState st;
    ok = sg::Decode(map.data, map.size, &st, &error);
    usable = ok && sg::BodyPoseFromState(st, &pose);
  } else {
    sg::MarkerPose mp;
    ok = sg::Decode(map.data, map.size, &mp, &error);
    if (ok && mp.valid) {
      usable = true;
      pose.position_mm = {mp.position_mm.x, mp.position_mm.y, mp.position_mm.z};
      pose.orientation = Eigen::Quaterniond(mp.orientation.w, mp.orientation.x, mp.orientation.y,
                                            mp.orientation.z);
    }
  }
  gst_buffer_unmap(buf, &map);
  // A broken buffer is no pose: the limiter halts after stale-timeout as for a lost marker.
  if (!ok) SG_BAD_INPUT(self, &impl.decode_errors, "pose buffer", error, buf);
  std::lock_guard<std::mutex> lock(impl.pose_mu);
  ++impl.buffers;
  if (!ok) return GST_FLOW_OK;
  if (!usable) {
    ++impl.invalid_buffers;
    return GST_FLOW_OK;
  }
  impl.pose = pose;
  impl.pose_ns = sg::RsiAnswerer::NowNs();
  impl.have_pose = true;
  return GST_FLOW_OK;
}

static void gst_rsi_sink_finalize(GObject *object) {
  GstRsiSink *self = GST_RSI_SINK(object);
  delete self->impl;
  self->impl = nullptr;
  G_OBJECT_CLASS(parent_class)->finalize(object);
}

static void gst_rsi_sink_init(GstRsiSink *self) {
  self->impl = new RsiSinkImpl();
  sg::AnswererSettings s;
  s.config_path = DEFAULT_CONFIG;
  self->impl->answerer.SetSettings(s);
  // Newest pose as soon as it arrives; never block a state change waiting for a first pose.
  gst_base_sink_set_sync(GST_BASE_SINK(self), FALSE);
  gst_base_sink_set_async_enabled(GST_BASE_SINK(self), FALSE);
  gst_base_sink_set_qos_enabled(GST_BASE_SINK(self), FALSE);
  gst_base_sink_set_last_sample_enabled(GST_BASE_SINK(self), FALSE);

  self->impl->answerer.SetLog([self](sg::RsiAnswerer::LogLevel level, const std::string &msg) {
    switch (level) {
      case sg::RsiAnswerer::LogLevel::kInfo:
        GST_INFO_OBJECT(self, "%s", msg.c_str());
        break;
      case sg::RsiAnswerer::LogLevel::kWarning:
        GST_WARNING_OBJECT(self, "%s", msg.c_str());
        break;
      case sg::RsiAnswerer::LogLevel::kNotice:
        GST_ELEMENT_WARNING(self, RESOURCE, SETTINGS, ("%s", msg.c_str()), (NULL));
        break;
      case sg::RsiAnswerer::LogLevel::kError:
        GST_ERROR_OBJECT(self, "%s", msg.c_str());
        break;
    }
  });
  self->impl->answerer.SetPoseSource(
      [self](int64_t now, int64_t ahead, sg::BodyPose *pose, int64_t *t) {
        return gst_rsi_sink_pose_at(self, now, ahead, pose, t);
      });
  self->impl->answerer.SetStatsSink([self](const sg::AnswerStats &st) {
    gst_element_post_message(
        GST_ELEMENT(self),
        gst_message_new_element(GST_OBJECT(self), gst_rsi_sink_stats_structure(st)));
  });
}

static void gst_rsi_sink_class_init(GstRsiSinkClass *klass) {
  GObjectClass *gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass *element_class = GST_ELEMENT_CLASS(klass);
  GstBaseSinkClass *base_class = GST_BASE_SINK_CLASS(klass);

  gobject_class->set_property = gst_rsi_sink_set_property;
  gobject_class->get_property = gst_rsi_sink_get_property;
  gobject_class->finalize = gst_rsi_sink_finalize;

  const GParamFlags rw = GParamFlags(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS);
  // The socket opens at NULL->READY (GstBaseSink::start): these take effect at the next start.
  const GParamFlags rw_ready = rw;
  const GParamFlags rw_play = GParamFlags(rw | GST_PARAM_MUTABLE_PLAYING);
  const GParamFlags ro = GParamFlags(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS);

  g_object_class_install_property(
      gobject_class, PROP_CONFIG,
      g_param_spec_string("config", "RSI configuration",
                          "RSI Ethernet configuration XML (the file the controller loads): bind "
                          "address/port, SENTYPE, the RECEIVE layout of the answer",
                          DEFAULT_CONFIG, rw_ready));
  g_object_class_install_property(
      gobject_class, PROP_ADDRESS,
      g_param_spec_string("address", "Bind address",
                          "IPv4 address to bind; empty = IP_NUMBER of the configuration", "",
                          rw_ready));
  g_object_class_install_property(
      gobject_class, PROP_PORT,
      g_param_spec_int("port", "Bind port",
                       "UDP port to bind; -1 = PORT of the configuration, 0 = any free port "
                       "(read it back from bound-port)",
                       -1, 65535, -1, rw_ready));
  g_object_class_install_property(
      gobject_class, PROP_CONTROLLER,
      g_param_spec_string("controller", "Controller address",
                          "IPv4 address of the robot controller; datagrams from any other "
                          "address are ignored and counted (empty = accept any, not recommended)",
                          "127.0.0.1", rw_ready));
  g_object_class_install_property(
      gobject_class, PROP_MODE,
      g_param_spec_enum("mode", "Correction mode",
                        "Must match the KRL program's RSI_ON(#ABSOLUTE | #RELATIVE)",
                        GST_TYPE_RSI_SINK_MODE, int(sg::CorrectionMode::kAbsolute), rw_ready));
  g_object_class_install_property(
      gobject_class, PROP_REGISTRATION,
      g_param_spec_string("registration", "Camera-to-base registration",
                          "YAML with R, T (x_base = R x_camera + T, mm); empty = the camera frame "
                          "is the base frame",
                          "", rw_play));
  const sg::LimiterParams defaults;
  for (const LimitProp &lp : kLimitProps) {
    sg::LimiterParams d = defaults;
    g_object_class_install_property(gobject_class, lp.id,
                                    g_param_spec_double(lp.name, lp.name, lp.blurb, lp.min, lp.max,
                                                        LimitField(d, lp), rw_play));
  }
  // The blurb states the automatic value the robot model gives, so gst-inspect cannot drift.
  static char lead_blurb[320];
  g_snprintf(lead_blurb, sizeof lead_blurb,
             "The pose-at query asks for the due time of the telegram that applies the next "
             "answer (two cycles ahead) plus this (ms): when the robot will actually be where "
             "that answer sends it; -1 = the robot "
             "model's dead time + drive lag at the controller's cycle (lib/rsi/robot_model.h: "
             "%.1f ms at 4 ms)",
             1e3 * sg::RobotFollowDelayS(sg::RobotModelParams(), 0.004));
  g_object_class_install_property(
      gobject_class, PROP_LEAD_TIME,
      g_param_spec_double("lead-time", "Lead time", lead_blurb, -1, 500, -1, rw_play));
  g_object_class_install_property(
      gobject_class, PROP_CYCLE_LOG,
      g_param_spec_string("cycle-log", "Cycle log",
                          "CSV written once per answered cycle (ipoc, mono_ns, state, limits "
                          "bitmask, absolute correction x,y,z mm a,b,c deg, target tx,ty,tz mm), "
                          "off the answering thread; empty = none",
                          "", rw_ready));
  g_object_class_install_property(
      gobject_class, PROP_ACTUAL_INPUT,
      g_param_spec_string("actual-input", "Actual input",
                          "Key of a Cartesian <Rob> field (SEND section, e.g. \"RIst\") with the "
                          "robot's actual pose, reported in the stats (actual-x .. actual-c, mm, "
                          "deg); empty = none; the configuration must send it",
                          "", rw_ready));
  g_object_class_install_property(
      gobject_class, PROP_ENGAGED,
      g_param_spec_boolean("engaged", "Engaged",
                           "Follow the body (anchored at its pose when engaged: no jump); FALSE "
                           "stops smoothly and holds",
                           FALSE, rw_play));
  g_object_class_install_property(
      gobject_class, PROP_ENGAGE_INPUT,
      g_param_spec_string("engage-input", "Engage input",
                          "Key of a <Rob> field (SEND section, e.g. \"Engage\") whose rising edge "
                          "engages and falling edge disengages; empty = not used",
                          "", rw_ready));
  g_object_class_install_property(
      gobject_class, PROP_STATUS_OUTPUT,
      g_param_spec_string("status-output", "Status output",
                          "Key of a <Sen> field (RECEIVE section) set to the status bits: 1 = "
                          "tracking, 2 = engaged; empty or absent from the configuration = not "
                          "used",
                          "DiO", rw_ready));
  g_object_class_install_property(
      gobject_class, PROP_REALTIME,
      g_param_spec_boolean("realtime", "Real-time",
                           "Run the answering thread SCHED_FIFO (a warning says so when the "
                           "system does not allow it)",
                           TRUE, rw_ready));
  g_object_class_install_property(
      gobject_class, PROP_RT_PRIORITY,
      g_param_spec_int("rt-priority", "Real-time priority", "SCHED_FIFO priority (1..99)", 1, 99,
                       50, rw_ready));
  g_object_class_install_property(
      gobject_class, PROP_CPU_AFFINITY,
      g_param_spec_int("cpu-affinity", "CPU affinity",
                       "Pin the answering thread to this CPU (0-based index); -1 = any CPU (a "
                       "warning says so when the CPU cannot be used)",
                       -1, CPU_SETSIZE - 1, DEFAULT_CPU_AFFINITY, rw_ready));
  g_object_class_install_property(
      gobject_class, PROP_BOUND_PORT,
      g_param_spec_int("bound-port", "Bound port", "UDP port actually bound (0 when stopped)", 0,
                       65535, 0, ro));
  g_object_class_install_property(
      gobject_class, PROP_STATE,
      g_param_spec_string("state", "Guidance state",
                          "disengaged, waiting-for-pose, tracking or halted (stale pose)",
                          "disengaged", ro));
  for (const CounterProp &c : kCounterProps)
    g_object_class_install_property(
        gobject_class, c.id, g_param_spec_uint64(c.name, c.name, c.blurb, 0, G_MAXUINT64, 0, ro));
  for (const FigureProp &f : kFigureProps)
    g_object_class_install_property(
        gobject_class, f.id, g_param_spec_double(f.name, f.name, f.blurb, 0, G_MAXDOUBLE, 0, ro));
  g_object_class_install_property(
      gobject_class, PROP_STATS,
      g_param_spec_boxed("stats", "Statistics",
                         "All counters, answer-time figures (us), state and the last correction "
                         "(mm, deg), as posted once a second in the rsisink-stats message",
                         GST_TYPE_STRUCTURE, ro));
  g_object_class_install_property(
      gobject_class, PROP_BAD_BUFFERS,
      g_param_spec_uint64("bad-buffers", "Bad buffers",
                          "Pose buffers that could not be decoded since start, taken as no pose "
                          "(count)",
                          0, G_MAXUINT64, 0, ro));

  signals[SIGNAL_ENGAGE] = g_signal_new_class_handler(
      "engage", G_TYPE_FROM_CLASS(klass), GSignalFlags(G_SIGNAL_RUN_LAST | G_SIGNAL_ACTION),
      G_CALLBACK(gst_rsi_sink_engage), NULL, NULL, NULL, G_TYPE_NONE, 0);
  signals[SIGNAL_DISENGAGE] = g_signal_new_class_handler(
      "disengage", G_TYPE_FROM_CLASS(klass), GSignalFlags(G_SIGNAL_RUN_LAST | G_SIGNAL_ACTION),
      G_CALLBACK(gst_rsi_sink_disengage), NULL, NULL, NULL, G_TYPE_NONE, 0);

  gst_element_class_add_static_pad_template(element_class, &sink_template);
  gst_element_class_set_static_metadata(
      element_class, "KUKA RSI sink", "Sink/Network/Robot",
      "Answers KUKA KRC4 RSI telegrams every cycle with limited hand-guidance corrections from "
      "a pose stream",
      "sensorguide");
  gst_type_mark_as_plugin_api(GST_TYPE_RSI_SINK_MODE, GstPluginAPIFlags(0));

  base_class->start = GST_DEBUG_FUNCPTR(gst_rsi_sink_start);
  base_class->stop = GST_DEBUG_FUNCPTR(gst_rsi_sink_stop);
  base_class->set_caps = GST_DEBUG_FUNCPTR(gst_rsi_sink_set_caps);
  base_class->render = GST_DEBUG_FUNCPTR(gst_rsi_sink_render);
  base_class->event = GST_DEBUG_FUNCPTR(gst_rsi_sink_event);

  GST_DEBUG_CATEGORY_INIT(gst_rsi_sink_debug, "rsisink", 0, "KUKA RSI sink");
}
