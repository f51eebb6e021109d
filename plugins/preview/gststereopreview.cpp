/**
 * SECTION:element-stereopreview
 * @title: stereopreview
 *
 * A preview of what the tracker sees, for a tee branch: both GRAY8 camera views side by side,
 * scaled to `width`, with the marker outlines and ids of the x-aruco-stereo observations, the
 * search region arucostereo looks in next, the pose axes (with `calibration`) and a status band
 * (the pair's running time, the pose numbers and the application's `status` text). Output:
 * video/x-raw,format=BGRx, one frame per stereo pair (or at most one per `interval` of running
 * time, at a variable frame rate), PTS = the pair's running time.
 *
 * sink_left / sink_right are always pads; sink_obs (application/x-aruco-stereo) and sink_pose
 * (application/x-marker-pose or application/x-pose-state) are request pads: leave them out and
 * nothing is drawn for them. For each frame pair the newest observation and pose whose running
 * time is at most the pair's are drawn; when an input has none queued yet the element waits for
 * it (non-live) or until the aggregator's live deadline (`latency`), then draws what it has.
 *
 * It must never slow tracking: put it behind `queue leaky=downstream` on every input, so a slow
 * display drops preview frames, never camera frames.
 *
 * Engine: lib/vision/preview.h; tests: tests/elements/test_stereopreview.cpp.
 *
 * ## Example launch lines
 * |[
 * gst-launch-1.0 stereopreview name=pv width=1280 ! videoconvert ! autovideosink \
 *   virtualrigsrc camera=left ! tee name=tl ! queue ! arucostereo name=m ! tee name=to ! queue !
 * fakesink \
 *   virtualrigsrc camera=right ! tee name=tr ! queue ! m.sink_right  tl. ! queue ! m.sink_left \
 *   tl. ! queue leaky=downstream max-size-buffers=2 ! pv.sink_left \
 *   tr. ! queue leaky=downstream max-size-buffers=2 ! pv.sink_right \
 *   to. ! queue leaky=downstream ! pv.sink_obs
 * ]| the live preview of the virtual cell (see pipelines/preview.pipeline).
 * |[
 * ... stereopreview name=pv interval=1000000000 ! videoconvert ! \
 *   pngenc snapshot=false ! multifilesink location=preview-%05d.png
 * ]| one PNG snapshot a second; `interval` thins the frames before they are rendered, so a
 * slow snapshot costs one render a second, not fifty (sg-run --preview builds this branch).
 */
#ifdef HAVE_CONFIG_H
#include "config.h"
#endif

#include "gststereopreview.h"

#include <gst/video/video.h>

#include <cstring>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "core/wire.h"
#include "geometry/calibration.h"
#include "sgerror.h"
#include "sgposequery.h"
#include "sgstereoinput.h"
#include "vision/marker_detector.h"
#include "vision/preview.h"

GST_DEBUG_CATEGORY_STATIC(gst_stereo_preview_debug);
#define GST_CAT_DEFAULT gst_stereo_preview_debug

namespace {

constexpr int kDefaultWidth = 1280;
// arucostereo's default, so that the region drawn is the one searched.
const double kDefaultRoiMargin = sg::DetectorConfig().roi_margin_px;

enum Side { kObs = 0, kPose = 1 };

// Everything C++ of the element, behind the one pointer of the GObject.
struct State {
  // Properties (GST_OBJECT_LOCK).
  int width = kDefaultWidth;
  guint64 interval = 0;  // ns of running time between rendered frames; 0 = every pair
  std::string status;
  double roi_margin = kDefaultRoiMargin;
  // The two camera pads, pairing, caps checks, calibration (tolerance and calibration_path are
  // properties, under the object lock).
  SgStereoInput stereo;

  // Streaming thread only.
  bool pose_is_state = false;  // sink_pose carries application/x-pose-state
  bool have_obs = false, have_pose = false;
  sg::StereoObservation obs;
  sg::MarkerPose pose;
  sg::PoseStatus pose_status = sg::PoseStatus::kInvalid;
  guint64 bad_buffers = 0;  // side-pad buffers that could not be decoded (object lock)
  GstVideoInfo out_info;
  bool have_out = false;
  sg::PreviewInput input;  // reused: keeps the frame copies' storage
  guint64 frames = 0;
  GstClockTime last_out = GST_CLOCK_TIME_NONE;  // running time of the last frame rendered
};

}  // namespace

struct _GstStereoPreview {
  GstAggregator parent;
  GstAggregatorPad *side[2];  // sink_obs, sink_pose (request pads, may be null)
  State *state;
};

enum {
  PROP_0,
  PROP_WIDTH,
  PROP_STATUS,
  PROP_CALIBRATION,
  PROP_TOLERANCE,
  PROP_ROI_MARGIN,
  PROP_INTERVAL,
  PROP_FRAMES,
  PROP_BAD_BUFFERS,
};

static GstStaticPadTemplate sink_obs_template = GST_STATIC_PAD_TEMPLATE(
    "sink_obs", GST_PAD_SINK, GST_PAD_REQUEST, GST_STATIC_CAPS("application/x-aruco-stereo"));
static GstStaticPadTemplate sink_pose_template =
    GST_STATIC_PAD_TEMPLATE("sink_pose", GST_PAD_SINK, GST_PAD_REQUEST,
                            GST_STATIC_CAPS("application/x-marker-pose; application/x-pose-state"));
static GstStaticPadTemplate src_template = GST_STATIC_PAD_TEMPLATE(
    "src", GST_PAD_SRC, GST_PAD_ALWAYS,
    GST_STATIC_CAPS("video/x-raw, format=(string)BGRx, width=(int)[2, MAX], "
                    "height=(int)[1, MAX], framerate=(fraction)[0/1, MAX]"));

#define gst_stereo_preview_parent_class parent_class
G_DEFINE_TYPE(GstStereoPreview, gst_stereo_preview, GST_TYPE_AGGREGATOR);
GST_ELEMENT_REGISTER_DEFINE(stereopreview, "stereopreview", GST_RANK_NONE, GST_TYPE_STEREO_PREVIEW);

static GstClockTime RunningTime(GstAggregatorPad *pad, GstBuffer *buf) {
  if (!GST_BUFFER_PTS_IS_VALID(buf)) return GST_CLOCK_TIME_NONE;
  return gst_segment_to_running_time(&pad->segment, GST_FORMAT_TIME, GST_BUFFER_PTS(buf));
}

// Decodes one side-pad buffer into the state; a bad buffer is warned about once and skipped.
static void TakeSide(GstStereoPreview *self, int side, GstBuffer *buf) {
  State *st = self->state;
  GstMapInfo map;
  if (!gst_buffer_map(buf, &map, GST_MAP_READ)) return;
  std::string error;
  bool ok;
  if (side == kObs) {
    ok = sg::Decode(map.data, map.size, &st->obs, &error);
    st->have_obs = ok;
  } else if (st->pose_is_state) {
    sg::PoseState ps;
    ok = sg::Decode(map.data, map.size, &ps, &error);
    if (ok) {
      st->pose = sg::MarkerPose();
      st->pose.pts_ns = ps.t_ns;
      st->pose.sequence = ps.sequence;
      st->pose.valid = ps.usable();
      st->pose.position_mm = ps.position_mm;
      st->pose.orientation = ps.orientation;
      st->pose_status = ps.status;
    }
    st->have_pose = ok;
  } else {
    ok = sg::Decode(map.data, map.size, &st->pose, &error);
    st->have_pose = ok;
  }
  gst_buffer_unmap(buf, &map);
  if (!ok)
    SG_BAD_INPUT(self, &st->bad_buffers,
                 side == kObs ? "sink_obs buffer" : "sink_pose buffer (not drawn)", error, buf);
}

// Consumes the side pads' buffers up to running time T (the newest one stays drawn). False:
// a linked side pad has nothing queued yet that could belong to T, so wait for it.
static bool TakeSidesUpTo(GstStereoPreview *self, GstClockTime t, bool timeout) {
  bool ready = true;
  for (int side = 0; side < 2; ++side) {
    GST_OBJECT_LOCK(self);
    GstAggregatorPad *pad =
        self->side[side] ? GST_AGGREGATOR_PAD(gst_object_ref(self->side[side])) : nullptr;
    GST_OBJECT_UNLOCK(self);
    if (!pad) continue;
    bool done = false;  // the pair's own buffer, or a later one, has been seen
    while (GstBuffer *buf = gst_aggregator_pad_peek_buffer(pad)) {
      const GstClockTime rt = RunningTime(pad, buf);
      if (GST_CLOCK_TIME_IS_VALID(rt) && rt > t) {
        done = true;
        gst_buffer_unref(buf);
        break;
      }
      if (rt == t) done = true;
      TakeSide(self, side, buf);
      gst_buffer_unref(buf);
      gst_aggregator_pad_drop_buffer(pad);
    }
    if (!done && !timeout && !gst_aggregator_pad_is_eos(pad)) ready = false;
    gst_object_unref(pad);
  }
  return ready;
}

// Makes the output caps follow the view size, the width property and the input frame rate.
static bool EnsureOutputCaps(GstStereoPreview *self, int vw, int vh) {
  State *st = self->state;
  GST_OBJECT_LOCK(self);
  const int width = st->width;
  const bool thinned = st->interval > 0;
  GST_OBJECT_UNLOCK(self);
  int ow, oh;
  sg::PreviewSize(vw, vh, width, &ow, &oh);
  const GstVideoInfo *ref = st->stereo.info(st->stereo.SizedView());
  // Frames thinned by `interval` come at no fixed rate: variable frame rate (0/1).
  const int fps_n = thinned ? 0 : GST_VIDEO_INFO_FPS_N(ref),
            fps_d = thinned ? 1 : GST_VIDEO_INFO_FPS_D(ref);
  if (st->have_out && GST_VIDEO_INFO_WIDTH(&st->out_info) == ow &&
      GST_VIDEO_INFO_HEIGHT(&st->out_info) == oh && GST_VIDEO_INFO_FPS_N(&st->out_info) == fps_n &&
      GST_VIDEO_INFO_FPS_D(&st->out_info) == fps_d)
    return true;
  GstVideoInfo info;
  gst_video_info_set_format(&info, GST_VIDEO_FORMAT_BGRx, ow, oh);
  GST_VIDEO_INFO_FPS_N(&info) = fps_n;
  GST_VIDEO_INFO_FPS_D(&info) = fps_d;
  GstCaps *caps = gst_video_info_to_caps(&info);
  GST_INFO_OBJECT(self, "output %" GST_PTR_FORMAT, caps);
  gst_aggregator_set_src_caps(GST_AGGREGATOR(self), caps);
  gst_caps_unref(caps);
  st->out_info = info;
  st->have_out = true;
  return true;
}

// Copies a GRAY8 frame (tightly packed) into the preview input; false for a gap or a bad buffer.
static bool CopyView(State *st, int v, GstBuffer *buf) {
  sg::PreviewFrame &f = st->input.view[v];
  f.width = f.height = 0;
  const GstVideoInfo *info = st->stereo.info(v);
  if (!buf || !info || GST_BUFFER_FLAG_IS_SET(buf, GST_BUFFER_FLAG_GAP)) return false;
  GstVideoFrame frame;
  if (!gst_video_frame_map(&frame, info, buf, GST_MAP_READ)) return false;
  const int w = GST_VIDEO_FRAME_WIDTH(&frame), h = GST_VIDEO_FRAME_HEIGHT(&frame);
  const int stride = GST_VIDEO_FRAME_PLANE_STRIDE(&frame, 0);
  const auto *src = static_cast<const uint8_t *>(GST_VIDEO_FRAME_PLANE_DATA(&frame, 0));
  f.pixels.resize(size_t(w) * h);
  for (int y = 0; y < h; ++y) std::memcpy(&f.pixels[size_t(y) * w], src + size_t(y) * stride, w);
  gst_video_frame_unmap(&frame);
  f.width = w;
  f.height = h;
  return true;
}

// Renders the pair (null = view absent) at running time T and pushes one BGRx frame.
static GstFlowReturn EmitFrame(GstStereoPreview *self, GstBuffer *buf[2], GstClockTime t) {
  State *st = self->state;
  bool any = false;
  for (int v = 0; v < 2; ++v) any |= CopyView(st, v, buf[v]);
  const int sized = st->stereo.SizedView();
  if (sized < 0) return GST_FLOW_OK;  // no caps yet: nothing to size the output by
  const int vw = GST_VIDEO_INFO_WIDTH(st->stereo.info(sized)),
            vh = GST_VIDEO_INFO_HEIGHT(st->stereo.info(sized));
  if (!any) {
    // Both views gaps: draw a blank canvas of the right size so the output keeps its pace.
    st->input.view[0].width = vw;
    st->input.view[0].height = vh;
    st->input.view[0].pixels.assign(size_t(vw) * vh, 0);
  }
  if (!EnsureOutputCaps(self, vw, vh)) return GST_FLOW_NOT_NEGOTIATED;

  GST_OBJECT_LOCK(self);
  const int width = st->width;
  const std::string user_status = st->status;
  st->input.roi_margin_px = st->roi_margin;
  GST_OBJECT_UNLOCK(self);
  sg::PreviewInput &in = st->input;
  in.have_obs = st->have_obs;
  if (st->have_obs) in.obs = st->obs;
  in.have_pose = st->have_pose;
  if (st->have_pose) in.pose = st->pose;
  in.calib = st->stereo.calibration();
  char head[160];
  std::snprintf(head, sizeof head, "t %" GST_TIME_FORMAT "  frame %" G_GUINT64_FORMAT "%s%s%s",
                GST_TIME_ARGS(t), st->frames, st->have_pose && st->pose_is_state ? "  filter " : "",
                st->have_pose && st->pose_is_state ? sg::PoseStatusName(st->pose_status) : "",
                user_status.empty() ? "" : "  |  ");
  in.status = head + user_status;

  cv::Mat bgr;
  std::string error;
  if (!sg::RenderPreview(in, width, &bgr, &error)) {
    GST_ELEMENT_ERROR(self, STREAM, FAILED, ("cannot render the preview: %s", error.c_str()),
                      (NULL));
    return GST_FLOW_ERROR;
  }
  GstBuffer *out = gst_buffer_new_allocate(nullptr, GST_VIDEO_INFO_SIZE(&st->out_info), nullptr);
  GstVideoFrame frame;
  if (!gst_video_frame_map(&frame, &st->out_info, out, GST_MAP_WRITE)) {
    gst_buffer_unref(out);
    GST_ELEMENT_ERROR(self, CORE, FAILED, ("cannot map the output frame"), (NULL));
    return GST_FLOW_ERROR;
  }
  cv::Mat dst(GST_VIDEO_FRAME_HEIGHT(&frame), GST_VIDEO_FRAME_WIDTH(&frame), CV_8UC4,
              GST_VIDEO_FRAME_PLANE_DATA(&frame, 0), GST_VIDEO_FRAME_PLANE_STRIDE(&frame, 0));
  cv::cvtColor(bgr, dst, cv::COLOR_BGR2BGRA);  // BGRx: the fourth byte is padding
  gst_video_frame_unmap(&frame);

  const GstClockTime period = st->stereo.Period();
  GST_BUFFER_PTS(out) = t;
  GST_BUFFER_DURATION(out) = period;
  GST_BUFFER_OFFSET(out) = st->frames++;
  st->last_out = t;
  sg_aggregator_advance_position(GST_AGGREGATOR(self), t + period);
  GST_LOG_OBJECT(self, "frame at %" GST_TIME_FORMAT, GST_TIME_ARGS(t));
  return gst_aggregator_finish_buffer(GST_AGGREGATOR(self), out);
}

static GstFlowReturn Aggregate(GstAggregator *agg, gboolean timeout) {
  GstStereoPreview *self = GST_STEREO_PREVIEW(agg);
  State *st = self->state;
  if (st->stereo.caps_failed()) return GST_FLOW_NOT_NEGOTIATED;
  SgStereoPair pair;
  switch (st->stereo.Next(agg, timeout, &pair)) {
    case SgStereoStep::kWait:
    case SgStereoStep::kTimeout:
      return GST_FLOW_OK;
    case SgStereoStep::kEos:
      return GST_FLOW_EOS;
    case SgStereoStep::kPair:
      break;
  }
  const GstClockTime t = pair.t[pair.ref()];
  if (!TakeSidesUpTo(self, t, timeout)) {  // the observation of this pair is on its way
    SgStereoInput::Release(&pair);
    return GST_FLOW_OK;
  }
  GST_OBJECT_LOCK(self);
  const guint64 interval = st->interval;
  GST_OBJECT_UNLOCK(self);
  GstFlowReturn ret = GST_FLOW_OK;
  if (interval && GST_CLOCK_TIME_IS_VALID(st->last_out) && t >= st->last_out &&
      t - st->last_out < interval) {
    // Thinned out: consumed without rendering (rendering is the cost at 50 fps).
    sg_aggregator_advance_position(agg, t + st->stereo.Period());
  } else {
    ret = EmitFrame(self, pair.buf, t);
  }
  st->stereo.Consume(&pair);
  return ret;
}

static gboolean SinkEvent(GstAggregator *agg, GstAggregatorPad *pad, GstEvent *event) {
  GstStereoPreview *self = GST_STEREO_PREVIEW(agg);
  State *st = self->state;
  if (st->stereo.RefuseCapsEvent(agg, pad, event)) return FALSE;
  if (GST_EVENT_TYPE(event) == GST_EVENT_CAPS && pad == self->side[kPose]) {
    GstCaps *caps;
    gst_event_parse_caps(event, &caps);
    st->pose_is_state = gst_structure_has_name(gst_caps_get_structure(caps, 0), sg::kPoseStateCaps);
  }
  return GST_AGGREGATOR_CLASS(parent_class)->sink_event(agg, pad, event);
}

static gboolean SinkQuery(GstAggregator *agg, GstAggregatorPad *pad, GstQuery *query) {
  if (GST_STEREO_PREVIEW(agg)->state->stereo.AnswerAcceptCaps(agg, pad, query)) return TRUE;
  return GST_AGGREGATOR_CLASS(parent_class)->sink_query(agg, pad, query);
}

static GstAggregatorPad *CreateNewPad(GstAggregator *agg, GstPadTemplate *templ, const gchar *,
                                      const GstCaps *) {
  GstStereoPreview *self = GST_STEREO_PREVIEW(agg);
  const gchar *name = GST_PAD_TEMPLATE_NAME_TEMPLATE(templ);
  const int side = g_str_equal(name, "sink_obs")    ? kObs
                   : g_str_equal(name, "sink_pose") ? kPose
                                                    : -1;
  if (side < 0) return nullptr;
  GST_OBJECT_LOCK(self);
  if (self->side[side]) {
    GST_OBJECT_UNLOCK(self);
    GST_WARNING_OBJECT(self, "%s already requested", name);
    return nullptr;
  }
  GstAggregatorPad *pad =
      GST_AGGREGATOR_PAD(g_object_new(GST_TYPE_AGGREGATOR_PAD, "name", name, "direction",
                                      GST_PAD_SINK, "template", templ, nullptr));
  self->side[side] = pad;  // the element's reference is the one gst_element_add_pad takes
  GST_OBJECT_UNLOCK(self);
  return pad;
}

static void ReleasePad(GstElement *element, GstPad *pad) {
  GstStereoPreview *self = GST_STEREO_PREVIEW(element);
  GST_OBJECT_LOCK(self);
  for (auto &p : self->side)
    if (GST_PAD(p) == pad) p = nullptr;
  GST_OBJECT_UNLOCK(self);
  GST_ELEMENT_CLASS(parent_class)->release_pad(element, pad);
}

static gboolean Start(GstAggregator *agg) {
  GstStereoPreview *self = GST_STEREO_PREVIEW(agg);
  State *st = self->state;
  if (!st->stereo.Start(agg,
                        "the 'calibration' property names a stereo calibration YAML "
                        "(M1 D1 M2 D2 R T image_width image_height); leave it empty for no "
                        "pose axes"))
    return FALSE;
  st->have_obs = st->have_pose = st->have_out = false;
  st->pose_status = sg::PoseStatus::kInvalid;
  st->frames = 0;
  st->last_out = GST_CLOCK_TIME_NONE;
  GST_OBJECT_LOCK(self);
  st->bad_buffers = 0;
  GST_OBJECT_UNLOCK(self);
  return TRUE;
}

static GstFlowReturn Flush(GstAggregator *agg) {
  State *st = GST_STEREO_PREVIEW(agg)->state;
  st->stereo.Flush();
  st->have_obs = st->have_pose = false;
  return GST_FLOW_OK;
}

static gboolean gst_stereo_preview_stop(GstAggregator *agg) {
  GST_STEREO_PREVIEW(agg)->state->stereo.Stop();
  return TRUE;
}

static void gst_stereo_preview_set_property(GObject *object, guint prop_id, const GValue *value,
                                            GParamSpec *pspec) {
  GstStereoPreview *self = GST_STEREO_PREVIEW(object);
  State *st = self->state;
  GST_OBJECT_LOCK(self);
  switch (prop_id) {
    case PROP_WIDTH:
      st->width = g_value_get_int(value);
      break;
    case PROP_STATUS:
      st->status = g_value_get_string(value) ? g_value_get_string(value) : "";
      break;
    case PROP_CALIBRATION:
      st->stereo.calibration_path = g_value_get_string(value) ? g_value_get_string(value) : "";
      break;
    case PROP_TOLERANCE:
      st->stereo.tolerance = g_value_get_uint64(value);
      break;
    case PROP_ROI_MARGIN:
      st->roi_margin = g_value_get_double(value);
      break;
    case PROP_INTERVAL:
      st->interval = g_value_get_uint64(value);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec);
      break;
  }
  GST_OBJECT_UNLOCK(self);
}

static void gst_stereo_preview_get_property(GObject *object, guint prop_id, GValue *value,
                                            GParamSpec *pspec) {
  GstStereoPreview *self = GST_STEREO_PREVIEW(object);
  State *st = self->state;
  GST_OBJECT_LOCK(self);
  switch (prop_id) {
    case PROP_WIDTH:
      g_value_set_int(value, st->width);
      break;
    case PROP_STATUS:
      g_value_set_string(value, st->status.c_str());
      break;
    case PROP_CALIBRATION:
      g_value_set_string(value, st->stereo.calibration_path.c_str());
      break;
    case PROP_TOLERANCE:
      g_value_set_uint64(value, st->stereo.tolerance);
      break;
    case PROP_ROI_MARGIN:
      g_value_set_double(value, st->roi_margin);
      break;
    case PROP_INTERVAL:
      g_value_set_uint64(value, st->interval);
      break;
    case PROP_FRAMES:
      g_value_set_uint64(value, st->frames);
      break;
    case PROP_BAD_BUFFERS:
      g_value_set_uint64(value, st->bad_buffers);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec);
      break;
  }
  GST_OBJECT_UNLOCK(self);
}

static void gst_stereo_preview_finalize(GObject *object) {
  GstStereoPreview *self = GST_STEREO_PREVIEW(object);
  delete self->state;
  self->state = nullptr;
  G_OBJECT_CLASS(parent_class)->finalize(object);
}

static void gst_stereo_preview_class_init(GstStereoPreviewClass *klass) {
  GObjectClass *gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass *element_class = GST_ELEMENT_CLASS(klass);
  GstAggregatorClass *agg_class = GST_AGGREGATOR_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(gst_stereo_preview_debug, "stereopreview", 0, "stereo tracker preview");

  gobject_class->set_property = gst_stereo_preview_set_property;
  gobject_class->get_property = gst_stereo_preview_get_property;
  gobject_class->finalize = gst_stereo_preview_finalize;
  const auto rw = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS |
                                           GST_PARAM_MUTABLE_PLAYING);
  const auto rw_ready = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS |
                                                 GST_PARAM_MUTABLE_READY);
  g_object_class_install_property(
      gobject_class, PROP_WIDTH,
      g_param_spec_int("width", "Width",
                       "Output width (px), both views side by side; the height follows the "
                       "cameras' aspect ratio plus a 44 px status band",
                       2, 16384, kDefaultWidth, rw));
  g_object_class_install_property(
      gobject_class, PROP_STATUS,
      g_param_spec_string("status", "Status",
                          "Text the application shows in the status band (after the pair's "
                          "running time)",
                          "", rw));
  g_object_class_install_property(
      gobject_class, PROP_CALIBRATION,
      g_param_spec_string("calibration", "Calibration",
                          "Stereo calibration YAML (path) to project the pose axes into both "
                          "views; empty: no axes",
                          "", rw_ready));
  g_object_class_install_property(
      gobject_class, PROP_TOLERANCE,
      g_param_spec_uint64("tolerance", "Tolerance",
                          "Largest running-time difference (ns) of a left and a right frame "
                          "shown as one pair",
                          0, G_MAXUINT64, SgStereoInput::kDefaultTolerance, rw));
  g_object_class_install_property(
      gobject_class, PROP_ROI_MARGIN,
      g_param_spec_double("roi-margin", "ROI margin",
                          "Margin (px) around the markers of the search region drawn; set it to "
                          "arucostereo's roi-margin",
                          0, 10000, kDefaultRoiMargin, rw));
  g_object_class_install_property(
      gobject_class, PROP_INTERVAL,
      g_param_spec_uint64("interval", "Interval",
                          "Shortest running-time spacing (ns) of two preview frames: the pairs "
                          "in between are consumed without rendering (e.g. 1000000000 for one "
                          "snapshot a second); 0: every pair",
                          0, G_MAXUINT64, 0, rw));
  g_object_class_install_property(
      gobject_class, PROP_FRAMES,
      g_param_spec_uint64("frames", "Frames", "Preview frames produced", 0, G_MAXUINT64, 0,
                          static_cast<GParamFlags>(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS)));
  g_object_class_install_property(
      gobject_class, PROP_BAD_BUFFERS,
      g_param_spec_uint64("bad-buffers", "Bad buffers",
                          "Observation or pose buffers that could not be decoded since start, "
                          "skipped (count)",
                          0, G_MAXUINT64, 0,
                          static_cast<GParamFlags>(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS)));

  SgStereoInput::AddPadTemplates(element_class);
  gst_element_class_add_static_pad_template_with_gtype(element_class, &sink_obs_template,
                                                       GST_TYPE_AGGREGATOR_PAD);
  gst_element_class_add_static_pad_template_with_gtype(element_class, &sink_pose_template,
                                                       GST_TYPE_AGGREGATOR_PAD);
  gst_element_class_add_static_pad_template_with_gtype(element_class, &src_template,
                                                       GST_TYPE_AGGREGATOR_PAD);
  gst_element_class_set_static_metadata(
      element_class, "Stereo tracker preview", "Filter/Editor/Video",
      "Both GRAY8 camera views side by side with the marker outlines, ids, search region, pose "
      "axes and a status text (BGRx); for a leaky preview branch",
      "sensorguide");
  element_class->release_pad = GST_DEBUG_FUNCPTR(ReleasePad);

  // C++ exceptions in the vfuncs become element errors (SG_GUARDED).
  agg_class->aggregate = SG_GUARDED(Aggregate, GST_FLOW_ERROR);
  agg_class->sink_event = SG_GUARDED(SinkEvent, FALSE);
  agg_class->sink_query = SG_GUARDED(SinkQuery, FALSE);
  agg_class->start = SG_GUARDED(Start, FALSE);
  agg_class->stop = GST_DEBUG_FUNCPTR(gst_stereo_preview_stop);
  agg_class->flush = SG_GUARDED(Flush, GST_FLOW_ERROR);
  agg_class->create_new_pad = SG_GUARDED(CreateNewPad, nullptr);
  agg_class->get_next_time = gst_aggregator_simple_get_next_time;
}

static void gst_stereo_preview_init(GstStereoPreview *self) {
  self->state = new State();
  self->side[0] = self->side[1] = nullptr;
  self->state->stereo.Init(GST_AGGREGATOR(self));
}
