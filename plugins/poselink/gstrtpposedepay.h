#pragma once

#include <gst/rtp/gstrtpbasedepayload.h>

G_BEGIN_DECLS

#define GST_TYPE_RTP_POSE_DEPAY (gst_rtp_pose_depay_get_type())
G_DECLARE_FINAL_TYPE(GstRtpPoseDepay, gst_rtp_pose_depay, GST, RTP_POSE_DEPAY, GstRTPBaseDepayload)

GST_ELEMENT_REGISTER_DECLARE(rtpposedepay);

G_END_DECLS
