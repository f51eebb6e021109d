#include "sglinkevent.h"

GstEvent *sg_link_restored_event_new(double silence_ms) {
  // Sticky: a leaky queue that drops items also drops plain custom events (a full queue of two
  // before posefilter did, once in ten runs over wan: the robot re-anchored by itself after the
  // link came back); sticky ones it keeps on its source pad and sends before the next buffer.
  return gst_event_new_custom(GST_EVENT_CUSTOM_DOWNSTREAM_STICKY,
                              gst_structure_new(SG_LINK_RESTORED_EVENT_NAME, "silence-ms",
                                                G_TYPE_DOUBLE, silence_ms, NULL));
}

gboolean sg_link_restored_event_parse(GstEvent *event, double *silence_ms) {
  if (GST_EVENT_TYPE(event) != GST_EVENT_CUSTOM_DOWNSTREAM_STICKY) return FALSE;
  const GstStructure *s = gst_event_get_structure(event);
  if (!s || !gst_structure_has_name(s, SG_LINK_RESTORED_EVENT_NAME)) return FALSE;
  double v = 0;
  if (!gst_structure_get_double(s, "silence-ms", &v)) return FALSE;
  if (silence_ms) *silence_ms = v;
  return TRUE;
}
