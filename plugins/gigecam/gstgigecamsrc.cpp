/**
 * SECTION:element-gigecamsrc
 * @title: gigecamsrc
 *
 * A GigE Vision camera through Aravis, GRAY8, whose PTS is the frame's **exposure instant** on
 * the pipeline clock (the data contract of every camera frame here), not the moment the frame
 * reached the host. Two cameras stamped this way pair by what they saw, whatever the network
 * and the host's scheduling did to their frames.
 *
 * The stamp comes from the camera's own timestamp (the frame's leader packet), mapped onto the
 * host clock as `camera-clock` says (lib/camera/exposure_clock.h):
 * - `fitted` (default, any camera): the camera's free-running clock is fitted to the leader
 *   packets' arrival over the last second. The stamps are late by the camera's shortest
 *   exposure-to-leader time, which `leader-delay` takes off when it is known.
 * - `realtime`: the camera's clock is the host's CLOCK_REALTIME (Aravis's fake cameras, or a
 *   camera synchronised to the host's UTC time).
 * - `tai`: an IEEE 1588 (PTP) GigE Vision 2.0 camera and a host whose system clock follows the
 *   same grandmaster (ptp4l + phc2sys, which also set the kernel's TAI offset). Enable the
 *   camera's PTP with `features="GevIEEE1588=true"` (PtpEnable on newer SFNC cameras) and check
 *   that it reaches the Slave state (GevIEEE1588Status).
 * - `arrival`: the leader's arrival minus `leader-delay`.
 * A synchronised mode whose timestamps are more than a second off the host's clock posts a
 * warning and falls back to `fitted`.
 *
 * Aravis's AF_PACKET receive ring is off unless `packet-socket=true`: Aravis 0.8 creates it on
 * every interface and binds and filters it only afterwards, so as root a stream could begin with
 * packets of another camera (seen: the first frame of one camera showing the other's image).
 *
 * Unlike aravissrc 0.8, a frame's memory goes back to the camera only when the last downstream
 * reference to it is dropped, so a frame held downstream is never overwritten by a later one;
 * the latency it reports is the frame's transfer at `link-speed`. A camera that stops sending
 * is a warning every `timeout` (the stream goes on, and the tracker reports no pose), not an
 * error; a camera that cannot be opened or configured is an error.
 *
 * Engine: lib/camera/exposure_clock.h; tests: tests/elements/test_gigecamsrc.cpp (Aravis's
 * in-process fake camera), tests/cell/test_fake_rig.cpp (the fake rig's namespaces),
 * tests/camera/test_exposure_clock.cpp.
 *
 * Counters in the `stats` property: frames, incomplete (frames Aravis could not complete),
 * underruns (frames lost because every buffer was held downstream), before-start (exposed
 * before the pipeline started), clock-restarts, and the exposure-to-push delay of the last frame
 * and its maximum (ms).
 *
 * ## Example launch lines
 * |[
 * gst-launch-1.0 gigecamsrc camera-name=Aravis-Fake-LEFT camera-clock=realtime \
 *     packet-size=8192 ! video/x-raw,width=1920,height=1200,framerate=50/1 ! fakesink
 * ]| One camera of the virtual cell's fake rig (fake-rig's client namespace).
 * |[
 * gst-launch-1.0 gigecamsrc camera-name=TIS-33GP200e-1234 packet-size=8192 \
 *     features="TriggerSelector=FrameStart TriggerMode=On TriggerSource=Line1" ! fakesink
 * ]| A real camera on an external trigger line (GenICam SFNC feature names).
 */
#ifdef HAVE_CONFIG_H
#include "config.h"
#endif

#include "gstgigecamsrc.h"

#include <arv.h>
#include <gst/video/video.h>
#include <time.h>

#include <algorithm>
#include <memory>
#include <string>

#include "camera/exposure_clock.h"
#include "sgerror.h"

GST_DEBUG_CATEGORY_STATIC(gst_gige_cam_src_debug);
#define GST_CAT_DEFAULT gst_gige_cam_src_debug

#define DEFAULT_PACKET_SIZE 0
#define DEFAULT_NUM_ARV_BUFFERS 12
#define DEFAULT_CAMERA_CLOCK sg::CameraClock::kFitted
#define DEFAULT_LEADER_DELAY 0.0
#define DEFAULT_LINK_SPEED 1000
#define DEFAULT_TIMEOUT 2000

enum {
  PROP_0,
  PROP_CAMERA_NAME,
  PROP_PACKET_SIZE,
  PROP_NUM_ARV_BUFFERS,
  PROP_FEATURES,
  PROP_CAMERA_CLOCK,
  PROP_LEADER_DELAY,
  PROP_LINK_SPEED,
  PROP_TIMEOUT,
  PROP_PACKET_SOCKET,
  PROP_CAMERA,
  PROP_STATS,
};

struct GigeCamProps {
  std::string camera_name;
  std::string features;
  guint packet_size = DEFAULT_PACKET_SIZE;
  guint num_arv_buffers = DEFAULT_NUM_ARV_BUFFERS;
  sg::CameraClock camera_clock = DEFAULT_CAMERA_CLOCK;
  double leader_delay_ms = DEFAULT_LEADER_DELAY;
  guint link_speed_mbps = DEFAULT_LINK_SPEED;
  guint timeout_ms = DEFAULT_TIMEOUT;
  bool packet_socket = false;
};

struct GigeCamStats {
  guint64 frames = 0, incomplete = 0, underruns = 0, before_start = 0, clock_restarts = 0;
  double last_delay_ms = 0, max_delay_ms = 0;
};

struct _GstGigeCamSrc {
  GstPushSrc parent;
  GigeCamProps *props;  // GST_OBJECT_LOCK
  GigeCamStats *stats;  // GST_OBJECT_LOCK
  ArvCamera *camera;    // opened in start, closed in stop
  ArvStream *stream;    // created in set_caps
  sg::ExposureClock *clock;
  guint payload;
  gboolean acquiring;
  gboolean flushing;  // unlock .. unlock_stop: create returns FLUSHING
  gboolean warned_fallback;
  gint64 last_frame_us;  // monotonic time of the last frame (or of the start): the timeout
  gboolean warned_timeout;
  GstClockTime frame_duration;
};

G_DEFINE_TYPE(GstGigeCamSrc, gst_gige_cam_src, GST_TYPE_PUSH_SRC);
GST_ELEMENT_REGISTER_DEFINE(gigecamsrc, "gigecamsrc", GST_RANK_NONE, GST_TYPE_GIGE_CAM_SRC);

#define VIDEO_CAPS                                                                     \
  "video/x-raw, format=(string)GRAY8, width=(int)[1, 32767], height=(int)[1, 32767], " \
  "framerate=(fraction)[0/1, 1000/1]"

static GstStaticPadTemplate src_template =
    GST_STATIC_PAD_TEMPLATE("src", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS(VIDEO_CAPS));

#define GST_TYPE_GIGE_CAM_CLOCK (gst_gige_cam_clock_get_type())
static GType gst_gige_cam_clock_get_type(void) {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(sg::CameraClock::kFitted),
       "The camera's clock runs free: fitted to the leader packets' arrival", "fitted"},
      {static_cast<gint>(sg::CameraClock::kRealtime),
       "The camera's clock is the host's CLOCK_REALTIME (fake cameras, UTC-synchronised)",
       "realtime"},
      {static_cast<gint>(sg::CameraClock::kTai),
       "IEEE 1588 camera on TAI, host system clock on the same grandmaster (phc2sys)", "tai"},
      {static_cast<gint>(sg::CameraClock::kArrival),
       "The leader packet's arrival minus leader-delay (no camera timestamp)", "arrival"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) {
    GType t = g_enum_register_static("GstGigeCamClock", values);
    g_once_init_leave(&type, t);
  }
  return type;
}

static int64_t NowNs(clockid_t id) {
  timespec ts;
  clock_gettime(id, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000ll + ts.tv_nsec;
}

// Posts ERROR (RESOURCE/CODE) with the camera's name and Aravis's message, and frees ERROR.
#define CAMERA_ERROR(self, code, what, error, hint)                           \
  do {                                                                        \
    GST_ELEMENT_ERROR(self, RESOURCE, code,                                   \
                      ("camera '%s': %s: %s", CameraName(self).c_str(), what, \
                       (error) ? (error)->message : "unknown error"),         \
                      hint);                                                  \
    g_clear_error(&(error));                                                  \
  } while (0)

static std::string CameraName(GstGigeCamSrc *self) {
  GST_OBJECT_LOCK(self);
  const std::string name = self->props->camera_name;
  GST_OBJECT_UNLOCK(self);
  return name.empty() ? "(first found)" : name;
}

static void gst_gige_cam_src_set_property(GObject *object, guint prop_id, const GValue *value,
                                          GParamSpec *pspec) {
  GstGigeCamSrc *self = GST_GIGE_CAM_SRC(object);
  GST_OBJECT_LOCK(self);
  GigeCamProps &p = *self->props;
  switch (prop_id) {
    case PROP_CAMERA_NAME: {
      const gchar *v = g_value_get_string(value);
      p.camera_name = v ? v : "";
      break;
    }
    case PROP_PACKET_SIZE:
      p.packet_size = g_value_get_uint(value);
      break;
    case PROP_NUM_ARV_BUFFERS:
      p.num_arv_buffers = g_value_get_uint(value);
      break;
    case PROP_FEATURES: {
      const gchar *v = g_value_get_string(value);
      p.features = v ? v : "";
      break;
    }
    case PROP_CAMERA_CLOCK:
      p.camera_clock = static_cast<sg::CameraClock>(g_value_get_enum(value));
      break;
    case PROP_LEADER_DELAY:
      p.leader_delay_ms = g_value_get_double(value);
      break;
    case PROP_LINK_SPEED:
      p.link_speed_mbps = g_value_get_uint(value);
      break;
    case PROP_TIMEOUT:
      p.timeout_ms = g_value_get_uint(value);
      break;
    case PROP_PACKET_SOCKET:
      p.packet_socket = g_value_get_boolean(value);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec);
      break;
  }
  GST_OBJECT_UNLOCK(self);
}

static GstStructure *StatsStructure(GstGigeCamSrc *self) {
  const GigeCamStats &s = *self->stats;
  return gst_structure_new("gigecamsrc-stats", "frames", G_TYPE_UINT64, s.frames, "incomplete",
                           G_TYPE_UINT64, s.incomplete, "underruns", G_TYPE_UINT64, s.underruns,
                           "before-start", G_TYPE_UINT64, s.before_start, "clock-restarts",
                           G_TYPE_UINT64, s.clock_restarts, "last-delay-ms", G_TYPE_DOUBLE,
                           s.last_delay_ms, "max-delay-ms", G_TYPE_DOUBLE, s.max_delay_ms, NULL);
}

static void gst_gige_cam_src_get_property(GObject *object, guint prop_id, GValue *value,
                                          GParamSpec *pspec) {
  GstGigeCamSrc *self = GST_GIGE_CAM_SRC(object);
  GST_OBJECT_LOCK(self);
  const GigeCamProps &p = *self->props;
  switch (prop_id) {
    case PROP_CAMERA_NAME:
      g_value_set_string(value, p.camera_name.c_str());
      break;
    case PROP_PACKET_SIZE:
      g_value_set_uint(value, p.packet_size);
      break;
    case PROP_NUM_ARV_BUFFERS:
      g_value_set_uint(value, p.num_arv_buffers);
      break;
    case PROP_FEATURES:
      g_value_set_string(value, p.features.c_str());
      break;
    case PROP_CAMERA_CLOCK:
      g_value_set_enum(value, static_cast<gint>(p.camera_clock));
      break;
    case PROP_LEADER_DELAY:
      g_value_set_double(value, p.leader_delay_ms);
      break;
    case PROP_LINK_SPEED:
      g_value_set_uint(value, p.link_speed_mbps);
      break;
    case PROP_TIMEOUT:
      g_value_set_uint(value, p.timeout_ms);
      break;
    case PROP_PACKET_SOCKET:
      g_value_set_boolean(value, p.packet_socket);
      break;
    case PROP_CAMERA:
      g_value_set_object(value, self->camera);
      break;
    case PROP_STATS:
      g_value_take_boxed(value, StatsStructure(self));
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec);
      break;
  }
  GST_OBJECT_UNLOCK(self);
}

static gboolean gst_gige_cam_src_start(GstBaseSrc *src) {
  GstGigeCamSrc *self = GST_GIGE_CAM_SRC(src);
  GST_OBJECT_LOCK(self);
  const GigeCamProps p = *self->props;
  *self->stats = GigeCamStats();
  GST_OBJECT_UNLOCK(self);
  GError *error = nullptr;
  self->camera = arv_camera_new(p.camera_name.empty() ? nullptr : p.camera_name.c_str(), &error);
  if (!self->camera) {
    CAMERA_ERROR(self, NOT_FOUND, "cannot open it", error,
                 ("check camera-name (arv-tool-0.8 lists the cameras this host sees), the cable "
                  "and the camera NIC's address"));
    return FALSE;
  }
  if (arv_camera_is_gv_device(self->camera)) {
    // Aravis 0.8's AF_PACKET ring (root only) listens on every interface until it binds and
    // filters: a stream may start with a frame, or packets, of another camera.
    if (!p.packet_socket)
      arv_camera_gv_set_stream_options(self->camera, ARV_GV_STREAM_OPTION_PACKET_SOCKET_DISABLED);
    if (p.packet_size > 0)
      arv_camera_gv_set_packet_size(self->camera, static_cast<gint>(p.packet_size), &error);
  }
  if (!error) arv_camera_set_pixel_format(self->camera, ARV_PIXEL_FORMAT_MONO_8, &error);
  if (!error)
    arv_camera_set_acquisition_mode(self->camera, ARV_ACQUISITION_MODE_CONTINUOUS, &error);
  if (!error && !p.features.empty())
    arv_device_set_features_from_string(arv_camera_get_device(self->camera), p.features.c_str(),
                                        &error);
  if (error) {
    CAMERA_ERROR(self, SETTINGS, "cannot configure it", error,
                 ("check packet-size (at most the camera NIC's MTU less 28 bytes) and features "
                  "(GenICam names the camera has; arv-tool-0.8 features lists them); the camera "
                  "must offer Mono8"));
    g_clear_object(&self->camera);
    return FALSE;
  }
  const int64_t tai_offset = NowNs(CLOCK_TAI) - NowNs(CLOCK_REALTIME);
  self->clock = new sg::ExposureClock(
      p.camera_clock, static_cast<int64_t>(p.leader_delay_ms * 1e6),
      // The kernel's TAI offset in whole seconds (the two readings are µs apart).
      (tai_offset + 500000000) / 1000000000 * 1000000000);
  if (p.camera_clock == sg::CameraClock::kTai && tai_offset < 500000000)
    GST_ELEMENT_WARNING(self, RESOURCE, SETTINGS,
                        ("camera-clock=tai, but the kernel's TAI offset is 0: PTP camera stamps "
                         "would be 37 s off"),
                        ("run phc2sys with -w (or ptp4l's utc_offset) so that CLOCK_TAI = UTC "
                         "+ 37 s"));
  self->acquiring = FALSE;
  self->warned_fallback = FALSE;
  self->warned_timeout = FALSE;
  GST_INFO_OBJECT(self, "camera '%s' (%s %s), clock %s", CameraName(self).c_str(),
                  arv_camera_get_vendor_name(self->camera, nullptr),
                  arv_camera_get_model_name(self->camera, nullptr),
                  sg::CameraClockName(p.camera_clock));
  return TRUE;
}

static void StopAcquisition(GstGigeCamSrc *self) {
  if (self->camera && self->acquiring) {
    GError *error = nullptr;
    arv_camera_stop_acquisition(self->camera, &error);
    if (error) {
      GST_WARNING_OBJECT(self, "stopping the acquisition: %s", error->message);
      g_clear_error(&error);
    }
  }
  self->acquiring = FALSE;
  // Buffers still held downstream keep the stream alive (their own reference).
  g_clear_object(&self->stream);
}

static gboolean gst_gige_cam_src_stop(GstBaseSrc *src) {
  GstGigeCamSrc *self = GST_GIGE_CAM_SRC(src);
  StopAcquisition(self);
  g_clear_object(&self->camera);
  delete self->clock;
  self->clock = nullptr;
  return TRUE;
}

static GstCaps *gst_gige_cam_src_get_caps(GstBaseSrc *src, GstCaps *filter) {
  GstGigeCamSrc *self = GST_GIGE_CAM_SRC(src);
  GstCaps *caps;
  gint wmin = 0, wmax = 0, hmin = 0, hmax = 0;
  double fmin = 0, fmax = 0;
  GError *error = nullptr;
  if (self->camera) arv_camera_get_width_bounds(self->camera, &wmin, &wmax, &error);
  if (self->camera && !error) arv_camera_get_height_bounds(self->camera, &hmin, &hmax, &error);
  if (self->camera && !error) arv_camera_get_frame_rate_bounds(self->camera, &fmin, &fmax, &error);
  g_clear_error(&error);  // a camera without frame rate bounds (triggered): any rate
  if (self->camera && wmax > 0 && hmax > 0) {
    caps = gst_caps_new_simple("video/x-raw", "format", G_TYPE_STRING, "GRAY8", "width",
                               GST_TYPE_INT_RANGE, std::max(wmin, 1), wmax, "height",
                               GST_TYPE_INT_RANGE, std::max(hmin, 1), hmax, NULL);
    if (fmax > 0) {
      gint n = 0, d = 1;
      gst_util_double_to_fraction(fmax, &n, &d);
      gst_caps_set_simple(caps, "framerate", GST_TYPE_FRACTION_RANGE, 0, 1, n, d, NULL);
    } else {
      gst_caps_set_simple(caps, "framerate", GST_TYPE_FRACTION_RANGE, 0, 1, 1000, 1, NULL);
    }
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

static GstCaps *gst_gige_cam_src_fixate(GstBaseSrc *src, GstCaps *caps) {
  GstGigeCamSrc *self = GST_GIGE_CAM_SRC(src);
  caps = gst_caps_make_writable(caps);
  GstStructure *s = gst_caps_get_structure(caps, 0);
  // Without a request: the camera's current region and rate.
  gint x, y, w = 640, h = 480;
  double fps = 50;
  GError *error = nullptr;
  if (self->camera) arv_camera_get_region(self->camera, &x, &y, &w, &h, &error);
  g_clear_error(&error);
  if (self->camera) fps = arv_camera_get_frame_rate(self->camera, &error);
  g_clear_error(&error);
  gst_structure_fixate_field_nearest_int(s, "width", w);
  gst_structure_fixate_field_nearest_int(s, "height", h);
  gint n = 50, d = 1;
  if (fps > 0) gst_util_double_to_fraction(fps, &n, &d);
  gst_structure_fixate_field_nearest_fraction(s, "framerate", n, d);
  return GST_BASE_SRC_CLASS(gst_gige_cam_src_parent_class)->fixate(src, caps);
}

// A frame back to the camera's stream once the last downstream reference is gone.
struct HeldFrame {
  ArvStream *stream;  // a reference
  ArvBuffer *buffer;
};

static void ReleaseFrame(gpointer data) {
  auto *held = static_cast<HeldFrame *>(data);
  arv_stream_push_buffer(held->stream, held->buffer);
  g_object_unref(held->stream);
  delete held;
}

static gboolean gst_gige_cam_src_set_caps(GstBaseSrc *src, GstCaps *caps) {
  GstGigeCamSrc *self = GST_GIGE_CAM_SRC(src);
  GstVideoInfo info;
  if (!self->camera || !gst_video_info_from_caps(&info, caps)) {
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("invalid caps %" GST_PTR_FORMAT, caps), (NULL));
    return FALSE;
  }
  StopAcquisition(self);  // a renegotiation: a new region needs a new stream
  GError *error = nullptr;
  arv_camera_set_region(self->camera, -1, -1, info.width, info.height, &error);
  if (error) {
    CAMERA_ERROR(self, SETTINGS, "cannot set the image size", error,
                 ("the caps' width and height must be a size the camera offers"));
    return FALSE;
  }
  if (info.fps_n > 0) {
    arv_camera_set_frame_rate(self->camera, double(info.fps_n) / info.fps_d, &error);
    if (error) {  // triggered cameras may not have the feature: the trigger sets the rate
      GST_WARNING_OBJECT(self, "frame rate not set: %s", error->message);
      g_clear_error(&error);
    }
    self->frame_duration = gst_util_uint64_scale(GST_SECOND, info.fps_d, info.fps_n);
  } else {
    self->frame_duration = GST_CLOCK_TIME_NONE;
  }
  self->payload = arv_camera_get_payload(self->camera, &error);
  if (!error) self->stream = arv_camera_create_stream(self->camera, nullptr, nullptr, &error);
  if (!self->stream) {
    CAMERA_ERROR(self, OPEN_READ, "cannot open its stream", error,
                 ("another program may hold the camera (one controller per camera)"));
    return FALSE;
  }
  if (ARV_IS_GV_STREAM(self->stream)) {
    // A socket buffer of four frames (the kernel caps it at net.core.rmem_max): Aravis's own
    // choice, one frame, loses packets whenever a frame arrives faster than it is read.
    const guint64 bytes = std::min<guint64>(4ull * self->payload, G_MAXINT);
    g_object_set(self->stream, "packet-resend", ARV_GV_STREAM_PACKET_RESEND_ALWAYS, "socket-buffer",
                 ARV_GV_STREAM_SOCKET_BUFFER_FIXED, "socket-buffer-size", static_cast<gint>(bytes),
                 NULL);
  }
  GST_OBJECT_LOCK(self);
  const guint n = self->props->num_arv_buffers;
  GST_OBJECT_UNLOCK(self);
  for (guint i = 0; i < n; ++i)
    arv_stream_push_buffer(self->stream, arv_buffer_new(self->payload, nullptr));
  self->clock->Reset();  // a new acquisition: the camera may restart its clock
  return TRUE;
}

static gboolean gst_gige_cam_src_query(GstBaseSrc *src, GstQuery *query) {
  GstGigeCamSrc *self = GST_GIGE_CAM_SRC(src);
  if (GST_QUERY_TYPE(query) == GST_QUERY_LATENCY && self->payload > 0) {
    // The stamp is the exposure; a frame is here one transfer at the link's speed later.
    GST_OBJECT_LOCK(self);
    const double mbps = std::max(1u, self->props->link_speed_mbps);
    const double leader_ms = self->props->leader_delay_ms;
    GST_OBJECT_UNLOCK(self);
    const GstClockTime transfer = static_cast<GstClockTime>(
        (self->payload * 8.0 / (mbps * 1e6) + leader_ms * 1e-3) * GST_SECOND);
    // The most: one frame more (a frame may wait for the one ahead); unknown without a rate.
    const GstClockTime most = GST_CLOCK_TIME_IS_VALID(self->frame_duration)
                                  ? transfer + self->frame_duration
                                  : GST_CLOCK_TIME_NONE;
    gst_query_set_latency(query, TRUE, transfer, most);
    return TRUE;
  }
  return GST_BASE_SRC_CLASS(gst_gige_cam_src_parent_class)->query(src, query);
}

static gboolean gst_gige_cam_src_unlock(GstBaseSrc *src) {
  GstGigeCamSrc *self = GST_GIGE_CAM_SRC(src);
  g_atomic_int_set(&self->flushing, TRUE);
  return TRUE;
}

static gboolean gst_gige_cam_src_unlock_stop(GstBaseSrc *src) {
  GstGigeCamSrc *self = GST_GIGE_CAM_SRC(src);
  g_atomic_int_set(&self->flushing, FALSE);
  return TRUE;
}

// The next complete frame, or nullptr when flushing. Incomplete frames go back to the stream
// and are counted; a silence longer than `timeout` is a warning, once per silence.
static ArvBuffer *NextFrame(GstGigeCamSrc *self) {
  GST_OBJECT_LOCK(self);
  const gint64 timeout_us = gint64(self->props->timeout_ms) * 1000;
  GST_OBJECT_UNLOCK(self);
  while (!g_atomic_int_get(&self->flushing)) {
    ArvBuffer *b = arv_stream_timeout_pop_buffer(self->stream, 50000);  // 50 ms: see flushing
    if (!b) {
      if (!self->warned_timeout && g_get_monotonic_time() - self->last_frame_us > timeout_us) {
        self->warned_timeout = TRUE;
        GST_ELEMENT_WARNING(
            self, RESOURCE, READ,
            ("camera '%s': no frame for %.1f s", CameraName(self).c_str(), timeout_us / 1e6),
            ("check the camera's power, cable and trigger; the stream goes on "
             "and resumes with the camera"));
      }
      continue;
    }
    if (arv_buffer_get_status(b) == ARV_BUFFER_STATUS_SUCCESS) return b;
    GST_OBJECT_LOCK(self);
    ++self->stats->incomplete;
    GST_OBJECT_UNLOCK(self);
    GST_DEBUG_OBJECT(self, "frame %" G_GUINT64_FORMAT " incomplete (status %d)",
                     arv_buffer_get_frame_id(b), arv_buffer_get_status(b));
    arv_stream_push_buffer(self->stream, b);
  }
  return nullptr;
}

static GstFlowReturn gst_gige_cam_src_create(GstPushSrc *psrc, GstBuffer **out) {
  GstGigeCamSrc *self = GST_GIGE_CAM_SRC(psrc);
  if (!self->stream) return GST_FLOW_NOT_NEGOTIATED;
  if (!self->acquiring) {
    // Frames begin when the pipeline plays: none waits from before, with a stale stamp.
    GError *error = nullptr;
    arv_camera_start_acquisition(self->camera, &error);
    if (error) {
      CAMERA_ERROR(self, FAILED, "cannot start the acquisition", error, (NULL));
      return GST_FLOW_ERROR;
    }
    self->acquiring = TRUE;
    self->last_frame_us = g_get_monotonic_time();
  }
  for (;;) {
    ArvBuffer *b = NextFrame(self);
    if (!b) return GST_FLOW_FLUSHING;
    if (self->warned_timeout) {
      GST_INFO_OBJECT(self, "frames again after %.1f s",
                      (g_get_monotonic_time() - self->last_frame_us) / 1e6);
      self->warned_timeout = FALSE;
    }
    self->last_frame_us = g_get_monotonic_time();
    size_t size = 0;
    const void *data = arv_buffer_get_data(b, &size);
    const gint w = arv_buffer_get_image_width(b), h = arv_buffer_get_image_height(b);
    if (!data || w <= 0 || h <= 0 || size < static_cast<size_t>(w) * h) {
      arv_stream_push_buffer(self->stream, b);  // not an image (Aravis said complete)
      GST_OBJECT_LOCK(self);
      ++self->stats->incomplete;
      GST_OBJECT_UNLOCK(self);
      continue;
    }

    const int64_t exposure =
        self->clock->Exposure({static_cast<int64_t>(arv_buffer_get_timestamp(b)),
                               static_cast<int64_t>(arv_buffer_get_system_timestamp(b))});
    if (!self->warned_fallback && !self->clock->fallback_reason().empty()) {
      self->warned_fallback = TRUE;
      GST_ELEMENT_WARNING(
          self, RESOURCE, SETTINGS,
          ("camera '%s': %s", CameraName(self).c_str(), self->clock->fallback_reason().c_str()),
          ("camera-clock=realtime needs a camera on the host's UTC time, tai a "
           "PTP camera and phc2sys"));
    }
    // The exposure's age, taken off the pipeline clock's now: any pipeline clock will do.
    GstClock *clock = gst_element_get_clock(GST_ELEMENT(self));
    const GstClockTime base = gst_element_get_base_time(GST_ELEMENT(self));
    const GstClockTime now = clock ? gst_clock_get_time(clock) : GST_CLOCK_TIME_NONE;
    const int64_t age = NowNs(CLOCK_REALTIME) - exposure;
    if (clock) gst_object_unref(clock);
    GST_OBJECT_LOCK(self);
    GigeCamStats &st = *self->stats;
    st.underruns = arv_stream_get_info_uint64_by_name(self->stream, "n_underruns");
    st.clock_restarts = self->clock->restarts();
    const bool early = !GST_CLOCK_TIME_IS_VALID(now) || int64_t(now) - age < int64_t(base);
    if (early) {
      ++st.before_start;
    } else {
      ++st.frames;
      st.last_delay_ms = age / 1e6;
      st.max_delay_ms = std::max(st.max_delay_ms, st.last_delay_ms);
    }
    GST_OBJECT_UNLOCK(self);
    if (early) {  // no running time to give it
      arv_stream_push_buffer(self->stream, b);
      continue;
    }

    auto *held = new HeldFrame{ARV_STREAM(g_object_ref(self->stream)), b};
    GstBuffer *buf = gst_buffer_new_wrapped_full(
        static_cast<GstMemoryFlags>(0), const_cast<void *>(data), static_cast<gsize>(w) * h, 0,
        static_cast<gsize>(w) * h, held, ReleaseFrame);
    GST_BUFFER_PTS(buf) = now - age - base;
    GST_BUFFER_DTS(buf) = GST_CLOCK_TIME_NONE;
    GST_BUFFER_DURATION(buf) = self->frame_duration;
    GST_BUFFER_OFFSET(buf) = arv_buffer_get_frame_id(b);
    GST_BUFFER_OFFSET_END(buf) = arv_buffer_get_frame_id(b) + 1;
    *out = buf;
    return GST_FLOW_OK;
  }
}

static void gst_gige_cam_src_finalize(GObject *object) {
  GstGigeCamSrc *self = GST_GIGE_CAM_SRC(object);
  g_clear_object(&self->stream);
  g_clear_object(&self->camera);
  delete self->clock;
  delete self->stats;
  delete self->props;
  G_OBJECT_CLASS(gst_gige_cam_src_parent_class)->finalize(object);
}

static void gst_gige_cam_src_class_init(GstGigeCamSrcClass *klass) {
  GObjectClass *gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass *element_class = GST_ELEMENT_CLASS(klass);
  GstBaseSrcClass *base_class = GST_BASE_SRC_CLASS(klass);
  GstPushSrcClass *push_class = GST_PUSH_SRC_CLASS(klass);

  gobject_class->set_property = gst_gige_cam_src_set_property;
  gobject_class->get_property = gst_gige_cam_src_get_property;
  gobject_class->finalize = gst_gige_cam_src_finalize;

  const GParamFlags rw = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS |
                                                  GST_PARAM_MUTABLE_READY);
  g_object_class_install_property(
      gobject_class, PROP_CAMERA_NAME,
      g_param_spec_string("camera-name", "Camera name",
                          "The camera's Aravis id (vendor-model-serial, or its address; "
                          "arv-tool-0.8 lists them); empty = the first camera found",
                          "", rw));
  g_object_class_install_property(
      gobject_class, PROP_PACKET_SIZE,
      g_param_spec_uint("packet-size", "Packet size",
                        "GigE Vision stream packet size (bytes): at most the camera NIC's MTU "
                        "less 28; 0 = the camera's own setting",
                        0, 65535, DEFAULT_PACKET_SIZE, rw));
  g_object_class_install_property(
      gobject_class, PROP_NUM_ARV_BUFFERS,
      g_param_spec_uint("num-arv-buffers", "Number of Aravis buffers",
                        "Frame buffers of the camera's stream; frames held downstream are not "
                        "available, so more than downstream holds (frames)",
                        2, 1024, DEFAULT_NUM_ARV_BUFFERS, rw));
  g_object_class_install_property(
      gobject_class, PROP_FEATURES,
      g_param_spec_string("features", "Features",
                          "GenICam feature assignments applied at start, space separated "
                          "(e.g. \"TriggerMode=On TriggerSource=Line1 ExposureTime=2000\")",
                          "", rw));
  g_object_class_install_property(
      gobject_class, PROP_CAMERA_CLOCK,
      g_param_spec_enum("camera-clock", "Camera clock",
                        "How the camera's frame timestamps map onto the host's clock",
                        GST_TYPE_GIGE_CAM_CLOCK, static_cast<gint>(DEFAULT_CAMERA_CLOCK), rw));
  g_object_class_install_property(
      gobject_class, PROP_LEADER_DELAY,
      g_param_spec_double("leader-delay", "Leader delay",
                          "The camera's shortest time from exposure to its leader packet "
                          "(exposure, read-out; ms): taken off fitted and arrival stamps",
                          0.0, 1000.0, DEFAULT_LEADER_DELAY, rw));
  g_object_class_install_property(
      gobject_class, PROP_LINK_SPEED,
      g_param_spec_uint("link-speed", "Link speed",
                        "The camera link's speed (Mbit/s): the reported latency is a frame's "
                        "transfer at this speed",
                        1, 1000000, DEFAULT_LINK_SPEED, rw));
  g_object_class_install_property(
      gobject_class, PROP_TIMEOUT,
      g_param_spec_uint("timeout", "Timeout",
                        "A warning when no frame came for this long (ms); the stream goes on", 1,
                        3600000, DEFAULT_TIMEOUT, rw));
  g_object_class_install_property(
      gobject_class, PROP_PACKET_SOCKET,
      g_param_spec_boolean("packet-socket", "Packet socket",
                           "Receive through Aravis's AF_PACKET ring (root): less CPU, but "
                           "Aravis 0.8 opens it unfiltered, so a stream may start with "
                           "another camera's packets",
                           FALSE, rw));
  g_object_class_install_property(
      gobject_class, PROP_CAMERA,
      g_param_spec_object("camera", "Camera", "The Aravis camera, once started (READY to PAUSED)",
                          ARV_TYPE_CAMERA,
                          static_cast<GParamFlags>(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS)));
  g_object_class_install_property(
      gobject_class, PROP_STATS,
      g_param_spec_boxed("stats", "Statistics",
                         "frames, incomplete, underruns, before-start, clock-restarts (counts); "
                         "last-delay-ms, max-delay-ms (exposure to push, ms)",
                         GST_TYPE_STRUCTURE,
                         static_cast<GParamFlags>(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS)));

  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_element_class_set_static_metadata(
      element_class, "GigE Vision camera, exposure-stamped", "Source/Video",
      "A GigE Vision camera (Aravis), GRAY8, each frame stamped with its exposure instant",
      "sensorguide");

  base_class->start = GST_DEBUG_FUNCPTR(gst_gige_cam_src_start);
  base_class->stop = GST_DEBUG_FUNCPTR(gst_gige_cam_src_stop);
  base_class->get_caps = GST_DEBUG_FUNCPTR(gst_gige_cam_src_get_caps);
  base_class->fixate = GST_DEBUG_FUNCPTR(gst_gige_cam_src_fixate);
  base_class->set_caps = GST_DEBUG_FUNCPTR(gst_gige_cam_src_set_caps);
  base_class->query = GST_DEBUG_FUNCPTR(gst_gige_cam_src_query);
  base_class->unlock = GST_DEBUG_FUNCPTR(gst_gige_cam_src_unlock);
  base_class->unlock_stop = GST_DEBUG_FUNCPTR(gst_gige_cam_src_unlock_stop);
  push_class->create = GST_DEBUG_FUNCPTR(gst_gige_cam_src_create);

  gst_type_mark_as_plugin_api(GST_TYPE_GIGE_CAM_CLOCK, static_cast<GstPluginAPIFlags>(0));
  GST_DEBUG_CATEGORY_INIT(gst_gige_cam_src_debug, "gigecamsrc", 0,
                          "GigE Vision camera, exposure-stamped");
}

static void gst_gige_cam_src_init(GstGigeCamSrc *self) {
  self->props = new GigeCamProps();
  self->stats = new GigeCamStats();
  self->camera = nullptr;
  self->stream = nullptr;
  self->clock = nullptr;
  self->payload = 0;
  self->acquiring = FALSE;
  self->flushing = FALSE;
  self->frame_duration = GST_CLOCK_TIME_NONE;
  gst_base_src_set_format(GST_BASE_SRC(self), GST_FORMAT_TIME);
  gst_base_src_set_live(GST_BASE_SRC(self), TRUE);
  gst_base_src_set_do_timestamp(GST_BASE_SRC(self), FALSE);
}
