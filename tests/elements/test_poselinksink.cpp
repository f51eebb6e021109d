// poselinksink: the operator's pipeline runs on the gateway's clock (and says how far it is from
// this host's), a missing gateway clock or an unknown emulation profile is a clear error.
#include "poselink_fixtures.h"

using namespace sgtest_link;

// The operator's pipeline clock is the net clock slaved to the gateway's, and its stats say it is
// synchronised; in one process both follow one monotonic clock, so the offset it reports is the
// residual error of the synchronisation: well below a millisecond on loopback.
GST_START_TEST(test_runs_on_the_gateway_clock) {
  const int port = FreePortPair(), clock_port = FreePortPair();
  const std::string key = KeyFile(kKey);
  Gateway g(port, clock_port, key);
  Operator op(port, clock_port, key);
  GstClock *clock = gst_pipeline_get_clock(GST_PIPELINE(op.pipe));
  ck_assert_str_eq(GST_OBJECT_NAME(clock), "poselink-clock");
  ck_assert(gst_clock_is_synced(clock));
  gst_object_unref(clock);
  GstBus *bus = gst_element_get_bus(op.pipe);
  int stats = 0;
  for (int i = 0; i < 150; ++i) {
    op.Push(i, i);
    g_usleep(20000);
    while (GstMessage *m = gst_bus_pop_filtered(bus, GST_MESSAGE_ELEMENT)) {
      const GstStructure *s = gst_message_get_structure(m);
      if (gst_structure_has_name(s, "poselinksink-stats")) {
        gboolean synced = FALSE;
        gint64 offset = 0;
        guint64 sent = 0;
        ck_assert(gst_structure_get_boolean(s, "clock-synced", &synced) && synced);
        ck_assert(gst_structure_get_int64(s, "clock-offset", &offset));
        ck_assert(gst_structure_get_uint64(s, "sent", &sent) && sent > 0);
        std::printf("clock offset %" G_GINT64_FORMAT " ns after %" G_GUINT64_FORMAT " poses\n",
                    offset, sent);
        ck_assert_int_lt(offset < 0 ? -offset : offset, 1000000);
        gint64 max = -1;
        ck_assert(gst_structure_get_int64(s, "clock-offset-max", &max));
        ck_assert_int_ge(max, offset < 0 ? -offset : offset);
        ck_assert_int_lt(max, 1000000);
        ++stats;
      }
      gst_message_unref(m);
    }
  }
  gst_object_unref(bus);
  ck_assert_int_ge(stats, 2);  // once a second for 3 s
}
GST_END_TEST;

// No gateway clock to follow: the operator does not start, and says why.
GST_START_TEST(test_no_gateway_clock_is_an_error) {
  const std::string key = KeyFile(kKey);
  const int nobody = FreePortPair();
  GstElement *p = Launch(
      "appsrc is-live=true caps=application/x-marker-pose ! poselinksink "
      "port=" +
      std::to_string(nobody) + " clock-port=" + std::to_string(nobody) +
      " clock-timeout=300 key-file=" + key);
  gst_element_set_state(p, GST_STATE_PLAYING);
  ck_assert_int_eq(gst_element_get_state(p, nullptr, nullptr, 10 * GST_SECOND),
                   GST_STATE_CHANGE_FAILURE);
  const std::string e = BusError(p);
  ck_assert_msg(e.find("no time from the gateway's clock") != std::string::npos, "%s", e.c_str());
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(p);
}
GST_END_TEST;

GST_START_TEST(test_unknown_emulation_is_an_error) {
  const std::string key = KeyFile(kKey);
  GstElement *p = Launch("fakesrc ! poselinksink clock-port=0 emulation=moon key-file=" + key);
  ck_assert_int_eq(gst_element_set_state(p, GST_STATE_READY), GST_STATE_CHANGE_FAILURE);
  const std::string e = BusError(p);
  ck_assert_msg(e.find("unknown link profile 'moon'") != std::string::npos, "%s", e.c_str());
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(p);
}
GST_END_TEST;

static Suite *poselinksink_suite(void) {
  Suite *s = suite_create("poselinksink");
  TCase *tc = tcase_create("general");
  tcase_set_timeout(tc, 120);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_runs_on_the_gateway_clock);
  tcase_add_test(tc, test_no_gateway_clock_is_an_error);
  tcase_add_test(tc, test_unknown_emulation_is_an_error);
  return s;
}

GST_CHECK_MAIN(poselinksink);
