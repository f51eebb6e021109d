// rsisink element: answers over loopback UDP, limits, halt, engage, modes, statistics, bad input
// and clear errors. The controller side is a plain socket (rsi_loopback.h).
#include <dirent.h>
#include <gst/check/gstharness.h>

#include <Eigen/Geometry>
#include <atomic>
#include <cmath>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "core/wire.h"
#include "rsi_loopback.h"
#include "sglinkevent.h"
#include "sgposequery.h"
#include "sgtest.h"

static std::string Config() { return SgSourcePath("rsi/sensorguide.xml"); }

static GstHarness* NewSink(const char* caps = sg::kMarkerPoseCaps) {
  GstHarness* h = gst_harness_new("rsisink");
  // The harness starts the element; rsisink binds at NULL->READY: configure it in NULL.
  gst_element_set_state(h->element, GST_STATE_NULL);
  // Staleness is the subject of one test only: elsewhere a busy machine must not make the
  // pushed pose stale while the test is cycling.
  g_object_set(h->element, "port", 0, "config", Config().c_str(), "stale-timeout", 10000.0, NULL);
  gst_harness_set_src_caps_str(h, caps);
  return h;
}

static int BoundPort(GstHarness* h) {
  int port = 0;
  g_object_get(h->element, "bound-port", &port, NULL);
  ck_assert_int_gt(port, 0);
  return port;
}

static void PushPose(GstHarness* h, double x, double y, double z,
                     Eigen::Quaterniond q = Eigen::Quaterniond::Identity(), bool valid = true) {
  sg::MarkerPose p;
  p.valid = valid;
  p.position_mm = {x, y, z};
  p.orientation = {q.w(), q.x(), q.y(), q.z()};
  std::vector<uint8_t> bytes = sg::Encode(p);
  GstBuffer* buf = gst_buffer_new_memdup(bytes.data(), bytes.size());
  ck_assert_int_eq(gst_harness_push(h, buf), GST_FLOW_OK);
}

static std::string State(GstHarness* h) {
  gchar* s = nullptr;
  g_object_get(h->element, "state", &s, NULL);
  std::string out = s ? s : "";
  g_free(s);
  return out;
}

static guint64 Counter(GstHarness* h, const char* name) {
  guint64 v = 0;
  g_object_get(h->element, name, &v, NULL);
  return v;
}

#define ASSERT_STATE(h, expected)                                                   \
  do {                                                                              \
    const std::string st_ = State(h);                                               \
    ck_assert_msg(st_ == expected, "state %s, expected %s", st_.c_str(), expected); \
  } while (0)

// One cycle: send IPOC, expect the answer with the same IPOC, strictly well-formed.
static sg::RsiTelegram Cycle(LoopbackController& c, uint64_t ipoc, const char* field = nullptr,
                             double value = 0) {
  c.Send(ipoc, field, value);
  sg::RsiTelegram t;
  sg::RsiReject r = sg::RsiReject::kMalformed;
  ck_assert_msg(c.Recv(&t, 2000, &r), "no answer to IPOC %llu", (unsigned long long)ipoc);
  ck_assert_msg(r == sg::RsiReject::kNone, "answer rejected (%s): %s", sg::RsiRejectName(r),
                c.last_raw.c_str());
  ck_assert_uint_eq(t.ipoc, ipoc);
  return t;
}

GST_START_TEST(test_answers_before_first_pose) {
  GstHarness* h = NewSink();
  // PAUSED is enough: the robot may start RSI before the cameras deliver.
  ck_assert_int_ne(gst_element_set_state(h->element, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  LoopbackController c(Config(), BoundPort(h));
  for (uint64_t i = 0; i < 20; ++i) {
    sg::RsiTelegram t = Cycle(c, 1000 + 4 * i);
    for (const char* k : {"RKorr.X", "RKorr.Y", "RKorr.Z", "RKorr.A", "RKorr.B", "RKorr.C"})
      SG_ASSERT_NEAR(c.Get(t, k), 0, 0);
    SG_ASSERT_NEAR(c.Get(t, "DiO"), 0, 0);
  }
  ck_assert(c.last_raw.find("<Sen Type=\"SensorGuide\">") == 0);
  ck_assert(c.last_raw.find("<IPOC>1076</IPOC>") != std::string::npos);
  ck_assert_uint_eq(Counter(h, "answered"), 20);
  ck_assert_uint_eq(Counter(h, "telegrams"), 20);
  ASSERT_STATE(h, "disengaged");
  gst_harness_teardown(h);
}
GST_END_TEST;

GST_START_TEST(test_follows_within_limits) {
  GstHarness* h = NewSink();
  g_object_set(h->element, "registration",
               SgSourcePath("data/virtual-cell/registration.yml").c_str(), NULL);
  gst_harness_play(h);
  LoopbackController c(Config(), BoundPort(h));
  uint64_t ipoc = 5000;
  PushPose(h, 0, 0, 800);
  Cycle(c, ipoc += 4);
  g_signal_emit_by_name(h->element, "engage");
  Cycle(c, ipoc += 4);
  ASSERT_STATE(h, "tracking");
  // The hand 10 mm right in the camera image: the robot 10 mm along base +y.
  PushPose(h, 10, 0, 800);
  double prev = 0;
  sg::RsiTelegram t;
  for (int i = 0; i < 200; ++i) {
    t = Cycle(c, ipoc += 4);
    const double y = c.Get(t, "RKorr.Y");
    ck_assert(std::fabs(y - prev) <= 250 * 0.004 + 1e-9);  // default max-speed 250 mm/s
    prev = y;
  }
  SG_ASSERT_NEAR(c.Get(t, "RKorr.Y"), 10, 1e-3);
  SG_ASSERT_NEAR(c.Get(t, "RKorr.X"), 0, 1e-9);
  SG_ASSERT_NEAR(c.Get(t, "DiO"), 3, 0);  // tracking | engaged
  // A slower limit and an absurd jump: each step at most 50 mm/s * 4 ms, ending on the box wall.
  g_object_set(h->element, "max-speed", 50.0, "workspace-y-max", 100.0, NULL);
  double max_step = 0;
  for (int i = 0; i < 700; ++i) {
    if (i % 20 == 0) PushPose(h, 1e5, 0, 800);
    t = Cycle(c, ipoc += 4);
    const double y = c.Get(t, "RKorr.Y");
    max_step = std::max(max_step, std::fabs(y - prev));
    ck_assert(y <= 100 + 1e-9);
    prev = y;
  }
  ck_assert(max_step <= 0.2 + 1e-9);
  SG_ASSERT_NEAR(max_step, 0.2, 1e-6);
  SG_ASSERT_NEAR(prev, 100, 1e-6);
  // A rotation of the hand: 10 deg about the camera z axis is C = -10 (base -x).
  PushPose(h, 1e5, 0, 800,
           Eigen::Quaterniond(Eigen::AngleAxisd(0.1745329251994, Eigen::Vector3d::UnitZ())));
  for (int i = 0; i < 400; ++i) {
    if (i % 20 == 0)
      PushPose(h, 1e5, 0, 800,
               Eigen::Quaterniond(Eigen::AngleAxisd(0.1745329251994, Eigen::Vector3d::UnitZ())));
    t = Cycle(c, ipoc += 4);
  }
  SG_ASSERT_NEAR(c.Get(t, "RKorr.C"), -10, 1e-3);
  gst_harness_teardown(h);
}
GST_END_TEST;

GST_START_TEST(test_stale_pose_halts_and_answers_continue) {
  GstHarness* h = NewSink();
  g_object_set(h->element, "engaged", TRUE, "stale-timeout", 100.0, NULL);
  gst_harness_play(h);
  LoopbackController c(Config(), BoundPort(h));
  uint64_t ipoc = 100;
  PushPose(h, 0, 0, 0);
  Cycle(c, ipoc += 4);
  Cycle(c, ipoc += 4);  // the anchor pose is fetched after an answer
  PushPose(h, 200, 0, 0);
  sg::RsiTelegram t = Cycle(c, ipoc += 4);
  double before = 0;
  for (int i = 0; i < 60; ++i) {
    if (i % 5 == 0) PushPose(h, 200, 0, 0);  // fresh within the 100 ms even on a busy machine
    before = c.Get(t, "RKorr.X");
    t = Cycle(c, ipoc += 4);
  }
  const double x_moving = c.Get(t, "RKorr.X");
  ck_assert(x_moving > 10);
  // The stream stops: after stale-timeout (wall clock) the correction decelerates and holds.
  g_usleep(150000);
  double prev = x_moving, prev_step = x_moving - before;
  for (int i = 0; i < 300; ++i) {
    t = Cycle(c, ipoc += 4);
    const double x = c.Get(t, "RKorr.X");
    const double step = x - prev;
    ck_assert_msg(step >= -1e-9, "moved backwards");
    ck_assert_msg(std::fabs(step - prev_step) <= 1000 * 0.004 * 0.004 + 1e-9,
                  "deceleration beyond max-accel: %g -> %g mm/cycle", prev_step, step);
    prev_step = step;
    prev = x;
  }
  ASSERT_STATE(h, "halted");
  ck_assert(prev < 200);
  // Held: further answers carry the same correction.
  for (int i = 0; i < 20; ++i) SG_ASSERT_NEAR(c.Get(Cycle(c, ipoc += 4), "RKorr.X"), prev, 0);
  SG_ASSERT_NEAR(c.Get(t, "DiO"), 2, 0);  // engaged, not tracking
  // The pose comes back somewhere else: re-anchored, no jump.
  PushPose(h, -300, 50, 0);
  t = Cycle(c, ipoc += 4);  // fetched after this answer, used from the next one on
  SG_ASSERT_NEAR(c.Get(t, "RKorr.X"), prev, 1e-9);
  t = Cycle(c, ipoc += 4);
  SG_ASSERT_NEAR(c.Get(t, "RKorr.X"), prev, 1e-9);
  ASSERT_STATE(h, "tracking");
  // Invalid poses are no poses: halted again after the timeout.
  PushPose(h, 0, 0, 0, Eigen::Quaterniond::Identity(), false);
  g_usleep(150000);
  Cycle(c, ipoc += 4);
  ASSERT_STATE(h, "halted");
  gst_harness_teardown(h);
}
GST_END_TEST;

GST_START_TEST(test_engage_by_signal_property_and_input) {
  GstHarness* h = NewSink();
  g_object_set(h->element, "engage-input", "Engage", NULL);
  gst_harness_play(h);
  LoopbackController c(Config(), BoundPort(h));
  gboolean engaged = TRUE;
  g_object_get(h->element, "engaged", &engaged, NULL);
  ck_assert(!engaged);
  g_signal_emit_by_name(h->element, "engage");
  g_object_get(h->element, "engaged", &engaged, NULL);
  ck_assert(engaged);
  g_signal_emit_by_name(h->element, "disengage");
  g_object_get(h->element, "engaged", &engaged, NULL);
  ck_assert(!engaged);
  // The controller's digital input: rising edge engages, falling edge disengages.
  uint64_t ipoc = 40;
  Cycle(c, ipoc += 4, "Engage", 0);
  g_object_get(h->element, "engaged", &engaged, NULL);
  ck_assert(!engaged);
  Cycle(c, ipoc += 4, "Engage", 1);
  g_object_get(h->element, "engaged", &engaged, NULL);
  ck_assert(engaged);
  ASSERT_STATE(h, "waiting-for-pose");
  Cycle(c, ipoc += 4, "Engage", 1);  // level, not edge: the property still wins
  g_object_set(h->element, "engaged", FALSE, NULL);
  Cycle(c, ipoc += 4, "Engage", 1);
  g_object_get(h->element, "engaged", &engaged, NULL);
  ck_assert(!engaged);
  Cycle(c, ipoc += 4, "Engage", 0);
  Cycle(c, ipoc += 4, "Engage", 1);
  g_object_get(h->element, "engaged", &engaged, NULL);
  ck_assert(engaged);
  Cycle(c, ipoc += 4, "Engage", 0);
  g_object_get(h->element, "engaged", &engaged, NULL);
  ck_assert(!engaged);
  gst_harness_teardown(h);
}
GST_END_TEST;

// After an outage of the remote pose link (the link-restored event, in the stream) it stops
// following, warns, and follows again only after a fresh rising edge of the engage input.
GST_START_TEST(test_link_outage_needs_a_fresh_engage) {
  GstHarness* h = NewSink();
  g_object_set(h->element, "engage-input", "Engage", NULL);
  gst_harness_play(h);
  LoopbackController c(Config(), BoundPort(h));
  uint64_t ipoc = 40;
  Cycle(c, ipoc += 4, "Engage", 0);
  Cycle(c, ipoc += 4, "Engage", 1);
  PushPose(h, 0, 0, 800);
  Cycle(c, ipoc += 4, "Engage", 1);  // fetched after this answer, used from the next one on
  Cycle(c, ipoc += 4, "Engage", 1);
  ASSERT_STATE(h, "tracking");
  GstBus* bus = gst_bus_new();
  gst_element_set_bus(h->element, bus);
  ck_assert(gst_harness_push_event(h, sg_link_restored_event_new(850)));
  GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_WARNING);
  ck_assert_msg(m != nullptr, "no warning on the bus");
  GError* e = nullptr;
  gst_message_parse_warning(m, &e, nullptr);
  ck_assert_msg(std::string(e->message).find("silent for 850 ms") != std::string::npos, "%s",
                e->message);
  g_error_free(e);
  gst_message_unref(m);
  gboolean engaged = TRUE;
  g_object_get(h->element, "engaged", &engaged, NULL);
  ck_assert(!engaged);
  // Poses come back, the input is still high: no following.
  PushPose(h, 5, 0, 800);
  Cycle(c, ipoc += 4, "Engage", 1);
  Cycle(c, ipoc += 4, "Engage", 1);
  ASSERT_STATE(h, "disengaged");
  // A fresh engage: down and up again.
  Cycle(c, ipoc += 4, "Engage", 0);
  Cycle(c, ipoc += 4, "Engage", 1);
  g_object_get(h->element, "engaged", &engaged, NULL);
  ck_assert(engaged);
  // The event while disengaged says nothing.
  g_object_set(h->element, "engaged", FALSE, NULL);
  ck_assert(gst_harness_push_event(h, sg_link_restored_event_new(900)));
  ck_assert(gst_bus_pop_filtered(bus, GST_MESSAGE_WARNING) == nullptr);
  gst_element_set_bus(h->element, nullptr);
  gst_object_unref(bus);
  gst_harness_teardown(h);
}
GST_END_TEST;

// With actual-input, the robot's actual pose of the latest telegram is in the stats (the cell's
// picture draws it); without, it is not.
GST_START_TEST(test_actual_pose_in_stats) {
  for (const char* input : {"RIst", ""}) {
    GstHarness* h = NewSink();
    g_object_set(h->element, "actual-input", input, NULL);
    gst_harness_play(h);
    LoopbackController c(Config(), BoundPort(h));
    Cycle(c, 40, "RIst.Y", 42.5);
    GstStructure* st = nullptr;
    g_object_get(h->element, "stats", &st, NULL);
    double y = 0;
    const gboolean has = gst_structure_get_double(st, "actual-y", &y);
    gst_structure_free(st);
    if (*input) {
      ck_assert(has);
      SG_ASSERT_NEAR(y, 42.5, 1e-9);
    } else {
      ck_assert(!has);
    }
    gst_harness_teardown(h);
  }
}
GST_END_TEST;

GST_START_TEST(test_relative_mode) {
  GstHarness* h = NewSink();
  const std::string rel = SgSourcePath("rsi/sensorguide-relative.xml");
  g_object_set(h->element, "config", rel.c_str(), "mode", 1, "engaged", TRUE, NULL);
  gst_harness_play(h);
  LoopbackController c(rel, BoundPort(h));
  uint64_t ipoc = 0;
  PushPose(h, 0, 0, 0);
  // The answer to a cycle uses the pose fetched after the previous answer: two cycles make sure
  // the engage anchor is this first pose, not the next one.
  Cycle(c, ipoc += 4);
  Cycle(c, ipoc += 4);
  PushPose(h, 0, -30, 20);
  double y = 0, z = 0, max_inc = 0;
  for (int i = 0; i < 300; ++i) {
    sg::RsiTelegram t = Cycle(c, ipoc += 4);
    const double dy = c.Get(t, "RKorr.Y"), dz = c.Get(t, "RKorr.Z");
    max_inc = std::max(max_inc, std::hypot(dy, dz));
    y += dy;
    z += dz;
  }
  SG_ASSERT_NEAR(y, -30, 1e-3);  // identity registration: camera = base
  SG_ASSERT_NEAR(z, 20, 1e-3);
  ck_assert(max_inc <= 1.0 + 1e-9);
  // Holding sends zero increments.
  sg::RsiTelegram t = Cycle(c, ipoc += 4);
  SG_ASSERT_NEAR(c.Get(t, "RKorr.Y"), 0, 1e-9);
  gst_harness_teardown(h);
}
GST_END_TEST;

static std::string Slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

GST_START_TEST(test_bad_telegrams_never_move_the_robot) {
  GstHarness* h = NewSink();
  g_object_set(h->element, "engaged", TRUE, NULL);
  gst_harness_play(h);
  LoopbackController c(Config(), BoundPort(h));
  uint64_t ipoc = 1000;
  PushPose(h, 0, 0, 0);
  Cycle(c, ipoc += 4);
  Cycle(c, ipoc += 4);     // the anchor pose is fetched after an answer
  PushPose(h, 100, 0, 0);  // under way: every answered telegram steps the correction
  double x = 0;
  for (int i = 0; i < 30; ++i) x = c.Get(Cycle(c, ipoc += 4), "RKorr.X");

  const std::string dir = SgSourcePath("tests/rsi/telegrams");
  DIR* d = opendir(dir.c_str());
  ck_assert(d != nullptr);
  int bad = 0, good = 0;
  // Every answer, after each good datagram and after each run of bad ones, has moved by one
  // cycle's step at most from the one before (and never backwards: the target is ahead in +X).
  // (No extra cycles between the files: their fixed IPOCs would then be older ones, superseded.)
  auto step_ok = [&](double now, const std::string& after) {
    ck_assert_msg(now - x <= 1.0 + 1e-9 && now >= x, "after %s: moved %g mm", after.c_str(),
                  now - x);
    x = now;
  };
  while (dirent* e = readdir(d)) {
    const std::string name = e->d_name;
    if (name.find("__") == std::string::npos || name.rfind("ok__sen", 0) == 0) continue;
    c.SendRaw(Slurp(dir + "/" + name));
    sg::RsiTelegram t;
    const bool answered = c.Recv(&t, 100);
    if (name.rfind("ok__rob", 0) == 0) {
      ck_assert_msg(answered, "%s not answered", name.c_str());
      ++good;
      // IPOC 8 after the silence of the bad files is a new RSI session: the correction is
      // re-anchored there, so its value is no step of the robot.
      if (t.ipoc < ipoc)
        x = c.Get(t, "RKorr.X");
      else
        step_ok(c.Get(t, "RKorr.X"), name);
    } else {
      ck_assert_msg(!answered, "%s answered", name.c_str());
      ++bad;
    }
  }
  closedir(d);
  // Broken pose buffers (garbage, a NaN, which the wire decoder refuses) are no pose.
  const guint8 junk_bytes[] = {'S', 'G', 'M', 'P', 1, 0, 0, 0, 0xff, 0xff, 0, 0};
  ck_assert_int_eq(gst_harness_push(h, gst_buffer_new_memdup(junk_bytes, sizeof junk_bytes)),
                   GST_FLOW_OK);
  PushPose(h, std::nan(""), 0, 0);
  step_ok(c.Get(Cycle(c, ipoc += 4), "RKorr.X"), "a junk and a NaN pose");
  for (const char* k : {"RKorr.X", "RKorr.Y", "RKorr.Z", "RKorr.A", "RKorr.B", "RKorr.C"}) {
    const sg::RsiTelegram a = Cycle(c, ipoc += 4);
    ck_assert(std::isfinite(c.Get(a, k)));
    step_ok(c.Get(a, "RKorr.X"), k);
  }
  // 64 KiB of junk, and a telegram padded beyond 16 KiB.
  c.SendRaw(std::string(65507, 'x'));
  sg::RsiTelegram junk;
  ck_assert(!c.Recv(&junk, 100));
  ck_assert_int_ge(bad, 30);
  ck_assert_uint_eq(Counter(h, "rejected"), uint64_t(bad + 1));
  // The robot moved by one cycle at most since the last valid answer.
  const double x_after = c.Get(Cycle(c, ipoc += 4), "RKorr.X");
  ck_assert_msg(x_after - x <= 1.0 + 1e-9 && x_after >= x, "moved %g mm", x_after - x);
  GstStructure* st = nullptr;
  g_object_get(h->element, "stats", &st, NULL);
  guint64 wrong_type = 0, oversized = 0;
  ck_assert(gst_structure_get_uint64(st, "rejected-wrong-type", &wrong_type));
  ck_assert(gst_structure_get_uint64(st, "rejected-oversized", &oversized));
  ck_assert_uint_ge(wrong_type, 3);
  ck_assert_uint_eq(oversized, 1);
  gst_structure_free(st);
  gst_harness_teardown(h);

  // A foreign sender: ignored and counted, never answered.
  GstHarness* f = NewSink();
  g_object_set(f->element, "controller", "127.0.0.2", NULL);
  gst_harness_play(f);
  LoopbackController other(Config(), BoundPort(f));
  for (int i = 0; i < 5; ++i) {
    other.Send(4 * i);
    sg::RsiTelegram t;
    ck_assert(!other.Recv(&t, 50));
  }
  ck_assert_uint_eq(Counter(f, "foreign"), 5);
  ck_assert_uint_eq(Counter(f, "telegrams"), 0);
  gst_harness_teardown(f);
}
GST_END_TEST;

GST_START_TEST(test_statistics_and_ipoc_gaps) {
  GstHarness* h = NewSink();
  GstBus* bus = gst_bus_new();
  gst_element_set_bus(h->element, bus);
  gst_harness_play(h);
  LoopbackController c(Config(), BoundPort(h));
  uint64_t ipoc = 10000;
  for (int i = 0; i < 50; ++i) Cycle(c, ipoc += 4);
  Cycle(c, ipoc += 40);  // a gap of 9 cycles
  for (int i = 0; i < 10; ++i) Cycle(c, ipoc += 4);
  ck_assert_uint_eq(Counter(h, "ipoc-gaps"), 1);
  ck_assert_uint_eq(Counter(h, "answered"), 61);
  double p50 = -1, p999 = -1, mx = -1;
  g_object_get(h->element, "answer-p50", &p50, "answer-p999", &p999, "answer-max", &mx, NULL);
  ck_assert(p50 > 0 && p50 <= p999 && p999 <= mx + 1);
  // The once-a-second element message.
  GstMessage* m = gst_bus_timed_pop_filtered(bus, 3 * GST_SECOND, GST_MESSAGE_ELEMENT);
  ck_assert(m != nullptr);
  const GstStructure* s = gst_message_get_structure(m);
  ck_assert(gst_structure_has_name(s, "rsisink-stats"));
  guint64 answered = 0;
  ck_assert(gst_structure_get_uint64(s, "answered", &answered));
  ck_assert_uint_eq(answered, 61);
  ck_assert(gst_structure_has_field(s, "answer-p99-us"));
  ck_assert_str_eq(gst_structure_get_string(s, "state"), "disengaged");
  gst_message_unref(m);
  gst_element_set_bus(h->element, NULL);
  gst_object_unref(bus);
  gst_harness_teardown(h);
}
GST_END_TEST;

GST_START_TEST(test_new_session_restarts_at_zero) {
  GstHarness* h = NewSink();
  g_object_set(h->element, "engaged", TRUE, NULL);
  gst_harness_play(h);
  LoopbackController c(Config(), BoundPort(h));
  uint64_t ipoc = 100000;
  PushPose(h, 0, 0, 0);
  Cycle(c, ipoc += 4);
  Cycle(c, ipoc += 4);
  double x = 0;
  for (int i = 0; i < 400; ++i) {  // the approach, then the 4 Hz feedback's last micrometre
    if (i % 10 == 0) PushPose(h, 5, 0, 0);  // fresh, so the jerk-limited move completes
    x = c.Get(Cycle(c, ipoc += 4), "RKorr.X");
  }
  SG_ASSERT_NEAR(x, 5, 1e-6);
  // A duplicate gets the same answer; an older IPOC is not answered; neither moves it.
  SG_ASSERT_NEAR(c.Get(Cycle(c, ipoc), "RKorr.X"), 5, 1e-9);
  c.Send(ipoc - 8);
  sg::RsiTelegram old;
  ck_assert(!c.Recv(&old, 100));
  // An IPOC jump without silence is a gap, not a new session: the correction stays.
  PushPose(h, 5, 0, 0);
  SG_ASSERT_NEAR(c.Get(Cycle(c, ipoc += 2000), "RKorr.X"), 5, 1e-6);
  // RSI_OFF ... RSI_ON: silence and a jump. The controller's correction is zero again; so is ours,
  // and it re-anchors at the current pose instead of jumping to the old offset.
  g_usleep(400000);
  PushPose(h, 5, 0, 0);
  sg::RsiTelegram t = Cycle(c, ipoc += 5000);
  SG_ASSERT_NEAR(c.Get(t, "RKorr.X"), 0, 0);
  for (int i = 0; i < 20; ++i) t = Cycle(c, ipoc += 4);
  SG_ASSERT_NEAR(c.Get(t, "RKorr.X"), 0, 1e-9);
  ASSERT_STATE(h, "tracking");
  GstStructure* st = nullptr;
  g_object_get(h->element, "stats", &st, NULL);
  guint64 sessions = 0;
  ck_assert(gst_structure_get_uint64(st, "sessions", &sessions));
  ck_assert_uint_eq(sessions, 2);
  gst_structure_free(st);
  gst_harness_teardown(h);
}
GST_END_TEST;

static std::string ErrorOnStart(GstHarness* h) {
  GstBus* bus = gst_bus_new();
  gst_element_set_bus(h->element, bus);
  ck_assert_int_eq(gst_element_set_state(h->element, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR);
  ck_assert(m != nullptr);
  GError* err = nullptr;
  gst_message_parse_error(m, &err, nullptr);
  std::string text = err->message;
  g_error_free(err);
  gst_message_unref(m);
  gst_element_set_state(h->element, GST_STATE_NULL);
  gst_element_set_bus(h->element, NULL);
  gst_object_unref(bus);
  return text;
}

GST_START_TEST(test_clear_errors) {
  const std::string dir = SgTempDir();
  // A broken configuration: named with file and line.
  const std::string xml = dir + "/broken.xml";
  std::ofstream(xml) << "<ROOT>\n<CONFIG>\n<IP_NUMBER>127.0.0.1</IP_NUMBER>\n<PORT>49152</PORT>\n"
                        "<SENTYPE>X</SENTYPE>\n<ONLYSEND>FALSE</ONLYSEND>\n</CONFIG>\n<SEND>"
                        "<ELEMENTS/></SEND>\n<RECEIVE><ELEMENTS>\n"
                        "<ELEMENT TAG=\"RKorr.X\" TYPE=\"FLOAT\" INDX=\"1\" HOLDON=\"1\"/>\n"
                        "</ELEMENTS></RECEIVE>\n</ROOT>\n";
  GstHarness* h = NewSink();
  g_object_set(h->element, "config", xml.c_str(), NULL);
  std::string e = ErrorOnStart(h);
  ck_assert_msg(e.find(xml + ":10:") != std::string::npos, "%s", e.c_str());
  // A configuration without RKorr in RECEIVE.
  const std::string norkorr = dir + "/norkorr.xml";
  std::ofstream(norkorr) << "<ROOT>\n<CONFIG>\n<IP_NUMBER>127.0.0.1</IP_NUMBER>\n<PORT>49152</PORT>"
                            "\n<SENTYPE>X</SENTYPE>\n<ONLYSEND>FALSE</ONLYSEND>\n</CONFIG>\n<SEND>"
                            "<ELEMENTS/></SEND>\n<RECEIVE><ELEMENTS>\n"
                            "<ELEMENT TAG=\"DiO\" TYPE=\"LONG\" INDX=\"1\" HOLDON=\"1\"/>\n"
                            "</ELEMENTS></RECEIVE>\n</ROOT>\n";
  g_object_set(h->element, "config", norkorr.c_str(), NULL);
  e = ErrorOnStart(h);
  ck_assert_msg(e.find("RKorr") != std::string::npos, "%s", e.c_str());
  // Missing file.
  g_object_set(h->element, "config", (dir + "/absent.xml").c_str(), NULL);
  e = ErrorOnStart(h);
  ck_assert_msg(e.find("absent.xml") != std::string::npos, "%s", e.c_str());
  // Port busy.
  int s = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
  g_object_set(h->element, "config", Config().c_str(), "port", int(ntohs(a.sin_port)), NULL);
  e = ErrorOnStart(h);
  ck_assert_msg(e.find("port busy") != std::string::npos, "%s", e.c_str());
  close(s);
  // A broken registration, and an unknown engage input.
  const std::string reg = dir + "/reg.yml";
  std::ofstream(reg) << "%YAML:1.0\n---\nR: 3\n";
  g_object_set(h->element, "port", 0, "registration", reg.c_str(), NULL);
  e = ErrorOnStart(h);
  ck_assert_msg(e.find(reg) != std::string::npos, "%s", e.c_str());
  g_object_set(h->element, "registration", "", "engage-input", "NoSuchInput", NULL);
  e = ErrorOnStart(h);
  ck_assert_msg(e.find("NoSuchInput") != std::string::npos, "%s", e.c_str());
  gst_harness_teardown(h);
}
GST_END_TEST;

// The harness's source pad answers the pose-at query like posefilter would.
static GstPadQueryFunction harness_query = nullptr;
static std::atomic<int> pose_at_count{0};
static std::atomic<guint64> pose_at_last_rt{0};
static std::atomic<int> pose_at_status{int(sg::PoseStatus::kPredicted)};
// How far ahead of the sink's running time (when the query arrives) the largest request was.
static GstElement* pose_at_sink = nullptr;
static std::atomic<gint64> pose_at_max_ahead{G_MININT64};

static gboolean AnswerPoseAt(GstPad* pad, GstObject* parent, GstQuery* query) {
  GstClockTime rt = 0;
  if (sg_pose_at_query_parse_request(query, &rt)) {
    if (GstClock* clock = pose_at_sink ? gst_element_get_clock(pose_at_sink) : nullptr) {
      const gint64 now =
          gint64(gst_clock_get_time(clock)) - gint64(gst_element_get_base_time(pose_at_sink));
      gst_object_unref(clock);
      if (gint64(rt) - now > pose_at_max_ahead) pose_at_max_ahead = gint64(rt) - now;
    }
    sg::PoseState st;
    st.t_ns = rt;
    st.measurement_ns = rt > 2000000 ? rt - 2000000 : 0;
    st.status = sg::PoseStatus(pose_at_status.load());
    st.position_mm = {20, 0, 0};
    sg_pose_at_query_set_answer(query, st);
    pose_at_last_rt = rt;
    ++pose_at_count;
    return TRUE;
  }
  return harness_query(pad, parent, query);
}

GST_START_TEST(test_pose_at_query) {
  GstHarness* h = NewSink(sg::kPoseStateCaps);
  harness_query = GST_PAD_QUERYFUNC(h->srcpad);
  gst_pad_set_query_function(h->srcpad, AnswerPoseAt);
  gst_harness_use_systemclock(h);  // the running time must advance with the wall clock
  pose_at_status = int(sg::PoseStatus::kStale);
  gst_harness_play(h);
  LoopbackController c(Config(), BoundPort(h));
  uint64_t ipoc = 0;
  Cycle(c, ipoc += 4);
  g_object_set(h->element, "engaged", TRUE, NULL);
  for (int i = 0; i < 5; ++i) Cycle(c, ipoc += 4);
  ASSERT_STATE(h, "waiting-for-pose");  // stale answers are no pose
  // No buffer was ever pushed: the pose comes from the query alone.
  pose_at_status = int(sg::PoseStatus::kPredicted);
  Cycle(c, ipoc += 4);  // the pose is fetched after an answer, for the next one
  Cycle(c, ipoc += 4);
  ASSERT_STATE(h, "tracking");
  ck_assert_int_gt(pose_at_count.load(), 5);
  const guint64 rt1 = pose_at_last_rt;
  g_usleep(20000);
  Cycle(c, ipoc += 4);
  ck_assert_msg(pose_at_last_rt > rt1 + 15000000,
                "running time did not advance: %" G_GUINT64_FORMAT " -> %" G_GUINT64_FORMAT, rt1,
                pose_at_last_rt.load());
  gst_harness_teardown(h);
}
GST_END_TEST;

// The pose fetched after answering telegram k is commanded by the answer to telegram k+1, which
// the controller applies with telegram k+2 (lib/rsi/robot_model.h's time line): the query asks
// for two cycles plus lead-time after telegram k. (It asked one cycle short until 2026-12-21.)
// Scheduling between the telegram's arrival and the query only makes a request look nearer, so
// the largest one over many cycles is the intended instant, less at most a fraction of a ms.
GST_START_TEST(test_pose_at_asks_for_when_the_next_answer_is_reached) {
  GstHarness* h = NewSink(sg::kPoseStateCaps);
  harness_query = GST_PAD_QUERYFUNC(h->srcpad);
  gst_pad_set_query_function(h->srcpad, AnswerPoseAt);
  gst_harness_use_systemclock(h);
  pose_at_sink = h->element;
  pose_at_max_ahead = G_MININT64;
  const double lead_ms = 10;
  g_object_set(h->element, "lead-time", lead_ms, NULL);
  gst_harness_play(h);
  LoopbackController c(Config(), BoundPort(h));
  uint64_t ipoc = 0;
  for (int i = 0; i < 50; ++i) {
    Cycle(c, ipoc += 4);
    g_usleep(4000);
  }
  const double ahead_ms = pose_at_max_ahead.load() * 1e-6, expected = 2 * 4 + lead_ms;
  g_print("pose-at: largest request %.3f ms ahead of the running time (expected %.1f)\n", ahead_ms,
          expected);
  ck_assert_msg(ahead_ms > expected - 2 && ahead_ms <= expected + 0.5,
                "pose-at asked %.3f ms ahead, not two cycles + lead-time = %.1f ms", ahead_ms,
                expected);
  pose_at_sink = nullptr;
  gst_harness_teardown(h);
}
GST_END_TEST;

static Suite* rsisink_suite(void) {
  Suite* s = suite_create("rsisink");
  TCase* tc = tcase_create("general");
  tcase_set_timeout(tc, 120);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_answers_before_first_pose);
  tcase_add_test(tc, test_follows_within_limits);
  tcase_add_test(tc, test_stale_pose_halts_and_answers_continue);
  tcase_add_test(tc, test_engage_by_signal_property_and_input);
  tcase_add_test(tc, test_link_outage_needs_a_fresh_engage);
  tcase_add_test(tc, test_actual_pose_in_stats);
  tcase_add_test(tc, test_relative_mode);
  tcase_add_test(tc, test_bad_telegrams_never_move_the_robot);
  tcase_add_test(tc, test_statistics_and_ipoc_gaps);
  tcase_add_test(tc, test_clear_errors);
  tcase_add_test(tc, test_new_session_restarts_at_zero);
  tcase_add_test(tc, test_pose_at_query);
  tcase_add_test(tc, test_pose_at_asks_for_when_the_next_answer_is_reached);
  return s;
}

GST_CHECK_MAIN(rsisink);
