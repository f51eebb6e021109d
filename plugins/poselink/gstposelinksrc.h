#pragma once

#include <gst/gst.h>

G_BEGIN_DECLS

#define GST_TYPE_POSE_LINK_SRC (gst_pose_link_src_get_type())
G_DECLARE_FINAL_TYPE(GstPoseLinkSrc, gst_pose_link_src, GST, POSE_LINK_SRC, GstBin)

GST_ELEMENT_REGISTER_DECLARE(poselinksrc);

G_END_DECLS
