// arucostereo through GstHarness: pairing by running time (matched, skewed within and outside the
// tolerance, one side missing, late frames), a live timeout with the test clock, EOS on one pad,
// gap buffers and gap events, latency, bad caps and calibration, and detection on rendered
// frames with ground truth.
#include <gst/check/gstharness.h>
#include <gst/check/gsttestclock.h>

#include <cstring>
#include <vector>

#include "core/wire.h"
#include "geometry/body.h"
#include "render/renderer.h"
#include "render/trajectory.h"
#include "sgtest.h"
#include "vision_fixtures.h"

namespace {

constexpr int kW = 64, kH = 48;
#define SMALL_CAPS "video/x-raw,format=GRAY8,width=64,height=48,framerate=50/1"

struct Rig {
  GstHarness *left = nullptr;   // owns the element, pulls from src
  GstHarness *right = nullptr;  // feeds sink_right
  GstElement *element = nullptr;
  GstBus *bus = nullptr;
};

// Caps and segment without the harness's assertion that the element accepts them.
// (Sticky events are stored even when refused: the refusal shows at the next buffer push.)
void PushCaps(GstHarness *h, const char *caps) {
  gst_pad_push_event(h->srcpad, gst_event_new_caps(gst_caps_from_string(caps)));
  GstSegment seg;
  gst_segment_init(&seg, GST_FORMAT_TIME);
  gst_pad_push_event(h->srcpad, gst_event_new_segment(&seg));
}

Rig MakeRig(const char *caps = SMALL_CAPS, const char *calibration = nullptr) {
  Rig r;
  r.left = gst_harness_new_with_padnames("arucostereo", "sink_left", "src");
  r.element = r.left->element;
  r.right = gst_harness_new_with_element(r.element, "sink_right", nullptr);
  r.bus = gst_bus_new();
  gst_element_set_bus(r.element, r.bus);
  gst_element_set_state(r.element, GST_STATE_NULL);
  g_object_set(r.element, "tolerance", (guint64)(5 * GST_MSECOND), "processing-latency", (guint64)0,
               nullptr);
  if (calibration) g_object_set(r.element, "calibration", calibration, nullptr);
  gst_harness_play(r.left);
  if (caps) {
    gst_harness_set_src_caps_str(r.left, caps);
    gst_harness_set_src_caps_str(r.right, caps);
  }
  return r;
}

void FreeRig(Rig *r) {
  gst_element_set_bus(r->element, nullptr);
  gst_object_unref(r->bus);
  gst_harness_teardown(r->right);
  gst_harness_teardown(r->left);
}

GstBuffer *Frame(GstClockTime pts, uint8_t fill = 128, int w = kW, int h = kH) {
  GstBuffer *b = gst_buffer_new_allocate(nullptr, static_cast<gsize>(w) * h, nullptr);
  gst_buffer_memset(b, 0, fill, static_cast<gsize>(w) * h);
  GST_BUFFER_PTS(b) = pts;
  GST_BUFFER_DURATION(b) = 20 * GST_MSECOND;
  return b;
}

sg::StereoObservation Decode(GstBuffer *b) {
  GstMapInfo map;
  ck_assert(gst_buffer_map(b, &map, GST_MAP_READ));
  sg::StereoObservation obs;
  std::string err;
  ck_assert_msg(sg::Decode(map.data, map.size, &obs, &err), "decode: %s", err.c_str());
  gst_buffer_unmap(b, &map);
  ck_assert_uint_eq(GST_BUFFER_PTS(b), obs.pts_ns);
  ck_assert_uint_eq(GST_BUFFER_OFFSET(b), obs.sequence);
  return obs;
}

sg::StereoObservation Pull(Rig &r) {
  GstBuffer *b = gst_harness_pull(r.left);
  ck_assert(b != nullptr);
  sg::StereoObservation o = Decode(b);
  gst_buffer_unref(b);
  return o;
}

guint64 U64(GstElement *e, const char *name) {
  guint64 v = 0;
  g_object_get(e, name, &v, nullptr);
  return v;
}

// The first error on the bus (text and debug), or "" if none.
std::string BusError(GstBus *bus) {
  std::string out;
  while (GstMessage *m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR)) {
    GError *e = nullptr;
    gchar *dbg = nullptr;
    gst_message_parse_error(m, &e, &dbg);
    if (out.empty()) out = std::string(e->message) + " | " + (dbg ? dbg : "");
    g_error_free(e);
    g_free(dbg);
    gst_message_unref(m);
  }
  return out;
}

}  // namespace

GST_START_TEST(test_matched_and_skewed) {
  Rig r = MakeRig();
  ck_assert_int_eq(gst_harness_push(r.left, Frame(0)), GST_FLOW_OK);
  ck_assert_int_eq(gst_harness_push(r.right, Frame(0)), GST_FLOW_OK);
  sg::StereoObservation o = Pull(r);
  ck_assert(o.left.present && o.right.present);
  ck_assert_uint_eq(o.pts_ns, 0);
  ck_assert_uint_eq(o.sequence, 0);
  ck_assert_uint_eq(o.width, kW);
  ck_assert_uint_eq(o.height, kH);
  ck_assert(o.left.markers.empty() && o.right.markers.empty());  // a flat grey frame

  // Right 4 ms late: within the 5 ms tolerance, one pair, PTS = the left frame's.
  gst_harness_push(r.left, Frame(20 * GST_MSECOND));
  gst_harness_push(r.right, Frame(24 * GST_MSECOND));
  o = Pull(r);
  ck_assert(o.left.present && o.right.present);
  ck_assert_uint_eq(o.pts_ns, 20 * GST_MSECOND);
  ck_assert_uint_eq(o.left.pts_ns, 20 * GST_MSECOND);
  ck_assert_uint_eq(o.right.pts_ns, 24 * GST_MSECOND);
  ck_assert_uint_eq(o.sequence, 1);

  // 6 ms apart: outside; the older (left 40) has no partner and is dropped, left 46 pairs.
  gst_harness_push(r.left, Frame(40 * GST_MSECOND));
  gst_harness_push(r.right, Frame(46 * GST_MSECOND));
  gst_harness_push(r.left, Frame(46 * GST_MSECOND));
  o = Pull(r);
  ck_assert_uint_eq(o.pts_ns, 46 * GST_MSECOND);
  ck_assert(o.left.present && o.right.present);
  ck_assert_uint_eq(U64(r.element, "dropped-left"), 1);
  ck_assert_uint_eq(U64(r.element, "dropped-right"), 0);
  ck_assert_uint_eq(U64(r.element, "pairs"), 3);
  ck_assert_uint_eq(gst_harness_buffers_in_queue(r.left), 0);
  FreeRig(&r);
}
GST_END_TEST;

GST_START_TEST(test_one_side_missing) {
  // Left 0, 20, 40, 60; right misses 20: left 20 is dropped, nothing is invented.
  // (At most two frames queued per pad: a GstAggregatorPad blocks the pusher beyond that.)
  Rig r = MakeRig();
  std::vector<guint64> pts;
  gst_harness_push(r.left, Frame(0));
  gst_harness_push(r.right, Frame(0));
  pts.push_back(Pull(r).pts_ns);
  gst_harness_push(r.left, Frame(20 * GST_MSECOND));
  gst_harness_push(r.left, Frame(40 * GST_MSECOND));
  gst_harness_push(r.right, Frame(40 * GST_MSECOND));
  sg::StereoObservation o = Pull(r);
  ck_assert(o.left.present && o.right.present);
  pts.push_back(o.pts_ns);
  gst_harness_push(r.left, Frame(60 * GST_MSECOND));
  gst_harness_push(r.right, Frame(60 * GST_MSECOND));
  pts.push_back(Pull(r).pts_ns);
  ck_assert_uint_eq(pts[0], 0);
  ck_assert_uint_eq(pts[1], 40 * GST_MSECOND);
  ck_assert_uint_eq(pts[2], 60 * GST_MSECOND);
  ck_assert_uint_eq(U64(r.element, "dropped-left"), 1);
  ck_assert_uint_eq(U64(r.element, "dropped-right"), 0);
  FreeRig(&r);
}
GST_END_TEST;

GST_START_TEST(test_live_timeout) {
  // The harness is live (it answers the latency query); the right camera stalls.
  Rig r = MakeRig();
  gst_harness_set_upstream_latency(r.left, 0);
  gst_harness_set_upstream_latency(r.right, 0);
  // Make the aggregator learn that upstream is live (a sink would do this in a pipeline).
  GstQuery *q = gst_query_new_latency();
  ck_assert(gst_pad_peer_query(r.left->sinkpad, q));
  gst_query_unref(q);
  GstClock *c = gst_element_get_clock(r.element);
  ck_assert(c && GST_IS_TEST_CLOCK(c));
  GstTestClock *clock = GST_TEST_CLOCK(c);
  gst_harness_push(r.left, Frame(0));
  gst_harness_push(r.right, Frame(0));
  sg::StereoObservation o = Pull(r);
  ck_assert(o.left.present && o.right.present);

  gst_harness_push(r.left, Frame(20 * GST_MSECOND));
  // Nothing comes out while the right frame may still arrive: the aggregator waits on the clock
  // for position 20 ms + latency 5 ms...
  GstClockID id = nullptr;
  gst_test_clock_wait_for_next_pending_id(clock, &id);
  ck_assert_uint_eq(gst_clock_id_get_time(id), 25 * GST_MSECOND);
  gst_clock_id_unref(id);
  ck_assert_uint_eq(gst_harness_buffers_in_queue(r.left), 0);
  // ...the deadline passes: the left view goes alone.
  ck_assert(gst_test_clock_crank(clock));
  o = Pull(r);
  ck_assert(o.left.present);
  ck_assert(!o.right.present);
  ck_assert_uint_eq(o.pts_ns, 20 * GST_MSECOND);
  ck_assert_uint_eq(U64(r.element, "timeouts"), 1);
  ck_assert_uint_eq(U64(r.element, "single-views"), 1);

  // Both stall: the timeout at 45 ms emits nothing but moves the deadline one frame on (to
  // 60 + 5 ms), so the aggregator neither spins nor repeats the old deadline.
  gst_test_clock_wait_for_next_pending_id(clock, &id);
  ck_assert_uint_eq(gst_clock_id_get_time(id), 45 * GST_MSECOND);
  gst_clock_id_unref(id);
  ck_assert(gst_test_clock_crank(clock));
  gst_test_clock_wait_for_next_pending_id(clock, &id);
  ck_assert_uint_eq(gst_clock_id_get_time(id), 65 * GST_MSECOND);
  gst_clock_id_unref(id);
  ck_assert_uint_eq(gst_harness_buffers_in_queue(r.left), 0);
  ck_assert_uint_eq(U64(r.element, "timeouts"), 2);

  // The stalled right frame of 20 ms arrives late: dropped. Then both resume at 60 ms.
  gst_harness_push(r.right, Frame(20 * GST_MSECOND));
  gst_harness_push(r.left, Frame(60 * GST_MSECOND));
  gst_harness_push(r.right, Frame(60 * GST_MSECOND));
  o = Pull(r);
  ck_assert(o.left.present && o.right.present);
  ck_assert_uint_eq(o.pts_ns, 60 * GST_MSECOND);
  ck_assert_uint_eq(U64(r.element, "dropped-right"), 1);
  gst_object_unref(clock);
  FreeRig(&r);
}
GST_END_TEST;

GST_START_TEST(test_eos_on_one_pad) {
  Rig r = MakeRig();
  gst_harness_push(r.left, Frame(0));
  gst_harness_push(r.right, Frame(0));
  Pull(r);
  gst_harness_push_event(r.left, gst_event_new_eos());
  gst_harness_push(r.right, Frame(20 * GST_MSECOND));
  gst_harness_push(r.right, Frame(40 * GST_MSECOND));
  for (guint64 t : {20, 40}) {
    sg::StereoObservation o = Pull(r);
    ck_assert(!o.left.present);
    ck_assert(o.right.present);
    ck_assert_uint_eq(o.pts_ns, t * GST_MSECOND);
  }
  gst_harness_push_event(r.right, gst_event_new_eos());
  // EOS goes downstream once both pads are done.
  bool eos = false;
  for (int i = 0; i < 50 && !eos; ++i) {
    GstEvent *e = gst_harness_pull_event(r.left);
    if (!e) break;
    eos = GST_EVENT_TYPE(e) == GST_EVENT_EOS;
    gst_event_unref(e);
  }
  ck_assert(eos);
  ck_assert_uint_eq(U64(r.element, "single-views"), 2);
  // The final stats message says the same.
  GstMessage *m = gst_bus_pop_filtered(r.bus, GST_MESSAGE_ELEMENT);
  bool final_seen = false;
  while (m) {
    const GstStructure *s = gst_message_get_structure(m);
    gboolean fin = FALSE;
    guint64 singles = 0;
    if (gst_structure_has_name(s, "arucostereo-stats") &&
        gst_structure_get_boolean(s, "final", &fin) && fin) {
      gst_structure_get_uint64(s, "single-views", &singles);
      ck_assert_uint_eq(singles, 2);
      final_seen = true;
    }
    gst_message_unref(m);
    m = gst_bus_pop_filtered(r.bus, GST_MESSAGE_ELEMENT);
  }
  ck_assert(final_seen);
  FreeRig(&r);
}
GST_END_TEST;

GST_START_TEST(test_gap_buffers) {
  Rig r = MakeRig();
  // A gap buffer (empty, GAP flag) on the left pairs by time; its view is absent.
  GstBuffer *gap = gst_buffer_new();
  GST_BUFFER_PTS(gap) = 0;
  GST_BUFFER_DURATION(gap) = 20 * GST_MSECOND;
  GST_BUFFER_FLAG_SET(gap, GST_BUFFER_FLAG_GAP);
  gst_harness_push(r.left, gap);
  gst_harness_push(r.right, Frame(0));
  sg::StereoObservation o = Pull(r);
  ck_assert(!o.left.present);
  ck_assert(o.right.present);
  ck_assert_uint_eq(o.left.pts_ns, 0);
  // A GAP event on the right: the aggregator queues it as a gap buffer.
  gst_harness_push(r.left, Frame(20 * GST_MSECOND));
  gst_harness_push_event(r.right, gst_event_new_gap(20 * GST_MSECOND, 20 * GST_MSECOND));
  o = Pull(r);
  ck_assert(o.left.present);
  ck_assert(!o.right.present);
  ck_assert_uint_eq(o.pts_ns, 20 * GST_MSECOND);
  // A buffer too small for the caps: a warning, the view absent, nothing crashes.
  GstBuffer *small = gst_buffer_new_allocate(nullptr, 10, nullptr);
  GST_BUFFER_PTS(small) = 40 * GST_MSECOND;
  gst_harness_push(r.left, small);
  gst_harness_push(r.right, Frame(40 * GST_MSECOND));
  o = Pull(r);
  ck_assert(!o.left.present && o.right.present);
  GstMessage *w = gst_bus_pop_filtered(r.bus, GST_MESSAGE_WARNING);
  ck_assert(w != nullptr);
  gst_message_unref(w);
  FreeRig(&r);
}
GST_END_TEST;

GST_START_TEST(test_padded_stride) {
  // 62 px wide GRAY8 rows are padded to 64 bytes (GStreamer's default stride): mapped with the
  // stride, detected; an unpadded 62x48 buffer is too small for the caps: view absent.
  Rig r = MakeRig("video/x-raw,format=GRAY8,width=62,height=48,framerate=50/1");
  gst_harness_push(r.left, Frame(0, 200, 64, 48));
  gst_harness_push(r.right, Frame(0, 200, 64, 48));
  sg::StereoObservation o = Pull(r);
  ck_assert(o.left.present && o.right.present);
  ck_assert_uint_eq(o.width, 62);
  gst_harness_push(r.left, Frame(20 * GST_MSECOND, 200, 62, 48));
  gst_harness_push(r.right, Frame(20 * GST_MSECOND, 200, 64, 48));
  o = Pull(r);
  ck_assert(!o.left.present && o.right.present);
  FreeRig(&r);
}
GST_END_TEST;

GST_START_TEST(test_tolerance_warning) {
  // 15 ms at 50 fps (20 ms period) could pair a frame with its partner's neighbour: warned.
  Rig r = MakeRig(nullptr);
  g_object_set(r.element, "tolerance", (guint64)(15 * GST_MSECOND), nullptr);
  gst_harness_set_src_caps_str(r.left, SMALL_CAPS);
  gst_harness_set_src_caps_str(r.right, SMALL_CAPS);
  gst_harness_push(r.left, Frame(0));
  gst_harness_push(r.right, Frame(0));
  Pull(r);
  GstMessage *w = gst_bus_pop_filtered(r.bus, GST_MESSAGE_WARNING);
  ck_assert(w != nullptr);
  GError *e = nullptr;
  gst_message_parse_warning(w, &e, nullptr);
  ck_assert_msg(strstr(e->message, "half the frame period") != nullptr, "%s", e->message);
  g_error_free(e);
  gst_message_unref(w);
  FreeRig(&r);
}
GST_END_TEST;

GST_START_TEST(test_latency) {
  Rig r = MakeRig();
  gst_harness_set_upstream_latency(r.left, 10 * GST_MSECOND);
  gst_harness_set_upstream_latency(r.right, 10 * GST_MSECOND);
  g_object_set(r.element, "processing-latency", (guint64)(8 * GST_MSECOND), nullptr);
  gst_harness_push(r.left, Frame(0));
  gst_harness_push(r.right, Frame(0));
  Pull(r);
  GstQuery *q = gst_query_new_latency();
  ck_assert(gst_pad_peer_query(r.left->sinkpad, q));
  gboolean live;
  GstClockTime min, max;
  gst_query_parse_latency(q, &live, &min, &max);
  gst_query_unref(q);
  ck_assert(live);
  // upstream 10 ms + tolerance 5 ms + processing 8 ms
  ck_assert_uint_eq(min, 23 * GST_MSECOND);
  FreeRig(&r);
}
GST_END_TEST;

GST_START_TEST(test_wrong_format_refused) {
  Rig r = MakeRig(nullptr);
  PushCaps(r.left, "video/x-raw,format=RGB,width=64,height=48,framerate=50/1");
  GstBuffer *b = gst_buffer_new_allocate(nullptr, kW * kH * 3, nullptr);
  GST_BUFFER_PTS(b) = 0;
  ck_assert_int_eq(gst_harness_push(r.left, b), GST_FLOW_NOT_NEGOTIATED);
  const std::string err = BusError(r.bus);
  ck_assert_msg(err.find("sink_left") != std::string::npos &&
                    err.find("GRAY8") != std::string::npos && err.find("RGB") != std::string::npos,
                "unclear error: %s", err.c_str());
  FreeRig(&r);
}
GST_END_TEST;

GST_START_TEST(test_calibration_size_mismatch) {
  // The virtual cell is 1920x1200; 64x48 frames do not fit it.
  const std::string calib = SgSourcePath("data/virtual-cell/calibration.yml");
  Rig r = MakeRig(nullptr, calib.c_str());
  PushCaps(r.left, SMALL_CAPS);
  ck_assert_int_ne(gst_harness_push(r.left, Frame(0)), GST_FLOW_OK);
  const std::string err = BusError(r.bus);
  ck_assert_msg(err.find("calibration.yml") != std::string::npos &&
                    err.find("does not fit") != std::string::npos,
                "unclear error: %s", err.c_str());
  FreeRig(&r);
  GstBus *bus = nullptr;

  // A missing calibration file fails the start with its name.
  GstElement *e = gst_element_factory_make("arucostereo", nullptr);
  bus = gst_bus_new();
  gst_element_set_bus(e, bus);
  g_object_set(e, "calibration", "/nonexistent/calib.yml", nullptr);
  ck_assert_int_eq(gst_element_set_state(e, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  const std::string err2 = BusError(bus);
  ck_assert_msg(err2.find("/nonexistent/calib.yml") != std::string::npos, "unclear: %s",
                err2.c_str());
  gst_element_set_state(e, GST_STATE_NULL);
  gst_element_set_bus(e, nullptr);
  gst_object_unref(bus);
  gst_object_unref(e);
}
GST_END_TEST;

GST_START_TEST(test_properties) {
  GstElement *e = gst_element_factory_make("arucostereo", nullptr);
  gchar *s = nullptr;
  g_object_get(e, "dictionary", &s, nullptr);
  ck_assert_str_eq(s, "DICT_4X4_50");
  g_free(s);
  g_object_set(e, "ids", " 3, 1,2", nullptr);
  g_object_get(e, "ids", &s, nullptr);
  ck_assert_str_eq(s, " 3, 1,2");  // as written; parsed when the element starts
  g_free(s);
  gint refinement = -1;
  g_object_get(e, "corner-refinement", &refinement, nullptr);
  GEnumClass *ec = G_ENUM_CLASS(g_type_class_ref(G_PARAM_SPEC_VALUE_TYPE(
      g_object_class_find_property(G_OBJECT_GET_CLASS(e), "corner-refinement"))));
  ck_assert_str_eq(g_enum_get_value(ec, refinement)->value_nick, "edge");
  for (const char *nick : {"none", "subpix", "contour", "apriltag", "edge"})
    ck_assert(g_enum_get_value_by_nick(ec, nick) != nullptr);
  g_type_class_unref(ec);
  // Bad values fail the start with an error that names them.
  GstBus *bus = gst_bus_new();
  gst_element_set_bus(e, bus);
  for (auto [prop, value] :
       {std::pair<const char *, const char *>{"dictionary", "DICT_NOPE"}, {"ids", "1,x"}}) {
    GstElement *f = gst_element_factory_make("arucostereo", nullptr);
    gst_element_set_bus(f, bus);
    g_object_set(f, prop, value, nullptr);
    ck_assert_int_eq(gst_element_set_state(f, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
    const std::string err = BusError(bus);
    ck_assert_msg(err.find(prop) != std::string::npos && err.find(value) != std::string::npos,
                  "unclear error for %s=%s: %s", prop, value, err.c_str());
    gst_element_set_state(f, GST_STATE_NULL);
    gst_element_set_bus(f, nullptr);
    gst_object_unref(f);
  }
  guint64 tol = 0;
  g_object_get(e, "tolerance", &tol, nullptr);
  ck_assert_uint_eq(tol, 5 * GST_MSECOND);
  gst_element_set_bus(e, nullptr);
  gst_object_unref(bus);
  gst_object_unref(e);
}
GST_END_TEST;

GST_START_TEST(test_detects_rendered_pair) {
  // The virtual cell's pair at 1920x1200 with a 50 mm marker: found in both views, corners at
  // the ground truth, ids filtered.
  const sg::StereoCalibration calib = sgtest::VirtualCellCalibration(SgSourcePath(""));
  const sg::Body body = sg::SingleMarkerBody(7, 50.0);
  sg::CameraRenderer rl(calib, sg::CameraSide::kLeft, body),
      rr(calib, sg::CameraSide::kRight, body);
  auto traj = sg::MakeTrajectory("figure8", sg::MakeTrajectoryFrame(calib, body));
  const std::string path = SgSourcePath("data/virtual-cell/calibration.yml");
  Rig r = MakeRig("video/x-raw,format=GRAY8,width=1920,height=1200,framerate=50/1", path.c_str());
  sgtest::CornerStats stats[2];
  const int frames = 6;
  for (int i = 0; i < frames; ++i) {
    const GstClockTime t = i * 20 * GST_MSECOND;
    const sg::BodyPose pose = traj->At(static_cast<int64_t>(t) * 50);  // spread over the eight
    sg::CameraRenderer *ren[2] = {&rl, &rr};
    GstHarness *hs[2] = {r.left, r.right};
    for (int v = 0; v < 2; ++v) {
      GstBuffer *b = gst_buffer_new_allocate(nullptr, 1920 * 1200, nullptr);
      GstMapInfo map;
      gst_buffer_map(b, &map, GST_MAP_WRITE);
      ren[v]->Render(&pose, i, map.data, 1920);
      gst_buffer_unmap(b, &map);
      GST_BUFFER_PTS(b) = t;
      GST_BUFFER_DURATION(b) = 20 * GST_MSECOND;
      ck_assert_int_eq(gst_harness_push(hs[v], b), GST_FLOW_OK);
    }
    sg::StereoObservation o = Pull(r);
    const sg::ViewObservation *views[2] = {&o.left, &o.right};
    for (int v = 0; v < 2; ++v) {
      ck_assert(views[v]->present);
      ck_assert_uint_eq(views[v]->markers.size(), 1);
      ck_assert_int_eq(views[v]->markers[0].id, 7);
      stats[v].Add(views[v]->markers[0], sgtest::TruthCorners(*ren[v], body, pose).at(7));
    }
  }
  for (int v = 0; v < 2; ++v) {
    ck_assert_msg(stats[v].rms() < 0.05, "view %d corner RMS %.4f px", v, stats[v].rms());
    ck_assert_msg(std::fabs(stats[v].bias()) < 0.02, "view %d bias %.4f px", v, stats[v].bias());
  }
  // Only id 3 accepted: the marker (id 7) is not reported.
  g_object_set(r.element, "ids", "3", nullptr);
  const sg::BodyPose pose = traj->At(0);
  for (int v = 0; v < 2; ++v) {
    GstBuffer *b = gst_buffer_new_allocate(nullptr, 1920 * 1200, nullptr);
    GstMapInfo map;
    gst_buffer_map(b, &map, GST_MAP_WRITE);
    (v ? rr : rl).Render(&pose, 99, map.data, 1920);
    gst_buffer_unmap(b, &map);
    GST_BUFFER_PTS(b) = frames * 20 * GST_MSECOND;
    gst_harness_push(v ? r.right : r.left, b);
  }
  sg::StereoObservation o = Pull(r);
  ck_assert(o.left.present && o.right.present);
  ck_assert(o.left.markers.empty() && o.right.markers.empty());
  FreeRig(&r);
}
GST_END_TEST;

static Suite *arucostereo_suite(void) {
  Suite *s = suite_create("arucostereo");
  TCase *tc = tcase_create("general");
  tcase_set_timeout(tc, 120);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_matched_and_skewed);
  tcase_add_test(tc, test_one_side_missing);
  tcase_add_test(tc, test_live_timeout);
  tcase_add_test(tc, test_eos_on_one_pad);
  tcase_add_test(tc, test_gap_buffers);
  tcase_add_test(tc, test_padded_stride);
  tcase_add_test(tc, test_tolerance_warning);
  tcase_add_test(tc, test_latency);
  tcase_add_test(tc, test_wrong_format_refused);
  tcase_add_test(tc, test_calibration_size_mismatch);
  tcase_add_test(tc, test_properties);
  tcase_add_test(tc, test_detects_rendered_pair);
  return s;
}

GST_CHECK_MAIN(arucostereo);
