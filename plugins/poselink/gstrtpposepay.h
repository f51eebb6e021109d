#pragma once

#include <gst/rtp/gstrtpbasepayload.h>

G_BEGIN_DECLS

#define GST_TYPE_RTP_POSE_PAY (gst_rtp_pose_pay_get_type())
G_DECLARE_FINAL_TYPE(GstRtpPosePay, gst_rtp_pose_pay, GST, RTP_POSE_PAY, GstRTPBasePayload)

GST_ELEMENT_REGISTER_DECLARE(rtpposepay);

G_END_DECLS
