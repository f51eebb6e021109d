// The parts both ends of the remote link (poselinksink, poselinksrc) are built of.
//
// SgSrtpKeyring: the key side of an srtpdec in the remote link (poselinksrc's pose stream,
// poselinksink's picture from the cell): srtpdec asks for the key of each SSRC it has not seen
// (request-key); the keyring gives the link's key to at most kMaxPending SSRCs that have not
// authenticated a packet yet, and takes it back from one that authenticated nothing within a
// second, so that a flood of packets with made-up SSRCs cannot grow srtpdec's stream table.
#pragma once

#include <gst/gst.h>

#include <map>
#include <mutex>
#include <set>
#include <vector>

#include "link/key_file.h"
#include "link/link_profile.h"

class SgSrtpKeyring {
 public:
  static constexpr size_t kMaxPending = 8;
  static constexpr GstClockTime kPendingTimeout = GST_SECOND;

  SgSrtpKeyring();
  ~SgSrtpKeyring();
  SgSrtpKeyring(const SgSrtpKeyring &) = delete;
  SgSrtpKeyring &operator=(const SgSrtpKeyring &) = delete;

  // The key (AES-128 counter mode, HMAC-SHA1-80 for SRTP and SRTCP); until set, no SSRC gets one.
  void SetKey(const sg::SrtpKey &key);
  void Reset();  // forgets the SSRCs (a new run)

  // Connects to SRTPDEC: its request-key signal, and probes on its pads that see which SSRCs
  // authenticate and, once a second, take the key back from those that did not. The keyring
  // must outlive SRTPDEC's streaming.
  void Attach(GstElement *srtpdec);

  size_t senders();  // SSRCs that authenticated a packet

 private:
  static GstCaps *OnRequestKey(GstElement *, guint ssrc, gpointer self);
  static GstPadProbeReturn OnIn(GstPad *, GstPadProbeInfo *, gpointer self);
  static GstPadProbeReturn OnOut(GstPad *, GstPadProbeInfo *, gpointer self);

  std::mutex mutex_;
  GstClock *clock_;
  GstElement *dec_ = nullptr;
  GstCaps *key_caps_ = nullptr;
  std::map<guint32, GstClockTime> pending_;  // SSRC -> when it was given the key
  std::set<guint32> authenticated_;
  GstClockTime last_expiry_ = GST_CLOCK_TIME_NONE;
};

// The SSRC of an RTP (RTCP: RTCP) packet, 0 if too short.
guint32 sg_packet_ssrc(GstBuffer *buf, gboolean rtcp);

// Makes FACTORY's element NAME and adds it to BIN; when it cannot be made, *MISSING (if still
// NULL) takes the factory's name (the bin says so as an error at NULL -> READY) and NULL is
// returned.
GstElement *sg_link_make(GstBin *bin, gchar **missing, const char *factory, const char *name);

// FALSE, after an element error on BIN that names MISSING and the packages to install, when an
// inner element could not be made (sg_link_make); TRUE when MISSING is NULL. For NULL -> READY.
gboolean sg_link_check_made(GstElement *bin, const gchar *missing);

// srtpenc with the link's suite (AES-128 counter mode, HMAC-SHA1-80, RTP and RTCP) and KEY.
void sg_link_set_srtpenc(GstElement *srtpenc, const sg::SrtpKey &key);
// netsim as PROFILE says (no delay, loss or duplicates for off / lan).
void sg_link_set_netsim(GstElement *netsim, const sg::LinkProfile &profile);

// rtpbin's new receive pad PAD (a sender that restarted comes back with a new SSRC): DEPAY
// follows it, unlinked from the old one. A failure is a warning on OWNER.
void sg_link_follow(GstElement *owner, GstPad *pad, GstElement *depay);
