// gigecamsrc against Aravis's in-process fake camera (Fake_1, no root): frames flow with their
// exposure as PTS, a frame held downstream is never overwritten, a camera that cannot be opened
// or configured is a clear error. Through the fake rig's network namespaces (root) it is tested
// in tests/cell/test_fake_rig.
#include <arv.h>
#include <gst/app/gstappsink.h>

#include <cstring>
#include <vector>

#include "sgtest.h"

namespace {

struct Pulled {
  GstBuffer *buf;  // held only when Pull was asked to keep them (else nullptr)
  GstClockTime pts, duration, running_at_pull;
  guint64 offset;
};

GstElement *Launch(const std::string &src_props, GstElement **sink,
                   const char *framerate = "50/1") {
  const std::string desc = "gigecamsrc name=cam camera-name=Fake_1 " + src_props +
                           " ! video/x-raw,width=64,height=48,framerate=" + framerate +
                           " ! appsink name=out sync=false max-buffers=64 drop=false";
  GError *err = nullptr;
  GstElement *p = gst_parse_launch(desc.c_str(), &err);
  ck_assert_msg(p, "%s", err ? err->message : "?");
  *sink = gst_bin_get_by_name(GST_BIN(p), "out");
  return p;
}

std::vector<Pulled> Pull(GstElement *p, GstElement *sink, int n, bool keep = false) {
  std::vector<Pulled> out;
  for (int i = 0; i < n; ++i) {
    GstSample *s = gst_app_sink_try_pull_sample(GST_APP_SINK(sink), 2 * GST_SECOND);
    ck_assert_msg(s, "no frame %d within 2 s", i);
    GstClock *clock = gst_element_get_clock(p);
    const GstClockTime now = gst_clock_get_time(clock) - gst_element_get_base_time(p);
    gst_object_unref(clock);
    GstBuffer *b = gst_sample_get_buffer(s);
    out.push_back({keep ? gst_buffer_ref(b) : nullptr, GST_BUFFER_PTS(b), GST_BUFFER_DURATION(b),
                   now, GST_BUFFER_OFFSET(b)});
    gst_sample_unref(s);
  }
  return out;
}

// The ERROR message of a pipeline that fails to start ("" if it started).
std::string StartError(GstElement *p, GError **error_out) {
  gst_element_set_state(p, GST_STATE_PLAYING);
  GstBus *bus = gst_element_get_bus(p);
  GstMessage *m = gst_bus_timed_pop_filtered(bus, 5 * GST_SECOND, GST_MESSAGE_ERROR);
  gst_object_unref(bus);
  std::string text;
  if (m) {
    gst_message_parse_error(m, error_out, nullptr);
    text = (*error_out)->message;
    gst_message_unref(m);
  }
  gst_element_set_state(p, GST_STATE_NULL);
  return text;
}

}  // namespace

// PTS = exposure: before the frame's arrival, by little (in-process: no transfer), spaced by
// the frame period; the counters say every frame came complete.
GST_START_TEST(test_frames_carry_their_exposure) {
  for (const char *mode : {"camera-clock=realtime", "camera-clock=fitted"}) {
    GstElement *sink;
    GstElement *p = Launch(mode, &sink);
    ck_assert_int_ne(gst_element_set_state(p, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
    std::vector<Pulled> f = Pull(p, sink, 30);
    for (size_t i = 0; i < f.size(); ++i) {
      const GstClockTime pts = f[i].pts;
      ck_assert(GST_CLOCK_TIME_IS_VALID(pts));
      ck_assert_msg(pts <= f[i].running_at_pull, "%s: PTS after the frame was pulled", mode);
      ck_assert_msg(f[i].running_at_pull - pts < 100 * GST_MSECOND,
                    "%s: frame %zu pulled %.1f ms after its PTS", mode, i,
                    (f[i].running_at_pull - pts) / 1e6);
      ck_assert_uint_eq(f[i].duration, 20 * GST_MSECOND);
      if (i > 0) {
        const double dt_ms = double(pts - f[i - 1].pts) / 1e6;
        ck_assert_msg(dt_ms > 10 && dt_ms < 45, "%s: frames %.1f ms apart", mode, dt_ms);
        ck_assert_uint_gt(f[i].offset, f[i - 1].offset);
      }
    }
    GstElement *cam = gst_bin_get_by_name(GST_BIN(p), "cam");
    GstStructure *st = nullptr;
    g_object_get(cam, "stats", &st, nullptr);
    guint64 frames = 0, incomplete = 1;
    gst_structure_get_uint64(st, "frames", &frames);
    gst_structure_get_uint64(st, "incomplete", &incomplete);
    ck_assert_uint_ge(frames, 30);
    ck_assert_uint_eq(incomplete, 0);
    gst_structure_free(st);
    gst_object_unref(cam);
    gst_element_set_state(p, GST_STATE_NULL);
    gst_object_unref(sink);
    gst_object_unref(p);
  }
}
GST_END_TEST;

// A frame held downstream keeps its memory: with 6 camera buffers, 3 held while 20 more frames
// pass, the held frames still show what they showed (aravissrc 0.8 gives the buffer back to the
// camera at once, and a later frame overwrites it).
GST_START_TEST(test_held_frames_are_not_overwritten) {
  GstElement *sink;
  GstElement *p = Launch("camera-clock=realtime num-arv-buffers=6", &sink);
  ck_assert_int_ne(gst_element_set_state(p, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  std::vector<Pulled> held = Pull(p, sink, 3, true);
  std::vector<std::vector<uint8_t>> copy;
  for (auto &h : held) {
    GstMapInfo map;
    ck_assert(gst_buffer_map(h.buf, &map, GST_MAP_READ));
    copy.emplace_back(map.data, map.data + map.size);
    gst_buffer_unmap(h.buf, &map);
  }
  Pull(p, sink, 19);
  std::vector<Pulled> last = Pull(p, sink, 1, true);
  // The fake camera's pattern moves: a later frame differs from a held one.
  GstMapInfo lm;
  ck_assert(gst_buffer_map(last[0].buf, &lm, GST_MAP_READ));
  ck_assert(lm.size != copy[0].size() || std::memcmp(lm.data, copy[0].data(), lm.size) != 0);
  gst_buffer_unmap(last[0].buf, &lm);
  gst_buffer_unref(last[0].buf);
  for (size_t i = 0; i < held.size(); ++i) {
    GstMapInfo map;
    ck_assert(gst_buffer_map(held[i].buf, &map, GST_MAP_READ));
    ck_assert_msg(
        map.size == copy[i].size() && std::memcmp(map.data, copy[i].data(), map.size) == 0,
        "held frame %zu was overwritten", i);
    gst_buffer_unmap(held[i].buf, &map);
  }
  gst_element_set_state(p, GST_STATE_NULL);  // the held buffers outlive the stream
  for (auto &x : held) gst_buffer_unref(x.buf);
  gst_object_unref(sink);
  gst_object_unref(p);
}
GST_END_TEST;

// The latency it reports: a frame's transfer at link-speed, at most one frame more; without a
// frame rate the most is unknown (not a sum that wraps around).
GST_START_TEST(test_latency_is_the_transfer) {
  for (const char *rate : {"50/1", "0/1"}) {
    GstElement *sink;
    GstElement *p = Launch("camera-clock=realtime link-speed=100", &sink, rate);
    ck_assert_int_ne(gst_element_set_state(p, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
    Pull(p, sink, 2);
    GstElement *cam = gst_bin_get_by_name(GST_BIN(p), "cam");
    GstPad *pad = gst_element_get_static_pad(cam, "src");
    GstQuery *q = gst_query_new_latency();
    ck_assert(gst_pad_query(pad, q));
    gboolean live = FALSE;
    GstClockTime min = 0, max = 0;
    gst_query_parse_latency(q, &live, &min, &max);
    ck_assert(live);
    const GstClockTime transfer = 64 * 48 * 8 * GST_SECOND / 100000000;  // 3072 B, 100 Mbit/s
    ck_assert_msg(min + 1 >= transfer && min <= transfer + 1, "min latency %" GST_TIME_FORMAT,
                  GST_TIME_ARGS(min));
    if (std::string(rate) == "50/1")
      ck_assert_uint_eq(max, min + 20 * GST_MSECOND);
    else
      ck_assert(!GST_CLOCK_TIME_IS_VALID(max));
    gst_query_unref(q);
    gst_object_unref(pad);
    gst_object_unref(cam);
    gst_element_set_state(p, GST_STATE_NULL);
    gst_object_unref(sink);
    gst_object_unref(p);
  }
}
GST_END_TEST;

// No such camera, or a feature it does not have: an error that names the camera and says what
// to check; the pipeline does not start.
GST_START_TEST(test_bad_camera_is_a_clear_error) {
  GstElement *sink;
  GError *e = nullptr;
  GstElement *p = Launch("camera-clock=realtime", &sink);
  GstElement *cam = gst_bin_get_by_name(GST_BIN(p), "cam");
  g_object_set(cam, "camera-name", "No-Such-Camera-42", nullptr);
  std::string text = StartError(p, &e);
  ck_assert_msg(text.find("No-Such-Camera-42") != std::string::npos &&
                    text.find("cannot open") != std::string::npos,
                "%s", text.c_str());
  ck_assert(g_error_matches(e, GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_NOT_FOUND));
  g_clear_error(&e);
  g_object_set(cam, "camera-name", "Fake_1", "features", "NoSuchFeature=7", nullptr);
  text = StartError(p, &e);
  ck_assert_msg(text.find("cannot configure") != std::string::npos, "%s", text.c_str());
  ck_assert(g_error_matches(e, GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_SETTINGS));
  g_clear_error(&e);
  gst_object_unref(cam);
  gst_object_unref(sink);
  gst_object_unref(p);
}
GST_END_TEST;

static Suite *gigecamsrc_suite(void) {
  arv_enable_interface("Fake");
  Suite *s = suite_create("gigecamsrc");
  TCase *tc = tcase_create("general");
  tcase_set_timeout(tc, 60);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_frames_carry_their_exposure);
  tcase_add_test(tc, test_held_frames_are_not_overwritten);
  tcase_add_test(tc, test_latency_is_the_transfer);
  tcase_add_test(tc, test_bad_camera_is_a_clear_error);
  return s;
}

GST_CHECK_MAIN(gigecamsrc);
