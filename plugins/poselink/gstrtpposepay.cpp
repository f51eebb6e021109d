/**
 * SECTION:element-rtpposepay
 * @title: rtpposepay
 *
 * Packs the project's custom caps (application/x-marker-pose, application/x-pose-state,
 * application/x-aruco-stereo) into RTP, one buffer per packet (encoding-name X-SG-POSE), with
 * the buffer's exposure instant as an absolute time of the pipeline clock (running time + base
 * time). With a clock that both hosts share (poselinksink's clock-port), rtpposedepay on the
 * other host turns it back into its own running time: the pose keeps its exposure instant across
 * the network, whatever the network's delay and jitter. Payload layout: lib/link/pose_rtp.h.
 *
 * A buffer too large for the MTU is dropped with a warning (a pose is ~400 bytes).
 *
 * Engine: lib/link/pose_rtp.h; tests: tests/elements/test_rtpposepay.cpp.
 *
 * Usually inside poselinksink (which adds SRTP, RTCP and the shared clock); by hand:
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 ... ! stereotriangulate calibration=cal.yml body=body.yml ! rtpposepay ! \
 *     udpsink host=127.0.0.1 port=5004
 * ]|
 */
#ifdef HAVE_CONFIG_H
#include "config.h"
#endif

#include "gstrtpposepay.h"

#include <gst/rtp/gstrtpbuffer.h>

#include <cstring>
#include <string>

#include "link/pose_rtp.h"

GST_DEBUG_CATEGORY_STATIC(gst_rtp_pose_pay_debug);
#define GST_CAT_DEFAULT gst_rtp_pose_pay_debug

struct _GstRtpPosePay {
  GstRTPBasePayload parent;
  sg::PoseRtpHeader header;  // kind and framerate from the caps
  guint64 too_large;
};

G_DEFINE_TYPE(GstRtpPosePay, gst_rtp_pose_pay, GST_TYPE_RTP_BASE_PAYLOAD);
GST_ELEMENT_REGISTER_DEFINE(rtpposepay, "rtpposepay", GST_RANK_NONE, GST_TYPE_RTP_POSE_PAY);

static GstStaticPadTemplate sink_template =
    GST_STATIC_PAD_TEMPLATE("sink", GST_PAD_SINK, GST_PAD_ALWAYS,
                            GST_STATIC_CAPS("application/x-marker-pose; application/x-pose-state; "
                                            "application/x-aruco-stereo"));
static GstStaticPadTemplate src_template = GST_STATIC_PAD_TEMPLATE(
    "src", GST_PAD_SRC, GST_PAD_ALWAYS,
    GST_STATIC_CAPS("application/x-rtp, media=(string)application, payload=(int)[96, 127], "
                    "clock-rate=(int)90000, encoding-name=(string)X-SG-POSE"));

static gboolean gst_rtp_pose_pay_set_caps(GstRTPBasePayload *payload, GstCaps *caps) {
  GstRtpPosePay *self = GST_RTP_POSE_PAY(payload);
  const GstStructure *s = gst_caps_get_structure(caps, 0);
  self->header.kind = sg::PoseRtpKindOfCaps(gst_structure_get_name(s));
  gint n = 0, d = 1;
  if (gst_structure_get_fraction(s, "framerate", &n, &d) && n > 0 && d > 0) {
    self->header.fps_n = n;
    self->header.fps_d = d;
  } else {
    self->header.fps_n = 0;
    self->header.fps_d = 1;
  }
  gst_rtp_base_payload_set_options(payload, "application", TRUE, sg::kPoseRtpEncodingName, 90000);
  return gst_rtp_base_payload_set_outcaps(payload, NULL);
}

static GstFlowReturn gst_rtp_pose_pay_handle_buffer(GstRTPBasePayload *payload, GstBuffer *buf) {
  GstRtpPosePay *self = GST_RTP_POSE_PAY(payload);
  const GstClockTime rt =
      gst_segment_to_running_time(&payload->segment, GST_FORMAT_TIME, GST_BUFFER_PTS(buf));
  const GstClockTime base = gst_element_get_base_time(GST_ELEMENT(self));
  if (!GST_CLOCK_TIME_IS_VALID(rt) || !GST_CLOCK_TIME_IS_VALID(base)) {
    GST_DEBUG_OBJECT(self, "buffer without a running time, dropped");
    gst_buffer_unref(buf);
    return GST_FLOW_OK;
  }
  sg::PoseRtpHeader h = self->header;
  h.exposure_ns = rt + base;
  h.sequence = GST_BUFFER_OFFSET_IS_VALID(buf) ? GST_BUFFER_OFFSET(buf) : 0;

  GstMapInfo in;
  if (!gst_buffer_map(buf, &in, GST_MAP_READ)) {
    gst_buffer_unref(buf);
    return GST_FLOW_ERROR;
  }
  const std::vector<uint8_t> bytes = sg::EncodePoseRtp(h, in.data, in.size);
  gst_buffer_unmap(buf, &in);

  const guint mtu = GST_RTP_BASE_PAYLOAD_MTU(payload);
  if (gst_rtp_buffer_calc_packet_len(bytes.size(), 0, 0) > mtu) {
    if (self->too_large++ == 0)
      GST_ELEMENT_WARNING(
          self, STREAM, ENCODE, ("buffer too large for one packet"),
          ("%zu payload bytes, MTU %u: dropped (and every such buffer)", bytes.size(), mtu));
    gst_buffer_unref(buf);
    return GST_FLOW_OK;
  }
  GstBuffer *out = gst_rtp_base_payload_allocate_output_buffer(payload, bytes.size(), 0, 0);
  GstRTPBuffer rtp = GST_RTP_BUFFER_INIT;
  gst_rtp_buffer_map(out, GST_MAP_WRITE, &rtp);
  std::memcpy(gst_rtp_buffer_get_payload(&rtp), bytes.data(), bytes.size());
  gst_rtp_buffer_set_marker(&rtp, TRUE);
  gst_rtp_buffer_unmap(&rtp);
  GST_BUFFER_PTS(out) = GST_BUFFER_PTS(buf);
  GST_BUFFER_DURATION(out) = GST_BUFFER_DURATION(buf);
  gst_buffer_unref(buf);
  return gst_rtp_base_payload_push(payload, out);
}

static void gst_rtp_pose_pay_class_init(GstRtpPosePayClass *klass) {
  GstElementClass *element_class = GST_ELEMENT_CLASS(klass);
  GstRTPBasePayloadClass *pay_class = GST_RTP_BASE_PAYLOAD_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(gst_rtp_pose_pay_debug, "rtpposepay", 0,
                          "sensorguide pose stream RTP payloader");
  pay_class->set_caps = gst_rtp_pose_pay_set_caps;
  pay_class->handle_buffer = gst_rtp_pose_pay_handle_buffer;
  gst_element_class_add_static_pad_template(element_class, &sink_template);
  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_element_class_set_static_metadata(
      element_class, "sensorguide pose RTP payloader", "Codec/Payloader/Network/RTP",
      "Packs poses, filtered states and marker observations into RTP (X-SG-POSE), each with its "
      "exposure instant on the pipeline clock",
      "sensorguide");
}

static void gst_rtp_pose_pay_init(GstRtpPosePay *self) {
  self->header = sg::PoseRtpHeader{};
  self->too_large = 0;
}
