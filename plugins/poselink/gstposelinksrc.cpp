/**
 * SECTION:element-poselinksrc
 * @title: poselinksrc
 *
 * The cell gateway's end of the remote link: receives poselinksink's pose stream (RTP and RTCP
 * on `port` and `port` + 1), checks every packet with SRTP (srtpdec, the master key from
 * `key-file`; a key file that others can read is refused) and puts out the poses with their
 * exposure instants as this pipeline's running time (rtpposedepay).
 *
 * Nothing but the holder of the key reaches downstream: a packet with a wrong key, tampered
 * with, replayed (SRTP's replay window) or not SRTP at all is dropped inside srtpdec and counted
 * as `rejected`. A flood of packets with made-up SSRCs cannot grow srtpdec's stream table
 * without bound: at most 8 SSRCs that have not yet authenticated a packet hold a key at a time,
 * and one that authenticates nothing within a second loses it again.
 *
 * With `clock-port` (the default) it serves the pipeline's clock (GstNetTimeProvider) to the
 * operator station, whose poselinksink runs its pipeline on it: one clock on both hosts.
 *
 * A `video_sink` pad (requested, VP8) sends the cell's picture back to the station over SRTP with
 * the same key (rtpbin session 1, netsim as `emulation` says), to `video-port` at the address the
 * authenticated pose stream comes from: never to a host that does not hold the key.
 *
 * `latency` is the jitter buffer's (rtpbin): 0, the default, pushes every pose as it comes; a pose
 * that a newer one overtook is dropped (the filter needs time order, and the newer one holds more).
 *
 * Once a second while packets arrive, and at EOS, it posts a `poselinksrc-stats` element message
 * (also the `stats` property), counts since start: `packets` (RTP and RTCP received), `rejected`
 * (dropped by SRTP: wrong key, tampered, replayed, malformed), `poses` (pushed), `lost` (RTP
 * sequence gaps), `out-of-order` (duplicates and overtaken poses, dropped), `outages` (silences
 * longer than `link-timeout`), `senders` (SSRCs that authenticated).
 *
 * After an outage (the station crashed or stalled, the network went down: the robot halted on
 * the stale pose meanwhile) the robot follows again only after a fresh engage: the first pose
 * after the silence comes with the `sensorguide/link-restored` event, on which rsisink stops
 * following (rtpposedepay's `link-timeout`).
 *
 * Engine: lib/link/key_file.h (the key), the payload in lib/link/pose_rtp.h; tests:
 * tests/elements/test_poselinksrc.cpp.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 poselinksrc port=5004 key-file=/etc/sensorguide/link.key ! posefilter ! \
 *     rsisink config=rsi/sensorguide.xml controller=192.168.1.147
 * ]|
 */
#ifdef HAVE_CONFIG_H
#include "config.h"
#endif

#include "gstposelinksrc.h"

#include <gst/net/gstnet.h>
#include <gst/video/video.h>

#include <map>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "link/key_file.h"
#include "link/link_profile.h"
#include "sgerror.h"
#include "sglinkparts.h"

GST_DEBUG_CATEGORY_STATIC(gst_pose_link_src_debug);
#define GST_CAT_DEFAULT gst_pose_link_src_debug

#define DEFAULT_ADDRESS "0.0.0.0"
#define DEFAULT_PORT 5004
#define DEFAULT_CLOCK_PORT 5006
#define DEFAULT_LATENCY_MS 0
#define DEFAULT_VIDEO_PORT 5008
#define DEFAULT_EMULATION "off"

namespace {
struct LinkState {
  std::mutex mutex;
  SgSrtpKeyring keyring;
  std::string station;  // the authenticated sender's address: where the picture goes
  // Per srtpdec input (RTP, RTCP; one streaming thread each). srtpdec drops silently, so a
  // packet's fate is known when the next one on its pad arrives: did anything come out since?
  struct Count {
    guint64 in = 0, out = 0, rejected = 0, out_at_last_in = 0;
    void In() {
      Settle();
      ++in;
    }
    // The previous packet's fate, now that the next one is here.
    void Settle() {
      if (in > 0 && out == out_at_last_in) ++rejected;
      out_at_last_in = out;
    }
    // At EOS nothing is in flight: whatever did not come out was dropped.
    void Final() {
      rejected = in - out;
      out_at_last_in = out;
    }
  } rtp, rtcp;
  GstClockTime last_post = GST_CLOCK_TIME_NONE;
};
}  // namespace

struct _GstPoseLinkSrc {
  GstBin parent;
  GstElement *rtp_in, *rtcp_in, *dec, *rtpbin, *depay;
  GstElement *video_out;              // the picture's multiudpsink, once video_sink is requested
  GstElement *video_enc, *video_sim;  // its srtpenc and netsim
  gchar *missing;
  GstClock *local;
  GstNetTimeProvider *provider;
  LinkState *state;
  // properties, under the object lock
  gchar *address, *key_file, *emulation;
  gint port, clock_port, video_port;
  guint latency_ms;
  sg::SrtpKey key;  // loaded at NULL -> READY
};

G_DEFINE_TYPE(GstPoseLinkSrc, gst_pose_link_src, GST_TYPE_BIN);
GST_ELEMENT_REGISTER_DEFINE(poselinksrc, "poselinksrc", GST_RANK_NONE, GST_TYPE_POSE_LINK_SRC);

enum {
  PROP_0,
  PROP_ADDRESS,
  PROP_PORT,
  PROP_KEY_FILE,
  PROP_CLOCK_PORT,
  PROP_LATENCY,
  PROP_LINK_TIMEOUT,
  PROP_VIDEO_PORT,
  PROP_EMULATION,
  PROP_STATS
};

static GstStaticPadTemplate src_template =
    GST_STATIC_PAD_TEMPLATE("src", GST_PAD_SRC, GST_PAD_ALWAYS,
                            GST_STATIC_CAPS("application/x-marker-pose; application/x-pose-state; "
                                            "application/x-aruco-stereo"));

static GstStaticPadTemplate video_template = GST_STATIC_PAD_TEMPLATE(
    "video_sink", GST_PAD_SINK, GST_PAD_REQUEST, GST_STATIC_CAPS("video/x-vp8"));

static GstStructure *make_stats(GstPoseLinkSrc *self) {
  GstStructure *d = NULL;
  g_object_get(self->depay, "stats", &d, NULL);
  guint64 poses = 0, lost = 0, out_of_order = 0, outages = 0;
  if (d) {
    gst_structure_get_uint64(d, "poses", &poses);
    gst_structure_get_uint64(d, "lost", &lost);
    gst_structure_get_uint64(d, "out-of-order", &out_of_order);
    gst_structure_get_uint64(d, "outages", &outages);
    gst_structure_free(d);
  }
  LinkState *st = self->state;
  std::lock_guard<std::mutex> lock(st->mutex);
  return gst_structure_new(
      "poselinksrc-stats", "packets", G_TYPE_UINT64, st->rtp.in + st->rtcp.in, "rejected",
      G_TYPE_UINT64, st->rtp.rejected + st->rtcp.rejected, "poses", G_TYPE_UINT64, poses, "lost",
      G_TYPE_UINT64, lost, "out-of-order", G_TYPE_UINT64, out_of_order, "outages", G_TYPE_UINT64,
      outages, "senders", G_TYPE_UINT64, static_cast<guint64>(st->keyring.senders()), NULL);
}

// Every packet into srtpdec (both pads, their streaming threads): count it; once a second post
// the stats.
static GstPadProbeReturn on_packet_in(GstPad *pad, GstPadProbeInfo *, gpointer data) {
  GstPoseLinkSrc *self = GST_POSE_LINK_SRC(data);
  LinkState *st = self->state;
  const GstClockTime now = gst_clock_get_time(self->local);
  bool post = false;
  {
    std::lock_guard<std::mutex> lock(st->mutex);
    (g_str_has_prefix(GST_PAD_NAME(pad), "rtcp") ? st->rtcp : st->rtp).In();
    if (!GST_CLOCK_TIME_IS_VALID(st->last_post) || now >= st->last_post + GST_SECOND) {
      st->last_post = now;
      post = true;
    }
  }
  if (post)
    gst_element_post_message(GST_ELEMENT(self),
                             gst_message_new_element(GST_OBJECT(self), make_stats(self)));
  return GST_PAD_PROBE_OK;
}

// The address an authenticated pose packet came from (udpsrc's GstNetAddressMeta).
static std::string sender_address(GstBuffer *buf) {
  GstNetAddressMeta *meta = gst_buffer_get_net_address_meta(buf);
  if (!meta || !G_IS_INET_SOCKET_ADDRESS(meta->addr)) return "";
  gchar *s = g_inet_address_to_string(
      g_inet_socket_address_get_address(G_INET_SOCKET_ADDRESS(meta->addr)));
  std::string out = s ? s : "";
  g_free(s);
  return out;
}

// Every packet srtpdec let through: authenticated. The picture goes back to where the pose
// stream comes from, so never to a host that does not hold the key.
static GstPadProbeReturn on_packet_out(GstPad *pad, GstPadProbeInfo *info, gpointer data) {
  GstPoseLinkSrc *self = GST_POSE_LINK_SRC(data);
  LinkState *st = self->state;
  const gboolean rtcp = g_str_has_prefix(GST_PAD_NAME(pad), "rtcp");
  const std::string from = rtcp ? "" : sender_address(GST_PAD_PROBE_INFO_BUFFER(info));
  bool moved = false;
  {
    std::lock_guard<std::mutex> lock(st->mutex);
    ++(rtcp ? st->rtcp : st->rtp).out;
    if (!from.empty() && from != st->station) {
      st->station = from;
      moved = true;
    }
  }
  if (!moved) return GST_PAD_PROBE_OK;
  GST_OBJECT_LOCK(self);
  GstElement *video = self->video_out ? GST_ELEMENT(gst_object_ref(self->video_out)) : NULL;
  const gint video_port = self->video_port;
  GST_OBJECT_UNLOCK(self);
  if (video) {
    GST_INFO_OBJECT(self, "the cell's picture goes to the station at %s:%d", from.c_str(),
                    video_port);
    g_signal_emit_by_name(video, "clear");
    g_signal_emit_by_name(video, "add", from.c_str(), video_port);
    gst_object_unref(video);
    // The station decodes from a key frame on: ask the encoder for one now.
    GstPad *ghost = gst_element_get_static_pad(GST_ELEMENT(self), "video_sink");
    if (ghost) {
      gst_pad_push_event(ghost,
                         gst_video_event_new_upstream_force_key_unit(GST_CLOCK_TIME_NONE, TRUE, 0));
      gst_object_unref(ghost);
    }
  }
  return GST_PAD_PROBE_OK;
}

// EOS out of the depayloader: nothing is in flight any more, the counts are final; post them.
static GstPadProbeReturn on_eos(GstPad *, GstPadProbeInfo *info, gpointer data) {
  GstPoseLinkSrc *self = GST_POSE_LINK_SRC(data);
  if (GST_EVENT_TYPE(GST_PAD_PROBE_INFO_EVENT(info)) != GST_EVENT_EOS) return GST_PAD_PROBE_OK;
  {
    LinkState *st = self->state;
    std::lock_guard<std::mutex> lock(st->mutex);
    st->rtp.Final();
    st->rtcp.Final();
  }
  gst_element_post_message(GST_ELEMENT(self),
                           gst_message_new_element(GST_OBJECT(self), make_stats(self)));
  return GST_PAD_PROBE_OK;
}

// rtpbin's pad for a new sender: the depayloader follows it (an operator station that restarted
// comes back with a new SSRC).
static void on_pad_added(GstElement *, GstPad *pad, gpointer data) {
  GstPoseLinkSrc *self = GST_POSE_LINK_SRC(data);
  if (g_str_has_prefix(GST_PAD_NAME(pad), "recv_rtp_src_0_"))
    sg_link_follow(GST_ELEMENT(self), pad, self->depay);
}

static void configure_video(GstPoseLinkSrc *self);

static void configure(GstPoseLinkSrc *self) {
  GST_OBJECT_LOCK(self);
  const std::string address = self->address ? self->address : DEFAULT_ADDRESS;
  const std::string key_file = self->key_file ? self->key_file : "";
  const std::string emulation = self->emulation ? self->emulation : DEFAULT_EMULATION;
  const gint port = self->port;
  const guint latency = self->latency_ms;
  GST_OBJECT_UNLOCK(self);
  self->key = sg::LoadKeyFile(key_file);
  sg::LinkProfileByName(emulation);  // an unknown profile is an error now, not at video_sink
  self->state->keyring.SetKey(self->key);
  configure_video(self);
  GstCaps *rtp_caps = gst_caps_from_string(
      "application/x-srtp, media=(string)application, clock-rate=(int)90000, "
      "encoding-name=(string)X-SG-POSE, payload=(int)96");
  GstCaps *rtcp_caps = gst_caps_new_empty_simple("application/x-srtcp");
  g_object_set(self->rtp_in, "address", address.c_str(), "port", port, "caps", rtp_caps, NULL);
  g_object_set(self->rtcp_in, "address", address.c_str(), "port", port + 1, "caps", rtcp_caps,
               NULL);
  gst_caps_unref(rtp_caps);
  gst_caps_unref(rtcp_caps);
  g_object_set(self->rtpbin, "latency", latency, NULL);
  GST_INFO_OBJECT(self, "on %s:%d (RTCP %d), jitter buffer %u ms", address.c_str(), port, port + 1,
                  latency);
}

// The pipeline's clock arrives here on the way to PLAYING: serve it.
static gboolean gst_pose_link_src_set_clock(GstElement *element, GstClock *clock) {
  GstPoseLinkSrc *self = GST_POSE_LINK_SRC(element);
  GST_OBJECT_LOCK(self);
  const gint clock_port = self->clock_port;
  const std::string address = self->address ? self->address : DEFAULT_ADDRESS;
  GST_OBJECT_UNLOCK(self);
  if (clock && clock_port > 0 && !self->provider) {
    self->provider = gst_net_time_provider_new(clock, address.c_str(), clock_port);
    if (!self->provider) {
      GST_ELEMENT_ERROR(self, RESOURCE, OPEN_READ,
                        ("cannot serve the clock on %s:%d", address.c_str(), clock_port),
                        ("is the UDP port taken (another gateway)? clock-port=0 serves none"));
      return FALSE;
    }
    GST_INFO_OBJECT(self, "serving the pipeline clock on %s:%d", address.c_str(), clock_port);
  }
  return GST_ELEMENT_CLASS(gst_pose_link_src_parent_class)->set_clock(element, clock);
}

static GstStateChangeReturn gst_pose_link_src_change_state(GstElement *element, GstStateChange t) {
  GstPoseLinkSrc *self = GST_POSE_LINK_SRC(element);
  if (t == GST_STATE_CHANGE_NULL_TO_READY) {
    if (!sg_link_check_made(element, self->missing)) return GST_STATE_CHANGE_FAILURE;
    if (!SG_TRY_ELEMENT(self, configure(self))) return GST_STATE_CHANGE_FAILURE;
  }
  if (t == GST_STATE_CHANGE_READY_TO_PAUSED) {
    LinkState *st = self->state;
    std::lock_guard<std::mutex> lock(st->mutex);
    st->keyring.Reset();
    st->station.clear();
    st->rtp = st->rtcp = LinkState::Count{};
    st->last_post = GST_CLOCK_TIME_NONE;
  }
  const GstStateChangeReturn ret =
      GST_ELEMENT_CLASS(gst_pose_link_src_parent_class)->change_state(element, t);
  if (t == GST_STATE_CHANGE_PAUSED_TO_READY && self->provider) {
    gst_object_unref(self->provider);
    self->provider = NULL;
  }
  return ret;
}

static void gst_pose_link_src_set_property(GObject *object, guint id, const GValue *value,
                                           GParamSpec *pspec) {
  GstPoseLinkSrc *self = GST_POSE_LINK_SRC(object);
  GST_OBJECT_LOCK(self);
  switch (id) {
    case PROP_ADDRESS:
      g_free(self->address);
      self->address = g_value_dup_string(value);
      break;
    case PROP_PORT:
      self->port = g_value_get_int(value);
      break;
    case PROP_KEY_FILE:
      g_free(self->key_file);
      self->key_file = g_value_dup_string(value);
      break;
    case PROP_CLOCK_PORT:
      self->clock_port = g_value_get_int(value);
      break;
    case PROP_LATENCY:
      self->latency_ms = g_value_get_uint(value);
      break;
    case PROP_LINK_TIMEOUT:
      if (self->depay) g_object_set_property(G_OBJECT(self->depay), "link-timeout", value);
      break;
    case PROP_VIDEO_PORT:
      self->video_port = g_value_get_int(value);
      break;
    case PROP_EMULATION:
      g_free(self->emulation);
      self->emulation = g_value_dup_string(value);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
  }
  GST_OBJECT_UNLOCK(self);
}

static void gst_pose_link_src_get_property(GObject *object, guint id, GValue *value,
                                           GParamSpec *pspec) {
  GstPoseLinkSrc *self = GST_POSE_LINK_SRC(object);
  if (id == PROP_STATS) {
    g_value_take_boxed(value, make_stats(self));
    return;
  }
  GST_OBJECT_LOCK(self);
  switch (id) {
    case PROP_ADDRESS:
      g_value_set_string(value, self->address);
      break;
    case PROP_PORT:
      g_value_set_int(value, self->port);
      break;
    case PROP_KEY_FILE:
      g_value_set_string(value, self->key_file);
      break;
    case PROP_CLOCK_PORT:
      g_value_set_int(value, self->clock_port);
      break;
    case PROP_LATENCY:
      g_value_set_uint(value, self->latency_ms);
      break;
    case PROP_LINK_TIMEOUT:
      if (self->depay)
        g_object_get_property(G_OBJECT(self->depay), "link-timeout", value);
      else
        g_value_set_uint(value, 200);
      break;
    case PROP_VIDEO_PORT:
      g_value_set_int(value, self->video_port);
      break;
    case PROP_EMULATION:
      g_value_set_string(value, self->emulation);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
  }
  GST_OBJECT_UNLOCK(self);
}

static void gst_pose_link_src_finalize(GObject *object) {
  GstPoseLinkSrc *self = GST_POSE_LINK_SRC(object);
  g_free(self->address);
  g_free(self->key_file);
  g_free(self->emulation);
  g_free(self->missing);
  if (self->provider) gst_object_unref(self->provider);
  delete self->state;
  gst_object_unref(self->local);
  G_OBJECT_CLASS(gst_pose_link_src_parent_class)->finalize(object);
}

// The picture's path: the key and the emulation (once video_sink exists and the key is loaded).
static void configure_video(GstPoseLinkSrc *self) {
  if (!self->video_enc) return;
  GST_OBJECT_LOCK(self);
  const std::string emulation = self->emulation ? self->emulation : DEFAULT_EMULATION;
  GST_OBJECT_UNLOCK(self);
  const sg::LinkProfile profile = sg::LinkProfileByName(emulation);
  sg_link_set_srtpenc(self->video_enc, self->key);
  sg_link_set_netsim(self->video_sim, profile);
}

// video_sink: the cell's picture (VP8) back to the station, on the same key: rtpvp8pay ->
// rtpbin session 1 -> srtpenc -> netsim -> multiudpsink, whose one client is set when the first
// authenticated pose packet says where the station is.
static GstPad *gst_pose_link_src_request_new_pad(GstElement *element, GstPadTemplate *templ,
                                                 const gchar *, const GstCaps *) {
  GstPoseLinkSrc *self = GST_POSE_LINK_SRC(element);
  if (self->video_out || self->missing) return NULL;
  GstElement *pay = sg_link_make(GST_BIN(self), &self->missing, "rtpvp8pay", "video_pay");
  GstElement *enc = sg_link_make(GST_BIN(self), &self->missing, "srtpenc", "video_srtpenc");
  GstElement *sim = sg_link_make(GST_BIN(self), &self->missing, "netsim", "video_netsim");
  GstElement *out = sg_link_make(GST_BIN(self), &self->missing, "multiudpsink", "video_out");
  if (self->missing) return NULL;
  g_object_set(pay, "pt", 97, "mtu", 1200u, NULL);
  g_object_set(out, "sync", FALSE, "async", FALSE, NULL);
  if (!gst_element_link_pads(pay, "src", self->rtpbin, "send_rtp_sink_1") ||
      !gst_element_link_pads(self->rtpbin, "send_rtp_src_1", enc, "rtp_sink_0") ||
      !gst_element_link_pads(enc, "rtp_src_0", sim, "sink") || !gst_element_link(sim, out)) {
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("cannot build the picture's path"), (NULL));
    return NULL;
  }
  for (GstElement *e : {out, sim, enc, pay}) gst_element_sync_state_with_parent(e);
  GstPad *target = gst_element_get_static_pad(pay, "sink");
  GstPad *ghost = gst_ghost_pad_new_from_template("video_sink", target, templ);
  gst_object_unref(target);
  gst_pad_set_active(ghost, TRUE);
  gst_element_add_pad(element, ghost);
  std::string station;
  {
    std::lock_guard<std::mutex> lock(self->state->mutex);
    station = self->state->station;
  }
  GST_OBJECT_LOCK(self);
  self->video_out = out;
  self->video_enc = enc;
  self->video_sim = sim;
  const gint video_port = self->video_port;
  const GstState state = GST_STATE(self);
  GST_OBJECT_UNLOCK(self);
  // Requested before READY (gst-launch), the key and the emulation come at READY (configure).
  if (state >= GST_STATE_READY && !SG_TRY_ELEMENT(self, configure_video(self))) return NULL;
  if (!station.empty()) g_signal_emit_by_name(out, "add", station.c_str(), video_port);
  return ghost;
}

static void gst_pose_link_src_class_init(GstPoseLinkSrcClass *klass) {
  GObjectClass *gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass *element_class = GST_ELEMENT_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(gst_pose_link_src_debug, "poselinksrc", 0,
                          "sensorguide remote link, gateway side");
  gobject_class->set_property = gst_pose_link_src_set_property;
  gobject_class->get_property = gst_pose_link_src_get_property;
  gobject_class->finalize = gst_pose_link_src_finalize;
  element_class->change_state = gst_pose_link_src_change_state;
  element_class->set_clock = gst_pose_link_src_set_clock;
  const GParamFlags rw = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS);
  g_object_class_install_property(
      gobject_class, PROP_ADDRESS,
      g_param_spec_string("address", "Address",
                          "Local address to receive on (and serve the clock on)", DEFAULT_ADDRESS,
                          rw));
  g_object_class_install_property(
      gobject_class, PROP_PORT,
      g_param_spec_int("port", "Port", "UDP port for RTP; RTCP on the next one (port)", 1, 65534,
                       DEFAULT_PORT, rw));
  g_object_class_install_property(
      gobject_class, PROP_KEY_FILE,
      g_param_spec_string(
          "key-file", "Key file",
          "SRTP master key, 60 hexadecimal digits, mode 0600 (lib/link/key_file.h): "
          "the same file as the operator station's (path)",
          NULL, rw));
  g_object_class_install_property(
      gobject_class, PROP_CLOCK_PORT,
      g_param_spec_int("clock-port", "Clock port",
                       "UDP port to serve the pipeline clock on (GstNetTimeProvider), for the "
                       "operator station's poselinksink; 0 = none (port)",
                       0, 65535, DEFAULT_CLOCK_PORT, rw));
  g_object_class_install_property(
      gobject_class, PROP_LATENCY,
      g_param_spec_uint("latency", "Latency",
                        "Jitter buffer: how long to wait for a missing packet before going on "
                        "without it; 0 = never wait (ms)",
                        0, 10000, DEFAULT_LATENCY_MS, rw));
  g_object_class_install_property(
      gobject_class, PROP_LINK_TIMEOUT,
      g_param_spec_uint("link-timeout", "Link timeout",
                        "A packet after a silence longer than this is an outage: rsisink stops "
                        "following until a fresh engage (rtpposedepay); 0 = never; keep it at "
                        "rsisink's stale-timeout (ms)",
                        0, 600000, 200, rw));
  g_object_class_install_property(
      gobject_class, PROP_VIDEO_PORT,
      g_param_spec_int("video-port", "Video port",
                       "UDP port at the station that the cell's picture (video_sink) is sent to, "
                       "at the address the authenticated pose stream comes from (port)",
                       1, 65535, DEFAULT_VIDEO_PORT, rw));
  g_object_class_install_property(
      gobject_class, PROP_EMULATION,
      g_param_spec_string("emulation", "Network emulation",
                          "netsim in the picture's path, for tests and demos: off, lan, metro, wan "
                          "(as poselinksink's, lib/link/link_profile.h)",
                          DEFAULT_EMULATION, rw));
  g_object_class_install_property(
      gobject_class, PROP_STATS,
      g_param_spec_boxed("stats", "Statistics",
                         "Counters since start (counts): packets, rejected, poses, lost, "
                         "out-of-order, outages, senders, as in the poselinksrc-stats message",
                         GST_TYPE_STRUCTURE,
                         static_cast<GParamFlags>(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS)));
  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_element_class_add_static_pad_template(element_class, &video_template);
  element_class->request_new_pad = gst_pose_link_src_request_new_pad;
  gst_element_class_set_static_metadata(
      element_class, "sensorguide remote link source", "Source/Network",
      "Receives the operator station's pose stream: SRTP-checked RTP with RTCP; serves the clock "
      "the two hosts share",
      "sensorguide");
}

static void gst_pose_link_src_init(GstPoseLinkSrc *self) {
  self->missing = NULL;
  self->local = gst_system_clock_obtain();
  self->provider = NULL;
  self->state = new LinkState;
  self->address = g_strdup(DEFAULT_ADDRESS);
  self->key_file = NULL;
  self->port = DEFAULT_PORT;
  self->clock_port = DEFAULT_CLOCK_PORT;
  self->latency_ms = DEFAULT_LATENCY_MS;
  self->video_port = DEFAULT_VIDEO_PORT;
  self->emulation = g_strdup(DEFAULT_EMULATION);
  self->video_out = self->video_enc = self->video_sim = NULL;
  self->key = sg::SrtpKey{};

  self->rtp_in = sg_link_make(GST_BIN(self), &self->missing, "udpsrc", "rtp");
  self->rtcp_in = sg_link_make(GST_BIN(self), &self->missing, "udpsrc", "rtcp");
  self->dec = sg_link_make(GST_BIN(self), &self->missing, "srtpdec", "srtpdec");
  self->rtpbin = sg_link_make(GST_BIN(self), &self->missing, "rtpbin", "rtpbin");
  self->depay = sg_link_make(GST_BIN(self), &self->missing, "rtpposedepay", "depay");
  GstPad *ghost = gst_ghost_pad_new_no_target_from_template(
      "src", gst_element_class_get_pad_template(GST_ELEMENT_GET_CLASS(self), "src"));
  gst_element_add_pad(GST_ELEMENT(self), ghost);
  if (self->missing) return;
  GstPad *depay_src = gst_element_get_static_pad(self->depay, "src");
  gst_ghost_pad_set_target(GST_GHOST_PAD(ghost), depay_src);
  gst_pad_add_probe(depay_src, GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM, on_eos, self, NULL);
  gst_object_unref(depay_src);
  self->state->keyring.Attach(self->dec);
  g_signal_connect(self->rtpbin, "pad-added", G_CALLBACK(on_pad_added), self);
  for (const char *name : {"rtp_sink", "rtcp_sink"}) {
    GstPad *p = gst_element_get_static_pad(self->dec, name);
    gst_pad_add_probe(p, GST_PAD_PROBE_TYPE_BUFFER, on_packet_in, self, NULL);
    gst_object_unref(p);
  }
  for (const char *name : {"rtp_src", "rtcp_src"}) {
    GstPad *p = gst_element_get_static_pad(self->dec, name);
    gst_pad_add_probe(p, GST_PAD_PROBE_TYPE_BUFFER, on_packet_out, self, NULL);
    gst_object_unref(p);
  }
  if (!gst_element_link_pads(self->rtp_in, "src", self->dec, "rtp_sink") ||
      !gst_element_link_pads(self->rtcp_in, "src", self->dec, "rtcp_sink") ||
      !gst_element_link_pads(self->dec, "rtp_src", self->rtpbin, "recv_rtp_sink_0") ||
      !gst_element_link_pads(self->dec, "rtcp_src", self->rtpbin, "recv_rtcp_sink_0"))
    self->missing = g_strdup("(a link inside poselinksrc failed)");
}
