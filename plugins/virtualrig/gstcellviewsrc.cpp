/**
 * SECTION:element-cellviewsrc
 * @title: cellviewsrc
 *
 * The virtual cell's camera of the robot's tool, for the picture sent back to the welder's
 * station: a live GRAY8 front view (base y to the right, z up) of rsisink's workspace box (its
 * workspace-* properties) with
 * the tool at the robot's correction, filled while the robot follows, and a time code of the
 * instant the frame was drawn on the pipeline clock (the clock the two hosts share), which
 * timecodelatency at the station reads back: glass-to-glass latency.
 *
 * The robot's pose is read at each frame from the `stats` of the rsisink named by `robot` in the
 * same pipeline: its actual pose (actual-x, actual-y, actual-z: the controller's RIst, with
 * rsisink's `actual-input`), drawn as its displacement from where it stood without a correction;
 * without it, the commanded correction (x, y, z; about the robot model's 44 ms ahead of the
 * actual pose). The state says whether it follows. A real cell points a camera at the tool
 * instead (v4l2src, aravissrc) and needs no cellviewsrc.
 *
 * Engine: lib/render/cell_view.h; tests: tests/elements/test_cellviewsrc.cpp.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 cellviewsrc robot=rsi ! video/x-raw,width=640,height=360,framerate=25/1 ! \
 *     videoconvert ! vp8enc deadline=1 ! fakesink  ... rsisink name=rsi ...
 * ]|
 */
#ifdef HAVE_CONFIG_H
#include "config.h"
#endif

#include "gstcellviewsrc.h"

#include <gst/video/video.h>

#include <cstdio>
#include <string>

#include "render/cell_view.h"
#include "sgerror.h"

GST_DEBUG_CATEGORY_STATIC(gst_cell_view_src_debug);
#define GST_CAT_DEFAULT gst_cell_view_src_debug

#define DEFAULT_ROBOT ""

struct _GstCellViewSrc {
  GstPushSrc parent;
  GstVideoInfo info;
  guint64 frame;
  gchar *robot;               // property, under the object lock
  GstElement *rsisink;        // found at the first frame, NULL = none (yet)
  sg::CellViewLayout layout;  // its workspace box
  gboolean have_home;         // the robot's pose without a correction, from its actual pose
  double home[3];
  gboolean warned;  // no rsisink was found (said once, not looked for again)
  GstClockID wait;  // the frame's clock wait, under the object lock (unlock cancels it)
  gboolean flushing;
};

G_DEFINE_TYPE(GstCellViewSrc, gst_cell_view_src, GST_TYPE_PUSH_SRC);
GST_ELEMENT_REGISTER_DEFINE(cellviewsrc, "cellviewsrc", GST_RANK_NONE, GST_TYPE_CELL_VIEW_SRC);

enum { PROP_0, PROP_ROBOT };

static GstStaticPadTemplate src_template = GST_STATIC_PAD_TEMPLATE(
    "src", GST_PAD_SRC, GST_PAD_ALWAYS,
    GST_STATIC_CAPS("video/x-raw, format=(string)GRAY8, width=(int)[144, 4096], "
                    "height=(int)[96, 4096], framerate=(fraction)[1/1, 60/1]"));

// The rsisink named `robot` (any rsisink when empty) in the top-level bin.
static GstElement *find_robot(GstCellViewSrc *self) {
  GstObject *top = GST_OBJECT(gst_object_ref(self));
  while (GstObject *p = gst_object_get_parent(top)) {
    gst_object_unref(top);
    top = p;
  }
  GstElement *found = NULL;
  if (GST_IS_BIN(top)) {
    GST_OBJECT_LOCK(self);
    const std::string name = self->robot ? self->robot : "";
    GST_OBJECT_UNLOCK(self);
    if (!name.empty()) {
      found = gst_bin_get_by_name(GST_BIN(top), name.c_str());
    } else {
      GstIterator *it = gst_bin_iterate_recurse(GST_BIN(top));
      GValue v = G_VALUE_INIT;
      while (!found && gst_iterator_next(it, &v) == GST_ITERATOR_OK) {
        GstElement *e = GST_ELEMENT(g_value_get_object(&v));
        GstElementFactory *f = gst_element_get_factory(e);
        if (f && g_strcmp0(GST_OBJECT_NAME(f), "rsisink") == 0)
          found = GST_ELEMENT(gst_object_ref(e));
        g_value_reset(&v);
      }
      g_value_unset(&v);
      gst_iterator_free(it);
    }
  }
  gst_object_unref(top);
  return found;
}

static GstCaps *gst_cell_view_src_fixate(GstBaseSrc *src, GstCaps *caps) {
  caps = gst_caps_make_writable(caps);
  GstStructure *s = gst_caps_get_structure(caps, 0);
  gst_structure_fixate_field_nearest_int(s, "width", 640);
  gst_structure_fixate_field_nearest_int(s, "height", 360);
  gst_structure_fixate_field_nearest_fraction(s, "framerate", 25, 1);
  return GST_BASE_SRC_CLASS(gst_cell_view_src_parent_class)->fixate(src, caps);
}

static gboolean gst_cell_view_src_set_caps(GstBaseSrc *src, GstCaps *caps) {
  GstCellViewSrc *self = GST_CELL_VIEW_SRC(src);
  if (!gst_video_info_from_caps(&self->info, caps)) return FALSE;
  gst_base_src_set_blocksize(src, static_cast<guint>(self->info.size));
  return TRUE;
}

static gboolean gst_cell_view_src_unlock(GstBaseSrc *src) {
  GstCellViewSrc *self = GST_CELL_VIEW_SRC(src);
  GST_OBJECT_LOCK(self);
  self->flushing = TRUE;
  if (self->wait) gst_clock_id_unschedule(self->wait);
  GST_OBJECT_UNLOCK(self);
  return TRUE;
}

static gboolean gst_cell_view_src_unlock_stop(GstBaseSrc *src) {
  GstCellViewSrc *self = GST_CELL_VIEW_SRC(src);
  GST_OBJECT_LOCK(self);
  self->flushing = FALSE;
  GST_OBJECT_UNLOCK(self);
  return TRUE;
}

static gboolean gst_cell_view_src_start(GstBaseSrc *src) {
  GstCellViewSrc *self = GST_CELL_VIEW_SRC(src);
  self->frame = 0;
  self->have_home = FALSE;
  self->warned = FALSE;
  return TRUE;
}

static gboolean gst_cell_view_src_stop(GstBaseSrc *src) {
  GstCellViewSrc *self = GST_CELL_VIEW_SRC(src);
  gst_clear_object(&self->rsisink);
  return TRUE;
}

static GstFlowReturn gst_cell_view_src_fill(GstPushSrc *psrc, GstBuffer *buffer) {
  GstCellViewSrc *self = GST_CELL_VIEW_SRC(psrc);
  if (self->info.fps_n <= 0) return GST_FLOW_NOT_NEGOTIATED;
  guint64 n = self->frame++;
  const GstClockTime period = gst_util_uint64_scale(GST_SECOND, self->info.fps_d, self->info.fps_n);
  // Wait for the frame's instant here, then read the robot and draw: the picture shows that
  // instant, and the time code says so (basesrc's own sync would come after the drawing). The
  // first frame is the next point of the frame grid after start-up.
  GstClock *clock = gst_element_get_clock(GST_ELEMENT(self));
  const GstClockTime base = gst_element_get_base_time(GST_ELEMENT(self));
  if (clock) {
    if (n == 0) {
      const GstClockTime now = gst_clock_get_time(clock);
      n = (now > base ? (now - base) / period : 0) + 1;
      self->frame = n + 1;
    }
    GstClockID id = gst_clock_new_single_shot_id(clock, base + n * period);
    GST_OBJECT_LOCK(self);
    const gboolean flushing = self->flushing;
    self->wait = flushing ? NULL : id;
    GST_OBJECT_UNLOCK(self);
    const GstClockReturn r = flushing ? GST_CLOCK_UNSCHEDULED : gst_clock_id_wait(id, NULL);
    GST_OBJECT_LOCK(self);
    self->wait = NULL;
    GST_OBJECT_UNLOCK(self);
    gst_clock_id_unref(id);
    if (r == GST_CLOCK_UNSCHEDULED) {
      gst_object_unref(clock);
      return GST_FLOW_FLUSHING;
    }
  }
  const GstClockTime pts = n * period;
  sg::CellViewFrame f;
  // Looked for once, at the first frame (the pipeline is built by then); not again per frame.
  if (!self->rsisink && !self->warned && (self->rsisink = find_robot(self)))
    g_object_get(self->rsisink, "workspace-x-min", &self->layout.x_min_mm, "workspace-x-max",
                 &self->layout.x_max_mm, "workspace-y-min", &self->layout.y_min_mm,
                 "workspace-y-max", &self->layout.y_max_mm, "workspace-z-min",
                 &self->layout.z_min_mm, "workspace-z-max", &self->layout.z_max_mm, NULL);
  if (self->rsisink) {
    GstStructure *s = NULL;
    g_object_get(self->rsisink, "stats", &s, NULL);
    if (s) {
      // The robot's actual pose when rsisink has it (actual-input), else its correction. Both
      // are the robot's displacement: the actual pose relative to where it started.
      double ax, ay, az;
      if (gst_structure_get_double(s, "actual-x", &ax) &&
          gst_structure_get_double(s, "actual-y", &ay) &&
          gst_structure_get_double(s, "actual-z", &az)) {
        if (!self->have_home) {  // where the robot stood without a correction
          double cx = 0, cy = 0, cz = 0;
          gst_structure_get_double(s, "x", &cx);
          gst_structure_get_double(s, "y", &cy);
          gst_structure_get_double(s, "z", &cz);
          self->home[0] = ax - cx;
          self->home[1] = ay - cy;
          self->home[2] = az - cz;
          self->have_home = TRUE;
        }
        f.x_mm = ax - self->home[0];
        f.y_mm = ay - self->home[1];
        f.z_mm = az - self->home[2];
      } else {
        gst_structure_get_double(s, "x", &f.x_mm);
        gst_structure_get_double(s, "y", &f.y_mm);
        gst_structure_get_double(s, "z", &f.z_mm);
      }
      const gchar *state = gst_structure_get_string(s, "state");
      f.following = g_strcmp0(state, "tracking") == 0;
      char caption[128];
      std::snprintf(caption, sizeof caption, "robot %s   y %.1f  z %.1f  x %.1f mm",
                    state ? state : "?", f.y_mm, f.z_mm, f.x_mm);
      f.caption = caption;
      gst_structure_free(s);
    }
  } else if (!self->warned) {
    self->warned = TRUE;
    GST_ELEMENT_WARNING(self, RESOURCE, NOT_FOUND, ("no rsisink to show"),
                        ("set robot= to an rsisink of this pipeline; showing the box only"));
  }
  f.time_code_ns = clock ? gst_clock_get_time(clock) : base + pts;
  if (clock) gst_object_unref(clock);
  GstVideoFrame frame;
  if (!gst_video_frame_map(&frame, &self->info, buffer, GST_MAP_WRITE)) return GST_FLOW_ERROR;
  const bool ok = SG_TRY_ELEMENT(
      self, sg::DrawCellView(
                f, self->layout, static_cast<uint8_t *>(GST_VIDEO_FRAME_PLANE_DATA(&frame, 0)),
                self->info.width, self->info.height, GST_VIDEO_FRAME_PLANE_STRIDE(&frame, 0)));
  gst_video_frame_unmap(&frame);
  if (!ok) return GST_FLOW_ERROR;
  GST_BUFFER_PTS(buffer) = pts;
  GST_BUFFER_DURATION(buffer) = period;
  GST_BUFFER_OFFSET(buffer) = n;
  return GST_FLOW_OK;
}

static void gst_cell_view_src_set_property(GObject *object, guint id, const GValue *value,
                                           GParamSpec *pspec) {
  GstCellViewSrc *self = GST_CELL_VIEW_SRC(object);
  switch (id) {
    case PROP_ROBOT:
      GST_OBJECT_LOCK(self);
      g_free(self->robot);
      self->robot = g_value_dup_string(value);
      GST_OBJECT_UNLOCK(self);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
  }
}

static void gst_cell_view_src_get_property(GObject *object, guint id, GValue *value,
                                           GParamSpec *pspec) {
  GstCellViewSrc *self = GST_CELL_VIEW_SRC(object);
  switch (id) {
    case PROP_ROBOT:
      GST_OBJECT_LOCK(self);
      g_value_set_string(value, self->robot);
      GST_OBJECT_UNLOCK(self);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
  }
}

static void gst_cell_view_src_finalize(GObject *object) {
  GstCellViewSrc *self = GST_CELL_VIEW_SRC(object);
  g_free(self->robot);
  gst_clear_object(&self->rsisink);
  G_OBJECT_CLASS(gst_cell_view_src_parent_class)->finalize(object);
}

static void gst_cell_view_src_class_init(GstCellViewSrcClass *klass) {
  GObjectClass *gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass *element_class = GST_ELEMENT_CLASS(klass);
  GstBaseSrcClass *base_class = GST_BASE_SRC_CLASS(klass);
  GstPushSrcClass *push_class = GST_PUSH_SRC_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(gst_cell_view_src_debug, "cellviewsrc", 0,
                          "sensorguide picture of the robot's tool");
  gobject_class->set_property = gst_cell_view_src_set_property;
  gobject_class->get_property = gst_cell_view_src_get_property;
  gobject_class->finalize = gst_cell_view_src_finalize;
  base_class->fixate = GST_DEBUG_FUNCPTR(gst_cell_view_src_fixate);
  base_class->set_caps = GST_DEBUG_FUNCPTR(gst_cell_view_src_set_caps);
  base_class->start = GST_DEBUG_FUNCPTR(gst_cell_view_src_start);
  base_class->stop = GST_DEBUG_FUNCPTR(gst_cell_view_src_stop);
  base_class->unlock = GST_DEBUG_FUNCPTR(gst_cell_view_src_unlock);
  base_class->unlock_stop = GST_DEBUG_FUNCPTR(gst_cell_view_src_unlock_stop);
  push_class->fill = GST_DEBUG_FUNCPTR(gst_cell_view_src_fill);
  g_object_class_install_property(
      gobject_class, PROP_ROBOT,
      g_param_spec_string("robot", "Robot",
                          "Name of the rsisink in this pipeline whose correction is drawn; empty "
                          "= the first rsisink found",
                          DEFAULT_ROBOT,
                          static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS |
                                                   GST_PARAM_MUTABLE_READY)));
  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_element_class_set_static_metadata(
      element_class, "sensorguide cell view", "Source/Video",
      "The virtual cell's picture of the robot's tool at rsisink's correction, with a time code "
      "for glass-to-glass latency",
      "sensorguide");
}

static void gst_cell_view_src_init(GstCellViewSrc *self) {
  gst_video_info_init(&self->info);
  self->frame = 0;
  self->robot = g_strdup(DEFAULT_ROBOT);
  self->rsisink = NULL;
  self->warned = FALSE;
  self->wait = NULL;
  self->flushing = FALSE;
  self->layout = sg::CellViewLayout{};
  self->have_home = FALSE;
  gst_base_src_set_live(GST_BASE_SRC(self), TRUE);
  gst_base_src_set_format(GST_BASE_SRC(self), GST_FORMAT_TIME);
}
