/**
 * SECTION:element-posefilter
 * @title: posefilter
 *
 * Filters the measured pose of the tracked body (application/x-marker-pose) into a state with
 * velocity and covariance (application/x-pose-state, one buffer per measurement), and answers the
 * "pose-at" query (plugins/common/sgposequery.h) that rsisink sends upstream every robot cycle
 * with the prediction for that running time.
 *
 * model=eskf (default): error-state Kalman filter on position and quaternion, an IMM of a quiet
 * (constant-velocity) and two moving (constant-acceleration) models, one for starts and stops,
 * one for steady motion (smooth-jerk-noise); measurements are fused at their
 * time on the cameras' frame grid (dejitter, from the caps' framerate; else at the buffer PTS),
 * outliers are gated, the prediction is damped beyond fresh-age and
 * capped at the horizon, and answers older than max-age are stale (rsisink halts the robot).
 * model=seed: the seed's nine 1-D Kalman filters, kept as the baseline (it ignores the latency and
 * changes on every query).
 *
 * Queries never wait for the streaming thread: they predict from a lock-free snapshot.
 *
 * Engine: lib/filter/pose_filter.h; tests: tests/elements/test_posefilter.cpp, tests/filter.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 ... ! stereotriangulate calibration=cal.yml marker-size=50 ! \
 *     posefilter max-age=200 ! rsisink config=rsi/sensorguide.xml
 * ]|
 */
#ifdef HAVE_CONFIG_H
#include "config.h"
#endif

#include "gstposefilter.h"

#include <string>

#include "filter/pose_filter.h"
#include "sgerror.h"
#include "sgposequery.h"

GST_DEBUG_CATEGORY_STATIC(gst_pose_filter_debug);
#define GST_CAT_DEFAULT gst_pose_filter_debug

struct _GstPoseFilter {
  GstElement parent;
  GstPad *sinkpad, *srcpad;
  GstSegment segment;
  gboolean caps_sent;
  guint64 bad_buffers;  // under the object lock
  sg::PoseFilter *filter;
};

G_DEFINE_TYPE(GstPoseFilter, gst_pose_filter, GST_TYPE_ELEMENT);
GST_ELEMENT_REGISTER_DEFINE(posefilter, "posefilter", GST_RANK_NONE, GST_TYPE_POSE_FILTER);

static GstStaticPadTemplate sink_template = GST_STATIC_PAD_TEMPLATE(
    "sink", GST_PAD_SINK, GST_PAD_ALWAYS, GST_STATIC_CAPS("application/x-marker-pose"));
static GstStaticPadTemplate src_template = GST_STATIC_PAD_TEMPLATE(
    "src", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS("application/x-pose-state"));

enum {
  PROP_0,
  PROP_MODEL,
  PROP_USE_COVARIANCE,
  PROP_REINIT_AFTER,
  PROP_DEJITTER,
  PROP_MEASUREMENTS,
  PROP_REJECTED,
  PROP_BAD_BUFFERS,
  PROP_DOUBLE_FIRST,  // the table below, in order
};

struct DoubleProp {
  const char *name, *blurb;
  double min, max;
  double sg::FilterConfig::*field;
  bool deprecated = false;  // an old name kept for pipelines that use it
};
static const DoubleProp kDoubleProps[] = {
    {"max-age", "Answers whose newest measurement is older than this are stale (invalid) (ms)", 1,
     10000, &sg::FilterConfig::max_age_ms},
    {"fresh-age",
     "Answers whose newest measurement is at most this old are fresh; beyond, the "
     "extrapolation is damped (ms)",
     0, 10000, &sg::FilterConfig::fresh_age_ms},
    {"horizon", "Longest extrapolation past the newest measurement (ms)", 0, 10000,
     &sg::FilterConfig::horizon_ms},
    {"damping", "Time constant of the velocity decay beyond fresh-age, 0 = hold (ms)", 0, 10000,
     &sg::FilterConfig::damping_ms},
    {"timing-noise",
     "eskf, with dejitter: uncertainty of a re-timed pose's time, 1 sigma: the pose is "
     "uncertain along the motion by velocity x this (ms)",
     0, 1000, &sg::FilterConfig::timing_noise_ms},
    {"position-noise", "Measurement noise when a pose has no covariance, 1 sigma per axis (mm)",
     1e-6, 1000, &sg::FilterConfig::position_noise_mm},
    {"rotation-noise", "Measurement noise when a pose has no covariance, 1 sigma per axis (deg)",
     1e-6, 180, &sg::FilterConfig::rotation_noise_deg},
    {"quiet-accel-noise",
     "eskf: white acceleration of the quiet (hand still) model, spectral density (mm/s^2/sqrt(Hz))",
     0, 1e6, &sg::FilterConfig::quiet_accel_noise},
    {"move-jerk-noise",
     "eskf: white jerk of the moving (constant-acceleration) model, spectral density "
     "(mm/s^3/sqrt(Hz))",
     0, 1e9, &sg::FilterConfig::move_jerk_noise},
    {"quiet-angular-noise",
     "eskf: white angular acceleration of the quiet model (deg/s^2/sqrt(Hz))", 0, 1e6,
     &sg::FilterConfig::quiet_angular_noise},
    {"move-angular-jerk-noise",
     "eskf: white angular jerk of the moving model, spectral density (deg/s^3/sqrt(Hz))", 0, 1e9,
     &sg::FilterConfig::move_angular_jerk_noise},
    {"smooth-jerk-noise",
     "eskf: white jerk of the smooth moving model, a third model for steady motion, spectral "
     "density, 0 = off (mm/s^3/sqrt(Hz))",
     0, 1e9, &sg::FilterConfig::smooth_jerk_noise},
    {"smooth-angular-jerk-noise",
     "eskf: white angular jerk of the smooth moving model, 0 = off (deg/s^3/sqrt(Hz))", 0, 1e9,
     &sg::FilterConfig::smooth_angular_jerk_noise},
    {"mode-sojourn", "eskf: mean time in one model before a switch, IMM prior (ms)", 1, 1e6,
     &sg::FilterConfig::mode_sojourn_ms},
    {"gate", "eskf: chi-square gate of the 6-DoF innovation, 0 = off (dimensionless)", 0, 1e6,
     &sg::FilterConfig::gate},
    {"outlier-prior",
     "eskf: prior probability that a pose is an outlier, for the mode-aware outlier test, 0 = "
     "off (probability)",
     0, 0.5, &sg::FilterConfig::outlier_prior},
    {"outlier-spread", "eskf: spread of outlier jumps in position, 1 sigma (mm)", 0.01, 1000,
     &sg::FilterConfig::outlier_sigma_mm},
    {"outlier-rotation-spread", "eskf: spread of outlier jumps in rotation, 1 sigma (deg)", 0.01,
     180, &sg::FilterConfig::outlier_sigma_deg},
    {"max-jump", "eskf: reject a pose this far from the prediction (mm)", 0, 1e6,
     &sg::FilterConfig::max_jump_mm},
    {"max-rotation-jump", "eskf: reject a pose rotated this far from the prediction (deg)", 0, 360,
     &sg::FilterConfig::max_jump_deg},
    {"reject-speed", "eskf: reject a pose implying a faster motion since the last accepted (mm/s)",
     0, 1e7, &sg::FilterConfig::reject_speed_mm_s},
    {"reject-angular-speed",
     "eskf: reject a pose implying a faster rotation since the last accepted (deg/s)", 0, 1e7,
     &sg::FilterConfig::reject_angular_speed_deg_s},
    {"seed-q-position", "seed: Q = diag(0, q) of x, y, z, added per robot request ((mm/s)^2)", 0,
     1e9, &sg::FilterConfig::seed_q_position},
    {"seed-r-position", "seed: R of x, y, z (mm^2)", 1e-12, 1e9,
     &sg::FilterConfig::seed_r_position},
    {"seed-q-angle", "seed: Q = diag(0, q) of the sine/cosine filters, per request ((1/s)^2)", 0,
     1e9, &sg::FilterConfig::seed_q_angle},
    {"seed-r-angle", "seed: R of the sine/cosine filters (dimensionless^2)", 1e-15, 1e3,
     &sg::FilterConfig::seed_r_angle},
    // rsisink's max-speed is the robot's speed limit; these were the same words for the gate.
    {"max-speed", "Deprecated: the old name of reject-speed (mm/s)", 0, 1e7,
     &sg::FilterConfig::reject_speed_mm_s, true},
    {"max-angular-speed", "Deprecated: the old name of reject-angular-speed (deg/s)", 0, 1e7,
     &sg::FilterConfig::reject_angular_speed_deg_s, true},
};
constexpr int kNumDoubleProps = sizeof(kDoubleProps) / sizeof(kDoubleProps[0]);

#define GST_TYPE_POSE_FILTER_MODEL (gst_pose_filter_model_get_type())
static GType gst_pose_filter_model_get_type(void) {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(sg::FilterModel::kSeed), "The seed's nine 1-D Kalman filters (baseline)",
       "seed"},
      {static_cast<gint>(sg::FilterModel::kEskf),
       "Error-state filter on position and quaternion, IMM quiet/moving, latency compensated",
       "eskf"},
      {0, NULL, NULL}};
  if (g_once_init_enter(&type)) {
    GType t = g_enum_register_static("GstPoseFilterModel", values);
    g_once_init_leave(&type, t);
  }
  return type;
}

static GstClockTime running_time_now(GstPoseFilter *self, GstClockTime fallback) {
  GstClock *clock = gst_element_get_clock(GST_ELEMENT(self));
  if (!clock) return fallback;
  const GstClockTime now = gst_clock_get_time(clock);
  gst_object_unref(clock);
  const GstClockTime base = gst_element_get_base_time(GST_ELEMENT(self));
  return now >= base ? now - base : fallback;
}

static GstFlowReturn gst_pose_filter_chain(GstPad *pad, GstObject *parent, GstBuffer *buf) {
  GstPoseFilter *self = GST_POSE_FILTER(parent);
  (void)pad;
  sg::MarkerPose m;
  std::string why;
  GstMapInfo map;
  bool decoded = false;
  if (gst_buffer_map(buf, &map, GST_MAP_READ)) {
    decoded = sg::Decode(map.data, map.size, &m, &why);
    gst_buffer_unmap(buf, &map);
  } else {
    why = "cannot map the buffer";
  }
  if (!decoded) {
    // Keep running: the robot side sees no new measurement and halts once the state is stale.
    SG_BAD_INPUT(self, &self->bad_buffers, "application/x-marker-pose buffer", why, buf);
    m = sg::MarkerPose{};
  }
  // Measurement time: running time of the buffer (what rsisink's queries refer to).
  if (GST_BUFFER_PTS_IS_VALID(buf)) {
    const GstClockTime rt =
        gst_segment_to_running_time(&self->segment, GST_FORMAT_TIME, GST_BUFFER_PTS(buf));
    if (GST_CLOCK_TIME_IS_VALID(rt)) m.pts_ns = rt;
  }
  if (!decoded && GST_BUFFER_OFFSET_IS_VALID(buf)) m.sequence = GST_BUFFER_OFFSET(buf);
  const GstClockTime arrival = running_time_now(self, m.pts_ns);

  sg::PoseState state;
  if (!SG_TRY_ELEMENT(self, state = self->filter->Update(m, arrival))) {
    gst_buffer_unref(buf);
    return GST_FLOW_ERROR;
  }
  GST_LOG_OBJECT(self,
                 "measurement %" GST_TIME_FORMAT " arrived %" GST_TIME_FORMAT " -> %s flags 0x%x",
                 GST_TIME_ARGS(m.pts_ns), GST_TIME_ARGS(arrival), sg::PoseStatusName(state.status),
                 state.flags);
  if (state.flags & (sg::kStateOutlierRejected | sg::kStateJumpRejected))
    GST_DEBUG_OBJECT(self, "measurement %" GST_TIME_FORMAT " rejected (flags 0x%x)",
                     GST_TIME_ARGS(m.pts_ns), state.flags);

  if (!self->caps_sent) {
    GstCaps *caps = gst_caps_new_empty_simple(sg::kPoseStateCaps);
    gst_pad_push_event(self->srcpad, gst_event_new_caps(caps));
    gst_caps_unref(caps);
    self->caps_sent = TRUE;
  }
  const std::vector<uint8_t> payload = sg::Encode(state);
  GstBuffer *out = gst_buffer_new_memdup(payload.data(), payload.size());
  gst_buffer_copy_into(out, buf, GST_BUFFER_COPY_TIMESTAMPS, 0, -1);
  gst_buffer_unref(buf);
  return gst_pad_push(self->srcpad, out);
}

static gboolean gst_pose_filter_sink_event(GstPad *pad, GstObject *parent, GstEvent *event) {
  GstPoseFilter *self = GST_POSE_FILTER(parent);
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_CAPS: {
      // The cameras' frame period for re-timing (dejitter); our output caps do not depend on
      // the input's.
      GstCaps *in_caps = nullptr;
      gst_event_parse_caps(event, &in_caps);
      gint num = 0, den = 1;
      const GstStructure *st = in_caps ? gst_caps_get_structure(in_caps, 0) : nullptr;
      const double period_ms =
          st && gst_structure_get_fraction(st, "framerate", &num, &den) && num > 0 && den > 0
              ? 1000.0 * den / num
              : 0.0;
      sg::FilterConfig c = self->filter->config();
      if (c.frame_period_ms != period_ms) {
        GST_INFO_OBJECT(self, "frame period %.3f ms (0: unknown, poses fused at their PTS)",
                        period_ms);
        c.frame_period_ms = period_ms;
        SG_TRY_ELEMENT(self, self->filter->Configure(c));
      }
      gst_event_unref(event);
      GstCaps *caps = gst_caps_new_empty_simple(sg::kPoseStateCaps);
      const gboolean ok = gst_pad_push_event(self->srcpad, gst_event_new_caps(caps));
      gst_caps_unref(caps);
      self->caps_sent = TRUE;
      return ok;
    }
    case GST_EVENT_SEGMENT:
      gst_event_copy_segment(event, &self->segment);
      if (self->segment.format != GST_FORMAT_TIME) {
        GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("posefilter needs a TIME segment"),
                          ("got a %s segment", gst_format_get_name(self->segment.format)));
        gst_event_unref(event);
        return FALSE;
      }
      break;
    case GST_EVENT_FLUSH_STOP:
      // After a seek the old motion says nothing about the new position.
      gst_segment_init(&self->segment, GST_FORMAT_TIME);
      SG_TRY_ELEMENT(self, self->filter->Reset());
      break;
    default:
      break;
  }
  return gst_pad_event_default(pad, parent, event);
}

static gboolean gst_pose_filter_src_query(GstPad *pad, GstObject *parent, GstQuery *query) {
  GstPoseFilter *self = GST_POSE_FILTER(parent);
  GstClockTime rt;
  if (sg_pose_at_query_parse_request(query, &rt)) {
    sg::PoseState s;
    if (!SG_TRY_ELEMENT(self, s = self->filter->Query(rt))) return FALSE;
    sg_pose_at_query_set_answer(query, s);
    GST_TRACE_OBJECT(self, "pose-at %" GST_TIME_FORMAT " -> %s", GST_TIME_ARGS(rt),
                     sg::PoseStatusName(s.status));
    return TRUE;
  }
  return gst_pad_query_default(pad, parent, query);
}

static GstStateChangeReturn gst_pose_filter_change_state(GstElement *element,
                                                         GstStateChange transition) {
  GstPoseFilter *self = GST_POSE_FILTER(element);
  if (transition == GST_STATE_CHANGE_READY_TO_PAUSED) {
    gst_segment_init(&self->segment, GST_FORMAT_TIME);
    self->caps_sent = FALSE;
    GST_OBJECT_LOCK(self);
    self->bad_buffers = 0;
    GST_OBJECT_UNLOCK(self);
    if (!SG_TRY_ELEMENT(self, self->filter->Reset())) return GST_STATE_CHANGE_FAILURE;
  }
  return GST_ELEMENT_CLASS(gst_pose_filter_parent_class)->change_state(element, transition);
}

static gboolean settable(GstPoseFilter *self, const GParamSpec *pspec) {
  GST_OBJECT_LOCK(self);
  const gboolean ok =
      GST_STATE(self) <= GST_STATE_READY && GST_STATE_PENDING(self) <= GST_STATE_READY;
  GST_OBJECT_UNLOCK(self);
  if (!ok)
    g_warning("posefilter: '%s' can only be changed in the NULL or READY state", pspec->name);
  return ok;
}

static void gst_pose_filter_set_property(GObject *object, guint prop_id, const GValue *value,
                                         GParamSpec *pspec) {
  GstPoseFilter *self = GST_POSE_FILTER(object);
  if (prop_id == PROP_MEASUREMENTS || prop_id == PROP_REJECTED || prop_id == PROP_BAD_BUFFERS)
    return;
  if (!settable(self, pspec)) return;
  sg::FilterConfig c = self->filter->config();
  if (prop_id == PROP_MODEL) {
    c.model = static_cast<sg::FilterModel>(g_value_get_enum(value));
  } else if (prop_id == PROP_USE_COVARIANCE) {
    c.use_measurement_covariance = g_value_get_boolean(value);
  } else if (prop_id == PROP_REINIT_AFTER) {
    c.reinit_after = static_cast<int>(g_value_get_uint(value));
  } else if (prop_id == PROP_DEJITTER) {
    c.dejitter = g_value_get_boolean(value);
  } else if (prop_id >= PROP_DOUBLE_FIRST && prop_id < PROP_DOUBLE_FIRST + kNumDoubleProps) {
    c.*(kDoubleProps[prop_id - PROP_DOUBLE_FIRST].field) = g_value_get_double(value);
  } else {
    G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec);
    return;
  }
  SG_TRY_ELEMENT(self, self->filter->Configure(c));
}

static void gst_pose_filter_get_property(GObject *object, guint prop_id, GValue *value,
                                         GParamSpec *pspec) {
  GstPoseFilter *self = GST_POSE_FILTER(object);
  const sg::FilterConfig c = self->filter->config();
  if (prop_id == PROP_MODEL) {
    g_value_set_enum(value, static_cast<gint>(c.model));
  } else if (prop_id == PROP_USE_COVARIANCE) {
    g_value_set_boolean(value, c.use_measurement_covariance);
  } else if (prop_id == PROP_REINIT_AFTER) {
    g_value_set_uint(value, static_cast<guint>(c.reinit_after));
  } else if (prop_id == PROP_DEJITTER) {
    g_value_set_boolean(value, c.dejitter);
  } else if (prop_id == PROP_MEASUREMENTS) {
    g_value_set_uint64(value, self->filter->measurements());
  } else if (prop_id == PROP_REJECTED) {
    g_value_set_uint64(value, self->filter->rejected());
  } else if (prop_id == PROP_BAD_BUFFERS) {
    GST_OBJECT_LOCK(self);
    g_value_set_uint64(value, self->bad_buffers);
    GST_OBJECT_UNLOCK(self);
  } else if (prop_id >= PROP_DOUBLE_FIRST && prop_id < PROP_DOUBLE_FIRST + kNumDoubleProps) {
    g_value_set_double(value, c.*(kDoubleProps[prop_id - PROP_DOUBLE_FIRST].field));
  } else {
    G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec);
  }
}

static void gst_pose_filter_finalize(GObject *object) {
  GstPoseFilter *self = GST_POSE_FILTER(object);
  delete self->filter;
  self->filter = nullptr;
  G_OBJECT_CLASS(gst_pose_filter_parent_class)->finalize(object);
}

static void gst_pose_filter_class_init(GstPoseFilterClass *klass) {
  GObjectClass *gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass *element_class = GST_ELEMENT_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(gst_pose_filter_debug, "posefilter", 0, "sensorguide pose filter");

  gobject_class->set_property = gst_pose_filter_set_property;
  gobject_class->get_property = gst_pose_filter_get_property;
  gobject_class->finalize = gst_pose_filter_finalize;
  element_class->change_state = gst_pose_filter_change_state;

  const sg::FilterConfig d;
  const GParamFlags rw = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS |
                                                  GST_PARAM_MUTABLE_READY);
  g_object_class_install_property(
      gobject_class, PROP_MODEL,
      g_param_spec_enum("model", "Model", "Filter model: eskf (default) or seed (baseline)",
                        GST_TYPE_POSE_FILTER_MODEL, static_cast<gint>(d.model), rw));
  g_object_class_install_property(
      gobject_class, PROP_USE_COVARIANCE,
      g_param_spec_boolean("use-measurement-covariance", "Use measurement covariance",
                           "eskf: use each pose's own covariance when it has a valid one "
                           "(else position-noise / rotation-noise)",
                           d.use_measurement_covariance, rw));
  g_object_class_install_property(
      gobject_class, PROP_REINIT_AFTER,
      g_param_spec_uint("reinit-after", "Re-init after",
                        "eskf: consecutive rejected poses that re-initialise the filter (count)", 1,
                        1000, static_cast<guint>(d.reinit_after), rw));
  g_object_class_install_property(
      gobject_class, PROP_DEJITTER,
      g_param_spec_boolean("dejitter", "De-jitter",
                           "eskf: fuse each pose at its time on the camera's frame grid (the "
                           "caps' framerate), the earliest-arrival envelope of its PTS, instead "
                           "of the PTS itself: arrival stamps (aravissrc do-timestamp) jitter by "
                           "several ms, which a filter that trusts the poses reads as motion",
                           d.dejitter, rw));
  const GParamFlags ro = static_cast<GParamFlags>(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS);
  g_object_class_install_property(
      gobject_class, PROP_MEASUREMENTS,
      g_param_spec_uint64("measurements", "Measurements", "Poses received since start (count)", 0,
                          G_MAXUINT64, 0, ro));
  g_object_class_install_property(
      gobject_class, PROP_REJECTED,
      g_param_spec_uint64("rejected", "Rejected", "Poses rejected as outliers since start (count)",
                          0, G_MAXUINT64, 0, ro));
  g_object_class_install_property(
      gobject_class, PROP_BAD_BUFFERS,
      g_param_spec_uint64("bad-buffers", "Bad buffers",
                          "Input buffers that could not be decoded since start, each taken as an "
                          "invalid measurement (count)",
                          0, G_MAXUINT64, 0, ro));
  for (int i = 0; i < kNumDoubleProps; ++i) {
    const DoubleProp &p = kDoubleProps[i];
    g_object_class_install_property(
        gobject_class, PROP_DOUBLE_FIRST + i,
        g_param_spec_double(p.name, p.name, p.blurb, p.min, p.max, d.*(p.field),
                            p.deprecated ? static_cast<GParamFlags>(rw | G_PARAM_DEPRECATED) : rw));
  }

  gst_element_class_add_static_pad_template(element_class, &sink_template);
  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_element_class_set_static_metadata(
      element_class, "Pose filter", "Filter/Analyzer",
      "Kalman-filters marker poses into a state and predicts it for the robot's instants "
      "(answers the sensorguide/pose-at query)",
      "sensorguide");
  gst_type_mark_as_plugin_api(GST_TYPE_POSE_FILTER_MODEL, static_cast<GstPluginAPIFlags>(0));
}

static void gst_pose_filter_init(GstPoseFilter *self) {
  self->filter = new sg::PoseFilter();
  gst_segment_init(&self->segment, GST_FORMAT_TIME);
  self->caps_sent = FALSE;
  self->sinkpad = gst_pad_new_from_static_template(&sink_template, "sink");
  gst_pad_set_chain_function(self->sinkpad, GST_DEBUG_FUNCPTR(gst_pose_filter_chain));
  gst_pad_set_event_function(self->sinkpad, GST_DEBUG_FUNCPTR(gst_pose_filter_sink_event));
  gst_element_add_pad(GST_ELEMENT(self), self->sinkpad);
  self->srcpad = gst_pad_new_from_static_template(&src_template, "src");
  gst_pad_set_query_function(self->srcpad, GST_DEBUG_FUNCPTR(gst_pose_filter_src_query));
  gst_pad_use_fixed_caps(self->srcpad);
  gst_element_add_pad(GST_ELEMENT(self), self->srcpad);
}
