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

#include <map>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "link/key_file.h"
#include "sgerror.h"

GST_DEBUG_CATEGORY_STATIC(gst_pose_link_src_debug);
#define GST_CAT_DEFAULT gst_pose_link_src_debug

#define DEFAULT_ADDRESS "0.0.0.0"
#define DEFAULT_PORT 5004
#define DEFAULT_CLOCK_PORT 5006
#define DEFAULT_LATENCY_MS 0
// SSRCs given the key that have not authenticated a packet yet, at most; and how long one keeps it.
constexpr size_t kMaxPendingSsrcs = 8;
constexpr GstClockTime kPendingTimeout = GST_SECOND;

namespace {
struct LinkState {
  std::mutex mutex;
  GstCaps *key_caps = nullptr;              // what request-key answers
  std::map<guint32, GstClockTime> pending;  // SSRC -> when it was given the key
  std::set<guint32> authenticated;
  // Per srtpdec input (RTP, RTCP; one streaming thread each). srtpdec drops silently, so a
  // packet's fate is known when the next one on its pad arrives: did anything come out since?
  struct Count {
    guint64 in = 0, out = 0, rejected = 0, out_at_last_in = 0;
    void In() {
      Settle();
      ++in;
    }
    // The last packet's fate, once nothing is in flight (at the next packet, or at EOS).
    void Settle() {
      if (in > 0 && out == out_at_last_in) ++rejected;
      out_at_last_in = out;
    }
  } rtp, rtcp;
  GstClockTime last_post = GST_CLOCK_TIME_NONE;
};
}  // namespace

struct _GstPoseLinkSrc {
  GstBin parent;
  GstElement *rtp_in, *rtcp_in, *dec, *rtpbin, *depay;
  gchar *missing;
  GstClock *local;
  GstNetTimeProvider *provider;
  LinkState *state;
  // properties, under the object lock
  gchar *address, *key_file;
  gint port, clock_port;
  guint latency_ms;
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
  PROP_STATS
};

static GstStaticPadTemplate src_template =
    GST_STATIC_PAD_TEMPLATE("src", GST_PAD_SRC, GST_PAD_ALWAYS,
                            GST_STATIC_CAPS("application/x-marker-pose; application/x-pose-state; "
                                            "application/x-aruco-stereo"));

static GstElement *make(GstPoseLinkSrc *self, const char *factory, const char *name) {
  GstElement *e = gst_element_factory_make(factory, name);
  if (!e) {
    if (!self->missing) self->missing = g_strdup(factory);
    return NULL;
  }
  gst_bin_add(GST_BIN(self), e);
  return e;
}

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
      outages, "senders", G_TYPE_UINT64, static_cast<guint64>(st->authenticated.size()), NULL);
}

// Every packet into srtpdec (both pads, their streaming threads, before srtpdec's lock): count
// it; once a second take the key back from SSRCs that authenticated nothing, and post the stats.
static GstPadProbeReturn on_packet_in(GstPad *pad, GstPadProbeInfo *, gpointer data) {
  GstPoseLinkSrc *self = GST_POSE_LINK_SRC(data);
  LinkState *st = self->state;
  const GstClockTime now = gst_clock_get_time(self->local);
  std::vector<guint32> expired;
  bool post = false;
  {
    std::lock_guard<std::mutex> lock(st->mutex);
    (g_str_has_prefix(GST_PAD_NAME(pad), "rtcp") ? st->rtcp : st->rtp).In();
    if (!GST_CLOCK_TIME_IS_VALID(st->last_post) || now >= st->last_post + GST_SECOND) {
      st->last_post = now;
      post = true;
      for (auto it = st->pending.begin(); it != st->pending.end();) {
        if (now >= it->second + kPendingTimeout) {
          expired.push_back(it->first);
          it = st->pending.erase(it);
        } else {
          ++it;
        }
      }
    }
  }
  for (guint32 ssrc : expired) g_signal_emit_by_name(self->dec, "remove-key", ssrc);
  if (post)
    gst_element_post_message(GST_ELEMENT(self),
                             gst_message_new_element(GST_OBJECT(self), make_stats(self)));
  return GST_PAD_PROBE_OK;
}

static guint32 ssrc_of(GstBuffer *buf, gboolean rtcp) {
  guint8 b[12];
  const gsize n = gst_buffer_extract(buf, 0, b, sizeof b);
  const gsize at = rtcp ? 4 : 8;  // RTP: after seq and timestamp; RTCP: after the first word
  if (n < at + 4) return 0;
  return static_cast<guint32>(b[at]) << 24 | b[at + 1] << 16 | b[at + 2] << 8 | b[at + 3];
}

// Every packet srtpdec let through: authenticated.
static GstPadProbeReturn on_packet_out(GstPad *pad, GstPadProbeInfo *info, gpointer data) {
  GstPoseLinkSrc *self = GST_POSE_LINK_SRC(data);
  LinkState *st = self->state;
  const gboolean rtcp = g_str_has_prefix(GST_PAD_NAME(pad), "rtcp");
  const guint32 ssrc = ssrc_of(GST_PAD_PROBE_INFO_BUFFER(info), rtcp);
  std::lock_guard<std::mutex> lock(st->mutex);
  ++(rtcp ? st->rtcp : st->rtp).out;
  if (st->authenticated.insert(ssrc).second)
    GST_INFO_OBJECT(self, "sender SSRC %u authenticated", ssrc);
  st->pending.erase(ssrc);
  return GST_PAD_PROBE_OK;
}

// srtpdec asks for the key of an SSRC it has not seen (under its own lock: do not call it).
static GstCaps *on_request_key(GstElement *, guint ssrc, gpointer data) {
  GstPoseLinkSrc *self = GST_POSE_LINK_SRC(data);
  LinkState *st = self->state;
  std::lock_guard<std::mutex> lock(st->mutex);
  if (!st->key_caps) return NULL;
  if (!st->authenticated.count(ssrc)) {
    if (st->pending.size() >= kMaxPendingSsrcs && !st->pending.count(ssrc)) return NULL;
    st->pending.emplace(ssrc, gst_clock_get_time(self->local));
  }
  return gst_caps_ref(st->key_caps);
}

// EOS out of the depayloader: nothing is in flight any more, the counts are final; post them.
static GstPadProbeReturn on_eos(GstPad *, GstPadProbeInfo *info, gpointer data) {
  GstPoseLinkSrc *self = GST_POSE_LINK_SRC(data);
  if (GST_EVENT_TYPE(GST_PAD_PROBE_INFO_EVENT(info)) != GST_EVENT_EOS) return GST_PAD_PROBE_OK;
  {
    LinkState *st = self->state;
    std::lock_guard<std::mutex> lock(st->mutex);
    for (LinkState::Count *c : {&st->rtp, &st->rtcp})
      if (c->in > 0 && c->out == c->out_at_last_in && c->in > c->out + c->rejected) c->Settle();
  }
  gst_element_post_message(GST_ELEMENT(self),
                           gst_message_new_element(GST_OBJECT(self), make_stats(self)));
  return GST_PAD_PROBE_OK;
}

// rtpbin's pad for a new sender: the depayloader follows it (an operator station that restarted
// comes back with a new SSRC).
static void on_pad_added(GstElement *, GstPad *pad, gpointer data) {
  GstPoseLinkSrc *self = GST_POSE_LINK_SRC(data);
  if (!g_str_has_prefix(GST_PAD_NAME(pad), "recv_rtp_src_")) return;
  GstPad *sink = gst_element_get_static_pad(self->depay, "sink");
  if (GstPad *old = gst_pad_get_peer(sink)) {
    gst_pad_unlink(old, sink);
    gst_object_unref(old);
  }
  if (gst_pad_link(pad, sink) != GST_PAD_LINK_OK)
    GST_ELEMENT_WARNING(self, CORE, NEGOTIATION, ("cannot link the new sender's stream"),
                        ("pad %s", GST_PAD_NAME(pad)));
  else
    GST_INFO_OBJECT(self, "following %s", GST_PAD_NAME(pad));
  gst_object_unref(sink);
}

static void configure(GstPoseLinkSrc *self) {
  GST_OBJECT_LOCK(self);
  const std::string address = self->address ? self->address : DEFAULT_ADDRESS;
  const std::string key_file = self->key_file ? self->key_file : "";
  const gint port = self->port;
  const guint latency = self->latency_ms;
  GST_OBJECT_UNLOCK(self);
  const sg::SrtpKey key = sg::LoadKeyFile(key_file);
  GstBuffer *kb = gst_buffer_new_memdup(key.data(), key.size());
  GstCaps *key_caps = gst_caps_new_simple(
      "application/x-srtp", "srtp-key", GST_TYPE_BUFFER, kb, "srtp-cipher", G_TYPE_STRING,
      "aes-128-icm", "srtp-auth", G_TYPE_STRING, "hmac-sha1-80", "srtcp-cipher", G_TYPE_STRING,
      "aes-128-icm", "srtcp-auth", G_TYPE_STRING, "hmac-sha1-80", NULL);
  gst_buffer_unref(kb);
  {
    LinkState *st = self->state;
    std::lock_guard<std::mutex> lock(st->mutex);
    if (st->key_caps) gst_caps_unref(st->key_caps);
    st->key_caps = key_caps;
  }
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
    if (self->missing) {
      GST_ELEMENT_ERROR(self, CORE, MISSING_PLUGIN, ("element '%s' is missing", self->missing),
                        ("install gstreamer1.0-plugins-bad (srtp) and "
                         "gstreamer1.0-plugins-good (rtpmanager, udp)"));
      return GST_STATE_CHANGE_FAILURE;
    }
    if (!SG_TRY_ELEMENT(self, configure(self))) return GST_STATE_CHANGE_FAILURE;
  }
  if (t == GST_STATE_CHANGE_READY_TO_PAUSED) {
    LinkState *st = self->state;
    std::lock_guard<std::mutex> lock(st->mutex);
    st->pending.clear();
    st->authenticated.clear();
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
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
  }
  GST_OBJECT_UNLOCK(self);
}

static void gst_pose_link_src_finalize(GObject *object) {
  GstPoseLinkSrc *self = GST_POSE_LINK_SRC(object);
  g_free(self->address);
  g_free(self->key_file);
  g_free(self->missing);
  if (self->provider) gst_object_unref(self->provider);
  if (self->state->key_caps) gst_caps_unref(self->state->key_caps);
  delete self->state;
  gst_object_unref(self->local);
  G_OBJECT_CLASS(gst_pose_link_src_parent_class)->finalize(object);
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
      gobject_class, PROP_STATS,
      g_param_spec_boxed("stats", "Statistics",
                         "Counters since start (counts): packets, rejected, poses, lost, "
                         "out-of-order, outages, senders, as in the poselinksrc-stats message",
                         GST_TYPE_STRUCTURE,
                         static_cast<GParamFlags>(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS)));
  gst_element_class_add_static_pad_template(element_class, &src_template);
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

  self->rtp_in = make(self, "udpsrc", "rtp");
  self->rtcp_in = make(self, "udpsrc", "rtcp");
  self->dec = make(self, "srtpdec", "srtpdec");
  self->rtpbin = make(self, "rtpbin", "rtpbin");
  self->depay = make(self, "rtpposedepay", "depay");
  GstPad *ghost = gst_ghost_pad_new_no_target_from_template(
      "src", gst_element_class_get_pad_template(GST_ELEMENT_GET_CLASS(self), "src"));
  gst_element_add_pad(GST_ELEMENT(self), ghost);
  if (self->missing) return;
  GstPad *depay_src = gst_element_get_static_pad(self->depay, "src");
  gst_ghost_pad_set_target(GST_GHOST_PAD(ghost), depay_src);
  gst_pad_add_probe(depay_src, GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM, on_eos, self, NULL);
  gst_object_unref(depay_src);
  g_signal_connect(self->dec, "request-key", G_CALLBACK(on_request_key), self);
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
