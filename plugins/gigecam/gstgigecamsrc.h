#pragma once

#include <gst/base/gstpushsrc.h>

G_BEGIN_DECLS

#define GST_TYPE_GIGE_CAM_SRC (gst_gige_cam_src_get_type())
G_DECLARE_FINAL_TYPE(GstGigeCamSrc, gst_gige_cam_src, GST, GIGE_CAM_SRC, GstPushSrc)

GST_ELEMENT_REGISTER_DECLARE(gigecamsrc);

G_END_DECLS
