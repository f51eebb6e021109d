/**
 * SECTION:element-poselinksink
 * @title: poselinksink
 *
 * The operator station's end of the remote link: sends the pose stream to the cell gateway's
 * poselinksrc over RTP (rtpposepay, rtpbin with RTCP sender reports), encrypted and
 * authenticated with SRTP (AES-128 counter mode, HMAC-SHA1-80; the master key from `key-file`,
 * lib/link/key_file.h: a key file that others can read is refused).
 *
 * With `clock-port` (the default) the pipeline runs on the gateway's clock: this element
 * provides a GstNetClientClock slaved to poselinksrc's GstNetTimeProvider, and waits up to
 * `clock-timeout` for it to synchronise and settle (its regression's r-squared at 0.999) before
 * going to PAUSED. Each pose then carries its
 * exposure instant on the one clock that both hosts share (rtpposepay).
 *
 * With `video-port`, it also receives the cell's picture (poselinksrc's `video_sink`: VP8 over
 * SRTP with the same key, a jitter buffer of `video-latency`) and puts it out on the `video_src`
 * pad, which must then be linked (a decoder, timecodelatency, a display).
 *
 * `emulation` puts GStreamer's netsim into the link (lib/link/link_profile.h: lan, metro, wan),
 * for tests and demos.
 *
 * Once a second while poses flow, and at EOS, it posts a `poselinksink-stats` element message:
 * `sent` (poses, count), `clock-synced` (boolean), `clock-offset` (the shared clock minus this
 * host's monotonic clock, ns: between two hosts, their clocks' offset; between network namespaces
 * of one host, the residual error of the synchronisation), `clock-offset-max` (its largest size
 * since start, ns; sampled once a second), `send-errors` (packets the network refused, e.g. while
 * it was down: of each outage only udpsink's first warning is passed on). The net clock also posts
 * its own `gst-netclock-statistics` messages (rtt, rtt-average, local-clock-offset).
 *
 * Engine: lib/link/key_file.h (the key), lib/link/link_profile.h (the emulation); tests:
 * tests/elements/test_poselinksink.cpp, and with poselinksrc tests/elements/test_poselinksrc.cpp.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 ... ! stereotriangulate calibration=cal.yml body=body.yml ! \
 *     poselinksink host=198.51.100.2 port=5004 key-file=/etc/sensorguide/link.key
 * ]|
 */
#ifdef HAVE_CONFIG_H
#include "config.h"
#endif

#include "gstposelinksink.h"

#include <gst/net/gstnet.h>

#include <string>

#include "link/key_file.h"
#include "link/link_profile.h"
#include "sgerror.h"
#include "sglinkparts.h"

GST_DEBUG_CATEGORY_STATIC(gst_pose_link_sink_debug);
#define GST_CAT_DEFAULT gst_pose_link_sink_debug

#define DEFAULT_HOST "127.0.0.1"
#define DEFAULT_PORT 5004
#define DEFAULT_CLOCK_PORT 5006
#define DEFAULT_CLOCK_TIMEOUT_MS 10000
#define DEFAULT_EMULATION "off"
#define DEFAULT_VIDEO_PORT 0
#define DEFAULT_VIDEO_LATENCY_MS 20

struct _GstPoseLinkSink {
  GstBin parent;
  GstElement *pay, *rtpbin, *enc, *netsim, *rtp_out, *rtcp_out;
  gchar *missing;   // an element that could not be made, NULL = all there
  GstClock *clock;  // the net client clock, from READY while clock-port > 0
  GstClock *local;  // this host's monotonic clock, to measure clock-offset
  // The net clock's statistics come to this bus first (its thread): they say when the clock has
  // converged, then go on to ours.
  GstBus *clock_bus;
  GMutex clock_lock;
  GCond clock_cond;
  gboolean clock_converged;  // under clock_lock
  // The cell's picture (video-port > 0): udpsrc -> srtpdec -> rtpbin session 1 -> rtpvp8depay
  // -> video_src, built at NULL -> READY.
  GstElement *video_in, *video_dec, *video_depay;
  SgSrtpKeyring *keyring;
  // properties, under the object lock
  gchar *host, *key_file, *clock_address, *emulation;
  gint port, clock_port, video_port;
  guint clock_timeout_ms, video_latency_ms;
  // streaming
  guint64 sent;
  GstClockTime last_post;
  gint64 max_offset;        // largest |clock-offset| seen once synchronised (ns)
  guint64 send_errors;      // udpsink warnings (the network down), under the object lock
  GstClockTime last_error;  // when the last one came (local clock)
};

G_DEFINE_TYPE(GstPoseLinkSink, gst_pose_link_sink, GST_TYPE_BIN);
GST_ELEMENT_REGISTER_DEFINE(poselinksink, "poselinksink", GST_RANK_NONE, GST_TYPE_POSE_LINK_SINK);

enum {
  PROP_0,
  PROP_HOST,
  PROP_PORT,
  PROP_KEY_FILE,
  PROP_CLOCK_ADDRESS,
  PROP_CLOCK_PORT,
  PROP_CLOCK_TIMEOUT,
  PROP_EMULATION,
  PROP_VIDEO_PORT,
  PROP_VIDEO_LATENCY,
};

static GstStaticPadTemplate sink_template =
    GST_STATIC_PAD_TEMPLATE("sink", GST_PAD_SINK, GST_PAD_ALWAYS,
                            GST_STATIC_CAPS("application/x-marker-pose; application/x-pose-state; "
                                            "application/x-aruco-stereo"));

static GstStaticPadTemplate video_template = GST_STATIC_PAD_TEMPLATE(
    "video_src", GST_PAD_SRC, GST_PAD_SOMETIMES, GST_STATIC_CAPS("video/x-vp8"));

// The stats message (the streaming thread).
static void post_stats(GstPoseLinkSink *self) {
  GstClock *local = self->local;
  gboolean synced = FALSE;
  gint64 offset = 0;
  if (self->clock) {
    synced = gst_clock_is_synced(self->clock);
    // The shared clock between two reads of the local one; of five tries the tightest, so that
    // a preemption between the reads does not show as clock error.
    GstClockTime best = GST_CLOCK_TIME_NONE;
    for (int i = 0; i < 5; ++i) {
      const GstClockTime a = gst_clock_get_time(local);
      const GstClockTime shared = gst_clock_get_time(self->clock);
      const GstClockTime b = gst_clock_get_time(local);
      if (b - a < best) {
        best = b - a;
        offset = static_cast<gint64>(shared) - static_cast<gint64>(a / 2 + b / 2);
      }
    }
    if (synced) self->max_offset = MAX(self->max_offset, ABS(offset));
  }
  GST_OBJECT_LOCK(self);
  const guint64 send_errors = self->send_errors;
  GST_OBJECT_UNLOCK(self);
  GstStructure *s = gst_structure_new(
      "poselinksink-stats", "sent", G_TYPE_UINT64, self->sent, "clock-synced", G_TYPE_BOOLEAN,
      synced, "clock-offset", G_TYPE_INT64, offset, "clock-offset-max", G_TYPE_INT64,
      self->max_offset, "send-errors", G_TYPE_UINT64, send_errors, NULL);
  gst_element_post_message(GST_ELEMENT(self), gst_message_new_element(GST_OBJECT(self), s));
}

// Counts the poses, posts the stats once a second and at EOS (the final counts).
static GstPadProbeReturn on_pose(GstPad *, GstPadProbeInfo *info, gpointer data) {
  GstPoseLinkSink *self = GST_POSE_LINK_SINK(data);
  if (GST_PAD_PROBE_INFO_TYPE(info) & GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM) {
    if (GST_EVENT_TYPE(GST_PAD_PROBE_INFO_EVENT(info)) == GST_EVENT_EOS) {
      post_stats(self);
      // rtpbin sends EOS on the RTCP branch only after its BYE, whose timing follows RTCP's
      // interval rules: it took over 10 s in 1 of 10 runs, and the pipeline's EOS waited for
      // it. End that branch now (the BYE is not sent; the gateway times the sender out).
      if (GstPad *rtcp = gst_element_get_static_pad(self->enc, "rtcp_sink_0")) {
        gst_pad_send_event(rtcp, gst_event_new_eos());
        gst_object_unref(rtcp);
      }
    }
    return GST_PAD_PROBE_OK;
  }
  ++self->sent;
  const GstClockTime now = gst_clock_get_time(self->local);
  if (GST_CLOCK_TIME_IS_VALID(self->last_post) && now < self->last_post + GST_SECOND)
    return GST_PAD_PROBE_OK;
  self->last_post = now;
  post_stats(self);
  return GST_PAD_PROBE_OK;
}

// rtpbin's pad for the cell's picture: the depayloader follows it (a gateway that restarted comes
// back with a new SSRC).
static void on_video_pad(GstElement *, GstPad *pad, gpointer data) {
  GstPoseLinkSink *self = GST_POSE_LINK_SINK(data);
  if (g_str_has_prefix(GST_PAD_NAME(pad), "recv_rtp_src_1_"))
    sg_link_follow(GST_ELEMENT(self), pad, self->video_depay);
}

// EOS into the picture's path before any picture came: rtpbin has no pad to pass it on, so it
// goes to the depayloader directly (else the branch below never ends and neither does the
// pipeline).
static GstPadProbeReturn on_video_eos(GstPad *, GstPadProbeInfo *info, gpointer data) {
  GstPoseLinkSink *self = GST_POSE_LINK_SINK(data);
  if (GST_EVENT_TYPE(GST_PAD_PROBE_INFO_EVENT(info)) != GST_EVENT_EOS) return GST_PAD_PROBE_OK;
  GstPad *sink = gst_element_get_static_pad(self->video_depay, "sink");
  if (!gst_pad_is_linked(sink)) {
    gst_pad_send_event(sink, gst_event_new_stream_start("sensorguide-no-picture"));
    GstSegment seg;
    gst_segment_init(&seg, GST_FORMAT_TIME);
    gst_pad_send_event(sink, gst_event_new_segment(&seg));
    gst_pad_send_event(sink, gst_event_new_eos());
  }
  gst_object_unref(sink);
  return GST_PAD_PROBE_OK;
}

// The picture's path, once: built on the first NULL -> READY with video-port > 0.
static void build_video(GstPoseLinkSink *self, const sg::SrtpKey &key, gint port, guint latency) {
  if (!self->video_in) {
    self->video_in = sg_link_make(GST_BIN(self), &self->missing, "udpsrc", "video_in");
    self->video_dec = sg_link_make(GST_BIN(self), &self->missing, "srtpdec", "video_srtpdec");
    self->video_depay = sg_link_make(GST_BIN(self), &self->missing, "rtpvp8depay", "video_depay");
    if (self->missing)
      throw sg::Error(sg::ErrorCategory::kResource,
                      std::string("element ") + self->missing + " is missing");
    self->keyring->Attach(self->video_dec);
    g_signal_connect(self->rtpbin, "pad-added", G_CALLBACK(on_video_pad), self);
    GstPad *src = gst_element_get_static_pad(self->video_in, "src");
    gst_pad_add_probe(src, GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM, on_video_eos, self, NULL);
    gst_object_unref(src);
    if (!gst_element_link_pads(self->video_in, "src", self->video_dec, "rtp_sink") ||
        !gst_element_link_pads(self->video_dec, "rtp_src", self->rtpbin, "recv_rtp_sink_1"))
      throw sg::Error(sg::ErrorCategory::kResource, "cannot build the picture's path");
    GstPad *target = gst_element_get_static_pad(self->video_depay, "src");
    GstPad *ghost = gst_ghost_pad_new_from_template(
        "video_src", target,
        gst_element_class_get_pad_template(GST_ELEMENT_GET_CLASS(self), "video_src"));
    gst_object_unref(target);
    gst_pad_set_active(ghost, TRUE);
    gst_element_add_pad(GST_ELEMENT(self), ghost);
  }
  self->keyring->SetKey(key);
  GstCaps *caps = gst_caps_from_string(
      "application/x-srtp, media=(string)video, clock-rate=(int)90000, "
      "encoding-name=(string)VP8, payload=(int)97");
  g_object_set(self->video_in, "port", port, "caps", caps, NULL);
  gst_caps_unref(caps);
  g_object_set(self->rtpbin, "latency", latency, NULL);
}

// The net clock's statistics (its thread): converged once its regression fits (r-squared); then
// on to our bus.
static GstBusSyncReply on_clock_stats(GstBus *, GstMessage *m, gpointer data) {
  GstPoseLinkSink *self = GST_POSE_LINK_SINK(data);
  const GstStructure *s = gst_message_get_structure(m);
  gdouble r2 = 0;
  gboolean synced = FALSE;
  if (s && gst_structure_get_double(s, "r-squared", &r2) &&
      gst_structure_get_boolean(s, "synchronised", &synced) && synced && r2 >= 0.999 && r2 <= 1.0) {
    g_mutex_lock(&self->clock_lock);
    self->clock_converged = TRUE;
    g_cond_broadcast(&self->clock_cond);
    g_mutex_unlock(&self->clock_lock);
  }
  // From the clock still (sg-run keeps each source's latest message: not to hide our stats).
  if (s)
    gst_element_post_message(GST_ELEMENT(self),
                             gst_message_new_element(GST_MESSAGE_SRC(m), gst_structure_copy(s)));
  gst_message_unref(m);
  return GST_BUS_DROP;
}

// Lets go of the net clock. Its statistics go to our bus: unset that first, since the clock's
// thread lives on (GStreamer shares and caches the internal clock) and would post to a bus
// that is gone.
static void drop_clock(GstPoseLinkSink *self) {
  if (!self->clock) return;
  g_object_set(self->clock, "bus", NULL, NULL);
  gst_object_replace(reinterpret_cast<GstObject **>(&self->clock), NULL);
}

// Where the gateway's clock is: clock-address, or else host. Under the object lock.
static std::string clock_address(GstPoseLinkSink *self) {
  if (self->clock_address && *self->clock_address) return self->clock_address;
  return self->host ? self->host : "";
}

static void configure(GstPoseLinkSink *self) {
  GST_OBJECT_LOCK(self);
  const std::string host = self->host ? self->host : "",
                    key_file = self->key_file ? self->key_file : "";
  const std::string clock_at = clock_address(self);
  const std::string emulation = self->emulation ? self->emulation : DEFAULT_EMULATION;
  const gint port = self->port, clock_port = self->clock_port, video_port = self->video_port;
  const guint video_latency = self->video_latency_ms;
  GST_OBJECT_UNLOCK(self);

  const sg::LinkProfile profile = sg::LinkProfileByName(emulation);
  const sg::SrtpKey key = sg::LoadKeyFile(key_file);
  if (video_port > 0) build_video(self, key, video_port, video_latency);
  sg_link_set_srtpenc(self->enc, key);
  g_object_set(self->rtp_out, "host", host.c_str(), "port", port, NULL);
  g_object_set(self->rtcp_out, "host", host.c_str(), "port", port + 1, NULL);
  sg_link_set_netsim(self->netsim, profile);
  if (clock_port > 0) {
    GstClock *c = gst_net_client_clock_new("poselink-clock", clock_at.c_str(), clock_port, 0);
    if (!c)
      throw sg::Error(
          sg::ErrorCategory::kConfiguration,
          "cannot make a network clock client for " + clock_at + ":" + std::to_string(clock_port));
    drop_clock(self);
    g_mutex_lock(&self->clock_lock);
    self->clock_converged = FALSE;
    g_mutex_unlock(&self->clock_lock);
    g_object_set(c, "bus", self->clock_bus, NULL);  // its gst-netclock-statistics messages
    gst_object_replace(reinterpret_cast<GstObject **>(&self->clock), GST_OBJECT(c));
    gst_object_unref(c);
    // The parent bin chose its clock when we were added, before this one existed: tell it.
    GST_OBJECT_FLAG_SET(self, GST_ELEMENT_FLAG_PROVIDE_CLOCK);
    gst_element_post_message(GST_ELEMENT(self),
                             gst_message_new_clock_provide(GST_OBJECT(self), self->clock, TRUE));
  } else {
    drop_clock(self);
    GST_OBJECT_FLAG_UNSET(self, GST_ELEMENT_FLAG_PROVIDE_CLOCK);
  }
  GST_INFO_OBJECT(self, "to %s:%d (RTCP %d), clock %s:%d, emulation %s", host.c_str(), port,
                  port + 1, clock_at.c_str(), clock_port, emulation.c_str());
}

static GstStateChangeReturn gst_pose_link_sink_change_state(GstElement *element, GstStateChange t) {
  GstPoseLinkSink *self = GST_POSE_LINK_SINK(element);
  if (t == GST_STATE_CHANGE_NULL_TO_READY) {
    if (!sg_link_check_made(element, self->missing)) return GST_STATE_CHANGE_FAILURE;
    if (!SG_TRY_ELEMENT(self, configure(self))) return GST_STATE_CHANGE_FAILURE;
  }
  if (t == GST_STATE_CHANGE_READY_TO_PAUSED) {
    self->sent = 0;
    self->last_post = GST_CLOCK_TIME_NONE;
    self->max_offset = 0;
    self->send_errors = 0;
    self->last_error = GST_CLOCK_TIME_NONE;
    self->keyring->Reset();
    if (self->clock) {
      GST_OBJECT_LOCK(self);
      const guint timeout_ms = self->clock_timeout_ms;
      const std::string address = clock_address(self);
      const gint clock_port = self->clock_port;
      GST_OBJECT_UNLOCK(self);
      if (!gst_clock_wait_for_sync(self->clock, timeout_ms * GST_MSECOND)) {
        GST_ELEMENT_ERROR(self, RESOURCE, OPEN_READ,
                          ("no time from the gateway's clock at %s:%d within %u ms",
                           address.c_str(), clock_port, timeout_ms),
                          ("is the gateway (poselinksrc clock-port) running, and is UDP port %d "
                           "open towards it? Without one clock the poses' exposure instants "
                           "mean nothing on the gateway",
                           clock_port));
        return GST_STATE_CHANGE_FAILURE;
      }
      // Synchronised is its first answer; its rate and offset settle over the next second or
      // two (the first offsets were 0.1-0.8 ms off, then 5-30 us): poses are stamped with it,
      // so wait for that too, within the same timeout.
      const gint64 end = g_get_monotonic_time() + gint64(timeout_ms) * 1000;
      g_mutex_lock(&self->clock_lock);
      while (!self->clock_converged)
        if (!g_cond_wait_until(&self->clock_cond, &self->clock_lock, end)) break;
      const gboolean converged = self->clock_converged;
      g_mutex_unlock(&self->clock_lock);
      if (!converged)
        GST_ELEMENT_WARNING(self, RESOURCE, READ,
                            ("the gateway's clock at %s:%d did not settle within %u ms",
                             address.c_str(), clock_port, timeout_ms),
                            ("its answers vary too much (a loaded or lossy path): the poses' "
                             "exposure instants are less exact; see clock-offset"));
    }
  }
  const GstStateChangeReturn ret =
      GST_ELEMENT_CLASS(gst_pose_link_sink_parent_class)->change_state(element, t);
  if (t == GST_STATE_CHANGE_READY_TO_NULL) {
    drop_clock(self);
    GST_OBJECT_FLAG_UNSET(self, GST_ELEMENT_FLAG_PROVIDE_CLOCK);
  }
  return ret;
}

// udpsink warns at every packet it cannot send (the link down: ENETUNREACH): a welder needs to
// hear it once, not fifty times a second. The first one of each outage (5 s without one before
// it) goes on, the rest are counted (send-errors in the stats).
static void gst_pose_link_sink_handle_message(GstBin *bin, GstMessage *m) {
  GstPoseLinkSink *self = GST_POSE_LINK_SINK(bin);
  if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_WARNING &&
      (GST_MESSAGE_SRC(m) == GST_OBJECT(self->rtp_out) ||
       GST_MESSAGE_SRC(m) == GST_OBJECT(self->rtcp_out))) {
    const GstClockTime now = gst_clock_get_time(self->local);
    GST_OBJECT_LOCK(self);
    ++self->send_errors;
    const bool repeat =
        GST_CLOCK_TIME_IS_VALID(self->last_error) && now < self->last_error + 5 * GST_SECOND;
    self->last_error = now;
    GST_OBJECT_UNLOCK(self);
    if (repeat) {
      gst_message_unref(m);
      return;
    }
  }
  GST_BIN_CLASS(gst_pose_link_sink_parent_class)->handle_message(bin, m);
}

static GstClock *gst_pose_link_sink_provide_clock(GstElement *element) {
  GstPoseLinkSink *self = GST_POSE_LINK_SINK(element);
  return self->clock ? GST_CLOCK(gst_object_ref(self->clock)) : NULL;
}

static void gst_pose_link_sink_set_property(GObject *object, guint id, const GValue *value,
                                            GParamSpec *pspec) {
  GstPoseLinkSink *self = GST_POSE_LINK_SINK(object);
  GST_OBJECT_LOCK(self);
  switch (id) {
    case PROP_HOST:
      g_free(self->host);
      self->host = g_value_dup_string(value);
      break;
    case PROP_PORT:
      self->port = g_value_get_int(value);
      break;
    case PROP_KEY_FILE:
      g_free(self->key_file);
      self->key_file = g_value_dup_string(value);
      break;
    case PROP_CLOCK_ADDRESS:
      g_free(self->clock_address);
      self->clock_address = g_value_dup_string(value);
      break;
    case PROP_CLOCK_PORT:
      self->clock_port = g_value_get_int(value);
      break;
    case PROP_CLOCK_TIMEOUT:
      self->clock_timeout_ms = g_value_get_uint(value);
      break;
    case PROP_EMULATION:
      g_free(self->emulation);
      self->emulation = g_value_dup_string(value);
      break;
    case PROP_VIDEO_PORT:
      self->video_port = g_value_get_int(value);
      break;
    case PROP_VIDEO_LATENCY:
      self->video_latency_ms = g_value_get_uint(value);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
  }
  GST_OBJECT_UNLOCK(self);
}

static void gst_pose_link_sink_get_property(GObject *object, guint id, GValue *value,
                                            GParamSpec *pspec) {
  GstPoseLinkSink *self = GST_POSE_LINK_SINK(object);
  GST_OBJECT_LOCK(self);
  switch (id) {
    case PROP_HOST:
      g_value_set_string(value, self->host);
      break;
    case PROP_PORT:
      g_value_set_int(value, self->port);
      break;
    case PROP_KEY_FILE:
      g_value_set_string(value, self->key_file);
      break;
    case PROP_CLOCK_ADDRESS:
      g_value_set_string(value, self->clock_address);
      break;
    case PROP_CLOCK_PORT:
      g_value_set_int(value, self->clock_port);
      break;
    case PROP_CLOCK_TIMEOUT:
      g_value_set_uint(value, self->clock_timeout_ms);
      break;
    case PROP_EMULATION:
      g_value_set_string(value, self->emulation);
      break;
    case PROP_VIDEO_PORT:
      g_value_set_int(value, self->video_port);
      break;
    case PROP_VIDEO_LATENCY:
      g_value_set_uint(value, self->video_latency_ms);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
  }
  GST_OBJECT_UNLOCK(self);
}

static void gst_pose_link_sink_finalize(GObject *object) {
  GstPoseLinkSink *self = GST_POSE_LINK_SINK(object);
  g_free(self->host);
  g_free(self->key_file);
  g_free(self->clock_address);
  g_free(self->emulation);
  g_free(self->missing);
  drop_clock(self);
  gst_object_unref(self->local);
  gst_object_unref(self->clock_bus);
  g_mutex_clear(&self->clock_lock);
  g_cond_clear(&self->clock_cond);
  delete self->keyring;
  G_OBJECT_CLASS(gst_pose_link_sink_parent_class)->finalize(object);
}

static void gst_pose_link_sink_class_init(GstPoseLinkSinkClass *klass) {
  GObjectClass *gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass *element_class = GST_ELEMENT_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(gst_pose_link_sink_debug, "poselinksink", 0,
                          "sensorguide remote link, operator side");
  gobject_class->set_property = gst_pose_link_sink_set_property;
  gobject_class->get_property = gst_pose_link_sink_get_property;
  gobject_class->finalize = gst_pose_link_sink_finalize;
  element_class->change_state = gst_pose_link_sink_change_state;
  element_class->provide_clock = gst_pose_link_sink_provide_clock;
  GST_BIN_CLASS(klass)->handle_message = gst_pose_link_sink_handle_message;
  const GParamFlags rw = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS);
  g_object_class_install_property(
      gobject_class, PROP_HOST,
      g_param_spec_string("host", "Host", "The cell gateway's address (IPv4 or name)", DEFAULT_HOST,
                          rw));
  g_object_class_install_property(
      gobject_class, PROP_PORT,
      g_param_spec_int("port", "Port",
                       "UDP port of the gateway's poselinksrc: RTP on it, RTCP on the next one "
                       "(port)",
                       1, 65534, DEFAULT_PORT, rw));
  g_object_class_install_property(
      gobject_class, PROP_KEY_FILE,
      g_param_spec_string(
          "key-file", "Key file",
          "SRTP master key, 60 hexadecimal digits, mode 0600 (lib/link/key_file.h): "
          "the same file as the gateway's (path)",
          NULL, rw));
  g_object_class_install_property(
      gobject_class, PROP_CLOCK_ADDRESS,
      g_param_spec_string("clock-address", "Clock address",
                          "Address of the gateway's clock server; empty = host", NULL, rw));
  g_object_class_install_property(
      gobject_class, PROP_CLOCK_PORT,
      g_param_spec_int("clock-port", "Clock port",
                       "UDP port of the gateway's clock (poselinksrc clock-port): the pipeline "
                       "runs on that clock; 0 = the pipeline's own clock (one host only) (port)",
                       0, 65535, DEFAULT_CLOCK_PORT, rw));
  g_object_class_install_property(
      gobject_class, PROP_CLOCK_TIMEOUT,
      g_param_spec_uint("clock-timeout", "Clock timeout",
                        "Longest wait for the gateway's clock to synchronise before PAUSED fails "
                        "(ms)",
                        1, 600000, DEFAULT_CLOCK_TIMEOUT_MS, rw));
  g_object_class_install_property(
      gobject_class, PROP_EMULATION,
      g_param_spec_string("emulation", "Network emulation",
                          "netsim in the link, for tests and demos: off, lan, metro (5 +- 1 ms, "
                          "0.1 % loss), wan (25 +- 8 ms, 1 % loss, duplicates, reordering)",
                          DEFAULT_EMULATION, rw));
  gst_element_class_add_static_pad_template(element_class, &sink_template);
  gst_element_class_add_static_pad_template(element_class, &video_template);
  g_object_class_install_property(
      gobject_class, PROP_VIDEO_PORT,
      g_param_spec_int("video-port", "Video port",
                       "UDP port for the cell's picture (poselinksrc's video_sink, the same key): "
                       "it comes out of the video_src pad (VP8), which must then be linked; 0 = "
                       "no picture (port)",
                       0, 65535, DEFAULT_VIDEO_PORT, rw));
  g_object_class_install_property(
      gobject_class, PROP_VIDEO_LATENCY,
      g_param_spec_uint("video-latency", "Video latency",
                        "Jitter buffer of the cell's picture: how long a frame may wait for a late "
                        "packet (ms)",
                        0, 10000, DEFAULT_VIDEO_LATENCY_MS, rw));
  gst_element_class_set_static_metadata(
      element_class, "sensorguide remote link sink", "Sink/Network",
      "Sends the pose stream to the cell gateway: RTP with RTCP, SRTP-encrypted and authenticated, "
      "on the gateway's clock",
      "sensorguide");
}

static void gst_pose_link_sink_init(GstPoseLinkSink *self) {
  self->missing = NULL;
  self->clock = NULL;
  self->local = gst_system_clock_obtain();
  self->host = g_strdup(DEFAULT_HOST);
  self->key_file = NULL;
  self->clock_address = NULL;
  self->emulation = g_strdup(DEFAULT_EMULATION);
  self->port = DEFAULT_PORT;
  self->clock_port = DEFAULT_CLOCK_PORT;
  self->clock_timeout_ms = DEFAULT_CLOCK_TIMEOUT_MS;
  self->video_port = DEFAULT_VIDEO_PORT;
  self->video_latency_ms = DEFAULT_VIDEO_LATENCY_MS;
  self->video_in = self->video_dec = self->video_depay = NULL;
  self->keyring = new SgSrtpKeyring;
  self->clock_bus = gst_bus_new();
  gst_bus_set_sync_handler(self->clock_bus, on_clock_stats, self, NULL);
  g_mutex_init(&self->clock_lock);
  g_cond_init(&self->clock_cond);
  self->clock_converged = FALSE;
  self->sent = 0;
  self->last_post = GST_CLOCK_TIME_NONE;
  self->max_offset = 0;
  self->send_errors = 0;
  self->last_error = GST_CLOCK_TIME_NONE;

  self->pay = sg_link_make(GST_BIN(self), &self->missing, "rtpposepay", "pay");
  self->rtpbin = sg_link_make(GST_BIN(self), &self->missing, "rtpbin", "rtpbin");
  self->enc = sg_link_make(GST_BIN(self), &self->missing, "srtpenc", "srtpenc");
  self->netsim = sg_link_make(GST_BIN(self), &self->missing, "netsim", "netsim");
  self->rtp_out = sg_link_make(GST_BIN(self), &self->missing, "udpsink", "rtp");
  self->rtcp_out = sg_link_make(GST_BIN(self), &self->missing, "udpsink", "rtcp");
  GstPad *ghost = gst_ghost_pad_new_no_target_from_template(
      "sink", gst_element_class_get_pad_template(GST_ELEMENT_GET_CLASS(self), "sink"));
  gst_element_add_pad(GST_ELEMENT(self), ghost);
  if (self->missing) return;
  g_object_set(self->rtp_out, "sync", FALSE, "async", FALSE, NULL);
  g_object_set(self->rtcp_out, "sync", FALSE, "async", FALSE, NULL);
  GstPad *pay_sink = gst_element_get_static_pad(self->pay, "sink");
  gst_ghost_pad_set_target(GST_GHOST_PAD(ghost), pay_sink);
  gst_pad_add_probe(
      pay_sink,
      static_cast<GstPadProbeType>(GST_PAD_PROBE_TYPE_BUFFER | GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM),
      on_pose, self, NULL);
  gst_object_unref(pay_sink);
  if (!gst_element_link_pads(self->pay, "src", self->rtpbin, "send_rtp_sink_0") ||
      !gst_element_link_pads(self->rtpbin, "send_rtp_src_0", self->enc, "rtp_sink_0") ||
      !gst_element_link_pads(self->enc, "rtp_src_0", self->netsim, "sink") ||
      !gst_element_link(self->netsim, self->rtp_out) ||
      !gst_element_link_pads(self->rtpbin, "send_rtcp_src_0", self->enc, "rtcp_sink_0") ||
      !gst_element_link_pads(self->enc, "rtcp_src_0", self->rtcp_out, "sink"))
    self->missing = g_strdup("(a link inside poselinksink failed)");
}
