#pragma once

#include <gst/base/gstpushsrc.h>

G_BEGIN_DECLS

#define GST_TYPE_CELL_VIEW_SRC (gst_cell_view_src_get_type())
G_DECLARE_FINAL_TYPE(GstCellViewSrc, gst_cell_view_src, GST, CELL_VIEW_SRC, GstPushSrc)

GST_ELEMENT_REGISTER_DECLARE(cellviewsrc);

G_END_DECLS
