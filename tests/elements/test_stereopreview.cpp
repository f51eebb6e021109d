// stereopreview: output caps and size, left/right halves from the right inputs, marker outline and
// search region drawn where the corners project, pose numbers, unlinked obs/pose pads, bad caps,
// and the shipped live preview pipeline (virtual rig -> arucostereo -> stereopreview) for 2 s.
// C++ and OpenCV headers before gstcheck.h (its macros clash with <ios>).
#include <opencv2/calib3d.hpp>

#include "geometry/calibration.h"
// clang-format off
#include <gst/app/gstappsink.h>
#include <gst/app/gstappsrc.h>
#include <gst/check/gstcheck.h>
#include <gst/video/video.h>
// clang-format on

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "core/wire.h"
#include "pipeline_file.h"
#include "sgtest.h"

namespace {

constexpr int kW = 640, kH = 480;  // camera frames
constexpr int kOut = 640;          // preview width: each view 320 x 240 (scale 0.5) + 44 px band

GstBuffer *Frame(uint8_t value, GstClockTime pts) {
  GstBuffer *b = gst_buffer_new_allocate(nullptr, kW * kH, nullptr);
  gst_buffer_memset(b, 0, value, kW * kH);
  GST_BUFFER_PTS(b) = pts;
  GST_BUFFER_DURATION(b) = 20 * GST_MSECOND;
  return b;
}

template <typename T>
GstBuffer *Payload(const T &v, GstClockTime pts) {
  const std::vector<uint8_t> bytes = sg::Encode(v);
  GstBuffer *b = gst_buffer_new_memdup(bytes.data(), bytes.size());
  GST_BUFFER_PTS(b) = pts;
  return b;
}

// One marker, id 7, seen in the left view only: a 100 px square at (200..300, 200..300).
sg::StereoObservation Observation(GstClockTime pts) {
  sg::StereoObservation obs;
  obs.pts_ns = pts;
  obs.width = kW;
  obs.height = kH;
  obs.left.present = obs.right.present = true;
  obs.left.pts_ns = obs.right.pts_ns = pts;
  sg::MarkerObservation m;
  m.id = 7;
  m.corners = {sg::Point2{200, 200}, sg::Point2{300, 200}, sg::Point2{300, 300},
               sg::Point2{200, 300}};
  obs.left.markers.push_back(m);
  return obs;
}

struct Pipe {
  GstElement *pipeline = nullptr;
  GstAppSrc *src[4] = {nullptr, nullptr, nullptr, nullptr};  // left, right, obs, pose
  GstAppSink *sink = nullptr;
};

// appsrcs into stereopreview (obs / pose only if asked) into an appsink.
Pipe MakePipe(bool obs, bool pose, const char *view_caps = "video/x-raw,format=GRAY8",
              const std::string &props = "") {
  const std::string vcaps = std::string(view_caps) + ",width=" + std::to_string(kW) +
                            ",height=" + std::to_string(kH) + ",framerate=50/1";
  std::string desc = "stereopreview name=pv width=" + std::to_string(kOut) + " status=hello " +
                     props +
                     " ! appsink name=out sync=false "
                     "appsrc name=l format=time caps=\"" +
                     vcaps +
                     "\" ! pv.sink_left "
                     "appsrc name=r format=time caps=\"" +
                     vcaps + "\" ! pv.sink_right ";
  if (obs) desc += "appsrc name=o format=time caps=application/x-aruco-stereo ! pv.sink_obs ";
  if (pose) desc += "appsrc name=p format=time caps=application/x-marker-pose ! pv.sink_pose ";
  Pipe p;
  GError *err = nullptr;
  p.pipeline = gst_parse_launch(desc.c_str(), &err);
  ck_assert_msg(p.pipeline && !err, "parse: %s", err ? err->message : "?");
  const char *names[4] = {"l", "r", "o", "p"};
  for (int i = 0; i < 4; ++i) {
    GstElement *e = gst_bin_get_by_name(GST_BIN(p.pipeline), names[i]);
    p.src[i] = e ? GST_APP_SRC(e) : nullptr;
  }
  p.sink = GST_APP_SINK(gst_bin_get_by_name(GST_BIN(p.pipeline), "out"));
  ck_assert_int_ne(gst_element_set_state(p.pipeline, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  return p;
}

void Free(Pipe *p) {
  gst_element_set_state(p->pipeline, GST_STATE_NULL);
  for (auto *s : p->src)
    if (s) gst_object_unref(s);
  gst_object_unref(p->sink);
  gst_object_unref(p->pipeline);
}

void EndAll(Pipe *p) {
  for (auto *s : p->src)
    if (s) gst_app_src_end_of_stream(s);
}

struct Image {
  int width = 0, height = 0, stride = 0;
  std::vector<uint8_t> bytes;
  GstClockTime pts = GST_CLOCK_TIME_NONE;
  // B, G, R of pixel (x, y).
  const uint8_t *at(int x, int y) const { return &bytes[size_t(y) * stride + 4 * x]; }
};

Image Pull(Pipe *p) {
  GstSample *s = gst_app_sink_try_pull_sample(p->sink, 30 * GST_SECOND);
  ck_assert_msg(s != nullptr, "no preview frame");
  GstVideoInfo info;
  ck_assert(gst_video_info_from_caps(&info, gst_sample_get_caps(s)));
  ck_assert_int_eq(GST_VIDEO_INFO_FORMAT(&info), GST_VIDEO_FORMAT_BGRx);
  GstBuffer *b = gst_sample_get_buffer(s);
  Image img;
  img.width = GST_VIDEO_INFO_WIDTH(&info);
  img.height = GST_VIDEO_INFO_HEIGHT(&info);
  img.stride = GST_VIDEO_INFO_PLANE_STRIDE(&info, 0);
  img.pts = GST_BUFFER_PTS(b);
  img.bytes.resize(gst_buffer_get_size(b));
  gst_buffer_extract(b, 0, img.bytes.data(), img.bytes.size());
  gst_sample_unref(s);
  return img;
}

bool IsGray(const uint8_t *px, int value, int tol = 3) {
  return std::abs(px[0] - value) <= tol && std::abs(px[1] - value) <= tol &&
         std::abs(px[2] - value) <= tol;
}

// Some pixel within +-1 of (x, y) satisfies pred (lines are anti-aliased).
template <typename Pred>
bool Near(const Image &img, int x, int y, Pred pred) {
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx)
      if (pred(img.at(x + dx, y + dy))) return true;
  return false;
}

bool Green(const uint8_t *px) { return px[1] > 150 && px[0] < 120 && px[2] < 120; }
bool Blue(const uint8_t *px) { return px[0] > 150 && px[2] < 100; }

}  // namespace

GST_START_TEST(test_views_and_marker) {
  Pipe p = MakePipe(true, false);
  const GstClockTime t = 40 * GST_MSECOND;
  ck_assert_int_eq(gst_app_src_push_buffer(p.src[0], Frame(40, t)), GST_FLOW_OK);
  ck_assert_int_eq(gst_app_src_push_buffer(p.src[1], Frame(200, t)), GST_FLOW_OK);
  ck_assert_int_eq(gst_app_src_push_buffer(p.src[2], Payload(Observation(t), t)), GST_FLOW_OK);
  EndAll(&p);
  const Image img = Pull(&p);
  ck_assert_int_eq(img.width, kOut);
  ck_assert_int_eq(img.height, kH / 2 + 44);
  ck_assert_uint_eq(img.pts, t);
  // Left half from sink_left (40), right half from sink_right (200), band dark below.
  ck_assert_msg(IsGray(img.at(10, 30), 40), "left view pixel %d", img.at(10, 30)[1]);
  ck_assert_msg(IsGray(img.at(kOut - 10, 30), 200), "right view pixel %d",
                img.at(kOut - 10, 30)[1]);
  ck_assert_msg(IsGray(img.at(kOut / 2 + 125, 125), 200), "right view has no marker");
  // The marker outline (green) on the projected edges: corners (200,200)-(300,300) at scale 0.5.
  ck_assert_msg(Near(img, 125, 100, Green), "top edge not drawn");
  ck_assert_msg(Near(img, 150, 125, Green), "right edge not drawn");
  ck_assert_msg(Near(img, 125, 150, Green), "bottom edge not drawn");
  ck_assert_msg(Near(img, 100, 130, Green), "left edge not drawn");
  ck_assert_msg(IsGray(img.at(125, 125), 40), "marker interior overdrawn");
  // The search region (blue): half the marker side (50) + roi-margin (64) around the corners.
  ck_assert_msg(Near(img, (200 - 114) / 2, 125, Blue), "search region not drawn");
  ck_assert_msg(IsGray(img.at(30, 125), 40), "left of the search region overdrawn");
  // No more frames: EOS.
  ck_assert(gst_app_sink_try_pull_sample(p.sink, 10 * GST_SECOND) == nullptr);
  ck_assert(gst_app_sink_is_eos(p.sink));
  Free(&p);
}
GST_END_TEST

// The newest observation at or before the pair is drawn; a later one waits for its own pair.
GST_START_TEST(test_observation_matching) {
  Pipe p = MakePipe(true, true);
  const GstClockTime t0 = 0, t1 = 20 * GST_MSECOND;
  sg::MarkerPose pose;
  pose.valid = true;
  pose.position_mm = {12.5, -3, 700};
  for (GstClockTime t : {t0, t1}) {
    ck_assert_int_eq(gst_app_src_push_buffer(p.src[0], Frame(40, t)), GST_FLOW_OK);
    ck_assert_int_eq(gst_app_src_push_buffer(p.src[1], Frame(200, t)), GST_FLOW_OK);
  }
  // Only the second pair has markers; the pose arrives for the second pair only.
  sg::StereoObservation none = Observation(t0);
  none.left.markers.clear();
  ck_assert_int_eq(gst_app_src_push_buffer(p.src[2], Payload(none, t0)), GST_FLOW_OK);
  ck_assert_int_eq(gst_app_src_push_buffer(p.src[2], Payload(Observation(t1), t1)), GST_FLOW_OK);
  pose.pts_ns = t1;
  ck_assert_int_eq(gst_app_src_push_buffer(p.src[3], Payload(pose, t1)), GST_FLOW_OK);
  EndAll(&p);
  const Image a = Pull(&p), b = Pull(&p);
  ck_assert_uint_eq(a.pts, t0);
  ck_assert_uint_eq(b.pts, t1);
  ck_assert_msg(!Near(a, 125, 100, Green), "first pair shows the second pair's marker");
  ck_assert_msg(Near(b, 125, 100, Green), "second pair's marker not drawn");
  // Pose numbers in the band: text pixels (bright) appear there in b, not in a ("pose: none" is
  // shorter than the pose line), at the far end of the first band line.
  auto bright = [](const Image &img, int x0, int x1, int y0, int y1) {
    int n = 0;
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) n += img.at(x, y)[1] > 150;
    return n;
  };
  const int band = kH / 2;
  ck_assert_int_eq(bright(a, 150, kOut, band + 4, band + 22), 0);
  ck_assert_int_gt(bright(b, 150, kOut, band + 4, band + 22), 20);
  // The status line (pair time + the status property) is drawn in both.
  ck_assert_int_gt(bright(a, 0, kOut, band + 26, band + 42), 20);
  Free(&p);
}
GST_END_TEST

// A filtered state (x-pose-state) on sink_pose with `calibration`: the pose axes are drawn where
// the calibration projects them in both views (x red, here along +x from the body origin).
GST_START_TEST(test_pose_state_axes) {
  const std::string path = SgSourcePath("data/virtual-cell/calibration.yml");
  const sg::StereoCalibration calib = sg::LoadStereoCalibration(path);
  const int w = calib.image_width, h = calib.image_height;
  const std::string vcaps = "video/x-raw,format=GRAY8,width=" + std::to_string(w) +
                            ",height=" + std::to_string(h) + ",framerate=50/1";
  const std::string desc = "stereopreview name=pv width=" + std::to_string(kOut) +
                           " calibration=" + path +
                           " ! appsink name=out sync=false "
                           "appsrc name=l format=time caps=\"" +
                           vcaps +
                           "\" ! pv.sink_left "
                           "appsrc name=r format=time caps=\"" +
                           vcaps +
                           "\" ! pv.sink_right "
                           "appsrc name=p format=time caps=application/x-pose-state ! pv.sink_pose";
  GstElement *pipe = gst_parse_launch(desc.c_str(), nullptr);
  ck_assert(pipe);
  Pipe p;
  p.pipeline = pipe;
  const char *names[3] = {"l", "r", "p"};
  GstAppSrc *src[3];
  for (int i = 0; i < 3; ++i) src[i] = GST_APP_SRC(gst_bin_get_by_name(GST_BIN(pipe), names[i]));
  p.sink = GST_APP_SINK(gst_bin_get_by_name(GST_BIN(pipe), "out"));
  ck_assert_int_ne(gst_element_set_state(pipe, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  auto frame = [&](uint8_t value) {
    GstBuffer *b = gst_buffer_new_allocate(nullptr, size_t(w) * h, nullptr);
    gst_buffer_memset(b, 0, value, size_t(w) * h);
    GST_BUFFER_PTS(b) = 0;
    return b;
  };
  sg::PoseState ps;
  ps.status = sg::PoseStatus::kFresh;
  ps.position_mm = {0, 0, 800};
  ck_assert_int_eq(gst_app_src_push_buffer(src[0], frame(90)), GST_FLOW_OK);
  ck_assert_int_eq(gst_app_src_push_buffer(src[1], frame(90)), GST_FLOW_OK);
  ck_assert_int_eq(gst_app_src_push_buffer(src[2], Payload(ps, 0)), GST_FLOW_OK);
  for (auto *s : src) gst_app_src_end_of_stream(s);
  const Image img = Pull(&p);
  const double scale = (kOut / 2.0) / w;
  ck_assert_int_eq(img.height, int(std::lround(h * scale)) + 44);
  // Midpoints of the x axis (red) and the y axis (green), 50 mm long, in each view. In the right
  // view the toed-in camera sees the z axis (drawn last) over the x axis: only y is checked there.
  const std::vector<cv::Point3d> pts = {{0, 0, 800}, {50, 0, 800}, {0, 50, 800}};
  auto red = [](const uint8_t *c) { return c[2] > 150 && c[1] < 120; };
  for (int v = 0; v < 2; ++v) {
    cv::Vec3d rvec(0, 0, 0), tvec(0, 0, 0);
    if (v == 1) {
      cv::Rodrigues(cv::Mat(calib.R), rvec);
      tvec = calib.T;
    }
    std::vector<cv::Point2d> px;
    cv::projectPoints(pts, rvec, tvec, v ? cv::Mat(calib.M2) : cv::Mat(calib.M1),
                      v ? calib.D2 : calib.D1, px);
    auto at = [&](const cv::Point2d &q) {
      return cv::Point(int(q.x * scale) + v * (kOut / 2), int(q.y * scale));
    };
    const cv::Point xm = at((px[0] + px[1]) * 0.5), ym = at((px[0] + px[2]) * 0.5);
    if (v == 0)
      ck_assert_msg(Near(img, xm.x, xm.y, red), "left: no red x axis at (%d, %d)", xm.x, xm.y);
    ck_assert_msg(Near(img, ym.x, ym.y, Green), "view %d: no green y axis at (%d, %d)", v, ym.x,
                  ym.y);
    // Well away from the axes: the camera image.
    ck_assert(IsGray(img.at(v * (kOut / 2) + 5, 5), 90));
  }
  for (auto *s : src) gst_object_unref(s);
  Free(&p);
}
GST_END_TEST

// Without sink_obs / sink_pose the views alone make frames, one per pair.
GST_START_TEST(test_views_only) {
  Pipe p = MakePipe(false, false);
  ck_assert(p.src[2] == nullptr && p.src[3] == nullptr);
  for (int i = 0; i < 3; ++i) {
    const GstClockTime t = i * 20 * GST_MSECOND;
    ck_assert_int_eq(gst_app_src_push_buffer(p.src[0], Frame(40, t)), GST_FLOW_OK);
    ck_assert_int_eq(gst_app_src_push_buffer(p.src[1], Frame(200, t)), GST_FLOW_OK);
  }
  EndAll(&p);
  for (int i = 0; i < 3; ++i) {
    const Image img = Pull(&p);
    ck_assert_uint_eq(img.pts, i * 20 * GST_MSECOND);
    ck_assert(IsGray(img.at(10, 30), 40) && IsGray(img.at(kOut - 10, 30), 200));
  }
  ck_assert(gst_app_sink_try_pull_sample(p.sink, 10 * GST_SECOND) == nullptr);
  Free(&p);
}
GST_END_TEST

// `interval` thins the output before rendering: 10 pairs 20 ms apart at 50 ms give the pairs at 0,
// 60, 120 and 180 ms (each the first at least 50 ms after the last one shown), at a variable
// frame rate; the observations of the pairs skipped are still consumed (the last one drawn is
// the newest, not a stale one).
GST_START_TEST(test_interval_thins) {
  Pipe p = MakePipe(true, false, "video/x-raw,format=GRAY8", "interval=50000000");
  for (int i = 0; i < 10; ++i) {
    const GstClockTime t = i * 20 * GST_MSECOND;
    ck_assert_int_eq(gst_app_src_push_buffer(p.src[0], Frame(40, t)), GST_FLOW_OK);
    ck_assert_int_eq(gst_app_src_push_buffer(p.src[1], Frame(200, t)), GST_FLOW_OK);
    sg::StereoObservation obs = Observation(t);
    if (i != 9) obs.left.markers.clear();  // only the last pair (180 ms) has the marker
    ck_assert_int_eq(gst_app_src_push_buffer(p.src[2], Payload(obs, t)), GST_FLOW_OK);
  }
  EndAll(&p);
  std::vector<GstClockTime> shown;
  for (int i = 0; i < 4; ++i) {
    const Image img = Pull(&p);
    shown.push_back(img.pts);
    ck_assert_msg(Near(img, 125, 100, Green) == (img.pts == 180 * GST_MSECOND),
                  "frame at %" GST_TIME_FORMAT ": marker drawn from the wrong observation",
                  GST_TIME_ARGS(img.pts));
  }
  ck_assert(gst_app_sink_try_pull_sample(p.sink, 5 * GST_SECOND) == nullptr);
  const std::vector<GstClockTime> want = {0, 60 * GST_MSECOND, 120 * GST_MSECOND,
                                          180 * GST_MSECOND};
  ck_assert_msg(shown == want, "frames at %" GST_TIME_FORMAT ", %" GST_TIME_FORMAT ", ...",
                GST_TIME_ARGS(shown[0]), GST_TIME_ARGS(shown[1]));
  GstElement *pv = gst_bin_get_by_name(GST_BIN(p.pipeline), "pv");
  GstPad *src = gst_element_get_static_pad(pv, "src");
  GstCaps *caps = gst_pad_get_current_caps(src);
  gint n = -1, d = -1;
  ck_assert(gst_structure_get_fraction(gst_caps_get_structure(caps, 0), "framerate", &n, &d));
  ck_assert_int_eq(n, 0);
  guint64 frames = 0;
  g_object_get(pv, "frames", &frames, nullptr);
  ck_assert_uint_eq(frames, 4);
  gst_caps_unref(caps);
  gst_object_unref(src);
  gst_object_unref(pv);
  Free(&p);
}
GST_END_TEST

// A colour camera stream is refused when linking, naming the element and the caps.
GST_START_TEST(test_bad_caps_error) {
  const std::string desc =
      "videotestsrc num-buffers=2 ! video/x-raw,format=RGB,width=64,height=48 ! pv.sink_left "
      "videotestsrc num-buffers=2 ! video/x-raw,format=GRAY8,width=64,height=48 ! pv.sink_right "
      "stereopreview name=pv ! fakesink";
  GError *err = nullptr;
  GstElement *pipe = gst_parse_launch(desc.c_str(), &err);
  ck_assert_msg(err != nullptr, "RGB input linked");
  const std::string text = err->message;
  ck_assert_msg(text.find("pv") != std::string::npos && text.find("RGB") != std::string::npos, "%s",
                text.c_str());
  g_error_free(err);
  if (pipe) gst_object_unref(pipe);
}
GST_END_TEST

// Plays the live pipeline DESC for 2 s and returns how many frames its stereopreview PV made;
// an error or an early EOS fails the test.
static guint64 LiveFrames(const std::string &desc, const char *pv_name) {
  GError *err = nullptr;
  GstElement *pipe = gst_parse_launch(desc.c_str(), &err);
  ck_assert_msg(pipe && !err, "parse: %s\n%s", err ? err->message : "?", desc.c_str());
  GstElement *pv = gst_bin_get_by_name(GST_BIN(pipe), pv_name);
  ck_assert_msg(pv != nullptr, "no element named %s", pv_name);
  ck_assert_int_ne(gst_element_set_state(pipe, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  GstBus *bus = gst_element_get_bus(pipe);
  GstMessage *m = gst_bus_timed_pop_filtered(
      bus, 2 * GST_SECOND, static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  if (m) {
    GError *e = nullptr;
    if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_ERROR) gst_message_parse_error(m, &e, nullptr);
    ck_abort_msg("pipeline ended early: %s", e ? e->message : "EOS");
  }
  guint64 frames = 0;
  g_object_get(pv, "frames", &frames, nullptr);
  gst_object_unref(bus);
  gst_object_unref(pv);
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(pipe);
  return frames;
}

// The shipped preview pipeline, live, for 2 s: the preview runs at the cameras' pace.
GST_START_TEST(test_live_preview_pipeline) {
  sg::PipelineTemplate t = sg::LoadPipelineTemplate(SgSourcePath("pipelines/preview.pipeline"));
  const std::string desc =
      sg::Substitute(t, {{"PREVIEW_SINK", "fakesink name=previewsink sync=false"},
                         {"CALIBRATION", SgSourcePath("data/virtual-cell/calibration.yml")},
                         {"BODY", SgSourcePath("data/virtual-cell/body.yml")}});
  const guint64 frames = LiveFrames(desc, "preview");
  // 2 s at 50 fps is 100 pairs; a busy machine drops some in the leaky queues, never all.
  ck_assert_msg(frames >= 10 && frames <= 110, "%" G_GUINT64_FORMAT " preview frames in 2 s",
                frames);
}
GST_END_TEST

// Live, with an observation input that never delivers: the aggregator's deadline lets the views
// through anyway (a stalled tracker never stalls the preview).
GST_START_TEST(test_live_missing_input) {
  const std::string calib = SgSourcePath("data/virtual-cell/calibration.yml");
  const std::string desc =
      "virtualrigsrc camera=left is-live=true calibration=" + calib +
      " ! queue leaky=downstream max-size-buffers=2 ! pv.sink_left "
      "virtualrigsrc camera=right is-live=true calibration=" +
      calib +
      " ! queue leaky=downstream max-size-buffers=2 ! pv.sink_right "
      "appsrc is-live=true format=time caps=application/x-aruco-stereo ! queue leaky=downstream ! "
      "pv.sink_obs "
      "stereopreview name=pv latency=20000000 ! fakesink sync=false";
  const guint64 frames = LiveFrames(desc, "pv");
  ck_assert_msg(frames >= 10 && frames <= 110, "%" G_GUINT64_FORMAT " preview frames in 2 s",
                frames);
}
GST_END_TEST

static Suite *stereopreview_suite(void) {
  Suite *s = suite_create("stereopreview");
  TCase *tc = tcase_create("general");
  tcase_set_timeout(tc, 120);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_views_and_marker);
  tcase_add_test(tc, test_observation_matching);
  tcase_add_test(tc, test_pose_state_axes);
  tcase_add_test(tc, test_views_only);
  tcase_add_test(tc, test_interval_thins);
  tcase_add_test(tc, test_bad_caps_error);
  tcase_add_test(tc, test_live_preview_pipeline);
  tcase_add_test(tc, test_live_missing_input);
  return s;
}

GST_CHECK_MAIN(stereopreview)
