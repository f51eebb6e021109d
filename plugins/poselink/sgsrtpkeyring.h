// The key side of an srtpdec in the remote link (poselinksrc's pose stream, poselinksink's
// picture from the cell): srtpdec asks for the key of each SSRC it has not seen (request-key);
// the keyring gives the link's key to at most kMaxPending SSRCs that have not authenticated a
// packet yet, and takes it back from one that authenticated nothing within a second, so that a
// flood of packets with made-up SSRCs cannot grow srtpdec's stream table.
#pragma once

#include <gst/gst.h>

#include <map>
#include <mutex>
#include <set>
#include <vector>

#include "link/key_file.h"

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

// A new buffer holding KEY, for srtpenc's `key`.
GstBuffer *sg_srtp_key_buffer(const sg::SrtpKey &key);
