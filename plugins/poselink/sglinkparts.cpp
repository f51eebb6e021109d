#include "sglinkparts.h"

GST_DEBUG_CATEGORY_STATIC(sg_srtp_keyring_debug);
#define GST_CAT_DEFAULT sg_srtp_keyring_debug

SgSrtpKeyring::SgSrtpKeyring() : clock_(gst_system_clock_obtain()) {
  GST_DEBUG_CATEGORY_INIT(sg_srtp_keyring_debug, "sglinkparts", 0,
                          "sensorguide remote link: SRTP keys per SSRC");
}

SgSrtpKeyring::~SgSrtpKeyring() {
  if (key_caps_) gst_caps_unref(key_caps_);
  gst_object_unref(clock_);
}

void SgSrtpKeyring::SetKey(const sg::SrtpKey &key) {
  GstBuffer *kb = gst_buffer_new_memdup(key.data(), key.size());
  GstCaps *caps = gst_caps_new_simple(
      "application/x-srtp", "srtp-key", GST_TYPE_BUFFER, kb, "srtp-cipher", G_TYPE_STRING,
      "aes-128-icm", "srtp-auth", G_TYPE_STRING, "hmac-sha1-80", "srtcp-cipher", G_TYPE_STRING,
      "aes-128-icm", "srtcp-auth", G_TYPE_STRING, "hmac-sha1-80", NULL);
  gst_buffer_unref(kb);
  std::lock_guard<std::mutex> lock(mutex_);
  if (key_caps_) gst_caps_unref(key_caps_);
  key_caps_ = caps;
}

void SgSrtpKeyring::Reset() {
  std::lock_guard<std::mutex> lock(mutex_);
  pending_.clear();
  authenticated_.clear();
  last_expiry_ = GST_CLOCK_TIME_NONE;
}

size_t SgSrtpKeyring::senders() {
  std::lock_guard<std::mutex> lock(mutex_);
  return authenticated_.size();
}

void SgSrtpKeyring::Attach(GstElement *srtpdec) {
  dec_ = srtpdec;
  g_signal_connect(srtpdec, "request-key", G_CALLBACK(OnRequestKey), this);
  for (const char *name : {"rtp_sink", "rtcp_sink"}) {
    GstPad *p = gst_element_get_static_pad(srtpdec, name);
    gst_pad_add_probe(p, GST_PAD_PROBE_TYPE_BUFFER, OnIn, this, NULL);
    gst_object_unref(p);
  }
  for (const char *name : {"rtp_src", "rtcp_src"}) {
    GstPad *p = gst_element_get_static_pad(srtpdec, name);
    gst_pad_add_probe(p, GST_PAD_PROBE_TYPE_BUFFER, OnOut, this, NULL);
    gst_object_unref(p);
  }
}

// Called by srtpdec under its own lock: never call into it from here.
GstCaps *SgSrtpKeyring::OnRequestKey(GstElement *, guint ssrc, gpointer data) {
  auto *self = static_cast<SgSrtpKeyring *>(data);
  std::lock_guard<std::mutex> lock(self->mutex_);
  if (!self->key_caps_) return NULL;
  if (!self->authenticated_.count(ssrc)) {
    if (self->pending_.size() >= kMaxPending && !self->pending_.count(ssrc)) return NULL;
    self->pending_.emplace(ssrc, gst_clock_get_time(self->clock_));
  }
  return gst_caps_ref(self->key_caps_);
}

// Every packet into srtpdec (before its lock): once a second, take the key back from SSRCs that
// authenticated nothing.
GstPadProbeReturn SgSrtpKeyring::OnIn(GstPad *, GstPadProbeInfo *, gpointer data) {
  auto *self = static_cast<SgSrtpKeyring *>(data);
  const GstClockTime now = gst_clock_get_time(self->clock_);
  std::vector<guint32> expired;
  {
    std::lock_guard<std::mutex> lock(self->mutex_);
    if (GST_CLOCK_TIME_IS_VALID(self->last_expiry_) && now < self->last_expiry_ + GST_SECOND)
      return GST_PAD_PROBE_OK;
    self->last_expiry_ = now;
    for (auto it = self->pending_.begin(); it != self->pending_.end();) {
      if (now >= it->second + kPendingTimeout) {
        expired.push_back(it->first);
        it = self->pending_.erase(it);
      } else {
        ++it;
      }
    }
  }
  for (guint32 ssrc : expired) g_signal_emit_by_name(self->dec_, "remove-key", ssrc);
  return GST_PAD_PROBE_OK;
}

// Every packet srtpdec let through: its SSRC authenticated.
GstPadProbeReturn SgSrtpKeyring::OnOut(GstPad *pad, GstPadProbeInfo *info, gpointer data) {
  auto *self = static_cast<SgSrtpKeyring *>(data);
  const guint32 ssrc =
      sg_packet_ssrc(GST_PAD_PROBE_INFO_BUFFER(info), g_str_has_prefix(GST_PAD_NAME(pad), "rtcp"));
  std::lock_guard<std::mutex> lock(self->mutex_);
  if (self->authenticated_.insert(ssrc).second)
    GST_INFO_OBJECT(self->dec_, "sender SSRC %u authenticated", ssrc);
  self->pending_.erase(ssrc);
  return GST_PAD_PROBE_OK;
}

guint32 sg_packet_ssrc(GstBuffer *buf, gboolean rtcp) {
  guint8 b[12];
  const gsize n = gst_buffer_extract(buf, 0, b, sizeof b);
  const gsize at = rtcp ? 4 : 8;  // RTP: after seq and timestamp; RTCP: after the first word
  if (n < at + 4) return 0;
  return static_cast<guint32>(b[at]) << 24 | b[at + 1] << 16 | b[at + 2] << 8 | b[at + 3];
}

GstElement *sg_link_make(GstBin *bin, gchar **missing, const char *factory, const char *name) {
  GstElement *e = gst_element_factory_make(factory, name);
  if (!e) {
    if (!*missing) *missing = g_strdup(factory);
    return NULL;
  }
  gst_bin_add(bin, e);
  return e;
}

gboolean sg_link_check_made(GstElement *bin, const gchar *missing) {
  if (!missing) return TRUE;
  GST_ELEMENT_ERROR(bin, CORE, MISSING_PLUGIN, ("element '%s' is missing", missing),
                    ("install gstreamer1.0-plugins-bad (srtp, netsim) and "
                     "gstreamer1.0-plugins-good (rtpmanager, rtp, udp, vpx)"));
  return FALSE;
}

void sg_link_set_srtpenc(GstElement *srtpenc, const sg::SrtpKey &key) {
  GstBuffer *kb = gst_buffer_new_memdup(key.data(), key.size());
  g_object_set(srtpenc, "rtp-cipher", 1 /* aes-128-icm */, "rtp-auth", 2 /* hmac-sha1-80 */,
               "rtcp-cipher", 1, "rtcp-auth", 2, "key", kb, NULL);
  gst_buffer_unref(kb);
}

void sg_link_set_netsim(GstElement *netsim, const sg::LinkProfile &profile) {
  g_object_set(netsim, "delay-probability", profile.max_delay_ms > 0 ? 1.0f : 0.0f, "min-delay",
               profile.min_delay_ms, "max-delay", profile.max_delay_ms, "drop-probability",
               static_cast<gfloat>(profile.drop), "duplicate-probability",
               static_cast<gfloat>(profile.duplicate), NULL);
}

void sg_link_follow(GstElement *owner, GstPad *pad, GstElement *depay) {
  GstPad *sink = gst_element_get_static_pad(depay, "sink");
  if (GstPad *old = gst_pad_get_peer(sink)) {
    gst_pad_unlink(old, sink);
    gst_object_unref(old);
  }
  if (gst_pad_link(pad, sink) != GST_PAD_LINK_OK)
    GST_ELEMENT_WARNING(owner, CORE, NEGOTIATION, ("cannot link the new sender's stream"),
                        ("pad %s", GST_PAD_NAME(pad)));
  else
    GST_INFO_OBJECT(owner, "following %s", GST_PAD_NAME(pad));
  gst_object_unref(sink);
}
