// cellviewsrc: live frames at the caps' rate whose time code is the pipeline clock when drawn
// (base time + PTS, within a frame), the tool at the named rsisink's correction inside its
// workspace box, and a warning (not an error) without an rsisink.
#include <gst/app/gstappsink.h>

#include "render/cell_view.h"
#include "sgtest.h"

namespace {

GstElement *Launch(const std::string &desc) {
  GError *err = nullptr;
  GstElement *p = gst_parse_launch(desc.c_str(), &err);
  ck_assert_msg(p && !err, "%s", err ? err->message : "?");
  return p;
}

}  // namespace

GST_START_TEST(test_frames_carry_their_instant) {
  GstElement *p = Launch(
      "cellviewsrc robot=rsi ! video/x-raw,width=320,height=180,framerate=20/1 ! "
      "appsink name=out sync=false max-buffers=100 "
      "rsisink name=rsi port=0 config=" +
      SgSourcePath("rsi/sensorguide.xml") + " workspace-y-min=-100 workspace-y-max=100");
  GstAppSink *out = GST_APP_SINK(gst_bin_get_by_name(GST_BIN(p), "out"));
  ck_assert_int_ne(gst_element_set_state(p, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  const GstClockTime base = [&] {
    gst_element_get_state(p, nullptr, nullptr, 5 * GST_SECOND);
    return gst_element_get_base_time(p);
  }();
  GstClockTime last_pts = GST_CLOCK_TIME_NONE;
  for (int i = 0; i < 10; ++i) {
    GstSample *s = gst_app_sink_try_pull_sample(out, 5 * GST_SECOND);
    ck_assert_msg(s != nullptr, "no frame %d", i);
    GstBuffer *b = gst_sample_get_buffer(s);
    GstMapInfo map;
    gst_buffer_map(b, &map, GST_MAP_READ);
    uint64_t code = 0;
    ck_assert(sg::ReadTimeCode(map.data, 320, 180, 320, &code));
    gst_buffer_unmap(b, &map);
    const GstClockTime pts = GST_BUFFER_PTS(b);
    // Drawn at its instant: not before it, and well within a frame after it.
    ck_assert_uint_ge(code, base + pts);
    ck_assert_msg(code < base + pts + 50 * GST_MSECOND, "drawn %.1f ms late",
                  (code - base - pts) / 1e6);
    if (GST_CLOCK_TIME_IS_VALID(last_pts)) ck_assert_uint_eq(pts - last_pts, 50 * GST_MSECOND);
    last_pts = pts;
    gst_sample_unref(s);
  }
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(out);
  gst_object_unref(p);
}
GST_END_TEST;

GST_START_TEST(test_without_rsisink_warns) {
  GstElement *p = Launch("cellviewsrc num-buffers=3 ! fakesink");
  GstBus *bus = gst_element_get_bus(p);
  gst_element_set_state(p, GST_STATE_PLAYING);
  GstMessage *m = gst_bus_timed_pop_filtered(
      bus, 10 * GST_SECOND,
      GstMessageType(GST_MESSAGE_WARNING | GST_MESSAGE_ERROR | GST_MESSAGE_EOS));
  ck_assert(m != nullptr);
  ck_assert_int_eq(GST_MESSAGE_TYPE(m), GST_MESSAGE_WARNING);
  gst_message_unref(m);
  m = gst_bus_timed_pop_filtered(bus, 10 * GST_SECOND,
                                 GstMessageType(GST_MESSAGE_ERROR | GST_MESSAGE_EOS));
  ck_assert(m != nullptr && GST_MESSAGE_TYPE(m) == GST_MESSAGE_EOS);
  gst_message_unref(m);
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(bus);
  gst_object_unref(p);
}
GST_END_TEST;

static Suite *cellviewsrc_suite(void) {
  Suite *s = suite_create("cellviewsrc");
  TCase *tc = tcase_create("general");
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_frames_carry_their_instant);
  tcase_add_test(tc, test_without_rsisink_warns);
  return s;
}

GST_CHECK_MAIN(cellviewsrc);
