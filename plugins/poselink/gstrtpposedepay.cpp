/**
 * SECTION:element-rtpposedepay
 * @title: rtpposedepay
 *
 * Unpacks rtpposepay's packets (encoding-name X-SG-POSE, lib/link/pose_rtp.h) into the
 * project's custom caps. Each buffer's PTS is its exposure instant, carried as an absolute time
 * of the sender's pipeline clock, minus this element's base time: with a clock that both
 * pipelines share (poselinksrc's clock-port), it is the exposure in this pipeline's running
 * time, however long the packet travelled. posefilter then fuses the pose at its exposure.
 *
 * A packet whose exposure is not newer than the last one pushed (a duplicate, or one that a
 * newer pose overtook) is dropped and counted: the filter needs poses in time order, and a newer
 * one already holds more. So is a malformed payload, or one exposed before this pipeline started.
 * The counters are in the `stats` property (and poselinksrc's stats message).
 *
 * A packet after a silence longer than `link-timeout` (the operator station crashed or stalled,
 * the network went down) is an outage: before that packet, the `sensorguide/link-restored`
 * custom event (plugins/common/sglinkevent.h) goes downstream in the stream, and rsisink stops
 * following on it. The robot, halted by then (stale-timeout), follows again only after a fresh
 * engage, never by itself.
 *
 * Engine: lib/link/pose_rtp.h; tests: tests/elements/test_rtpposedepay.cpp.
 *
 * Usually inside poselinksrc (which adds SRTP, RTCP and the clock server); by hand:
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 udpsrc port=5004 caps="application/x-rtp,media=application,clock-rate=90000,\
 *     encoding-name=X-SG-POSE,payload=96" ! rtpposedepay ! posefilter ! rsisink ...
 * ]|
 */
#ifdef HAVE_CONFIG_H
#include "config.h"
#endif

#include "gstrtpposedepay.h"

#include <gst/rtp/gstrtpbuffer.h>

#include <string>
#include <vector>

#include "link/pose_rtp.h"
#include "sglinkevent.h"

GST_DEBUG_CATEGORY_STATIC(gst_rtp_pose_depay_debug);
#define GST_CAT_DEFAULT gst_rtp_pose_depay_debug

struct _GstRtpPoseDepay {
  GstRTPBaseDepayload parent;
  int kind;  // of the caps set on the src pad, 0 = none yet
  guint32 fps_n, fps_d;
  GstClockTime last_exposure;  // newest exposure pushed (shared clock, ns)
  gboolean have_seq;
  guint16 last_seq;
  GstClockTime last_arrival;  // clock time of the previous packet, NONE before the first
  guint link_timeout_ms;      // property, under the object lock
  // under the object lock
  guint64 poses, lost, out_of_order, malformed, before_start, outages;
};

#define DEFAULT_LINK_TIMEOUT_MS 200

G_DEFINE_TYPE(GstRtpPoseDepay, gst_rtp_pose_depay, GST_TYPE_RTP_BASE_DEPAYLOAD);
GST_ELEMENT_REGISTER_DEFINE(rtpposedepay, "rtpposedepay", GST_RANK_SECONDARY,
                            GST_TYPE_RTP_POSE_DEPAY);

enum { PROP_0, PROP_LINK_TIMEOUT, PROP_STATS };

static GstStaticPadTemplate sink_template = GST_STATIC_PAD_TEMPLATE(
    "sink", GST_PAD_SINK, GST_PAD_ALWAYS,
    GST_STATIC_CAPS("application/x-rtp, media=(string)application, clock-rate=(int)90000, "
                    "encoding-name=(string)X-SG-POSE"));
static GstStaticPadTemplate src_template =
    GST_STATIC_PAD_TEMPLATE("src", GST_PAD_SRC, GST_PAD_ALWAYS,
                            GST_STATIC_CAPS("application/x-marker-pose; application/x-pose-state; "
                                            "application/x-aruco-stereo"));

static gboolean gst_rtp_pose_depay_set_caps(GstRTPBaseDepayload *depay, GstCaps *caps) {
  (void)depay;
  (void)caps;
  return TRUE;  // the src caps come with the first packet: its kind and framerate
}

// A payload that does not decode: counted, the first one said on the bus.
static void count_malformed(GstRtpPoseDepay *self, const std::string &why) {
  GST_OBJECT_LOCK(self);
  const guint64 n = ++self->malformed;
  GST_OBJECT_UNLOCK(self);
  if (n == 1)
    GST_ELEMENT_WARNING(self, STREAM, DECODE, ("malformed pose packet"), ("%s", why.c_str()));
}

// A packet after a silence longer than link-timeout: say so downstream, in the stream, before
// it (rsisink stops following: a fresh engage is needed).
static void check_silence(GstRtpPoseDepay *self) {
  GstClock *clock = gst_element_get_clock(GST_ELEMENT(self));
  if (!clock) return;
  const GstClockTime now = gst_clock_get_time(clock);
  gst_object_unref(clock);
  GST_OBJECT_LOCK(self);
  const GstClockTime last = self->last_arrival;
  const GstClockTime timeout = self->link_timeout_ms * GST_MSECOND;
  self->last_arrival = now;
  const gboolean outage = GST_CLOCK_TIME_IS_VALID(last) && timeout > 0 && now > last + timeout;
  if (outage) ++self->outages;
  GST_OBJECT_UNLOCK(self);
  if (!outage) return;
  const double silence_ms = (now - last) / 1e6;
  GST_WARNING_OBJECT(self, "the link was silent for %.0f ms", silence_ms);
  gst_pad_push_event(GST_RTP_BASE_DEPAYLOAD_SRCPAD(self), sg_link_restored_event_new(silence_ms));
}

static GstBuffer *gst_rtp_pose_depay_process(GstRTPBaseDepayload *depay, GstRTPBuffer *rtp) {
  GstRtpPoseDepay *self = GST_RTP_POSE_DEPAY(depay);
  check_silence(self);
  const guint16 seq = gst_rtp_buffer_get_seq(rtp);
  const guint8 *data = static_cast<const guint8 *>(gst_rtp_buffer_get_payload(rtp));
  const guint size = gst_rtp_buffer_get_payload_len(rtp);
  // Sequence first: a packet that arrived is not lost, even if it does not decode.
  GST_OBJECT_LOCK(self);
  const gint16 step = self->have_seq ? static_cast<gint16>(seq - self->last_seq) : 1;
  if (step > 1) self->lost += step - 1;          // a gap ahead
  if (step < 0 && self->lost > 0) --self->lost;  // late, not lost: the gap counted it
  if (step > 0) self->last_seq = seq;
  self->have_seq = TRUE;
  GST_OBJECT_UNLOCK(self);
  sg::PoseRtpHeader h;
  std::string error;
  if (!sg::DecodePoseRtpHeader(data, size, &h, &error)) {
    count_malformed(self, error);
    return NULL;
  }
  const GstClockTime base = gst_element_get_base_time(GST_ELEMENT(self));
  std::vector<uint8_t> body;
  if (GST_CLOCK_TIME_IS_VALID(base) && h.exposure_ns >= base &&
      !sg::RetimeWireBody(h.kind, data + sg::kPoseRtpHeaderBytes, size - sg::kPoseRtpHeaderBytes,
                          h.exposure_ns - base, &body, &error)) {
    count_malformed(self, error);
    return NULL;
  }
  GST_OBJECT_LOCK(self);
  if (GST_CLOCK_TIME_IS_VALID(self->last_exposure) && h.exposure_ns <= self->last_exposure) {
    // A duplicate, or a pose that a newer one overtook.
    ++self->out_of_order;
    GST_OBJECT_UNLOCK(self);
    GST_LOG_OBJECT(self, "exposure %" G_GUINT64_FORMAT " not newer than the last, dropped",
                   h.exposure_ns);
    return NULL;
  }
  if (!GST_CLOCK_TIME_IS_VALID(base) || h.exposure_ns < base) {
    ++self->before_start;
    GST_OBJECT_UNLOCK(self);
    return NULL;
  }
  self->last_exposure = h.exposure_ns;
  ++self->poses;
  GST_OBJECT_UNLOCK(self);

  if (h.kind != self->kind || h.fps_n != self->fps_n || h.fps_d != self->fps_d) {
    GstCaps *caps = gst_caps_new_empty_simple(sg::PoseRtpCapsOfKind(h.kind));
    if (h.fps_n > 0)
      gst_caps_set_simple(caps, "framerate", GST_TYPE_FRACTION, static_cast<gint>(h.fps_n),
                          static_cast<gint>(h.fps_d), NULL);
    const gboolean ok = gst_pad_set_caps(GST_RTP_BASE_DEPAYLOAD_SRCPAD(depay), caps);
    gst_caps_unref(caps);
    if (!ok) return NULL;
    self->kind = h.kind;
    self->fps_n = h.fps_n;
    self->fps_d = h.fps_d;
  }
  GstBuffer *out = gst_buffer_new_memdup(body.data(), body.size());
  GST_BUFFER_PTS(out) = h.exposure_ns - base;
  GST_BUFFER_DTS(out) = GST_CLOCK_TIME_NONE;
  GST_BUFFER_OFFSET(out) = h.sequence;
  return out;
}

static GstStructure *gst_rtp_pose_depay_stats(GstRtpPoseDepay *self) {
  GST_OBJECT_LOCK(self);
  GstStructure *s = gst_structure_new(
      "rtpposedepay-stats", "poses", G_TYPE_UINT64, self->poses, "lost", G_TYPE_UINT64, self->lost,
      "out-of-order", G_TYPE_UINT64, self->out_of_order, "malformed", G_TYPE_UINT64,
      self->malformed, "before-start", G_TYPE_UINT64, self->before_start, "outages", G_TYPE_UINT64,
      self->outages, NULL);
  GST_OBJECT_UNLOCK(self);
  return s;
}

static void gst_rtp_pose_depay_set_property(GObject *object, guint id, const GValue *value,
                                            GParamSpec *pspec) {
  GstRtpPoseDepay *self = GST_RTP_POSE_DEPAY(object);
  switch (id) {
    case PROP_LINK_TIMEOUT:
      GST_OBJECT_LOCK(self);
      self->link_timeout_ms = g_value_get_uint(value);
      GST_OBJECT_UNLOCK(self);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
  }
}

static void gst_rtp_pose_depay_get_property(GObject *object, guint id, GValue *value,
                                            GParamSpec *pspec) {
  GstRtpPoseDepay *self = GST_RTP_POSE_DEPAY(object);
  switch (id) {
    case PROP_LINK_TIMEOUT:
      GST_OBJECT_LOCK(self);
      g_value_set_uint(value, self->link_timeout_ms);
      GST_OBJECT_UNLOCK(self);
      break;
    case PROP_STATS:
      g_value_take_boxed(value, gst_rtp_pose_depay_stats(self));
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
  }
}

static GstStateChangeReturn gst_rtp_pose_depay_change_state(GstElement *element, GstStateChange t) {
  GstRtpPoseDepay *self = GST_RTP_POSE_DEPAY(element);
  if (t == GST_STATE_CHANGE_READY_TO_PAUSED) {
    GST_OBJECT_LOCK(self);
    self->kind = 0;
    self->fps_n = 0;
    self->fps_d = 1;
    self->last_exposure = GST_CLOCK_TIME_NONE;
    self->have_seq = FALSE;
    self->last_arrival = GST_CLOCK_TIME_NONE;
    self->poses = self->lost = self->out_of_order = self->malformed = self->before_start = 0;
    self->outages = 0;
    GST_OBJECT_UNLOCK(self);
  }
  return GST_ELEMENT_CLASS(gst_rtp_pose_depay_parent_class)->change_state(element, t);
}

static void gst_rtp_pose_depay_class_init(GstRtpPoseDepayClass *klass) {
  GObjectClass *gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass *element_class = GST_ELEMENT_CLASS(klass);
  GstRTPBaseDepayloadClass *depay_class = GST_RTP_BASE_DEPAYLOAD_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(gst_rtp_pose_depay_debug, "rtpposedepay", 0,
                          "sensorguide pose stream RTP depayloader");
  gobject_class->set_property = gst_rtp_pose_depay_set_property;
  gobject_class->get_property = gst_rtp_pose_depay_get_property;
  element_class->change_state = gst_rtp_pose_depay_change_state;
  depay_class->set_caps = gst_rtp_pose_depay_set_caps;
  depay_class->process_rtp_packet = gst_rtp_pose_depay_process;
  g_object_class_install_property(
      gobject_class, PROP_LINK_TIMEOUT,
      g_param_spec_uint("link-timeout", "Link timeout",
                        "A packet after a silence longer than this is an outage: the "
                        "link-restored event goes downstream before it, and rsisink stops "
                        "following until a fresh engage; 0 = never; keep it at rsisink's "
                        "stale-timeout (ms)",
                        0, 600000, DEFAULT_LINK_TIMEOUT_MS,
                        static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS)));
  g_object_class_install_property(
      gobject_class, PROP_STATS,
      g_param_spec_boxed("stats", "Statistics",
                         "Counters since start (counts): poses pushed, lost (RTP sequence gaps), "
                         "out-of-order (duplicates and overtaken poses, dropped), malformed, "
                         "before-start (exposed before this pipeline started), outages (silences "
                         "beyond link-timeout)",
                         GST_TYPE_STRUCTURE,
                         static_cast<GParamFlags>(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS)));
  gst_element_class_add_static_pad_template(element_class, &sink_template);
  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_element_class_set_static_metadata(
      element_class, "sensorguide pose RTP depayloader", "Codec/Depayloader/Network/RTP",
      "Unpacks rtpposepay's packets; each buffer's PTS is its exposure in this pipeline's running "
      "time (the hosts share one clock)",
      "sensorguide");
}

static void gst_rtp_pose_depay_init(GstRtpPoseDepay *self) {
  self->kind = 0;
  self->fps_n = 0;
  self->fps_d = 1;
  self->last_exposure = GST_CLOCK_TIME_NONE;
  self->have_seq = FALSE;
  self->last_seq = 0;
  self->last_arrival = GST_CLOCK_TIME_NONE;
  self->link_timeout_ms = DEFAULT_LINK_TIMEOUT_MS;
  self->outages = 0;
  self->poses = self->lost = self->out_of_order = self->malformed = self->before_start = 0;
}
