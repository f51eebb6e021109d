#pragma once

#include <gst/base/gstbasetransform.h>

G_BEGIN_DECLS

#define GST_TYPE_TIME_CODE_LATENCY (gst_time_code_latency_get_type())
G_DECLARE_FINAL_TYPE(GstTimeCodeLatency, gst_time_code_latency, GST, TIME_CODE_LATENCY,
                     GstBaseTransform)

GST_ELEMENT_REGISTER_DECLARE(timecodelatency);

G_END_DECLS
