/**
 * SECTION:element-timecodelatency
 * @title: timecodelatency
 *
 * Glass-to-glass latency of the cell's picture at the welder's station: reads the time code that
 * cellviewsrc drew into each frame at the cell (lib/render/cell_view.h: the instant on the clock
 * both hosts share) and subtracts it from the pipeline clock now, on the station's copy of that
 * clock (poselinksink provides it). Put it where the picture is shown, after the decoder; it
 * passes every frame through untouched.
 *
 * Once a second it posts a `timecodelatency-stats` element message (also the `stats` property):
 * `frames` (read), `unreadable` (frames without a readable time code), `latency-p50-ms`,
 * `latency-p95-ms`, `latency-max-ms` (since start, ms).
 *
 * Engine: lib/render/cell_view.h; tests: tests/elements/test_timecodelatency.cpp.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 ... poselinksink name=link video-port=5008 link.video_src ! vp8dec ! \
 *     timecodelatency ! videoconvert ! autovideosink
 * ]|
 */
#ifdef HAVE_CONFIG_H
#include "config.h"
#endif

#include "gsttimecodelatency.h"

#include <gst/video/video.h>

#include <vector>

#include "core/percentile.h"
#include "render/cell_view.h"

GST_DEBUG_CATEGORY_STATIC(gst_time_code_latency_debug);
#define GST_CAT_DEFAULT gst_time_code_latency_debug

struct _GstTimeCodeLatency {
  GstBaseTransform parent;
  GstVideoInfo info;
  // under the object lock
  std::vector<double> *latency_ms;
  guint64 unreadable;
  GstClockTime last_post;
};

G_DEFINE_TYPE(GstTimeCodeLatency, gst_time_code_latency, GST_TYPE_BASE_TRANSFORM);
GST_ELEMENT_REGISTER_DEFINE(timecodelatency, "timecodelatency", GST_RANK_NONE,
                            GST_TYPE_TIME_CODE_LATENCY);

enum { PROP_0, PROP_STATS };

#define CAPS "video/x-raw, format=(string){ GRAY8, I420, NV12, YV12 }"
static GstStaticPadTemplate sink_template =
    GST_STATIC_PAD_TEMPLATE("sink", GST_PAD_SINK, GST_PAD_ALWAYS, GST_STATIC_CAPS(CAPS));
static GstStaticPadTemplate src_template =
    GST_STATIC_PAD_TEMPLATE("src", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS(CAPS));

static GstStructure *make_stats(GstTimeCodeLatency *self) {
  GST_OBJECT_LOCK(self);
  const std::vector<double> v = *self->latency_ms;
  const guint64 unreadable = self->unreadable;
  GST_OBJECT_UNLOCK(self);
  auto at = [&v](double p) { return v.empty() ? 0.0 : sg::Percentile(v, p); };
  return gst_structure_new("timecodelatency-stats", "frames", G_TYPE_UINT64,
                           static_cast<guint64>(v.size()), "unreadable", G_TYPE_UINT64, unreadable,
                           "latency-p50-ms", G_TYPE_DOUBLE, at(50), "latency-p95-ms", G_TYPE_DOUBLE,
                           at(95), "latency-max-ms", G_TYPE_DOUBLE, at(100), NULL);
}

static gboolean gst_time_code_latency_set_caps(GstBaseTransform *trans, GstCaps *in, GstCaps *) {
  GstTimeCodeLatency *self = GST_TIME_CODE_LATENCY(trans);
  return gst_video_info_from_caps(&self->info, in);
}

static GstFlowReturn gst_time_code_latency_transform_ip(GstBaseTransform *trans, GstBuffer *buf) {
  GstTimeCodeLatency *self = GST_TIME_CODE_LATENCY(trans);
  GstClock *clock = gst_element_get_clock(GST_ELEMENT(self));
  if (!clock) return GST_FLOW_OK;
  const GstClockTime now = gst_clock_get_time(clock);
  gst_object_unref(clock);
  GstVideoFrame frame;
  if (!gst_video_frame_map(&frame, &self->info, buf, GST_MAP_READ)) return GST_FLOW_OK;
  guint64 code = 0;
  const bool ok =
      sg::ReadTimeCode(static_cast<const uint8_t *>(GST_VIDEO_FRAME_PLANE_DATA(&frame, 0)),
                       GST_VIDEO_FRAME_WIDTH(&frame), GST_VIDEO_FRAME_HEIGHT(&frame),
                       GST_VIDEO_FRAME_PLANE_STRIDE(&frame, 0), &code);
  gst_video_frame_unmap(&frame);
  bool post = false;
  GST_OBJECT_LOCK(self);
  if (ok && self->latency_ms->size() < 10000000)
    self->latency_ms->push_back((static_cast<double>(now) - static_cast<double>(code)) / 1e6);
  else if (!ok)
    ++self->unreadable;
  if (!GST_CLOCK_TIME_IS_VALID(self->last_post) || now >= self->last_post + GST_SECOND) {
    self->last_post = now;
    post = true;
  }
  GST_OBJECT_UNLOCK(self);
  if (post)
    gst_element_post_message(GST_ELEMENT(self),
                             gst_message_new_element(GST_OBJECT(self), make_stats(self)));
  return GST_FLOW_OK;
}

static gboolean gst_time_code_latency_start(GstBaseTransform *trans) {
  GstTimeCodeLatency *self = GST_TIME_CODE_LATENCY(trans);
  GST_OBJECT_LOCK(self);
  self->latency_ms->clear();
  self->unreadable = 0;
  self->last_post = GST_CLOCK_TIME_NONE;
  GST_OBJECT_UNLOCK(self);
  return TRUE;
}

static void gst_time_code_latency_get_property(GObject *object, guint id, GValue *value,
                                               GParamSpec *pspec) {
  GstTimeCodeLatency *self = GST_TIME_CODE_LATENCY(object);
  if (id == PROP_STATS)
    g_value_take_boxed(value, make_stats(self));
  else
    G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
}

static void gst_time_code_latency_finalize(GObject *object) {
  delete GST_TIME_CODE_LATENCY(object)->latency_ms;
  G_OBJECT_CLASS(gst_time_code_latency_parent_class)->finalize(object);
}

static void gst_time_code_latency_class_init(GstTimeCodeLatencyClass *klass) {
  GObjectClass *gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass *element_class = GST_ELEMENT_CLASS(klass);
  GstBaseTransformClass *trans_class = GST_BASE_TRANSFORM_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(gst_time_code_latency_debug, "timecodelatency", 0,
                          "sensorguide glass-to-glass latency from the cell view's time code");
  gobject_class->get_property = gst_time_code_latency_get_property;
  gobject_class->finalize = gst_time_code_latency_finalize;
  trans_class->set_caps = GST_DEBUG_FUNCPTR(gst_time_code_latency_set_caps);
  trans_class->transform_ip = GST_DEBUG_FUNCPTR(gst_time_code_latency_transform_ip);
  trans_class->start = GST_DEBUG_FUNCPTR(gst_time_code_latency_start);
  trans_class->passthrough_on_same_caps = TRUE;
  g_object_class_install_property(
      gobject_class, PROP_STATS,
      g_param_spec_boxed("stats", "Statistics",
                         "frames, unreadable (counts), latency-p50-ms, latency-p95-ms, "
                         "latency-max-ms (ms, since start), as in the timecodelatency-stats "
                         "message",
                         GST_TYPE_STRUCTURE,
                         static_cast<GParamFlags>(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS)));
  gst_element_class_add_static_pad_template(element_class, &sink_template);
  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_element_class_set_static_metadata(
      element_class, "sensorguide glass-to-glass latency", "Filter/Analyzer/Video",
      "Reads the cell view's time code and measures how long the picture took to get here, on "
      "the shared clock",
      "sensorguide");
}

static void gst_time_code_latency_init(GstTimeCodeLatency *self) {
  gst_video_info_init(&self->info);
  self->latency_ms = new std::vector<double>;
  self->unreadable = 0;
  self->last_post = GST_CLOCK_TIME_NONE;
  gst_base_transform_set_in_place(GST_BASE_TRANSFORM(self), TRUE);
  gst_base_transform_set_passthrough(GST_BASE_TRANSFORM(self), TRUE);
}
