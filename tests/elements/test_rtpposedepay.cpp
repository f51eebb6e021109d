// rtpposedepay: the exposure back to running time (PTS and the payload's own time), the caps'
// framerate restored; a pose not newer than the last is dropped, a gap in the RTP sequence is
// counted as lost, a malformed payload is counted and dropped.
#include <gst/check/gstharness.h>
#include <gst/rtp/gstrtpbuffer.h>

#include "core/wire.h"
#include "link/pose_rtp.h"
#include "sglinkevent.h"
#include "sgtest.h"

namespace {

// An RTP packet of a pose exposed at EXPOSURE (shared clock), RTP sequence SEQ.
GstBuffer *Packet(guint16 seq, uint64_t exposure, uint64_t pose_seq, bool corrupt = false) {
  sg::MarkerPose m;
  m.pts_ns = 123;  // the sender's running time: the depayloader replaces it
  m.sequence = pose_seq;
  m.valid = true;
  m.position_mm = {static_cast<double>(pose_seq), 0, 700};
  std::vector<uint8_t> body = sg::Encode(m);
  if (corrupt) body[0] ^= 0xff;  // the wire magic
  sg::PoseRtpHeader h;
  h.kind = 2;
  h.exposure_ns = exposure;
  h.sequence = pose_seq;
  h.fps_n = 50;
  const std::vector<uint8_t> p = sg::EncodePoseRtp(h, body.data(), body.size());
  GstBuffer *b = gst_rtp_buffer_new_allocate(p.size(), 0, 0);
  GstRTPBuffer rtp = GST_RTP_BUFFER_INIT;
  gst_rtp_buffer_map(b, GST_MAP_WRITE, &rtp);
  gst_rtp_buffer_set_payload_type(&rtp, 96);
  gst_rtp_buffer_set_seq(&rtp, seq);
  gst_rtp_buffer_set_ssrc(&rtp, 42);
  gst_rtp_buffer_set_timestamp(&rtp, seq * 1800u);
  memcpy(gst_rtp_buffer_get_payload(&rtp), p.data(), p.size());
  gst_rtp_buffer_unmap(&rtp);
  return b;
}

guint64 Stat(GstHarness *h, const char *field) {
  GstStructure *s = nullptr;
  g_object_get(h->element, "stats", &s, NULL);
  guint64 v = 0;
  ck_assert(gst_structure_get_uint64(s, field, &v));
  gst_structure_free(s);
  return v;
}

GstHarness *NewDepay() {
  GstHarness *h = gst_harness_new("rtpposedepay");
  gst_harness_set_src_caps_str(h,
                               "application/x-rtp,media=application,clock-rate=90000,"
                               "encoding-name=X-SG-POSE,payload=96");
  return h;
}

}  // namespace

GST_START_TEST(test_exposure_becomes_running_time) {
  GstHarness *h = NewDepay();
  const GstClockTime base = gst_element_get_base_time(h->element);
  ck_assert_int_eq(gst_harness_push(h, Packet(10, base + 5 * GST_SECOND, 1)), GST_FLOW_OK);
  GstBuffer *out = gst_harness_pull(h);
  ck_assert_uint_eq(GST_BUFFER_PTS(out), 5 * GST_SECOND);
  ck_assert_uint_eq(GST_BUFFER_OFFSET(out), 1);
  GstMapInfo map;
  gst_buffer_map(out, &map, GST_MAP_READ);
  sg::MarkerPose m;
  std::string error;
  ck_assert_msg(sg::Decode(map.data, map.size, &m, &error), "%s", error.c_str());
  ck_assert_uint_eq(m.pts_ns, 5 * GST_SECOND);
  gst_buffer_unmap(out, &map);
  gst_buffer_unref(out);
  GstCaps *caps = gst_pad_get_current_caps(h->sinkpad);
  const GstStructure *s = gst_caps_get_structure(caps, 0);
  ck_assert_str_eq(gst_structure_get_name(s), "application/x-marker-pose");
  gint n = 0, d = 0;
  ck_assert(gst_structure_get_fraction(s, "framerate", &n, &d) && n == 50 && d == 1);
  gst_caps_unref(caps);
  gst_harness_teardown(h);
}
GST_END_TEST;

GST_START_TEST(test_order_loss_and_malformed) {
  GstHarness *h = NewDepay();
  const GstClockTime base = gst_element_get_base_time(h->element);
  auto at = [base](int i) { return base + GST_SECOND + i * 20 * GST_MSECOND; };
  gst_harness_push(h, Packet(100, at(0), 0));
  gst_harness_push(h, Packet(101, at(1), 1));
  gst_harness_push(h, Packet(104, at(4), 4));        // 102, 103 lost
  gst_harness_push(h, Packet(105, at(4), 5));        // same exposure as the last: dropped
  gst_harness_push(h, Packet(106, at(3), 6));        // older than the last: dropped
  gst_harness_push(h, Packet(107, at(7), 7, true));  // payload does not decode
  gst_harness_push(h, Packet(108, at(8), 8));
  ck_assert_uint_eq(gst_harness_buffers_received(h), 4);
  for (uint64_t want : {0, 1, 4, 8}) {
    GstBuffer *b = gst_harness_pull(h);
    ck_assert_uint_eq(GST_BUFFER_OFFSET(b), want);
    gst_buffer_unref(b);
  }
  ck_assert_uint_eq(Stat(h, "poses"), 4);
  ck_assert_uint_eq(Stat(h, "lost"), 2);
  ck_assert_uint_eq(Stat(h, "out-of-order"), 2);
  ck_assert_uint_eq(Stat(h, "malformed"), 1);
  gst_harness_teardown(h);
}
GST_END_TEST;

// A packet after a silence beyond link-timeout comes after the link-restored event; a shorter gap
// does not.
GST_START_TEST(test_outage_sends_link_restored) {
  GstHarness *h = NewDepay();
  g_object_set(h->element, "link-timeout", 200u, NULL);
  const GstClockTime base = gst_element_get_base_time(h->element);
  gst_harness_set_time(h, GST_SECOND);
  gst_harness_push(h, Packet(1, base + GST_SECOND, 1));
  gst_harness_set_time(h, GST_SECOND + 150 * GST_MSECOND);
  gst_harness_push(h, Packet(2, base + GST_SECOND + 20 * GST_MSECOND, 2));
  gst_harness_set_time(h, GST_SECOND + 500 * GST_MSECOND);
  gst_harness_push(h, Packet(3, base + GST_SECOND + 40 * GST_MSECOND, 3));
  ck_assert_uint_eq(gst_harness_buffers_received(h), 3);
  int restored = 0;
  while (GstEvent *e = gst_harness_try_pull_event(h)) {
    double ms = 0;
    if (sg_link_restored_event_parse(e, &ms)) {
      ++restored;
      SG_ASSERT_NEAR(ms, 350, 1e-6);
    }
    gst_event_unref(e);
  }
  ck_assert_int_eq(restored, 1);
  ck_assert_uint_eq(Stat(h, "outages"), 1);
  gst_harness_teardown(h);
}
GST_END_TEST;

// The event gets through a leaky queue that is full and drops (the gateway's queue of two before
// posefilter): a plain custom event was dropped with the buffers, the sticky one is not.
GST_START_TEST(test_link_restored_survives_a_leaky_queue) {
  GstHarness *h = gst_harness_new_parse("queue max-size-buffers=2 leaky=downstream");
  gst_harness_set_src_caps_str(h, "application/x-marker-pose");
  GstElement *q = gst_harness_find_element(h, "queue");
  GstPad *out = gst_element_get_static_pad(q, "src");
  const gulong block =
      gst_pad_add_probe(out, GST_PAD_PROBE_TYPE_BLOCK_DOWNSTREAM, nullptr, nullptr, nullptr);
  ck_assert(gst_harness_push_event(h, sg_link_restored_event_new(700)));
  for (int i = 0; i < 6; ++i) {
    GstBuffer *b = gst_buffer_new_allocate(nullptr, 8, nullptr);
    GST_BUFFER_PTS(b) = i * GST_MSECOND;
    ck_assert_int_eq(gst_harness_push(h, b), GST_FLOW_OK);
  }
  gst_pad_remove_probe(out, block);
  for (int i = 0; i < 2; ++i) gst_buffer_unref(gst_harness_pull(h));  // the two it kept
  bool restored = false;
  while (GstEvent *e = gst_harness_try_pull_event(h)) {
    double ms = 0;
    restored = restored || sg_link_restored_event_parse(e, &ms);
    gst_event_unref(e);
  }
  ck_assert_msg(restored, "the leaky queue dropped the link-restored event");
  gst_object_unref(out);
  gst_object_unref(q);
  gst_harness_teardown(h);
}
GST_END_TEST;

GST_START_TEST(test_round_trip_through_the_payloader) {
  GstHarness *h = gst_harness_new_parse("rtpposepay ! rtpposedepay");
  gst_harness_set_src_caps_str(h, "application/x-pose-state,framerate=25/1");
  for (int i = 1; i <= 5; ++i) {
    sg::PoseState s;
    s.t_ns = i * 40 * GST_MSECOND;
    s.measurement_ns = s.t_ns - GST_MSECOND;
    s.sequence = i;
    const std::vector<uint8_t> bytes = sg::Encode(s);
    GstBuffer *b = gst_buffer_new_memdup(bytes.data(), bytes.size());
    GST_BUFFER_PTS(b) = s.t_ns;
    ck_assert_int_eq(gst_harness_push(h, b), GST_FLOW_OK);
  }
  for (int i = 1; i <= 5; ++i) {
    GstBuffer *b = gst_harness_pull(h);
    ck_assert_uint_eq(GST_BUFFER_PTS(b), i * 40 * GST_MSECOND);
    GstMapInfo map;
    gst_buffer_map(b, &map, GST_MAP_READ);
    sg::PoseState s;
    std::string error;
    ck_assert_msg(sg::Decode(map.data, map.size, &s, &error), "%s", error.c_str());
    ck_assert_uint_eq(s.measurement_ns, i * 40 * GST_MSECOND - GST_MSECOND);
    gst_buffer_unmap(b, &map);
    gst_buffer_unref(b);
  }
  gst_harness_teardown(h);
}
GST_END_TEST;

static Suite *rtpposedepay_suite(void) {
  Suite *s = suite_create("rtpposedepay");
  TCase *tc = tcase_create("general");
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_exposure_becomes_running_time);
  tcase_add_test(tc, test_order_loss_and_malformed);
  tcase_add_test(tc, test_outage_sends_link_restored);
  tcase_add_test(tc, test_link_restored_survives_a_leaky_queue);
  tcase_add_test(tc, test_round_trip_through_the_payloader);
  return s;
}

GST_CHECK_MAIN(rtpposedepay);
