// rtpposepay: one pose per RTP packet (X-SG-POSE), its exposure on the pipeline clock (running
// time + base time), its sequence and the caps' framerate in the header, the buffer unchanged
// behind it; a buffer too large for the MTU is dropped.
#include <gst/check/gstharness.h>
#include <gst/rtp/gstrtpbuffer.h>

#include "core/wire.h"
#include "link/pose_rtp.h"
#include "sgtest.h"

GST_START_TEST(test_packs_pose_with_exposure) {
  GstHarness *h = gst_harness_new("rtpposepay");
  gst_harness_set_src_caps_str(h, "application/x-marker-pose,framerate=50/1");
  sg::MarkerPose m;
  m.pts_ns = GST_SECOND;
  m.sequence = 77;
  m.valid = true;
  const std::vector<uint8_t> bytes = sg::Encode(m);
  GstBuffer *in = gst_buffer_new_memdup(bytes.data(), bytes.size());
  GST_BUFFER_PTS(in) = GST_SECOND;
  GST_BUFFER_OFFSET(in) = 77;
  ck_assert_int_eq(gst_harness_push(h, in), GST_FLOW_OK);
  GstBuffer *out = gst_harness_pull(h);
  GstRTPBuffer rtp = GST_RTP_BUFFER_INIT;
  ck_assert(gst_rtp_buffer_map(out, GST_MAP_READ, &rtp));
  const auto *p = static_cast<const uint8_t *>(gst_rtp_buffer_get_payload(&rtp));
  const guint n = gst_rtp_buffer_get_payload_len(&rtp);
  sg::PoseRtpHeader hd;
  std::string error;
  ck_assert_msg(sg::DecodePoseRtpHeader(p, n, &hd, &error), "%s", error.c_str());
  ck_assert_uint_eq(hd.exposure_ns, GST_SECOND + gst_element_get_base_time(h->element));
  ck_assert_uint_eq(hd.sequence, 77);
  ck_assert_int_eq(hd.kind, 2);
  ck_assert_uint_eq(hd.fps_n, 50);
  ck_assert_uint_eq(n, sg::kPoseRtpHeaderBytes + bytes.size());
  ck_assert(std::equal(bytes.begin(), bytes.end(), p + sg::kPoseRtpHeaderBytes));
  ck_assert(gst_rtp_buffer_get_marker(&rtp));
  gst_rtp_buffer_unmap(&rtp);
  gst_buffer_unref(out);
  GstCaps *caps = gst_pad_get_current_caps(h->sinkpad);
  const GstStructure *s = gst_caps_get_structure(caps, 0);
  ck_assert_str_eq(gst_structure_get_string(s, "encoding-name"), "X-SG-POSE");
  gint rate = 0;
  ck_assert(gst_structure_get_int(s, "clock-rate", &rate) && rate == 90000);
  gst_caps_unref(caps);
  gst_harness_teardown(h);
}
GST_END_TEST;

GST_START_TEST(test_too_large_is_dropped) {
  GstHarness *h = gst_harness_new("rtpposepay");
  g_object_set(h->element, "mtu", 600u, NULL);
  gst_harness_set_src_caps_str(h, "application/x-aruco-stereo");
  GstBuffer *big = gst_buffer_new_allocate(NULL, 2000, NULL);
  gst_buffer_memset(big, 0, 0, 2000);
  GST_BUFFER_PTS(big) = GST_SECOND;
  ck_assert_int_eq(gst_harness_push(h, big), GST_FLOW_OK);
  GstBuffer *small = gst_buffer_new_allocate(NULL, 100, NULL);
  gst_buffer_memset(small, 0, 0, 100);
  GST_BUFFER_PTS(small) = 2 * GST_SECOND;
  ck_assert_int_eq(gst_harness_push(h, small), GST_FLOW_OK);
  ck_assert_uint_eq(gst_harness_buffers_received(h), 1);
  gst_harness_teardown(h);
}
GST_END_TEST;

static Suite *rtpposepay_suite(void) {
  Suite *s = suite_create("rtpposepay");
  TCase *tc = tcase_create("general");
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_packs_pose_with_exposure);
  tcase_add_test(tc, test_too_large_is_dropped);
  return s;
}

GST_CHECK_MAIN(rtpposepay);
