/**
 * SECTION:element-arucostereo
 * @title: arucostereo
 *
 * Pairs the frames of two synchronised GRAY8 cameras by running time and detects ArUco markers
 * in both views in parallel (one worker thread per camera), with unbiased sub-pixel corners.
 * Output: one application/x-aruco-stereo buffer per stereo pair (lib/core/wire.h), PTS = the
 * pair's running time (the left frame's when present), OFFSET = the pair's sequence number.
 *
 * Pairing: the two queue heads pair when their running times differ by at most `tolerance`;
 * otherwise the older frame has no partner and is dropped (dropped-left / dropped-right). In a
 * live pipeline a camera that stalls makes the aggregator time out: the frame that did arrive is
 * sent with the other view absent (present = FALSE), and the output position always advances, so
 * the stream keeps its pace. After EOS on one pad the other pad's frames are sent alone. Gap
 * buffers pair like frames but their view is absent; they never reach OpenCV.
 *
 * ## Messages
 * `arucostereo-stats`, an element message every `stats-interval` ms of running time and a final
 * one at EOS. Counters since start: pairs, single-views, dropped-left, dropped-right, timeouts.
 * Over the interval since the previous message: left-ms, right-ms (mean wall time to detect one
 * view, ms), pair-ms, pair-ms-max (mean and largest wall time per pair, ms), pair-cpu-ms (mean CPU
 * time of both workers per pair, ms), rejected (candidates rejected: ids, size, edge fit,
 * duplicates), left-tracked, right-tracked (fraction of frames searched in the tracking region
 * only, 0..1), fallbacks (views searched again by OpenCV's standard search because the fast one
 * found fewer markers than the frame before, see `fallback`), fallback-markers (markers only that
 * search found). Also running-time (ns) and final (TRUE for the EOS message).
 *
 * Engine: lib/vision/stereo_detector.h and lib/vision/stereo_pairing.h; tests:
 * tests/elements/test_arucostereo.cpp.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 arucostereo name=m calibration=data/virtual-cell/calibration.yml ! fakesink \
 *   virtualrigsrc camera=left ! m.sink_left  virtualrigsrc camera=right ! m.sink_right
 * ]|
 */
#ifdef HAVE_CONFIG_H
#include "config.h"
#endif

#include "gstarucostereo.h"

#include <gst/video/video.h>

#include <atomic>
#include <memory>
#include <optional>
#include <string>

#include "core/wire.h"
#include "geometry/calibration.h"
#include "geometry/camera_model.h"
#include "sgerror.h"
#include "sgposequery.h"
#include "sgstereoinput.h"
#include "vision/stereo_detector.h"

GST_DEBUG_CATEGORY_STATIC(gst_aruco_stereo_debug);
#define GST_CAT_DEFAULT gst_aruco_stereo_debug

namespace {

constexpr guint64 kDefaultProcessingLatency = 15 * GST_MSECOND;
constexpr guint kDefaultStatsInterval = 1000;  // ms

// Everything C++ of the element, behind the one pointer of the GObject.
struct State {
  // Properties (GST_OBJECT_LOCK).
  sg::DetectorConfig config;  // all but dictionary and ids, which are kept as the user wrote them
  std::string dictionary = sg::DetectorConfig().dictionary;
  std::string ids;
  guint64 processing_latency = kDefaultProcessingLatency;
  guint stats_interval_ms = kDefaultStatsInterval;
  bool dirty = true;  // detector must be rebuilt from the properties

  // The two camera pads, pairing, caps checks, calibration (tolerance and calibration_path are
  // properties, under the object lock).
  SgStereoInput stereo;

  // Streaming thread only.
  std::unique_ptr<sg::StereoDetector> detector;
  bool warned_bad_frame[2] = {false, false};
  bool eos_reported = false;
  GstClockTime last_out_pts = GST_CLOCK_TIME_NONE;
  guint64 sequence = 0;
  // Stats since the last message.
  GstClockTime stats_since = GST_CLOCK_TIME_NONE;
  sg::DetectionWindow window;

  // Counters (read by property getters from any thread).
  std::atomic<guint64> pairs{0}, singles{0};
};

}  // namespace

struct _GstArucoStereo {
  GstAggregator parent;
  State *state;
};

enum {
  PROP_0,
  PROP_DICTIONARY,
  PROP_IDS,
  PROP_TOLERANCE,
  PROP_CORNER_REFINEMENT,
  PROP_CALIBRATION,
  PROP_TRACKING,
  PROP_ROI_MARGIN,
  PROP_MIN_MARKER_SIZE,
  PROP_THRESHOLD_WINDOW,
  PROP_ARUCO3,
  PROP_FALLBACK,
  PROP_PROCESSING_LATENCY,
  PROP_STATS_INTERVAL,
  PROP_PAIRS,
  PROP_SINGLE_VIEWS,
  PROP_DROPPED_LEFT,
  PROP_DROPPED_RIGHT,
  PROP_TIMEOUTS,
};

static GstStaticPadTemplate src_template = GST_STATIC_PAD_TEMPLATE(
    "src", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS("application/x-aruco-stereo"));

#define GST_TYPE_ARUCO_STEREO_CORNER_REFINEMENT (gst_aruco_stereo_corner_refinement_get_type())
static GType gst_aruco_stereo_corner_refinement_get_type(void) {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(sg::CornerRefinement::kNone), "OpenCV's contour corners, unrefined",
       "none"},
      {static_cast<gint>(sg::CornerRefinement::kSubpix), "OpenCV cornerSubPix (biased inwards)",
       "subpix"},
      {static_cast<gint>(sg::CornerRefinement::kContour), "OpenCV contour line fit", "contour"},
      {static_cast<gint>(sg::CornerRefinement::kAprilTag), "OpenCV AprilTag refinement (slow)",
       "apriltag"},
      {static_cast<gint>(sg::CornerRefinement::kEdge),
       "Edge-line fit: 4 edges located to sub-pixel, lines intersected (unbiased)", "edge"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) {
    GType t = g_enum_register_static("GstArucoStereoCornerRefinement", values);
    g_once_init_leave(&type, t);
  }
  return type;
}

#define gst_aruco_stereo_parent_class parent_class
G_DEFINE_TYPE(GstArucoStereo, gst_aruco_stereo, GST_TYPE_AGGREGATOR);
GST_ELEMENT_REGISTER_DEFINE(arucostereo, "arucostereo", GST_RANK_NONE, GST_TYPE_ARUCO_STEREO);

static const char *ViewName(int v) { return SgStereoInput::ViewName(v); }

// Our own latency: the wait for a partner frame plus the detection time.
static void UpdateLatency(GstArucoStereo *self) {
  GST_OBJECT_LOCK(self);
  const GstClockTime lat = self->state->stereo.tolerance + self->state->processing_latency;
  GST_OBJECT_UNLOCK(self);
  gst_aggregator_set_latency(GST_AGGREGATOR(self), lat, lat);
}

// Rebuilds the detectors from the properties (streaming thread). A bad setting is an error at
// start; while streaming it is a warning and the previous detectors stay. False: error posted.
static bool EnsureDetector(GstArucoStereo *self, bool at_start) {
  State *st = self->state;
  GST_OBJECT_LOCK(self);
  const bool dirty = st->dirty || !st->detector;
  sg::DetectorConfig cfg = st->config;
  const std::string dictionary = st->dictionary, ids = st->ids;
  st->dirty = false;
  GST_OBJECT_UNLOCK(self);
  if (!dirty) return true;
  std::string error;
  try {
    std::optional<sg::CameraView> lens[2];
    if (const sg::StereoCalibration *calibration = st->stereo.calibration()) {
      sg::StereoCamera cam(*calibration);
      lens[0] = cam.left();
      lens[1] = cam.right();
    }
    const auto views = sg::ResolveStereoConfigs(cfg, dictionary, ids, lens[0], lens[1]);
    auto fresh = std::make_unique<sg::StereoDetector>(views[0], views[1]);
    st->detector = std::move(fresh);  // the old workers are joined here
    return true;
  } catch (const std::exception &e) {
    error = e.what();
  } catch (...) {
    error = "unknown C++ exception";
  }
  if (at_start || !st->detector) {
    GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("%s", error.c_str()),
                      ("see gst-inspect-1.0 arucostereo for the accepted values"));
    return false;
  }
  GST_ELEMENT_WARNING(self, RESOURCE, SETTINGS,
                      ("%s; keeping the previous settings", error.c_str()), (NULL));
  return true;
}

static void PostStats(GstArucoStereo *self, GstClockTime now, bool final_) {
  State *st = self->state;
  const sg::DetectionWindow::Summary w = st->window.Summarize();
  GstStructure *s = gst_structure_new(
      "arucostereo-stats", "running-time", G_TYPE_UINT64, now, "final", G_TYPE_BOOLEAN, final_,
      "pairs", G_TYPE_UINT64, st->pairs.load(), "single-views", G_TYPE_UINT64, st->singles.load(),
      "dropped-left", G_TYPE_UINT64, st->stereo.dropped[0].load(), "dropped-right", G_TYPE_UINT64,
      st->stereo.dropped[1].load(), "timeouts", G_TYPE_UINT64, st->stereo.timeouts.load(),
      "left-ms", G_TYPE_DOUBLE, w.view_ms[0], "right-ms", G_TYPE_DOUBLE, w.view_ms[1], "pair-ms",
      G_TYPE_DOUBLE, w.pair_ms, "pair-ms-max", G_TYPE_DOUBLE, w.pair_ms_max, "pair-cpu-ms",
      G_TYPE_DOUBLE, w.pair_cpu_ms, "rejected", G_TYPE_UINT64, guint64(w.rejected), "left-tracked",
      G_TYPE_DOUBLE, w.tracked[0], "right-tracked", G_TYPE_DOUBLE, w.tracked[1], "fallbacks",
      G_TYPE_UINT64, guint64(w.fallbacks), "fallback-markers", G_TYPE_UINT64,
      guint64(w.fallback_found), nullptr);
  gst_element_post_message(GST_ELEMENT(self), gst_message_new_element(GST_OBJECT(self), s));
  st->stats_since = now;
  st->window.Reset();
}

// Detects in the frames given (null = view absent) and pushes one x-aruco-stereo buffer.
static GstFlowReturn EmitPair(GstArucoStereo *self, const SgStereoPair &pair) {
  State *st = self->state;
  GstBuffer *const *buf = pair.buf;
  const GstClockTime *t = pair.t;
  sg::StereoObservation obs;
  sg::ViewObservation *views[2] = {&obs.left, &obs.right};
  GstVideoFrame frame[2];
  bool mapped[2] = {false, false};
  sg::GrayView gray[2];
  for (int v = 0; v < 2; ++v) {
    if (!buf[v]) continue;
    views[v]->pts_ns = t[v];
    if (GST_BUFFER_FLAG_IS_SET(buf[v], GST_BUFFER_FLAG_GAP) || gst_buffer_get_size(buf[v]) == 0)
      continue;  // a gap: no picture for this view
    const GstVideoInfo *info = st->stereo.info(v);
    if (!info || !gst_video_frame_map(&frame[v], info, buf[v], GST_MAP_READ)) {
      if (!st->warned_bad_frame[v]) {
        GST_ELEMENT_WARNING(self, STREAM, FORMAT,
                            ("%s: a %" G_GSIZE_FORMAT "-byte buffer is not a frame of the "
                             "negotiated caps; such frames are passed on as absent views",
                             ViewName(v), gst_buffer_get_size(buf[v])),
                            (NULL));
        st->warned_bad_frame[v] = true;
      }
      continue;
    }
    mapped[v] = true;
    gray[v].data = static_cast<const uint8_t *>(GST_VIDEO_FRAME_PLANE_DATA(&frame[v], 0));
    gray[v].width = GST_VIDEO_FRAME_WIDTH(&frame[v]);
    gray[v].height = GST_VIDEO_FRAME_HEIGHT(&frame[v]);
    gray[v].stride = GST_VIDEO_FRAME_PLANE_STRIDE(&frame[v], 0);
    views[v]->present = true;
  }
  sg::ViewResult res[2];
  const gint64 t0 = g_get_monotonic_time();
  st->detector->Process(mapped[0] ? &gray[0] : nullptr, mapped[1] ? &gray[1] : nullptr, &res[0],
                        &res[1]);
  const double pair_ms = (g_get_monotonic_time() - t0) / 1000.0;
  for (int v = 0; v < 2; ++v) {
    if (mapped[v]) gst_video_frame_unmap(&frame[v]);
    if (!res[v].error.empty())
      GST_WARNING_OBJECT(self, "%s: detection failed: %s", ViewName(v), res[v].error.c_str());
    views[v]->markers = std::move(res[v].markers);
    if (mapped[v]) st->window.AddView(v, res[v]);
  }
  const int ref = pair.ref();
  const GstClockTime pts = t[ref];
  const GstClockTime period = st->stereo.Period();
  obs.pts_ns = pts;
  st->last_out_pts = pts;
  obs.sequence = st->sequence++;
  const int sized = st->stereo.SizedView(ref);
  if (sized >= 0) {
    obs.width = GST_VIDEO_INFO_WIDTH(st->stereo.info(sized));
    obs.height = GST_VIDEO_INFO_HEIGHT(st->stereo.info(sized));
  }
  const std::vector<uint8_t> bytes = sg::Encode(obs);
  GstBuffer *out = gst_buffer_new_memdup(bytes.data(), bytes.size());
  GST_BUFFER_PTS(out) = pts;
  GST_BUFFER_DURATION(out) = period;
  GST_BUFFER_OFFSET(out) = obs.sequence;
  GST_BUFFER_OFFSET_END(out) = obs.sequence + 1;

  if (pair.both())
    st->pairs++;
  else
    st->singles++;
  st->window.AddPair(pair_ms);
  GST_LOG_OBJECT(self,
                 "pair %" G_GUINT64_FORMAT " at %" GST_TIME_FORMAT
                 ": %zu + %zu markers, "
                 "%.2f ms",
                 obs.sequence, GST_TIME_ARGS(pts), obs.left.markers.size(),
                 obs.right.markers.size(), pair_ms);
  sg_aggregator_advance_position(GST_AGGREGATOR(self), pts + period);

  GST_OBJECT_LOCK(self);
  const guint interval = st->stats_interval_ms;
  GST_OBJECT_UNLOCK(self);
  if (!GST_CLOCK_TIME_IS_VALID(st->stats_since)) st->stats_since = pts;
  if (interval > 0 && pts >= st->stats_since + interval * GST_MSECOND) PostStats(self, pts, false);
  return gst_aggregator_finish_buffer(GST_AGGREGATOR(self), out);
}

static GstFlowReturn Aggregate(GstAggregator *agg, gboolean timeout) {
  GstArucoStereo *self = GST_ARUCO_STEREO(agg);
  State *st = self->state;
  if (st->stereo.caps_failed()) return GST_FLOW_NOT_NEGOTIATED;
  if (!EnsureDetector(self, false)) return GST_FLOW_ERROR;
  SgStereoPair pair;
  switch (st->stereo.Next(agg, timeout, &pair)) {
    case SgStereoStep::kWait:
    case SgStereoStep::kTimeout:
      return GST_FLOW_OK;
    case SgStereoStep::kEos:
      if (!st->eos_reported) PostStats(self, st->last_out_pts, true);
      st->eos_reported = true;
      return GST_FLOW_EOS;
    case SgStereoStep::kPair:
      break;
  }
  GstFlowReturn ret = EmitPair(self, pair);
  st->stereo.Consume(&pair);
  return ret;
}

static gboolean SinkEvent(GstAggregator *agg, GstAggregatorPad *pad, GstEvent *event) {
  if (GST_ARUCO_STEREO(agg)->state->stereo.RefuseCapsEvent(agg, pad, event)) return FALSE;
  return GST_AGGREGATOR_CLASS(parent_class)->sink_event(agg, pad, event);
}

static gboolean SinkQuery(GstAggregator *agg, GstAggregatorPad *pad, GstQuery *query) {
  if (GST_ARUCO_STEREO(agg)->state->stereo.AnswerAcceptCaps(agg, pad, query)) return TRUE;
  return GST_AGGREGATOR_CLASS(parent_class)->sink_query(agg, pad, query);
}

static GstFlowReturn gst_aruco_stereo_update_src_caps(GstAggregator *agg, GstCaps *,
                                                      GstCaps **ret) {
  GstArucoStereo *self = GST_ARUCO_STEREO(agg);
  *ret = gst_caps_new_empty_simple(sg::kArucoStereoCaps);
  // The left camera's image size and frame rate travel on: stereotriangulate checks the size
  // against the calibration, posefilter re-times poses onto the frame grid (dejitter).
  GstCaps *in = gst_pad_get_current_caps(GST_PAD(self->state->stereo.pad(0)));
  if (in && !gst_caps_is_empty(in)) {
    const GstStructure *s = gst_caps_get_structure(in, 0);
    gint w = 0, h = 0, num = 0, den = 0;
    if (gst_structure_get_int(s, "width", &w) && gst_structure_get_int(s, "height", &h))
      gst_caps_set_simple(*ret, "width", G_TYPE_INT, w, "height", G_TYPE_INT, h, NULL);
    if (gst_structure_get_fraction(s, "framerate", &num, &den) && num > 0)
      gst_caps_set_simple(*ret, "framerate", GST_TYPE_FRACTION, num, den, NULL);
  }
  if (in) gst_caps_unref(in);
  return GST_FLOW_OK;
}

static gboolean Start(GstAggregator *agg) {
  GstArucoStereo *self = GST_ARUCO_STEREO(agg);
  State *st = self->state;
  GST_OBJECT_LOCK(self);
  st->dirty = true;
  GST_OBJECT_UNLOCK(self);
  if (!st->stereo.Start(agg,
                        "the 'calibration' property names a stereo calibration YAML "
                        "(M1 D1 M2 D2 R T image_width image_height)"))
    return FALSE;
  st->warned_bad_frame[0] = st->warned_bad_frame[1] = false;
  st->eos_reported = false;
  st->last_out_pts = GST_CLOCK_TIME_NONE;
  st->sequence = 0;
  st->stats_since = GST_CLOCK_TIME_NONE;
  st->window.Reset();
  st->pairs = st->singles = 0;
  if (!EnsureDetector(self, true)) return FALSE;
  UpdateLatency(self);
  return TRUE;
}

static gboolean gst_aruco_stereo_stop(GstAggregator *agg) {
  GstArucoStereo *self = GST_ARUCO_STEREO(agg);
  self->state->detector.reset();
  self->state->stereo.Stop();
  return TRUE;
}

static GstFlowReturn gst_aruco_stereo_flush(GstAggregator *agg) {
  GstArucoStereo *self = GST_ARUCO_STEREO(agg);
  State *st = self->state;
  st->stereo.Flush();
  st->eos_reported = false;
  if (st->detector) st->detector->ResetTracking();
  return GST_FLOW_OK;
}

static void gst_aruco_stereo_set_property(GObject *object, guint prop_id, const GValue *value,
                                          GParamSpec *pspec) {
  GstArucoStereo *self = GST_ARUCO_STEREO(object);
  State *st = self->state;
  bool latency = false;
  GST_OBJECT_LOCK(self);
  sg::DetectorConfig &c = st->config;
  switch (prop_id) {
    case PROP_DICTIONARY: {  // checked when the detectors are (re)built
      const char *s = g_value_get_string(value);
      st->dictionary = s ? s : "DICT_4X4_50";
      break;
    }
    case PROP_IDS: {
      const char *s = g_value_get_string(value);
      st->ids = s ? s : "";
      break;
    }
    case PROP_TOLERANCE:
      st->stereo.tolerance = g_value_get_uint64(value);
      latency = true;
      break;
    case PROP_CORNER_REFINEMENT:
      c.refinement = static_cast<sg::CornerRefinement>(g_value_get_enum(value));
      break;
    case PROP_CALIBRATION: {
      const char *s = g_value_get_string(value);
      st->stereo.calibration_path = s ? s : "";
      break;
    }
    case PROP_TRACKING:
      c.tracking = g_value_get_boolean(value);
      break;
    case PROP_ROI_MARGIN:
      c.roi_margin_px = g_value_get_double(value);
      break;
    case PROP_MIN_MARKER_SIZE:
      c.min_marker_px = g_value_get_double(value);
      break;
    case PROP_THRESHOLD_WINDOW:
      c.threshold_window = g_value_get_int(value);  // odd >= 3 or 0, checked on rebuild
      break;
    case PROP_ARUCO3:
      c.aruco3 = g_value_get_boolean(value);
      break;
    case PROP_FALLBACK:
      c.fallback = g_value_get_boolean(value);
      break;
    case PROP_PROCESSING_LATENCY:
      st->processing_latency = g_value_get_uint64(value);
      latency = true;
      break;
    case PROP_STATS_INTERVAL:
      st->stats_interval_ms = g_value_get_uint(value);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec);
      break;
  }
  // A detector setting: rebuild the detectors before the next pair.
  if (!latency && prop_id != PROP_STATS_INTERVAL) st->dirty = true;
  GST_OBJECT_UNLOCK(self);
  if (latency) UpdateLatency(self);
}

static void gst_aruco_stereo_get_property(GObject *object, guint prop_id, GValue *value,
                                          GParamSpec *pspec) {
  GstArucoStereo *self = GST_ARUCO_STEREO(object);
  State *st = self->state;
  GST_OBJECT_LOCK(self);
  const sg::DetectorConfig &c = st->config;
  switch (prop_id) {
    case PROP_DICTIONARY:
      g_value_set_string(value, st->dictionary.c_str());
      break;
    case PROP_IDS:
      g_value_set_string(value, st->ids.c_str());
      break;
    case PROP_TOLERANCE:
      g_value_set_uint64(value, st->stereo.tolerance);
      break;
    case PROP_CORNER_REFINEMENT:
      g_value_set_enum(value, static_cast<gint>(c.refinement));
      break;
    case PROP_CALIBRATION:
      g_value_set_string(value, st->stereo.calibration_path.c_str());
      break;
    case PROP_TRACKING:
      g_value_set_boolean(value, c.tracking);
      break;
    case PROP_ROI_MARGIN:
      g_value_set_double(value, c.roi_margin_px);
      break;
    case PROP_MIN_MARKER_SIZE:
      g_value_set_double(value, c.min_marker_px);
      break;
    case PROP_THRESHOLD_WINDOW:
      g_value_set_int(value, c.threshold_window);
      break;
    case PROP_ARUCO3:
      g_value_set_boolean(value, c.aruco3);
      break;
    case PROP_FALLBACK:
      g_value_set_boolean(value, c.fallback);
      break;
    case PROP_PROCESSING_LATENCY:
      g_value_set_uint64(value, st->processing_latency);
      break;
    case PROP_STATS_INTERVAL:
      g_value_set_uint(value, st->stats_interval_ms);
      break;
    case PROP_PAIRS:
      g_value_set_uint64(value, st->pairs.load());
      break;
    case PROP_SINGLE_VIEWS:
      g_value_set_uint64(value, st->singles.load());
      break;
    case PROP_DROPPED_LEFT:
      g_value_set_uint64(value, st->stereo.dropped[0].load());
      break;
    case PROP_DROPPED_RIGHT:
      g_value_set_uint64(value, st->stereo.dropped[1].load());
      break;
    case PROP_TIMEOUTS:
      g_value_set_uint64(value, st->stereo.timeouts.load());
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec);
      break;
  }
  GST_OBJECT_UNLOCK(self);
}

static void gst_aruco_stereo_finalize(GObject *object) {
  GstArucoStereo *self = GST_ARUCO_STEREO(object);
  delete self->state;
  self->state = nullptr;
  G_OBJECT_CLASS(parent_class)->finalize(object);
}

static void gst_aruco_stereo_class_init(GstArucoStereoClass *klass) {
  GObjectClass *gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass *element_class = GST_ELEMENT_CLASS(klass);
  GstAggregatorClass *agg_class = GST_AGGREGATOR_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(gst_aruco_stereo_debug, "arucostereo", 0,
                          "stereo ArUco marker detection");

  gobject_class->set_property = gst_aruco_stereo_set_property;
  gobject_class->get_property = gst_aruco_stereo_get_property;
  gobject_class->finalize = gst_aruco_stereo_finalize;

  const auto rw = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS |
                                           GST_PARAM_MUTABLE_PLAYING);
  const auto ro = static_cast<GParamFlags>(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS);
  // The detector's own defaults, so that gst-inspect and a new element cannot disagree.
  const sg::DetectorConfig d;
  g_object_class_install_property(
      gobject_class, PROP_DICTIONARY,
      g_param_spec_string("dictionary", "Dictionary",
                          "OpenCV predefined ArUco dictionary (e.g. DICT_4X4_50, DICT_6X6_250)",
                          d.dictionary.c_str(), rw));
  g_object_class_install_property(
      gobject_class, PROP_IDS,
      g_param_spec_string("ids", "Accepted ids",
                          "Comma-separated marker ids to report (e.g. \"1,2,3\"); empty = all", "",
                          rw));
  g_object_class_install_property(
      gobject_class, PROP_TOLERANCE,
      g_param_spec_uint64("tolerance", "Tolerance",
                          "Largest running-time difference of two frames that form a pair (ns); "
                          "keep it below half the frame period",
                          0, G_MAXUINT64, SgStereoInput::kDefaultTolerance, rw));
  g_object_class_install_property(
      gobject_class, PROP_CORNER_REFINEMENT,
      g_param_spec_enum("corner-refinement", "Corner refinement", "Sub-pixel corner method",
                        GST_TYPE_ARUCO_STEREO_CORNER_REFINEMENT, static_cast<gint>(d.refinement),
                        rw));
  g_object_class_install_property(
      gobject_class, PROP_CALIBRATION,
      g_param_spec_string("calibration", "Calibration",
                          "Stereo calibration YAML (optional): edge lines are fitted in "
                          "undistorted coordinates and the image size is checked",
                          "",
                          static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS |
                                                   GST_PARAM_MUTABLE_READY)));
  g_object_class_install_property(
      gobject_class, PROP_TRACKING,
      g_param_spec_boolean("tracking", "Tracking",
                           "Search a region around the last detection first (full frame when "
                           "the marker is lost)",
                           d.tracking, rw));
  g_object_class_install_property(
      gobject_class, PROP_ROI_MARGIN,
      g_param_spec_double("roi-margin", "ROI margin",
                          "Tracking region = last markers' box + half a marker side + this (px)", 0,
                          10000, d.roi_margin_px, rw));
  g_object_class_install_property(
      gobject_class, PROP_MIN_MARKER_SIZE,
      g_param_spec_double("min-marker-size", "Minimum marker size",
                          "Smallest marker side accepted (px), smaller candidates are ignored; "
                          "0 = 2 % of the image's larger side (38 px at 1920x1200), at least 8",
                          0, 10000, d.min_marker_px, rw));
  g_object_class_install_property(
      gobject_class, PROP_THRESHOLD_WINDOW,
      g_param_spec_int("threshold-window", "Threshold window",
                       "The one adaptive-threshold window (px, odd); 0 = OpenCV's 3..23 sweep", 0,
                       255, d.threshold_window, rw));
  g_object_class_install_property(
      gobject_class, PROP_ARUCO3,
      g_param_spec_boolean("aruco3", "ArUco3", "Use OpenCV's fast ArUco3 detection", d.aruco3, rw));
  g_object_class_install_property(
      gobject_class, PROP_FALLBACK,
      g_param_spec_boolean(
          "fallback", "Fall-back",
          "Where the fast search of the full frame finds fewer markers than the frame before (or "
          "none), search again with OpenCV's standard detector (no ArUco3, its 3..23 px "
          "threshold sweep) and add what it finds; after one that adds nothing, the next waits "
          "10 frames",
          d.fallback, rw));
  g_object_class_install_property(
      gobject_class, PROP_PROCESSING_LATENCY,
      g_param_spec_uint64("processing-latency", "Processing latency",
                          "Detection time reserved for one pair, added to the reported latency "
                          "together with the tolerance (ns)",
                          0, G_MAXUINT64, kDefaultProcessingLatency, rw));
  g_object_class_install_property(
      gobject_class, PROP_STATS_INTERVAL,
      g_param_spec_uint("stats-interval", "Stats interval",
                        "Post an 'arucostereo-stats' element message this often (ms of running "
                        "time, 0 = only at EOS)",
                        0, G_MAXUINT, kDefaultStatsInterval, rw));
  g_object_class_install_property(
      gobject_class, PROP_PAIRS,
      g_param_spec_uint64("pairs", "Pairs", "Pairs sent with both views", 0, G_MAXUINT64, 0, ro));
  g_object_class_install_property(
      gobject_class, PROP_SINGLE_VIEWS,
      g_param_spec_uint64("single-views", "Single views",
                          "Pairs sent with one view absent (live timeout or EOS on one pad)", 0,
                          G_MAXUINT64, 0, ro));
  g_object_class_install_property(
      gobject_class, PROP_DROPPED_LEFT,
      g_param_spec_uint64("dropped-left", "Dropped left",
                          "Left frames dropped: no partner within tolerance, late or untimed", 0,
                          G_MAXUINT64, 0, ro));
  g_object_class_install_property(
      gobject_class, PROP_DROPPED_RIGHT,
      g_param_spec_uint64("dropped-right", "Dropped right",
                          "Right frames dropped: no partner within tolerance, late or untimed", 0,
                          G_MAXUINT64, 0, ro));
  g_object_class_install_property(
      gobject_class, PROP_TIMEOUTS,
      g_param_spec_uint64("timeouts", "Timeouts", "Live timeouts (a camera did not deliver)", 0,
                          G_MAXUINT64, 0, ro));

  SgStereoInput::AddPadTemplates(element_class);
  gst_element_class_add_static_pad_template_with_gtype(element_class, &src_template,
                                                       GST_TYPE_AGGREGATOR_PAD);
  gst_element_class_set_static_metadata(
      element_class, "ArUco stereo detector", "Filter/Analyzer/Video",
      "Pairs two GRAY8 camera streams by running time and detects ArUco markers with "
      "unbiased sub-pixel corners in both views (application/x-aruco-stereo)",
      "sensorguide");

  // C++ exceptions in the vfuncs become element errors (SG_GUARDED).
  agg_class->aggregate = SG_GUARDED(Aggregate, GST_FLOW_ERROR);
  agg_class->sink_event = SG_GUARDED(SinkEvent, FALSE);
  agg_class->sink_query = SG_GUARDED(SinkQuery, FALSE);
  agg_class->update_src_caps = GST_DEBUG_FUNCPTR(gst_aruco_stereo_update_src_caps);
  agg_class->start = SG_GUARDED(Start, FALSE);
  agg_class->stop = GST_DEBUG_FUNCPTR(gst_aruco_stereo_stop);
  agg_class->flush = GST_DEBUG_FUNCPTR(gst_aruco_stereo_flush);
  agg_class->get_next_time = gst_aggregator_simple_get_next_time;

  gst_type_mark_as_plugin_api(GST_TYPE_ARUCO_STEREO_CORNER_REFINEMENT,
                              static_cast<GstPluginAPIFlags>(0));
}

static void gst_aruco_stereo_init(GstArucoStereo *self) {
  self->state = new State();
  self->state->stereo.Init(GST_AGGREGATOR(self));
}
