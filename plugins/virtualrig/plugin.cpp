// gstvirtualrig: the synthetic stereo scene source (virtualrigsrc) and the cell view (cellviewsrc).
#ifdef HAVE_CONFIG_H
#include "config.h"
#endif

#include <gst/gst.h>

#include "gstcellviewsrc.h"
#include "gstvirtualrigsrc.h"

static gboolean plugin_init(GstPlugin *plugin) {
  gboolean ok = FALSE;
  ok |= GST_ELEMENT_REGISTER(virtualrigsrc, plugin);
  ok |= GST_ELEMENT_REGISTER(cellviewsrc, plugin);
  return ok;
}

GST_PLUGIN_DEFINE(GST_VERSION_MAJOR, GST_VERSION_MINOR, virtualrig,
                  "Virtual calibrated stereo rig: rendered marker bodies with ground truth",
                  plugin_init, VERSION, GST_LICENSE, GST_PACKAGE_NAME, GST_PACKAGE_ORIGIN)
