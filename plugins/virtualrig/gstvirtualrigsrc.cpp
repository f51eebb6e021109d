/**
 * SECTION:element-virtualrigsrc
 * @title: virtualrigsrc
 *
 * One camera of a virtual calibrated stereo rig: renders what the left or right camera of the
 * calibration sees of a marker body (one ArUco marker, or a body YAML of several) moving along
 * a trajectory, as GRAY8 at the calibration's image size, with the calibration's lens
 * distortion, 8x8 supersampled, optionally with noise, blur, vignetting, a cluttered background
 * and an occlusion window. Writes the ground-truth poses (body -> left camera) to a CSV in
 * posesink's format.
 *
 * PTS = exposure time = frame index x frame duration (running time), so two instances
 * (camera=left and camera=right) on the same calibration and trajectory form a synchronised
 * pair. With is-live=true frames are paced by the pipeline clock.
 *
 * Engine: lib/render/virtual_rig.h; tests: tests/elements/test_virtualrigsrc.cpp, tests/render.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 virtualrigsrc camera=left trajectory=figure8 truth-location=truth.csv \
 *     num-buffers=500 ! video/x-raw,framerate=50/1 ! videoconvert ! autovideosink
 * ]|
 * Trajectory specs (lib/render/trajectory.h): figure8[:period=8,ax=150,ay=80,az=40,rot=25],
 * static[:x=..,y=..,z=..,a=..,b=..,c=..,abs=0], csv:PATH,
 * hand[:random-seed=1,vmin=100,vmax=500,wmax=90].
 */
#ifdef HAVE_CONFIG_H
#include "config.h"
#endif

#include "gstvirtualrigsrc.h"

#include <gst/video/video.h>

#include <exception>
#include <memory>
#include <string>

#include "core/data_path.h"
#include "core/pose_csv.h"
#include "geometry/body.h"
#include "geometry/calibration.h"
#include "render/virtual_rig.h"
#include "sgerror.h"
#include "sgposequery.h"

GST_DEBUG_CATEGORY_STATIC(gst_virtual_rig_src_debug);
#define GST_CAT_DEFAULT gst_virtual_rig_src_debug

#define DEFAULT_CALIBRATION (sg::DataFile("data/virtual-cell/calibration.yml").c_str())
#define DEFAULT_TRAJECTORY "figure8"
#define DEFAULT_MARKER_SIZE 50.0
#define DEFAULT_MARKER_ID 0
#define DEFAULT_DICTIONARY "DICT_4X4_50"
#define DEFAULT_NOISE 1.0
#define DEFAULT_SUPERSAMPLE 8

enum {
  PROP_0,
  PROP_CAMERA,
  PROP_CALIBRATION,
  PROP_TRAJECTORY,
  PROP_BODY,
  PROP_MARKER_SIZE,
  PROP_MARKER_ID,
  PROP_DICTIONARY,
  PROP_RANDOM_SEED,
  PROP_SEED,  // the old name of random-seed ("seed" alone names the seed project's baseline)
  PROP_IS_LIVE,
  PROP_TRUTH_LOCATION,
  PROP_NOISE,
  PROP_BLUR,
  PROP_VIGNETTING,
  PROP_CLUTTER,
  PROP_OCCLUSION,
  PROP_SUPERSAMPLE,
  PROP_BOARD,
};

// What the properties hold; copied into the rig at start.
struct VirtualRigProps {
  sg::VirtualRigSettings settings;
  bool is_live = false;
};

struct _GstVirtualRigSrc {
  GstPushSrc parent;
  VirtualRigProps *props;     // GST_OBJECT_LOCK
  sg::VirtualRigCamera *rig;  // created in start, deleted in stop
  GstVideoInfo info;
  guint64 frame;  // next frame index
};

G_DEFINE_TYPE(GstVirtualRigSrc, gst_virtual_rig_src, GST_TYPE_PUSH_SRC);
GST_ELEMENT_REGISTER_DEFINE(virtualrigsrc, "virtualrigsrc", GST_RANK_NONE,
                            GST_TYPE_VIRTUAL_RIG_SRC);

#define VIDEO_CAPS                                                                     \
  "video/x-raw, format=(string)GRAY8, width=(int)[1, 32767], height=(int)[1, 32767], " \
  "framerate=(fraction)[1/1, 1000/1]"

static GstStaticPadTemplate src_template =
    GST_STATIC_PAD_TEMPLATE("src", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS(VIDEO_CAPS));

#define GST_TYPE_VIRTUAL_RIG_CAMERA (gst_virtual_rig_camera_get_type())
static GType gst_virtual_rig_camera_get_type(void) {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(sg::CameraSide::kLeft), "Left camera (M1, D1; the reference frame)",
       "left"},
      {static_cast<gint>(sg::CameraSide::kRight), "Right camera (M2, D2, R, T)", "right"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) {
    GType t = g_enum_register_static("GstVirtualRigCamera", values);
    g_once_init_leave(&type, t);
  }
  return type;
}

static void gst_virtual_rig_src_set_property(GObject *object, guint prop_id, const GValue *value,
                                             GParamSpec *pspec) {
  GstVirtualRigSrc *self = GST_VIRTUAL_RIG_SRC(object);
  GST_OBJECT_LOCK(self);
  sg::VirtualRigSettings &s = self->props->settings;
  auto str = [value]() {
    const gchar *v = g_value_get_string(value);
    return std::string(v ? v : "");
  };
  switch (prop_id) {
    case PROP_CAMERA:
      s.camera = static_cast<sg::CameraSide>(g_value_get_enum(value));
      break;
    case PROP_CALIBRATION:
      s.calibration = str();
      break;
    case PROP_TRAJECTORY:
      s.trajectory = str();
      break;
    case PROP_BODY:
      s.body = str();
      break;
    case PROP_MARKER_SIZE:
      s.marker_size_mm = g_value_get_double(value);
      break;
    case PROP_MARKER_ID:
      s.marker_id = g_value_get_int(value);
      break;
    case PROP_DICTIONARY:
      s.dictionary = str();
      break;
    case PROP_RANDOM_SEED:
    case PROP_SEED:
      s.render.random_seed = g_value_get_uint64(value);
      break;
    case PROP_IS_LIVE:
      self->props->is_live = g_value_get_boolean(value);
      break;
    case PROP_TRUTH_LOCATION:
      s.truth_location = str();
      break;
    case PROP_NOISE:
      s.render.noise_sigma = g_value_get_double(value);
      break;
    case PROP_BLUR:
      s.render.blur_sigma_px = g_value_get_double(value);
      break;
    case PROP_VIGNETTING:
      s.render.vignetting = g_value_get_double(value);
      break;
    case PROP_CLUTTER:
      s.render.clutter = g_value_get_boolean(value);
      break;
    case PROP_OCCLUSION:
      s.occlusion = str();
      break;
    case PROP_SUPERSAMPLE:
      s.render.supersample = g_value_get_int(value);
      break;
    case PROP_BOARD:
      s.board = str();
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec);
      break;
  }
  const bool live = self->props->is_live;
  GST_OBJECT_UNLOCK(self);
  if (prop_id == PROP_IS_LIVE) gst_base_src_set_live(GST_BASE_SRC(self), live);
}

static void gst_virtual_rig_src_get_property(GObject *object, guint prop_id, GValue *value,
                                             GParamSpec *pspec) {
  GstVirtualRigSrc *self = GST_VIRTUAL_RIG_SRC(object);
  GST_OBJECT_LOCK(self);
  const sg::VirtualRigSettings &s = self->props->settings;
  switch (prop_id) {
    case PROP_CAMERA:
      g_value_set_enum(value, static_cast<gint>(s.camera));
      break;
    case PROP_CALIBRATION:
      g_value_set_string(value, s.calibration.c_str());
      break;
    case PROP_TRAJECTORY:
      g_value_set_string(value, s.trajectory.c_str());
      break;
    case PROP_BODY:
      g_value_set_string(value, s.body.c_str());
      break;
    case PROP_MARKER_SIZE:
      g_value_set_double(value, s.marker_size_mm);
      break;
    case PROP_MARKER_ID:
      g_value_set_int(value, s.marker_id);
      break;
    case PROP_DICTIONARY:
      g_value_set_string(value, s.dictionary.c_str());
      break;
    case PROP_RANDOM_SEED:
    case PROP_SEED:
      g_value_set_uint64(value, s.render.random_seed);
      break;
    case PROP_IS_LIVE:
      g_value_set_boolean(value, self->props->is_live);
      break;
    case PROP_TRUTH_LOCATION:
      g_value_set_string(value, s.truth_location.c_str());
      break;
    case PROP_NOISE:
      g_value_set_double(value, s.render.noise_sigma);
      break;
    case PROP_BLUR:
      g_value_set_double(value, s.render.blur_sigma_px);
      break;
    case PROP_VIGNETTING:
      g_value_set_double(value, s.render.vignetting);
      break;
    case PROP_CLUTTER:
      g_value_set_boolean(value, s.render.clutter);
      break;
    case PROP_OCCLUSION:
      g_value_set_string(value, s.occlusion.c_str());
      break;
    case PROP_SUPERSAMPLE:
      g_value_set_int(value, s.render.supersample);
      break;
    case PROP_BOARD:
      g_value_set_string(value, s.board.c_str());
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec);
      break;
  }
  GST_OBJECT_UNLOCK(self);
}

static gboolean gst_virtual_rig_src_start(GstBaseSrc *src) {
  GstVirtualRigSrc *self = GST_VIRTUAL_RIG_SRC(src);
  GST_OBJECT_LOCK(self);
  const sg::VirtualRigSettings settings = self->props->settings;
  GST_OBJECT_UNLOCK(self);
  self->frame = 0;
  try {
    self->rig = new sg::VirtualRigCamera(settings);
  } catch (const sg::CalibrationError &e) {
    SG_ELEMENT_EXCEPTION(self, e, NULL,
                         "check the 'calibration' property (a stereo calibration YAML: "
                         "image_width, image_height, M1, D1, M2, D2, R, T)");
    return FALSE;
  } catch (const sg::BodyError &e) {
    SG_ELEMENT_EXCEPTION(
        self, e, NULL, "check the 'body', 'marker-id', 'marker-size' and 'dictionary' properties");
    return FALSE;
  } catch (const sg::PoseCsvError &e) {
    // The ground truth is written: any failure to create it is OPEN_WRITE, as filesink says.
    GST_ELEMENT_ERROR(self, RESOURCE, OPEN_WRITE, ("%s", e.what()),
                      ("check the 'truth-location' property"));
    return FALSE;
  } catch (const std::exception &e) {
    SG_ELEMENT_EXCEPTION(self, e, NULL, NULL);
    return FALSE;
  }
  GST_INFO_OBJECT(self, "camera %s, %dx%d, trajectory '%s'",
                  settings.camera == sg::CameraSide::kLeft ? "left" : "right", self->rig->width(),
                  self->rig->height(), settings.trajectory.c_str());
  return TRUE;
}

static gboolean gst_virtual_rig_src_stop(GstBaseSrc *src) {
  GstVirtualRigSrc *self = GST_VIRTUAL_RIG_SRC(src);
  delete self->rig;  // closes the truth file
  self->rig = nullptr;
  return TRUE;
}

static GstCaps *gst_virtual_rig_src_get_caps(GstBaseSrc *src, GstCaps *filter) {
  GstVirtualRigSrc *self = GST_VIRTUAL_RIG_SRC(src);
  GstCaps *caps;
  if (self->rig) {
    // The calibration fixes the image size.
    caps = gst_caps_new_simple("video/x-raw", "format", G_TYPE_STRING, "GRAY8", "width", G_TYPE_INT,
                               self->rig->width(), "height", G_TYPE_INT, self->rig->height(),
                               "framerate", GST_TYPE_FRACTION_RANGE, 1, 1, 1000, 1, NULL);
  } else {
    caps = gst_pad_get_pad_template_caps(GST_BASE_SRC_PAD(src));
  }
  if (filter) {
    GstCaps *tmp = gst_caps_intersect_full(filter, caps, GST_CAPS_INTERSECT_FIRST);
    gst_caps_unref(caps);
    caps = tmp;
  }
  return caps;
}

static GstCaps *gst_virtual_rig_src_fixate(GstBaseSrc *src, GstCaps *caps) {
  caps = gst_caps_make_writable(caps);
  GstStructure *s = gst_caps_get_structure(caps, 0);
  gst_structure_fixate_field_nearest_fraction(s, "framerate", 50, 1);  // the virtual cell's rate
  return GST_BASE_SRC_CLASS(gst_virtual_rig_src_parent_class)->fixate(src, caps);
}

static gboolean gst_virtual_rig_src_set_caps(GstBaseSrc *src, GstCaps *caps) {
  GstVirtualRigSrc *self = GST_VIRTUAL_RIG_SRC(src);
  GstVideoInfo info;
  if (!gst_video_info_from_caps(&info, caps) || info.fps_n <= 0 || info.fps_d <= 0) {
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("invalid caps %" GST_PTR_FORMAT, caps),
                      ("need GRAY8 with a positive framerate"));
    return FALSE;
  }
  if (self->rig && (info.width != self->rig->width() || info.height != self->rig->height())) {
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION,
                      ("caps ask for %dx%d but the calibration is for %dx%d", info.width,
                       info.height, self->rig->width(), self->rig->height()),
                      (NULL));
    return FALSE;
  }
  self->info = info;
  gst_base_src_set_blocksize(src, static_cast<guint>(info.size));
  return TRUE;
}

static GstClockTime FrameTime(const GstVirtualRigSrc *self, guint64 n) {
  return gst_util_uint64_scale(n, GST_SECOND * static_cast<guint64>(self->info.fps_d),
                               static_cast<guint64>(self->info.fps_n));
}

static void gst_virtual_rig_src_get_times(GstBaseSrc *src, GstBuffer *buffer, GstClockTime *start,
                                          GstClockTime *end) {
  // Live: basesrc waits for the clock to reach the exposure time. Not for frame 0: basesrc
  // would shift every PTS by its start-up delay (ts_offset), different for each camera.
  if (gst_base_src_is_live(src) && GST_BUFFER_PTS_IS_VALID(buffer) &&
      GST_BUFFER_OFFSET(buffer) > 0) {
    *start = GST_BUFFER_PTS(buffer);
    *end = GST_BUFFER_DURATION_IS_VALID(buffer) ? *start + GST_BUFFER_DURATION(buffer)
                                                : GST_CLOCK_TIME_NONE;
  } else {
    *start = GST_CLOCK_TIME_NONE;
    *end = GST_CLOCK_TIME_NONE;
  }
}

static gboolean gst_virtual_rig_src_query(GstBaseSrc *src, GstQuery *query) {
  GstVirtualRigSrc *self = GST_VIRTUAL_RIG_SRC(src);
  if (GST_QUERY_TYPE(query) == GST_QUERY_LATENCY && self->info.fps_n > 0) {
    // A frame is delivered at its exposure time; allow one frame for it (like a camera).
    const GstClockTime frame = FrameTime(self, 1);
    gst_query_set_latency(query, gst_base_src_is_live(src), frame, frame);
    return TRUE;
  }
  return GST_BASE_SRC_CLASS(gst_virtual_rig_src_parent_class)->query(src, query);
}

static GstFlowReturn gst_virtual_rig_src_fill(GstPushSrc *psrc, GstBuffer *buffer) {
  GstVirtualRigSrc *self = GST_VIRTUAL_RIG_SRC(psrc);
  if (!self->rig || self->info.fps_n <= 0) return GST_FLOW_NOT_NEGOTIATED;
  const guint64 n = self->frame;
  const GstClockTime pts = FrameTime(self, n), next = FrameTime(self, n + 1);
  GstMapInfo map;
  if (!gst_buffer_map(buffer, &map, GST_MAP_WRITE)) {
    GST_ELEMENT_ERROR(self, RESOURCE, FAILED, ("cannot map the output buffer"), (NULL));
    return GST_FLOW_ERROR;
  }
  const bool ok = SG_TRY_ELEMENT(
      self, self->rig->Render(n, static_cast<int64_t>(pts), map.data,
                              static_cast<size_t>(GST_VIDEO_INFO_PLANE_STRIDE(&self->info, 0))));
  gst_buffer_unmap(buffer, &map);
  if (!ok) return GST_FLOW_ERROR;
  GST_BUFFER_PTS(buffer) = pts;
  GST_BUFFER_DTS(buffer) = GST_CLOCK_TIME_NONE;
  GST_BUFFER_DURATION(buffer) = next - pts;
  GST_BUFFER_OFFSET(buffer) = n;
  GST_BUFFER_OFFSET_END(buffer) = n + 1;
  if (n == 0) GST_BUFFER_FLAG_SET(buffer, GST_BUFFER_FLAG_DISCONT);
  self->frame = n + 1;
  return GST_FLOW_OK;
}

static gboolean gst_virtual_rig_src_is_seekable(GstBaseSrc *) { return FALSE; }

static void gst_virtual_rig_src_finalize(GObject *object) {
  GstVirtualRigSrc *self = GST_VIRTUAL_RIG_SRC(object);
  delete self->rig;
  delete self->props;
  G_OBJECT_CLASS(gst_virtual_rig_src_parent_class)->finalize(object);
}

static void gst_virtual_rig_src_class_init(GstVirtualRigSrcClass *klass) {
  GObjectClass *gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass *element_class = GST_ELEMENT_CLASS(klass);
  GstBaseSrcClass *base_class = GST_BASE_SRC_CLASS(klass);
  GstPushSrcClass *push_class = GST_PUSH_SRC_CLASS(klass);

  gobject_class->set_property = gst_virtual_rig_src_set_property;
  gobject_class->get_property = gst_virtual_rig_src_get_property;
  gobject_class->finalize = gst_virtual_rig_src_finalize;

  const GParamFlags rw = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS |
                                                  GST_PARAM_MUTABLE_READY);
  g_object_class_install_property(
      gobject_class, PROP_CAMERA,
      g_param_spec_enum("camera", "Camera", "Which camera of the calibrated pair this is",
                        GST_TYPE_VIRTUAL_RIG_CAMERA, static_cast<gint>(sg::CameraSide::kLeft), rw));
  g_object_class_install_property(
      gobject_class, PROP_CALIBRATION,
      g_param_spec_string("calibration", "Calibration",
                          "Stereo calibration YAML (OpenCV stereo_calib names; T in mm); sets "
                          "the image size and the lens model",
                          DEFAULT_CALIBRATION, rw));
  g_object_class_install_property(
      gobject_class, PROP_TRAJECTORY,
      g_param_spec_string("trajectory", "Trajectory",
                          "Motion of the body: figure8[:period=S,ax=MM,ay=MM,az=MM,rot=DEG], "
                          "static[:x=MM,y=MM,z=MM,a=DEG,b=DEG,c=DEG,abs=0|1], csv:PATH, "
                          "hand[:random-seed=N,vmin=MM/S,vmax=MM/S,wmax=DEG/S,length=S]",
                          DEFAULT_TRAJECTORY, rw));
  g_object_class_install_property(
      gobject_class, PROP_BODY,
      g_param_spec_string("body", "Body",
                          "Marker body YAML (several markers; overrides marker-id, marker-size "
                          "and dictionary); empty = a single marker",
                          "", rw));
  g_object_class_install_property(gobject_class, PROP_MARKER_SIZE,
                                  g_param_spec_double("marker-size", "Marker size",
                                                      "Black square edge of the single marker (mm)",
                                                      1.0, 10000.0, DEFAULT_MARKER_SIZE, rw));
  g_object_class_install_property(
      gobject_class, PROP_MARKER_ID,
      g_param_spec_int("marker-id", "Marker id", "Id of the single marker", 0, 1023,
                       DEFAULT_MARKER_ID, rw));
  g_object_class_install_property(
      gobject_class, PROP_DICTIONARY,
      g_param_spec_string("dictionary", "Dictionary",
                          "OpenCV ArUco dictionary of the single marker", DEFAULT_DICTIONARY, rw));
  g_object_class_install_property(
      gobject_class, PROP_RANDOM_SEED,
      g_param_spec_uint64("random-seed", "Random seed",
                          "Seed of the random noise and the cluttered background", 0, G_MAXUINT64,
                          0, rw));
  g_object_class_install_property(
      gobject_class, PROP_SEED,
      g_param_spec_uint64("seed", "Seed", "Deprecated: the old name of random-seed", 0, G_MAXUINT64,
                          0, static_cast<GParamFlags>(rw | G_PARAM_DEPRECATED)));
  g_object_class_install_property(
      gobject_class, PROP_IS_LIVE,
      g_param_spec_boolean("is-live", "Is live", "Pace the frames by the pipeline clock", FALSE,
                           rw));
  g_object_class_install_property(
      gobject_class, PROP_TRUTH_LOCATION,
      g_param_spec_string("truth-location", "Truth location",
                          "Ground-truth pose CSV (posesink's columns + frame, visible); empty = "
                          "none",
                          "", rw));
  g_object_class_install_property(
      gobject_class, PROP_NOISE,
      g_param_spec_double("noise", "Noise", "Gaussian sensor noise, standard deviation (DN)", 0.0,
                          50.0, DEFAULT_NOISE, rw));
  g_object_class_install_property(
      gobject_class, PROP_BLUR,
      g_param_spec_double("blur", "Blur", "Gaussian blur, standard deviation (px), 0 = none", 0.0,
                          20.0, 0.0, rw));
  g_object_class_install_property(
      gobject_class, PROP_VIGNETTING,
      g_param_spec_double("vignetting", "Vignetting",
                          "Relative darkening at the image corners (0 = none)", 0.0, 0.9, 0.0, rw));
  g_object_class_install_property(
      gobject_class, PROP_CLUTTER,
      g_param_spec_boolean("clutter", "Clutter",
                           "A cluttered background (deterministic for the seed) instead of a "
                           "plain one",
                           FALSE, rw));
  g_object_class_install_property(
      gobject_class, PROP_OCCLUSION,
      g_param_spec_string("occlusion", "Occlusion",
                          "Time windows in which the marker is hidden: START-END[,START-END...] "
                          "(ms of running time), e.g. 9000-10000",
                          "", rw));
  g_object_class_install_property(
      gobject_class, PROP_SUPERSAMPLE,
      g_param_spec_int("supersample", "Supersample",
                       "Samples per pixel along each axis (area sampling)", 1, 16,
                       DEFAULT_SUPERSAMPLE, rw));

  g_object_class_install_property(
      gobject_class, PROP_BOARD,
      g_param_spec_string(
          "board", "Board",
          "A calibration board instead of the marker: chessboard:COLSxROWS:"
          "SQUARE_MM (inner corners) or charuco:COLSxROWS:SQUARE_MM:MARKER_MM[:DICT] "
          "(squares); the trajectory moves its centre, the truth is the board "
          "frame's pose; empty = the marker",
          "", rw));

  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_element_class_set_static_metadata(
      element_class, "Virtual stereo rig camera", "Source/Video",
      "Renders one camera of a calibrated stereo pair viewing a moving ArUco marker body, with "
      "ground truth",
      "sensorguide");

  base_class->start = GST_DEBUG_FUNCPTR(gst_virtual_rig_src_start);
  base_class->stop = GST_DEBUG_FUNCPTR(gst_virtual_rig_src_stop);
  base_class->get_caps = GST_DEBUG_FUNCPTR(gst_virtual_rig_src_get_caps);
  base_class->fixate = GST_DEBUG_FUNCPTR(gst_virtual_rig_src_fixate);
  base_class->set_caps = GST_DEBUG_FUNCPTR(gst_virtual_rig_src_set_caps);
  base_class->get_times = GST_DEBUG_FUNCPTR(gst_virtual_rig_src_get_times);
  base_class->query = GST_DEBUG_FUNCPTR(gst_virtual_rig_src_query);
  base_class->is_seekable = GST_DEBUG_FUNCPTR(gst_virtual_rig_src_is_seekable);
  push_class->fill = GST_DEBUG_FUNCPTR(gst_virtual_rig_src_fill);

  gst_type_mark_as_plugin_api(GST_TYPE_VIRTUAL_RIG_CAMERA, static_cast<GstPluginAPIFlags>(0));
  GST_DEBUG_CATEGORY_INIT(gst_virtual_rig_src_debug, "virtualrigsrc", 0,
                          "virtual stereo rig camera");
}

static void gst_virtual_rig_src_init(GstVirtualRigSrc *self) {
  self->props = new VirtualRigProps();
  self->props->settings.calibration = DEFAULT_CALIBRATION;
  self->props->settings.trajectory = DEFAULT_TRAJECTORY;
  self->props->settings.marker_size_mm = DEFAULT_MARKER_SIZE;
  self->props->settings.marker_id = DEFAULT_MARKER_ID;
  self->props->settings.dictionary = DEFAULT_DICTIONARY;
  self->props->settings.render.noise_sigma = DEFAULT_NOISE;
  self->props->settings.render.supersample = DEFAULT_SUPERSAMPLE;
  self->rig = nullptr;
  self->frame = 0;
  gst_video_info_init(&self->info);
  gst_base_src_set_format(GST_BASE_SRC(self), GST_FORMAT_TIME);
  gst_base_src_set_live(GST_BASE_SRC(self), FALSE);
}
