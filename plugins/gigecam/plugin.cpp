// gstgigecam: a GigE Vision camera (Aravis) whose frames carry their exposure instant.
#ifdef HAVE_CONFIG_H
#include "config.h"
#endif

#include <gst/gst.h>

#include "gstgigecamsrc.h"

static gboolean plugin_init(GstPlugin *plugin) { return GST_ELEMENT_REGISTER(gigecamsrc, plugin); }

GST_PLUGIN_DEFINE(GST_VERSION_MAJOR, GST_VERSION_MINOR, gigecam,
                  "GigE Vision cameras (Aravis) stamped with their exposure instant", plugin_init,
                  VERSION, GST_LICENSE, GST_PACKAGE_NAME, GST_PACKAGE_ORIGIN)
