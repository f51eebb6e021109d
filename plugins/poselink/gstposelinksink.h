#pragma once

#include <gst/gst.h>

G_BEGIN_DECLS

#define GST_TYPE_POSE_LINK_SINK (gst_pose_link_sink_get_type())
G_DECLARE_FINAL_TYPE(GstPoseLinkSink, gst_pose_link_sink, GST, POSE_LINK_SINK, GstBin)

GST_ELEMENT_REGISTER_DECLARE(poselinksink);

G_END_DECLS
