/**
 * SECTION:element-posesink
 * @title: posesink
 *
 * Writes a pose stream or the detector's observations to a CSV file, one format per file, chosen
 * by the input caps.
 *
 * Poses: measured poses (application/x-marker-pose) or filter states (application/x-pose-state).
 * Columns: t_ns,valid,x,y,z,a,b,c,qw,qx,qy,qz (running time in ns, mm, KUKA degrees, quaternion)
 * then kind, sequence, status, flags, measurement_ns, residual_mm, reproj_px, velocity (mm/s),
 * angular velocity (deg/s), 1-sigma position (mm) and rotation (deg). Engine: lib/filter/pose_log.h
 * (over lib/core/pose_csv.h).
 *
 * Observations (application/x-aruco-stereo, from arucostereo): one row per marker per view, left
 * view first: t_ns,view,present,id,x0,y0,x1,y1,x2,y2,x3,y3,sharpness,sequence,view_t_ns,width,
 * height (the pair's running time in ns, left / right, 1 if the camera had a frame for the pair,
 * the marker id, its four corners in raw pixels in ArUco order, the detector's sharpness, the
 * pair's sequence number, the view's own exposure time in ns, the image size in px). A view with no
 * marker, and a view whose frame is missing (present=0), each still get one row with an empty id,
 * so that a gap is visible. Format and reader: lib/core/observation_csv.h.
 *
 * Every row is flushed to the OS as it is written, so nothing is lost on EOS, Ctrl-C or a crash;
 * a write error (full disk) stops the pipeline with an error naming the file. A buffer that cannot
 * be decoded is skipped, counted in bad-buffers, with one warning.
 *
 * With query-interval > 0 it also asks upstream (posefilter) for its "pose-at" prediction every
 * query-interval ms of the pipeline clock, from its own thread, and logs the answers (kind=query):
 * the seed's "local Kalman on a 4 ms timer" mode, without a robot. It needs pose input.
 *
 * Tests: tests/elements/test_posesink.cpp.
 *
 * ## Example launch lines
 * |[
 * gst-launch-1.0 -e ... ! posefilter ! posesink location=state.csv query-interval=4
 * ]|
 * The observations of the virtual rig's two cameras (pipelines/replay.pipeline writes them from a
 * recording, as OUT/observations.csv):
 * |[
 * gst-launch-1.0 -e virtualrigsrc camera=left num-buffers=250 ! stereo.sink_left \
 *   virtualrigsrc camera=right num-buffers=250 ! stereo.sink_right \
 *   arucostereo name=stereo ! posesink location=observations.csv
 * ]|
 */
#ifdef HAVE_CONFIG_H
#include "config.h"
#endif

#include "gstposesink.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>

#include "core/observation_csv.h"
#include "filter/pose_log.h"
#include "sgerror.h"
#include "sgposequery.h"

GST_DEBUG_CATEGORY_STATIC(gst_pose_sink_debug);
#define GST_CAT_DEFAULT gst_pose_sink_debug

namespace {
enum class Input { kNone, kMarkerPose, kPoseState, kStereo };

// Everything C++ the element owns (one pointer in the GObject struct). At most one of the two
// files is open: the pose log for pose input, the observation CSV for stereo input.
struct PoseSinkState {
  std::unique_ptr<sg::PoseLog> log;
  std::unique_ptr<sg::ObservationCsvWriter> observations;
  Input input = Input::kNone;  // from the caps
  gboolean query_warned = FALSE;

  bool open() const { return log || observations; }
  bool Flush() { return log ? log->Flush() : observations ? observations->Flush() : true; }
  std::string error() const {
    return log ? log->error() : observations ? observations->error() : std::string();
  }
};

const char *InputName(Input in) {
  switch (in) {
    case Input::kMarkerPose:
      return sg::kMarkerPoseCaps;
    case Input::kPoseState:
      return sg::kPoseStateCaps;
    case Input::kStereo:
      return sg::kArucoStereoCaps;
    case Input::kNone:
      break;
  }
  return "no caps";
}
}  // namespace

struct _GstPoseSink {
  GstBaseSink parent;
  gchar *location;
  guint query_interval_ms;
  guint64 bad_buffers;  // under the object lock
  PoseSinkState *st;
  // query thread
  GThread *thread;
  GMutex lock;
  gboolean running;
  GstClockID clock_id;
};

G_DEFINE_TYPE(GstPoseSink, gst_pose_sink, GST_TYPE_BASE_SINK);
GST_ELEMENT_REGISTER_DEFINE(posesink, "posesink", GST_RANK_NONE, GST_TYPE_POSE_SINK);

static GstStaticPadTemplate sink_template =
    GST_STATIC_PAD_TEMPLATE("sink", GST_PAD_SINK, GST_PAD_ALWAYS,
                            GST_STATIC_CAPS("application/x-marker-pose; application/x-pose-state; "
                                            "application/x-aruco-stereo"));

enum { PROP_0, PROP_LOCATION, PROP_QUERY_INTERVAL, PROP_BAD_BUFFERS };

static void post_write_error(GstPoseSink *self, const std::string &detail) {
  const bool full = detail.find(std::strerror(ENOSPC)) != std::string::npos;
  if (full)
    GST_ELEMENT_ERROR(self, RESOURCE, NO_SPACE_LEFT,
                      ("No space left on the device writing \"%s\"", self->location),
                      ("%s", detail.c_str()));
  else
    GST_ELEMENT_ERROR(self, RESOURCE, WRITE, ("Could not write to file \"%s\"", self->location),
                      ("%s", detail.c_str()));
}

static void post_open_error(GstPoseSink *self, const std::exception &e) {
  GST_ELEMENT_ERROR(self, RESOURCE, OPEN_WRITE,
                    ("Could not open file \"%s\" for writing", self->location), ("%s", e.what()));
}

// Opens the file for INPUT's format (the pose log or the observation CSV); false after posting
// an error.
static bool open_file(GstPoseSink *self, Input input) {
  PoseSinkState *st = self->st;
  try {
    if (input == Input::kStereo)
      st->observations = std::make_unique<sg::ObservationCsvWriter>(self->location);
    else
      st->log = std::make_unique<sg::PoseLog>(self->location);
  } catch (const std::exception &e) {
    post_open_error(self, e);
    return false;
  }
  const std::string err = st->error();
  if (!err.empty()) {
    post_write_error(self, err);
    st->log.reset();
    st->observations.reset();
    return false;
  }
  return true;
}

static gboolean gst_pose_sink_start(GstBaseSink *sink) {
  GstPoseSink *self = GST_POSE_SINK(sink);
  if (!self->location || !*self->location) {
    GST_ELEMENT_ERROR(self, RESOURCE, NOT_FOUND, ("No file name specified for writing"),
                      ("set the location property to the CSV path"));
    return FALSE;
  }
  GST_OBJECT_LOCK(self);
  self->bad_buffers = 0;
  GST_OBJECT_UNLOCK(self);
  self->st->input = Input::kNone;
  self->st->query_warned = FALSE;
  // The query thread writes pose rows from PLAYING on, caps or not: a pose log from the start.
  if (self->query_interval_ms > 0) return open_file(self, Input::kMarkerPose);
  // Otherwise the caps choose the format (set_caps opens the file). Create it now all the same,
  // as filesink does, so that a location that cannot be written fails the state change.
  std::FILE *f = std::fopen(self->location, "w");
  if (!f) {
    const int os_error = errno;
    post_open_error(
        self, sg::Error(sg::ErrorCategory::kResource,
                        std::string(self->location) + ": cannot create: " + std::strerror(os_error),
                        os_error));
    return FALSE;
  }
  std::fclose(f);
  return TRUE;
}

static gboolean gst_pose_sink_stop(GstBaseSink *sink) {
  GstPoseSink *self = GST_POSE_SINK(sink);
  if (self->st->open() && !self->st->Flush()) post_write_error(self, self->st->error());
  self->st->log.reset();
  self->st->observations.reset();
  return TRUE;
}

static gboolean gst_pose_sink_set_caps(GstBaseSink *sink, GstCaps *caps) {
  GstPoseSink *self = GST_POSE_SINK(sink);
  PoseSinkState *st = self->st;
  const GstStructure *s = gst_caps_get_structure(caps, 0);
  const Input input = gst_structure_has_name(s, sg::kArucoStereoCaps) ? Input::kStereo
                      : gst_structure_has_name(s, sg::kPoseStateCaps) ? Input::kPoseState
                                                                      : Input::kMarkerPose;
  // Poses and states share the pose log (its kind column tells them apart); observations have a
  // file of their own, so one file cannot switch between the two.
  const bool stereo_file = st->observations != nullptr;
  if (st->open() && stereo_file != (input == Input::kStereo)) {
    GST_ELEMENT_ERROR(
        self, CORE, NEGOTIATION,
        ("Cannot write %s into the %s file \"%s\"", InputName(input),
         stereo_file ? "observation" : "pose", self->location),
        ("one posesink writes one CSV format: poses (x-marker-pose, x-pose-state, and the "
         "query-interval predictions) or observations (x-aruco-stereo)"));
    return FALSE;
  }
  if (!st->open() && !open_file(self, input)) return FALSE;
  st->input = input;
  return TRUE;
}

static GstFlowReturn render_buffer(GstPoseSink *self, GstBuffer *buf) {
  PoseSinkState *st = self->st;
  if (!st->open()) return GST_FLOW_FLUSHING;
  GstMapInfo map;
  if (!gst_buffer_map(buf, &map, GST_MAP_READ)) {
    GST_ELEMENT_ERROR(self, STREAM, FAILED, ("Cannot map a buffer"), (NULL));
    return GST_FLOW_ERROR;
  }
  std::string why;
  bool decoded = false, written = true;
  if (st->input == Input::kStereo) {
    sg::StereoObservation so;
    decoded = sg::Decode(map.data, map.size, &so, &why);
    if (decoded) written = st->observations->Write(so);
  } else if (st->input == Input::kPoseState) {
    sg::PoseState ps;
    decoded = sg::Decode(map.data, map.size, &ps, &why);
    if (decoded) written = st->log->Write(ps, "state");
  } else {
    sg::MarkerPose mp;
    decoded = sg::Decode(map.data, map.size, &mp, &why);
    if (decoded) written = st->log->Write(mp);
  }
  gst_buffer_unmap(buf, &map);
  if (!decoded) {  // a log may have a gap; the pipeline goes on
    const std::string what = std::string(InputName(st->input)) + " buffer";
    SG_BAD_INPUT(self, &self->bad_buffers, what.c_str(), why, buf);
    return GST_FLOW_OK;
  }
  if (!written) {
    post_write_error(self, st->error());
    return GST_FLOW_ERROR;
  }
  return GST_FLOW_OK;
}

static GstFlowReturn gst_pose_sink_render(GstBaseSink *sink, GstBuffer *buf) {
  GstPoseSink *self = GST_POSE_SINK(sink);
  GstFlowReturn ret = GST_FLOW_ERROR;
  return SG_TRY_ELEMENT(self, ret = render_buffer(self, buf)) ? ret : GST_FLOW_ERROR;
}

static gboolean gst_pose_sink_event(GstBaseSink *sink, GstEvent *event) {
  GstPoseSink *self = GST_POSE_SINK(sink);
  if (GST_EVENT_TYPE(event) == GST_EVENT_EOS && self->st->open() && !self->st->Flush()) {
    post_write_error(self, self->st->error());
    gst_event_unref(event);
    return FALSE;
  }
  return GST_BASE_SINK_CLASS(gst_pose_sink_parent_class)->event(sink, event);
}

// The query thread: every query-interval of the pipeline clock, ask upstream for its prediction.
static gpointer gst_pose_sink_query_loop(gpointer data) {
  GstPoseSink *self = GST_POSE_SINK(data);
  GstClock *clock = gst_element_get_clock(GST_ELEMENT(self));
  if (!clock) return NULL;
  const GstClockTime base = gst_element_get_base_time(GST_ELEMENT(self));
  const GstClockTime interval = self->query_interval_ms * GST_MSECOND;
  GstClockTime next = gst_clock_get_time(clock);
  next = next - next % interval + interval;  // on the interval grid of the clock
  GstPad *pad = GST_BASE_SINK_PAD(self);
  for (;;) {
    g_mutex_lock(&self->lock);
    if (!self->running) {
      g_mutex_unlock(&self->lock);
      break;
    }
    self->clock_id = gst_clock_new_single_shot_id(clock, next);
    GstClockID id = self->clock_id;
    g_mutex_unlock(&self->lock);
    const GstClockReturn ret = gst_clock_id_wait(id, NULL);
    g_mutex_lock(&self->lock);
    self->clock_id = NULL;
    const gboolean running = self->running;
    g_mutex_unlock(&self->lock);
    gst_clock_id_unref(id);
    if (!running || ret == GST_CLOCK_UNSCHEDULED) break;
    const GstClockTime rt = next >= base ? next - base : 0;
    next += interval;
    GstQuery *q = sg_pose_at_query_new(rt);
    sg::PoseState s;
    if (gst_pad_peer_query(pad, q) && sg_pose_at_query_parse_answer(q, &s)) {
      bool written = false;
      if (!self->st->log || !SG_TRY_ELEMENT(self, written = self->st->log->Write(s, "query"))) {
        gst_query_unref(q);
        break;
      }
      if (!written) {
        post_write_error(self, self->st->log->error());
        gst_query_unref(q);
        break;
      }
    } else if (!self->st->query_warned) {
      self->st->query_warned = TRUE;
      GST_ELEMENT_WARNING(self, STREAM, FAILED, ("Nothing upstream answers the pose-at query"),
                          ("query-interval needs a posefilter upstream; no predictions logged"));
    }
    gst_query_unref(q);
  }
  gst_object_unref(clock);
  return NULL;
}

static void stop_query_thread(GstPoseSink *self) {
  g_mutex_lock(&self->lock);
  self->running = FALSE;
  if (self->clock_id) gst_clock_id_unschedule(self->clock_id);
  GThread *t = self->thread;
  self->thread = NULL;
  g_mutex_unlock(&self->lock);
  if (t) g_thread_join(t);
}

static GstStateChangeReturn gst_pose_sink_change_state(GstElement *element,
                                                       GstStateChange transition) {
  GstPoseSink *self = GST_POSE_SINK(element);
  if (transition == GST_STATE_CHANGE_PLAYING_TO_PAUSED) stop_query_thread(self);
  GstStateChangeReturn ret =
      GST_ELEMENT_CLASS(gst_pose_sink_parent_class)->change_state(element, transition);
  if (ret == GST_STATE_CHANGE_FAILURE) return ret;
  if (transition == GST_STATE_CHANGE_PAUSED_TO_PLAYING && self->query_interval_ms > 0) {
    g_mutex_lock(&self->lock);
    self->running = TRUE;
    self->thread = g_thread_new("posesink-query", gst_pose_sink_query_loop, self);
    g_mutex_unlock(&self->lock);
  }
  return ret;
}

static void gst_pose_sink_set_property(GObject *object, guint prop_id, const GValue *value,
                                       GParamSpec *pspec) {
  GstPoseSink *self = GST_POSE_SINK(object);
  switch (prop_id) {
    case PROP_LOCATION:
      GST_OBJECT_LOCK(self);
      g_free(self->location);
      self->location = g_value_dup_string(value);
      GST_OBJECT_UNLOCK(self);
      break;
    case PROP_QUERY_INTERVAL:
      self->query_interval_ms = g_value_get_uint(value);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec);
  }
}

static void gst_pose_sink_get_property(GObject *object, guint prop_id, GValue *value,
                                       GParamSpec *pspec) {
  GstPoseSink *self = GST_POSE_SINK(object);
  switch (prop_id) {
    case PROP_LOCATION:
      GST_OBJECT_LOCK(self);
      g_value_set_string(value, self->location);
      GST_OBJECT_UNLOCK(self);
      break;
    case PROP_QUERY_INTERVAL:
      g_value_set_uint(value, self->query_interval_ms);
      break;
    case PROP_BAD_BUFFERS:
      GST_OBJECT_LOCK(self);
      g_value_set_uint64(value, self->bad_buffers);
      GST_OBJECT_UNLOCK(self);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec);
  }
}

static void gst_pose_sink_finalize(GObject *object) {
  GstPoseSink *self = GST_POSE_SINK(object);
  stop_query_thread(self);
  g_free(self->location);
  delete self->st;
  g_mutex_clear(&self->lock);
  G_OBJECT_CLASS(gst_pose_sink_parent_class)->finalize(object);
}

static void gst_pose_sink_class_init(GstPoseSinkClass *klass) {
  GObjectClass *gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass *element_class = GST_ELEMENT_CLASS(klass);
  GstBaseSinkClass *sink_class = GST_BASE_SINK_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(gst_pose_sink_debug, "posesink", 0, "sensorguide pose CSV log");

  gobject_class->set_property = gst_pose_sink_set_property;
  gobject_class->get_property = gst_pose_sink_get_property;
  gobject_class->finalize = gst_pose_sink_finalize;
  element_class->change_state = gst_pose_sink_change_state;
  sink_class->start = gst_pose_sink_start;
  sink_class->stop = gst_pose_sink_stop;
  sink_class->set_caps = gst_pose_sink_set_caps;
  sink_class->render = gst_pose_sink_render;
  sink_class->event = gst_pose_sink_event;

  g_object_class_install_property(
      gobject_class, PROP_LOCATION,
      g_param_spec_string("location", "Location", "Path of the CSV file to write (path)", NULL,
                          static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS |
                                                   GST_PARAM_MUTABLE_READY)));
  g_object_class_install_property(
      gobject_class, PROP_QUERY_INTERVAL,
      g_param_spec_uint(
          "query-interval", "Query interval",
          "Also log upstream's pose-at prediction this often, 0 = off; needs pose input (ms)", 0,
          10000, 0,
          static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS |
                                   GST_PARAM_MUTABLE_READY)));
  g_object_class_install_property(
      gobject_class, PROP_BAD_BUFFERS,
      g_param_spec_uint64("bad-buffers", "Bad buffers",
                          "Input buffers that could not be decoded since start, not logged (count)",
                          0, G_MAXUINT64, 0,
                          static_cast<GParamFlags>(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS)));

  gst_element_class_add_static_pad_template(element_class, &sink_template);
  gst_element_class_set_static_metadata(
      element_class, "Pose CSV sink", "Sink/File",
      "Writes marker poses or filter states (mm, KUKA degrees, quaternion; optionally the "
      "upstream pose-at prediction at a fixed interval), or stereo marker observations (raw "
      "pixels), to a CSV file",
      "sensorguide");
}

static void gst_pose_sink_init(GstPoseSink *self) {
  self->st = new PoseSinkState();
  self->location = NULL;
  self->query_interval_ms = 0;
  self->thread = NULL;
  self->running = FALSE;
  self->clock_id = NULL;
  g_mutex_init(&self->lock);
  // A log, not a display: write as fast as buffers come.
  gst_base_sink_set_sync(GST_BASE_SINK(self), FALSE);
}
