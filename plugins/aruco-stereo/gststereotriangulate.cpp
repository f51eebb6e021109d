/**
 * SECTION:element-stereotriangulate
 * @title: stereotriangulate
 *
 * Turns the marker corners seen by both cameras of a calibrated stereo pair
 * (`application/x-aruco-stereo`, from arucostereo) into the 6-DoF pose of the tracked body in the
 * left camera frame (`application/x-marker-pose`): position in mm, orientation as a unit
 * quaternion, a 6x6 covariance (mm², deg²), the 3-D fit residual (mm) and the reprojection error
 * (px). Every visible marker of the body joins one fit. One pose leaves per input buffer, also
 * when no pose could be measured: then valid is FALSE and the flags say why (no marker, one view
 * only, too few points, degenerate geometry, residual or reprojection error over the threshold,
 * or the two views disagree).
 *
 * The views' consistency gate: with `method=kabsch` the reprojection error's sum of squares over
 * `corner-sigma`² is a chi-square variable for a clean pair (degrees of freedom: 4 per corner
 * minus the pose and the markers' scales); a pose beyond the bound that a clean pair exceeds
 * with probability `consistency-gate` is rejected with the flag "views disagree" and counted in
 * `views-disagree`. That is what a pair whose two frames show different instants of a moving
 * marker looks like: each view alone fits a marker, the two do not fit one pose.
 *
 * `method=kabsch` (default): corners triangulated (DLT, refined on the reprojection error),
 * Kabsch fit of the body's model corners, then a Levenberg-Marquardt refinement of the pose on
 * the reprojection error in both views. `method=seed`: the seed's midpoint triangulation and
 * 3-point axes on one marker, kept for comparison.
 *
 * Engine: lib/geometry/stereo_tracker.h; tests: tests/elements/test_stereotriangulate.cpp.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 arucostereo name=det ! stereotriangulate \
 *     calibration=data/virtual-cell/calibration.yml marker-size=50 ! posesink location=pose.csv \
 *   virtualrigsrc camera=left ! det.sink_left   virtualrigsrc camera=right ! det.sink_right
 * ]|
 */
#ifdef HAVE_CONFIG_H
#include "config.h"
#endif

#include "gststereotriangulate.h"

#include <string>

#include "core/data_path.h"
#include "core/wire.h"
#include "geometry/stereo_tracker.h"
#include "sgerror.h"
#include "sgposequery.h"

GST_DEBUG_CATEGORY_STATIC(gst_stereo_triangulate_debug);
#define GST_CAT_DEFAULT gst_stereo_triangulate_debug

#define DEFAULT_CALIBRATION (sg::DataFile("data/virtual-cell/calibration.yml").c_str())
#define DEFAULT_MARKER_SIZE 50.0
#define DEFAULT_MARKER_ID -1
#define DEFAULT_METHOD GST_STEREO_TRIANGULATE_METHOD_KABSCH
// The tracker's own defaults, so that gst-inspect and the engine cannot disagree.
#define DEFAULT_MAX_RESIDUAL (sg::TrackerParams().max_residual_mm)
#define DEFAULT_MAX_REPROJECTION (sg::TrackerParams().max_reproj_px)
#define DEFAULT_CORNER_SIGMA (sg::TrackerParams().corner_sigma_px)
#define DEFAULT_CONSISTENCY_GATE (sg::TrackerParams().consistency_p)

typedef enum {
  GST_STEREO_TRIANGULATE_METHOD_SEED = 0,
  GST_STEREO_TRIANGULATE_METHOD_KABSCH = 1,
} GstStereoTriangulateMethod;

enum {
  PROP_0,
  PROP_CALIBRATION,
  PROP_MARKER_SIZE,
  PROP_MARKER_ID,
  PROP_BODY,
  PROP_METHOD,
  PROP_MAX_RESIDUAL,
  PROP_MAX_REPROJECTION,
  PROP_CORNER_SIGMA,
  PROP_CONSISTENCY_GATE,
  PROP_POSES,
  PROP_REJECTED,
  PROP_BAD_BUFFERS,
  PROP_VIEWS_DISAGREE,
};

struct _GstStereoTriangulate {
  GstElement parent;
  GstPad *sinkpad, *srcpad;

  // Properties, under the object lock.
  gchar *calibration;
  gdouble marker_size;
  gint marker_id;
  gchar *body;
  GstStereoTriangulateMethod method;
  gdouble max_residual;
  gdouble max_reprojection;
  gdouble corner_sigma;
  gdouble consistency_gate;
  guint64 poses, rejected, bad_buffers, views_disagree;

  // Streaming state.
  gint caps_width, caps_height;  // from the caps, 0 = not given
  gint checked_width, checked_height;

  sg::StereoTrackerSession *session;  // made in _init, deleted in _finalize
};

static GstStaticPadTemplate sink_template = GST_STATIC_PAD_TEMPLATE(
    "sink", GST_PAD_SINK, GST_PAD_ALWAYS, GST_STATIC_CAPS("application/x-aruco-stereo"));
static GstStaticPadTemplate src_template = GST_STATIC_PAD_TEMPLATE(
    "src", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS("application/x-marker-pose"));

#define gst_stereo_triangulate_parent_class parent_class
G_DEFINE_TYPE(GstStereoTriangulate, gst_stereo_triangulate, GST_TYPE_ELEMENT);
GST_ELEMENT_REGISTER_DEFINE_WITH_CODE(stereotriangulate, "stereotriangulate", GST_RANK_NONE,
                                      GST_TYPE_STEREO_TRIANGULATE,
                                      GST_DEBUG_CATEGORY_INIT(gst_stereo_triangulate_debug,
                                                              "stereotriangulate", 0,
                                                              "stereo marker pose"));

static GType gst_stereo_triangulate_method_get_type(void) {
  static GType type = 0;
  static const GEnumValue values[] = {
      {GST_STEREO_TRIANGULATE_METHOD_SEED, "The seed's midpoint triangulation and 3-point axes",
       "seed"},
      {GST_STEREO_TRIANGULATE_METHOD_KABSCH,
       "All markers: DLT, Kabsch fit, reprojection refinement", "kabsch"},
      {0, NULL, NULL},
  };
  if (g_once_init_enter(&type)) {
    GType t = g_enum_register_static("GstStereoTriangulateMethod", values);
    g_once_init_leave(&type, t);
  }
  return type;
}

static void gst_stereo_triangulate_set_property(GObject *object, guint prop_id, const GValue *value,
                                                GParamSpec *pspec);
static void gst_stereo_triangulate_get_property(GObject *object, guint prop_id, GValue *value,
                                                GParamSpec *pspec);
static void gst_stereo_triangulate_finalize(GObject *object);
static GstStateChangeReturn gst_stereo_triangulate_change_state(GstElement *element,
                                                                GstStateChange transition);
static gboolean gst_stereo_triangulate_sink_event(GstPad *pad, GstObject *parent, GstEvent *event);
static GstFlowReturn gst_stereo_triangulate_chain(GstPad *pad, GstObject *parent, GstBuffer *buf);

static void gst_stereo_triangulate_class_init(GstStereoTriangulateClass *klass) {
  GObjectClass *gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass *element_class = GST_ELEMENT_CLASS(klass);

  gobject_class->set_property = gst_stereo_triangulate_set_property;
  gobject_class->get_property = gst_stereo_triangulate_get_property;
  gobject_class->finalize = gst_stereo_triangulate_finalize;

  const GParamFlags rw_ready =
      (GParamFlags)(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_READY);
  const GParamFlags rw_playing =
      (GParamFlags)(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_PLAYING);
  const GParamFlags ro = (GParamFlags)(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS);

  g_object_class_install_property(
      gobject_class, PROP_CALIBRATION,
      g_param_spec_string("calibration", "Calibration",
                          "Stereo calibration YAML (OpenCV stereo_calib names: image_width, "
                          "image_height, M1 D1 M2 D2 R T, T in mm)",
                          DEFAULT_CALIBRATION, rw_ready));
  g_object_class_install_property(
      gobject_class, PROP_MARKER_SIZE,
      g_param_spec_double("marker-size", "Marker size",
                          "Edge of the single tracked marker's black square (mm); ignored when "
                          "body is set",
                          0.001, 10000.0, DEFAULT_MARKER_SIZE, rw_ready));
  g_object_class_install_property(
      gobject_class, PROP_MARKER_ID,
      g_param_spec_int("marker-id", "Marker id",
                       "Id of the single tracked marker, -1 = any (the largest visible one); "
                       "ignored when body is set",
                       -1, G_MAXINT, DEFAULT_MARKER_ID, rw_ready));
  g_object_class_install_property(
      gobject_class, PROP_BODY,
      g_param_spec_string("body", "Body",
                          "Marker body YAML (several markers on one rigid tool: ids, sizes in mm, "
                          "poses); unset = a single marker of marker-size",
                          NULL, rw_ready));
  g_object_class_install_property(
      gobject_class, PROP_METHOD,
      g_param_spec_enum("method", "Method", "Pose estimation method",
                        gst_stereo_triangulate_method_get_type(), DEFAULT_METHOD, rw_ready));
  g_object_class_install_property(
      gobject_class, PROP_MAX_RESIDUAL,
      g_param_spec_double("max-residual", "Maximum residual",
                          "Reject a pose whose RMS 3-D fit residual exceeds this (mm), 0 = off", 0,
                          G_MAXDOUBLE, DEFAULT_MAX_RESIDUAL, rw_playing));
  g_object_class_install_property(
      gobject_class, PROP_MAX_REPROJECTION,
      g_param_spec_double("max-reprojection", "Maximum reprojection error",
                          "Reject a pose whose RMS reprojection error exceeds this (px), 0 = off",
                          0, G_MAXDOUBLE, DEFAULT_MAX_REPROJECTION, rw_playing));
  g_object_class_install_property(
      gobject_class, PROP_CORNER_SIGMA,
      g_param_spec_double("corner-sigma", "Corner sigma",
                          "Expected corner noise (px): the smallest noise the pose covariance "
                          "assumes",
                          0.0, 100.0, DEFAULT_CORNER_SIGMA, rw_ready));
  g_object_class_install_property(
      gobject_class, PROP_CONSISTENCY_GATE,
      g_param_spec_double("consistency-gate", "Consistency gate",
                          "Reject a pose whose reprojection error a clean pair with corner noise "
                          "corner-sigma exceeds with this probability (chi-square test; "
                          "flag 'views disagree'), 0 = off",
                          0.0, 1.0, DEFAULT_CONSISTENCY_GATE, rw_playing));
  g_object_class_install_property(
      gobject_class, PROP_POSES,
      g_param_spec_uint64("poses", "Poses", "Poses output since start (valid or not)", 0,
                          G_MAXUINT64, 0, ro));
  g_object_class_install_property(
      gobject_class, PROP_REJECTED,
      g_param_spec_uint64("rejected", "Rejected", "Invalid poses output since start", 0,
                          G_MAXUINT64, 0, ro));
  g_object_class_install_property(
      gobject_class, PROP_BAD_BUFFERS,
      g_param_spec_uint64("bad-buffers", "Bad buffers",
                          "Input buffers that could not be decoded since start, each output as an "
                          "invalid pose (count)",
                          0, G_MAXUINT64, 0, ro));
  g_object_class_install_property(
      gobject_class, PROP_VIEWS_DISAGREE,
      g_param_spec_uint64("views-disagree", "Views disagree",
                          "Poses rejected by the consistency gate since start (count)", 0,
                          G_MAXUINT64, 0, ro));

  gst_element_class_add_static_pad_template(element_class, &sink_template);
  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_element_class_set_static_metadata(
      element_class, "Stereo marker triangulation", "Filter/Analyzer",
      "Pose of a marker body (mm, quaternion, covariance) from both views' ArUco corners",
      "sensorguide");
  element_class->change_state = GST_DEBUG_FUNCPTR(gst_stereo_triangulate_change_state);
  gst_type_mark_as_plugin_api(gst_stereo_triangulate_method_get_type(), (GstPluginAPIFlags)0);
}

static void gst_stereo_triangulate_init(GstStereoTriangulate *self) {
  self->sinkpad = gst_pad_new_from_static_template(&sink_template, "sink");
  gst_pad_set_chain_function(self->sinkpad, GST_DEBUG_FUNCPTR(gst_stereo_triangulate_chain));
  gst_pad_set_event_function(self->sinkpad, GST_DEBUG_FUNCPTR(gst_stereo_triangulate_sink_event));
  gst_element_add_pad(GST_ELEMENT(self), self->sinkpad);
  self->srcpad = gst_pad_new_from_static_template(&src_template, "src");
  gst_pad_use_fixed_caps(self->srcpad);
  gst_element_add_pad(GST_ELEMENT(self), self->srcpad);

  self->calibration = g_strdup(DEFAULT_CALIBRATION);
  self->marker_size = DEFAULT_MARKER_SIZE;
  self->marker_id = DEFAULT_MARKER_ID;
  self->body = NULL;
  self->method = DEFAULT_METHOD;
  self->max_residual = DEFAULT_MAX_RESIDUAL;
  self->max_reprojection = DEFAULT_MAX_REPROJECTION;
  self->corner_sigma = DEFAULT_CORNER_SIGMA;
  self->consistency_gate = DEFAULT_CONSISTENCY_GATE;
  self->session = new sg::StereoTrackerSession();
}

static void gst_stereo_triangulate_finalize(GObject *object) {
  GstStereoTriangulate *self = GST_STEREO_TRIANGULATE(object);
  delete self->session;
  self->session = NULL;
  g_free(self->calibration);
  g_free(self->body);
  G_OBJECT_CLASS(parent_class)->finalize(object);
}

static void gst_stereo_triangulate_set_property(GObject *object, guint prop_id, const GValue *value,
                                                GParamSpec *pspec) {
  GstStereoTriangulate *self = GST_STEREO_TRIANGULATE(object);
  GST_OBJECT_LOCK(self);
  switch (prop_id) {
    case PROP_CALIBRATION:
      g_free(self->calibration);
      self->calibration = g_value_dup_string(value);
      break;
    case PROP_MARKER_SIZE:
      self->marker_size = g_value_get_double(value);
      break;
    case PROP_MARKER_ID:
      self->marker_id = g_value_get_int(value);
      break;
    case PROP_BODY:
      g_free(self->body);
      self->body = g_value_dup_string(value);
      break;
    case PROP_METHOD:
      self->method = (GstStereoTriangulateMethod)g_value_get_enum(value);
      break;
    case PROP_MAX_RESIDUAL:
      self->max_residual = g_value_get_double(value);
      break;
    case PROP_MAX_REPROJECTION:
      self->max_reprojection = g_value_get_double(value);
      break;
    case PROP_CORNER_SIGMA:
      self->corner_sigma = g_value_get_double(value);
      break;
    case PROP_CONSISTENCY_GATE:
      self->consistency_gate = g_value_get_double(value);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec);
      break;
  }
  GST_OBJECT_UNLOCK(self);
}

static void gst_stereo_triangulate_get_property(GObject *object, guint prop_id, GValue *value,
                                                GParamSpec *pspec) {
  GstStereoTriangulate *self = GST_STEREO_TRIANGULATE(object);
  GST_OBJECT_LOCK(self);
  switch (prop_id) {
    case PROP_CALIBRATION:
      g_value_set_string(value, self->calibration);
      break;
    case PROP_MARKER_SIZE:
      g_value_set_double(value, self->marker_size);
      break;
    case PROP_MARKER_ID:
      g_value_set_int(value, self->marker_id);
      break;
    case PROP_BODY:
      g_value_set_string(value, self->body);
      break;
    case PROP_METHOD:
      g_value_set_enum(value, self->method);
      break;
    case PROP_MAX_RESIDUAL:
      g_value_set_double(value, self->max_residual);
      break;
    case PROP_MAX_REPROJECTION:
      g_value_set_double(value, self->max_reprojection);
      break;
    case PROP_CORNER_SIGMA:
      g_value_set_double(value, self->corner_sigma);
      break;
    case PROP_CONSISTENCY_GATE:
      g_value_set_double(value, self->consistency_gate);
      break;
    case PROP_VIEWS_DISAGREE:
      g_value_set_uint64(value, self->views_disagree);
      break;
    case PROP_POSES:
      g_value_set_uint64(value, self->poses);
      break;
    case PROP_REJECTED:
      g_value_set_uint64(value, self->rejected);
      break;
    case PROP_BAD_BUFFERS:
      g_value_set_uint64(value, self->bad_buffers);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec);
      break;
  }
  GST_OBJECT_UNLOCK(self);
}

// Loads the calibration and the body; posts an error naming the file and what to do.
static gboolean gst_stereo_triangulate_start(GstStereoTriangulate *self) {
  sg::StereoTrackerSession::Settings st;
  GST_OBJECT_LOCK(self);
  st.calibration_path = self->calibration ? self->calibration : "";
  st.body_path = self->body ? self->body : "";
  st.marker_size_mm = self->marker_size;
  st.marker_id = self->marker_id;
  st.params.method = self->method == GST_STEREO_TRIANGULATE_METHOD_SEED ? sg::PoseMethod::kSeed
                                                                        : sg::PoseMethod::kKabsch;
  st.params.max_residual_mm = self->max_residual;
  st.params.max_reproj_px = self->max_reprojection;
  st.params.corner_sigma_px = self->corner_sigma;
  st.params.consistency_p = self->consistency_gate;
  self->poses = self->rejected = self->bad_buffers = self->views_disagree = 0;
  GST_OBJECT_UNLOCK(self);
  self->caps_width = self->caps_height = 0;
  self->checked_width = self->checked_height = -1;
  try {
    self->session->Start(st);
  } catch (const sg::CalibrationError &e) {
    SG_ELEMENT_EXCEPTION(self, e, "Cannot use the stereo calibration",
                         "Set the 'calibration' property to a stereo calibration YAML "
                         "(stereo-calibrate --output writes one).");
    return FALSE;
  } catch (const sg::BodyError &e) {
    SG_ELEMENT_EXCEPTION(self, e, "Cannot use the marker body",
                         "Set 'body' to a marker body YAML, or leave it unset and set "
                         "'marker-size' for a single marker.");
    return FALSE;
  } catch (const std::exception &e) {
    SG_ELEMENT_EXCEPTION(self, e, NULL, NULL);
    return FALSE;
  }
  GST_INFO_OBJECT(self, "started: calibration %s, %s, method %s", st.calibration_path.c_str(),
                  st.body_path.empty() ? "single marker" : st.body_path.c_str(),
                  sg::PoseMethodName(st.params.method));
  return TRUE;
}

static GstStateChangeReturn gst_stereo_triangulate_change_state(GstElement *element,
                                                                GstStateChange transition) {
  GstStereoTriangulate *self = GST_STEREO_TRIANGULATE(element);
  if (transition == GST_STATE_CHANGE_READY_TO_PAUSED && !gst_stereo_triangulate_start(self))
    return GST_STATE_CHANGE_FAILURE;
  GstStateChangeReturn ret = GST_ELEMENT_CLASS(parent_class)->change_state(element, transition);
  if (transition == GST_STATE_CHANGE_PAUSED_TO_READY) self->session->Stop();
  return ret;
}

// FALSE (and an element error) when the stream's image size is not the calibration's.
static gboolean gst_stereo_triangulate_check_size(GstStereoTriangulate *self, int width, int height,
                                                  const char *where) {
  if (width == self->checked_width && height == self->checked_height) return TRUE;
  const std::string why = self->session->CheckImageSize(width, height);
  if (!why.empty()) {
    gchar *calib = NULL;
    g_object_get(self, "calibration", &calib, NULL);
    GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("Wrong calibration for this stream: %s", why.c_str()),
                      ("%s; calibration file %s: use the calibration of these cameras at this "
                       "resolution",
                       where, calib ? calib : "(none)"));
    g_free(calib);
    return FALSE;
  }
  self->checked_width = width;
  self->checked_height = height;
  return TRUE;
}

static gboolean gst_stereo_triangulate_sink_event(GstPad *pad, GstObject *parent, GstEvent *event) {
  GstStereoTriangulate *self = GST_STEREO_TRIANGULATE(parent);
  if (GST_EVENT_TYPE(event) != GST_EVENT_CAPS) return gst_pad_event_default(pad, parent, event);

  GstCaps *caps;
  gst_event_parse_caps(event, &caps);
  const GstStructure *s = gst_caps_get_structure(caps, 0);
  gint w = 0, h = 0;
  gst_structure_get_int(s, "width", &w);
  gst_structure_get_int(s, "height", &h);
  self->caps_width = w;
  self->caps_height = h;
  if ((w || h) && !gst_stereo_triangulate_check_size(self, w, h, "caps")) {
    gst_event_unref(event);
    return FALSE;
  }
  GstCaps *out = gst_caps_new_empty_simple(sg::kMarkerPoseCaps);
  gint num, den;
  if (gst_structure_get_fraction(s, "framerate", &num, &den))
    gst_caps_set_simple(out, "framerate", GST_TYPE_FRACTION, num, den, NULL);
  gst_event_unref(event);
  gboolean ok = gst_pad_push_event(self->srcpad, gst_event_new_caps(out));
  gst_caps_unref(out);
  return ok;
}

static GstFlowReturn gst_stereo_triangulate_chain(GstPad *, GstObject *parent, GstBuffer *buf) {
  GstStereoTriangulate *self = GST_STEREO_TRIANGULATE(parent);
  sg::MarkerPose pose;
  GstMapInfo map;
  if (!gst_buffer_map(buf, &map, GST_MAP_READ)) {
    gst_buffer_unref(buf);
    GST_ELEMENT_ERROR(self, STREAM, FAILED, ("Cannot map the input buffer"), (NULL));
    return GST_FLOW_ERROR;
  }
  const bool gap = map.size == 0 && GST_BUFFER_FLAG_IS_SET(buf, GST_BUFFER_FLAG_GAP);
  sg::StereoObservation obs;
  std::string error;
  bool decoded = gap || sg::Decode(map.data, map.size, &obs, &error);
  gst_buffer_unmap(buf, &map);
  // A payload whose image size contradicts the (checked) caps is bad data, not a setup error.
  if (decoded && !gap && self->caps_width && (obs.width || obs.height) &&
      (int(obs.width) != self->caps_width || int(obs.height) != self->caps_height)) {
    error = "image size " + std::to_string(obs.width) + "x" + std::to_string(obs.height) +
            " is not the caps' " + std::to_string(self->caps_width) + "x" +
            std::to_string(self->caps_height);
    decoded = false;
  }
  // Bad data is an invalid pose at the buffer's time (DESIGN.md "Safety"): the robot side halts
  // as for a lost marker, and rsisink goes on answering.
  if (!decoded)
    SG_BAD_INPUT(self, &self->bad_buffers, "application/x-aruco-stereo buffer", error, buf);
  if (gap || !decoded) {  // nothing seen, the pose is invalid
    obs = sg::StereoObservation();
    const GstClockTime pts = GST_BUFFER_PTS(buf);
    obs.pts_ns = GST_CLOCK_TIME_IS_VALID(pts) ? pts : 0;
    obs.sequence = GST_BUFFER_OFFSET(buf) != GST_BUFFER_OFFSET_NONE ? GST_BUFFER_OFFSET(buf) : 0;
  } else if (!gst_stereo_triangulate_check_size(self, obs.width, obs.height, "buffer payload")) {
    gst_buffer_unref(buf);
    return GST_FLOW_ERROR;
  }

  GST_OBJECT_LOCK(self);
  const double max_residual = self->max_residual, max_reproj = self->max_reprojection;
  const double gate = self->consistency_gate;
  GST_OBJECT_UNLOCK(self);
  if (!SG_TRY_ELEMENT(self, pose = self->session->Process(obs, max_residual, max_reproj, gate))) {
    gst_buffer_unref(buf);
    return GST_FLOW_ERROR;
  }
  GST_LOG_OBJECT(self,
                 "pair %" G_GUINT64_FORMAT
                 ": valid %d flags 0x%x residual %.4f mm reproj "
                 "%.4f px",
                 pose.sequence, pose.valid, pose.flags, pose.residual_mm, pose.reproj_px);

  std::vector<uint8_t> bytes = sg::Encode(pose);
  GstBuffer *out = gst_buffer_new_allocate(NULL, bytes.size(), NULL);
  gst_buffer_fill(out, 0, bytes.data(), bytes.size());
  gst_buffer_copy_into(out, buf,
                       (GstBufferCopyFlags)(GST_BUFFER_COPY_TIMESTAMPS | GST_BUFFER_COPY_FLAGS), 0,
                       (gsize)-1);
  gst_buffer_unref(buf);
  GST_OBJECT_LOCK(self);
  self->poses++;
  if (!pose.valid) self->rejected++;
  if (pose.flags & sg::kPoseViewsDisagree) self->views_disagree++;
  GST_OBJECT_UNLOCK(self);
  return gst_pad_push(self->srcpad, out);
}
