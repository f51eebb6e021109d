// The "link-restored" event (DESIGN.md, two hosts): rtpposedepay sends it downstream, in the
// stream, before the first pose after the link was silent for longer than its link-timeout; the
// elements between pass it on (serialized custom events are forwarded by default), rsisink stops
// following on it, so that the robot follows again only after a fresh engage. A
// GST_EVENT_CUSTOM_DOWNSTREAM_STICKY (leaky queues keep sticky events) whose structure is
//   sensorguide/link-restored, silence-ms=(double)MS
#pragma once

#include <gst/gst.h>

#define SG_LINK_RESTORED_EVENT_NAME "sensorguide/link-restored"

GstEvent *sg_link_restored_event_new(double silence_ms);
// TRUE if EVENT is a link-restored event; SILENCE_MS (may be NULL) receives how long it was.
gboolean sg_link_restored_event_parse(GstEvent *event, double *silence_ms);
