#ifdef HAVE_CONFIG_H
#include "config.h"
#endif

#include <gst/gst.h>

#include "gstposelinksink.h"
#include "gstposelinksrc.h"
#include "gstrtpposedepay.h"
#include "gstrtpposepay.h"
#include "gsttimecodelatency.h"

static gboolean plugin_init(GstPlugin *plugin) {
  gboolean ok = FALSE;
  ok |= GST_ELEMENT_REGISTER(rtpposepay, plugin);
  ok |= GST_ELEMENT_REGISTER(rtpposedepay, plugin);
  ok |= GST_ELEMENT_REGISTER(poselinksink, plugin);
  ok |= GST_ELEMENT_REGISTER(poselinksrc, plugin);
  ok |= GST_ELEMENT_REGISTER(timecodelatency, plugin);
  return ok;
}

GST_PLUGIN_DEFINE(GST_VERSION_MAJOR, GST_VERSION_MINOR, poselink,
                  "sensorguide remote link: the pose stream between the operator station and the "
                  "cell gateway over SRTP, on one shared clock",
                  plugin_init, VERSION, GST_LICENSE, GST_PACKAGE_NAME, GST_PACKAGE_ORIGIN)
