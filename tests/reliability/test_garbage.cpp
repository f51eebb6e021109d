// Bad input on the data path (issue 12, DESIGN.md "Safety"): every element that decodes a
// custom payload takes garbage, truncated buffers, NaN numbers, wrong wire versions and wrong
// magics as an invalid pose or a skipped buffer, with one element WARNING and a `bad-buffers`
// counter, never an element ERROR. The last test sends garbage at every data pad of the chain
// upstream of rsisink while a loopback controller checks that every telegram is answered and
// the robot halts within the speed and acceleration limits.
#include <glib/gstdio.h>
#include <gst/app/gstappsink.h>
#include <gst/app/gstappsrc.h>
#include <gst/check/gstharness.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/wire.h"
#include "geometry/body.h"
#include "geometry/synthetic.h"
#include "geometry_fixtures.h"
#include "rsi/rsi_config.h"
#include "rsi_loopback.h"
#include "sgerror.h"
#include "sgtest.h"

namespace {

using Bytes = std::vector<uint8_t>;
using Garbage = std::vector<std::pair<std::string, Bytes>>;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Config() { return SgSourcePath("rsi/sensorguide.xml"); }
std::string Calibration() { return SgSourcePath("data/virtual-cell/calibration.yml"); }

sg::StereoObservation Observation(double phase) {
  const sg::StereoCamera cam(VirtualCell());
  return sg::ProjectBody(cam, sg::SingleMarkerBody(0, 50), sg::FigureEightPose(cam, phase));
}

sg::MarkerPose ValidPose() {
  sg::MarkerPose p;
  p.valid = true;
  p.position_mm = {10, 20, 700};
  for (int i = 0; i < 6; ++i) p.covariance[i * 7] = 0.01;
  return p;
}

// Every kind of bad payload, built from a valid one (VALID), the same with a NaN inside (NAN_)
// and another type's payload (OTHER, a wrong magic).
Garbage MakeGarbage(const Bytes &valid, const Bytes &nan_, const Bytes &other) {
  Garbage g;
  std::mt19937 rng(12);
  for (size_t n : {1, 11, 12, 64, 1000, 70000}) {
    Bytes b(n);
    for (auto &c : b) c = uint8_t(rng());
    g.push_back({"random " + std::to_string(n) + " bytes", b});
  }
  // Random bytes after a correct header: the body is garbage of the announced length.
  Bytes body = valid;
  for (size_t i = 12; i < body.size(); ++i) body[i] = uint8_t(rng());
  g.push_back({"random body", body});
  g.push_back({"empty, no GAP flag", {}});
  g.push_back({"header only", Bytes(valid.begin(), valid.begin() + 12)});
  g.push_back({"truncated by one byte", Bytes(valid.begin(), valid.end() - 1)});
  g.push_back({"truncated to half", Bytes(valid.begin(), valid.begin() + valid.size() / 2)});
  Bytes longer = valid;
  longer.insert(longer.end(), 8, 0);
  g.push_back({"8 bytes too long", longer});
  for (uint16_t v : {uint16_t(0), uint16_t(2), uint16_t(0xffff)}) {
    Bytes b = valid;
    b[4] = uint8_t(v & 0xff);
    b[5] = uint8_t(v >> 8);
    g.push_back({"wire version " + std::to_string(v), b});
  }
  Bytes length = valid;
  length[8] = length[9] = length[10] = length[11] = 0xff;
  g.push_back({"body length 4 GiB", length});
  g.push_back({"NaN inside", nan_});
  g.push_back({"wrong magic (another type)", other});
  return g;
}

// Keeps the items T's decoder rejects (a random body could, rarely, be a well-formed payload).
template <typename T>
Garbage Rejected(Garbage g) {
  Garbage out;
  for (auto &item : g) {
    T v;
    if (!sg::Decode(item.second.data(), item.second.size(), &v, nullptr))
      out.push_back(std::move(item));
  }
  ck_assert(out.size() + 1 >= g.size());  // at most the random body is dropped
  return out;
}

Garbage ObservationGarbage() {
  sg::StereoObservation nan_obs = Observation(0.1);
  ck_assert(!nan_obs.left.markers.empty());
  nan_obs.left.markers[0].corners[2].y = kNaN;
  Garbage g =
      MakeGarbage(sg::Encode(Observation(0.1)), sg::Encode(nan_obs), sg::Encode(ValidPose()));
  sg::StereoObservation other_size = Observation(0.1);
  other_size.width = 640;
  other_size.height = 480;
  g = Rejected<sg::StereoObservation>(g);
  g.push_back({"image size not the caps'", sg::Encode(other_size)});  // decodes, but wrong size
  return g;
}

Garbage PoseGarbage() {
  sg::MarkerPose nan_pose = ValidPose();
  nan_pose.orientation.x = kNaN;
  return Rejected<sg::MarkerPose>(
      MakeGarbage(sg::Encode(ValidPose()), sg::Encode(nan_pose), sg::Encode(Observation(0))));
}

Garbage StateGarbage() {
  sg::PoseState st;
  st.status = sg::PoseStatus::kFresh;
  st.position_mm = {1, 2, 700};
  sg::PoseState nan_state = st;
  nan_state.velocity_mm_s.y = kNaN;
  return Rejected<sg::PoseState>(
      MakeGarbage(sg::Encode(st), sg::Encode(nan_state), sg::Encode(ValidPose())));
}

GstBuffer *Buffer(const Bytes &b, GstClockTime pts, guint64 offset = GST_BUFFER_OFFSET_NONE) {
  GstBuffer *buf = gst_buffer_new_allocate(NULL, b.size(), NULL);
  if (!b.empty()) gst_buffer_fill(buf, 0, b.data(), b.size());
  GST_BUFFER_PTS(buf) = pts;
  GST_BUFFER_OFFSET(buf) = offset;
  return buf;
}

guint64 BadBuffers(GstElement *el) {
  guint64 n = 0;
  g_object_get(el, "bad-buffers", &n, NULL);
  return n;
}

// No ERROR on the bus, exactly one WARNING, naming the malformed input.
void AssertOneWarningNoError(GstBus *bus, const char *what) {
  int warnings = 0;
  while (GstMessage *m = gst_bus_pop(bus)) {
    GError *e = NULL;
    if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_ERROR) {
      gst_message_parse_error(m, &e, NULL);
      ck_abort_msg("element error on bad input: %s", e->message);
    }
    if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_WARNING) {
      gst_message_parse_warning(m, &e, NULL);
      ck_assert_msg(strstr(e->message, "Malformed") && strstr(e->message, what), "%s", e->message);
      g_error_free(e);
      ++warnings;
    }
    gst_message_unref(m);
  }
  ck_assert_int_eq(warnings, 1);
}

// FACTORY configured by PROPS (gst_util_set_object_arg pairs), its own bus, then harnessed and
// played; Finish() tears it down.
struct Harnessed {
  GstHarness *h;
  GstElement *el;
  GstBus *bus;
};
Harnessed Make(const char *factory, const char *src_pad,
               std::vector<std::pair<const char *, std::string>> props, const char *caps) {
  Harnessed x;
  x.el = gst_element_factory_make(factory, NULL);
  ck_assert_msg(x.el != NULL, "%s not found (GST_PLUGIN_PATH)", factory);
  gst_object_ref_sink(x.el);
  for (auto &p : props) gst_util_set_object_arg(G_OBJECT(x.el), p.first, p.second.c_str());
  x.bus = gst_bus_new();
  gst_element_set_bus(x.el, x.bus);
  x.h = gst_harness_new_with_element(x.el, "sink", src_pad);
  gst_harness_set_src_caps_str(x.h, caps);
  return x;
}
void Finish(Harnessed *x) {
  gst_harness_teardown(x->h);
  gst_element_set_bus(x->el, NULL);
  gst_object_unref(x->bus);
  gst_object_unref(x->el);
}

GstBus *AttachBus(GstElement *el) {
  GstBus *bus = gst_bus_new();
  gst_element_set_bus(el, bus);
  return bus;
}

void Detach(GstElement *el, GstBus *bus) {
  gst_element_set_bus(el, NULL);
  gst_object_unref(bus);
}

// Pulls the next output buffer and decodes it as T (a wire payload); `what` names the input in
// failures; the buffer's PTS in *pts.
template <typename T>
T PullDecoded(GstHarness *h, const std::string &what, GstClockTime *pts = nullptr) {
  GstBuffer *out = gst_harness_pull(h);
  ck_assert_msg(out != NULL, "%s: no output", what.c_str());
  GstMapInfo map;
  gst_buffer_map(out, &map, GST_MAP_READ);
  T v;
  std::string why;
  const bool ok = sg::Decode(map.data, map.size, &v, &why);
  gst_buffer_unmap(out, &map);
  if (pts) *pts = GST_BUFFER_PTS(out);
  gst_buffer_unref(out);
  ck_assert_msg(ok, "%s: %s", what.c_str(), why.c_str());
  return v;
}

}  // namespace

GST_START_TEST(test_stereotriangulate_garbage) {
  Harnessed x = Make("stereotriangulate", "src", {{"calibration", Calibration()}},
                     "application/x-aruco-stereo,width=1920,height=1200");
  GstHarness *h = x.h;
  GstElement *el = x.el;
  GstBus *bus = x.bus;
  const Garbage garbage = ObservationGarbage();
  GstClockTime pts = 0;
  for (const auto &g : garbage) {
    pts += 20 * GST_MSECOND;
    ck_assert_msg(gst_harness_push(h, Buffer(g.second, pts, 5)) == GST_FLOW_OK, "%s",
                  g.first.c_str());
    GstClockTime out_pts = GST_CLOCK_TIME_NONE;
    const sg::MarkerPose p = PullDecoded<sg::MarkerPose>(h, g.first, &out_pts);
    ck_assert_msg(!p.valid, "%s gave a valid pose", g.first.c_str());
    ck_assert_uint_eq(out_pts, pts);
  }
  ck_assert_uint_eq(BadBuffers(el), garbage.size());
  AssertOneWarningNoError(bus, "application/x-aruco-stereo");
  // Absurd but finite corners decode: whatever comes out is invalid or finite, never an error.
  sg::StereoObservation wild = Observation(0.2);
  for (auto &m : wild.left.markers)
    for (auto &c : m.corners) c = {c.x * 1e250, -c.y * 1e250};
  ck_assert_int_eq(gst_harness_push(h, Buffer(sg::Encode(wild), pts += GST_MSECOND)), GST_FLOW_OK);
  sg::MarkerPose p = PullDecoded<sg::MarkerPose>(h, "absurd corners");
  ck_assert(!p.valid || (std::isfinite(p.position_mm.x) && std::isfinite(p.orientation.w)));
  // And the next good pair is a good pose again.
  ck_assert_int_eq(gst_harness_push(h, Buffer(sg::Encode(Observation(0.3)), pts += GST_MSECOND)),
                   GST_FLOW_OK);
  p = PullDecoded<sg::MarkerPose>(h, "the next good pair");
  ck_assert(p.valid);
  ck_assert(gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR) == NULL);
  Finish(&x);
}
GST_END_TEST;

GST_START_TEST(test_posefilter_garbage) {
  Harnessed x = Make("posefilter", "src", {}, sg::kMarkerPoseCaps);
  GstHarness *h = x.h;
  GstElement *el = x.el;
  GstBus *bus = x.bus;
  const Garbage garbage = PoseGarbage();
  GstClockTime pts = 0;
  for (int i = 0; i < 3; ++i)
    ck_assert_int_eq(gst_harness_push(h, Buffer(sg::Encode(ValidPose()), pts += 20 * GST_MSECOND)),
                     GST_FLOW_OK);
  for (const auto &g : garbage)
    ck_assert_msg(gst_harness_push(h, Buffer(g.second, pts += 20 * GST_MSECOND)) == GST_FLOW_OK,
                  "%s", g.first.c_str());
  // One decodable state per input: the bad ones are invalid measurements, flagged.
  const guint n = 3 + garbage.size();
  ck_assert_uint_eq(gst_harness_buffers_received(h), n);
  for (guint i = 0; i < n; ++i) {
    const sg::PoseState st = PullDecoded<sg::PoseState>(h, "state " + std::to_string(i));
    if (i >= 3) ck_assert(st.flags & sg::kStateMeasurementInvalid);
  }
  ck_assert_uint_eq(BadBuffers(el), garbage.size());
  AssertOneWarningNoError(bus, "application/x-marker-pose");
  Finish(&x);
}
GST_END_TEST;

GST_START_TEST(test_posesink_garbage) {
  const std::string dir = SgTempDir();
  const std::string csv = dir + "/poses.csv";
  Harnessed x = Make("posesink", NULL, {{"location", csv}}, sg::kMarkerPoseCaps);
  GstHarness *h = x.h;
  GstElement *el = x.el;
  GstBus *bus = x.bus;
  const Garbage garbage = PoseGarbage();
  GstClockTime pts = 0;
  int good = 0;
  for (const auto &g : garbage) {
    ck_assert_msg(gst_harness_push(h, Buffer(g.second, pts += GST_MSECOND)) == GST_FLOW_OK, "%s",
                  g.first.c_str());
    ck_assert_int_eq(gst_harness_push(h, Buffer(sg::Encode(ValidPose()), pts += GST_MSECOND)),
                     GST_FLOW_OK);
    ++good;
  }
  ck_assert_uint_eq(BadBuffers(el), garbage.size());
  AssertOneWarningNoError(bus, "application/x-marker-pose");
  ck_assert(gst_harness_push_event(h, gst_event_new_eos()));
  Finish(&x);
  // Every good pose is logged, nothing else: header + one row each.
  std::ifstream in(csv);
  int lines = 0;
  for (std::string line; std::getline(in, line);) ++lines;
  ck_assert_int_eq(lines, 1 + good);
  std::remove(csv.c_str());
  g_rmdir(dir.c_str());
}
GST_END_TEST;

// rsisink takes both pose caps; a bad buffer is no pose and every telegram is still answered.
static void RsiSinkGarbage(const char *caps, const Garbage &garbage) {
  Harnessed x = Make("rsisink", NULL, {{"port", "0"}, {"config", Config()}}, caps);
  GstHarness *h = x.h;
  GstElement *el = x.el;
  GstBus *bus = x.bus;
  int port = 0;
  g_object_get(el, "bound-port", &port, NULL);
  LoopbackController c(Config(), port);
  uint64_t ipoc = 1000;
  GstClockTime pts = 0;
  for (const auto &g : garbage) {
    ck_assert_msg(gst_harness_push(h, Buffer(g.second, pts += GST_MSECOND)) == GST_FLOW_OK, "%s",
                  g.first.c_str());
    c.Send(ipoc += 4);
    sg::RsiTelegram t;
    sg::RsiReject r = sg::RsiReject::kMalformed;
    ck_assert_msg(c.Recv(&t, 2000, &r), "%s: no answer", g.first.c_str());
    ck_assert_int_eq(int(r), int(sg::RsiReject::kNone));
    ck_assert_uint_eq(t.ipoc, ipoc);
    SG_ASSERT_NEAR(c.Get(t, "RKorr.X"), 0, 0);
  }
  ck_assert_uint_eq(BadBuffers(el), garbage.size());
  AssertOneWarningNoError(bus, "pose buffer");
  Finish(&x);
}

GST_START_TEST(test_rsisink_garbage) {
  RsiSinkGarbage(sg::kMarkerPoseCaps, PoseGarbage());
  RsiSinkGarbage(sg::kPoseStateCaps, StateGarbage());
}
GST_END_TEST;

GST_START_TEST(test_stereopreview_garbage) {
  const int w = 64, hgt = 40;
  const std::string vcaps = "video/x-raw,format=GRAY8,width=" + std::to_string(w) +
                            ",height=" + std::to_string(hgt) + ",framerate=50/1";
  const std::string desc =
      "stereopreview name=pv width=128 ! appsink name=out sync=false "
      "appsrc name=l format=time caps=\"" +
      vcaps + "\" ! pv.sink_left appsrc name=r format=time caps=\"" + vcaps +
      "\" ! pv.sink_right "
      "appsrc name=o format=time caps=application/x-aruco-stereo ! pv.sink_obs "
      "appsrc name=p format=time caps=application/x-marker-pose ! pv.sink_pose";
  GError *err = nullptr;
  GstElement *pipe = gst_parse_launch(desc.c_str(), &err);
  ck_assert_msg(pipe && !err, "%s", err ? err->message : "?");
  GstAppSrc *src[4];
  const char *names[4] = {"l", "r", "o", "p"};
  for (int i = 0; i < 4; ++i) src[i] = GST_APP_SRC(gst_bin_get_by_name(GST_BIN(pipe), names[i]));
  GstElement *pv = gst_bin_get_by_name(GST_BIN(pipe), "pv");
  GstAppSink *sink = GST_APP_SINK(gst_bin_get_by_name(GST_BIN(pipe), "out"));
  ck_assert_int_ne(gst_element_set_state(pipe, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  const Garbage obs = ObservationGarbage(), pose = PoseGarbage();
  const size_t n = std::max(obs.size(), pose.size());
  for (size_t i = 0; i < n; ++i) {
    const GstClockTime pts = i * 20 * GST_MSECOND;
    for (int v = 0; v < 2; ++v) gst_app_src_push_buffer(src[v], Buffer(Bytes(w * hgt, 128), pts));
    if (i < obs.size()) gst_app_src_push_buffer(src[2], Buffer(obs[i].second, pts));
    if (i < pose.size()) gst_app_src_push_buffer(src[3], Buffer(pose[i].second, pts));
  }
  for (auto *s : src) gst_app_src_end_of_stream(s);
  GstBus *bus = gst_element_get_bus(pipe);
  // One preview frame per view pair: bad side buffers are skipped, the views still drawn.
  for (size_t i = 0; i < n; ++i) {
    GstSample *sample = gst_app_sink_try_pull_sample(sink, 30 * GST_SECOND);
    ck_assert_msg(sample != NULL, "preview frame %zu of %zu missing", i, n);
    gst_sample_unref(sample);
  }
  int warnings = 0;
  while (GstMessage *m = gst_bus_pop(bus)) {
    GError *e = NULL;
    gchar *dbg = NULL;
    if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_ERROR) {
      gst_message_parse_error(m, &e, &dbg);
      ck_abort_msg("error: %s (%s)", e->message, dbg ? dbg : "");
    }
    if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_WARNING) {
      gst_message_parse_warning(m, &e, &dbg);
      ck_assert_msg(strstr(e->message, "Malformed"), "%s", e->message);
      g_error_free(e);
      g_free(dbg);
      ++warnings;
    }
    gst_message_unref(m);
  }
  ck_assert_int_eq(warnings, 1);
  // All but the observation with the wrong image size: it decodes, and the preview draws it.
  ck_assert_uint_eq(BadBuffers(pv), obs.size() - 1 + pose.size());
  gst_object_unref(bus);
  gst_element_set_state(pipe, GST_STATE_NULL);
  for (auto *s : src) gst_object_unref(s);
  gst_object_unref(sink);
  gst_object_unref(pv);
  gst_object_unref(pipe);
}
GST_END_TEST;

// --- errors that are errors: configuration and resources, by category -----------------------

namespace {
// The bus holds an element error RESOURCE/NOT_FOUND whose text names PATH.
void ExpectNotFound(GstBus *bus, const char *path) {
  GstMessage *m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR);
  ck_assert(m != NULL);
  GError *e = NULL;
  gst_message_parse_error(m, &e, NULL);
  ck_assert_msg(g_error_matches(e, GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_NOT_FOUND) &&
                    strstr(e->message, path),
                "%s", e->message);
  g_error_free(e);
  gst_message_unref(m);
}

// A vfunc body as the elements write them (plain C++, may throw).
GstFlowReturn MayThrow(GstElement *, int n) {
  if (n < 0) throw sg::Error(sg::ErrorCategory::kResource, "cannot open /nonexistent/x", ENOENT);
  return n ? GST_FLOW_EOS : GST_FLOW_OK;
}
}  // namespace

GST_START_TEST(test_error_categories_and_domains) {
  const std::string dir = SgTempDir();
  const std::string bad = dir + "/bad.yml";
  std::ofstream(bad) << "%YAML:1.0\nimage_width: 0\n";
  struct Case {
    std::function<void()> load;
    sg::ErrorCategory category;
    GQuark domain;
    gint code;
  } cases[] = {
      {[] { sg::LoadStereoCalibration("/nonexistent/calib.yml"); }, sg::ErrorCategory::kResource,
       GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_NOT_FOUND},
      {[&] { sg::LoadStereoCalibration(bad); }, sg::ErrorCategory::kConfiguration,
       GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_SETTINGS},
      {[] { sg::LoadBody("/nonexistent/body.yml"); }, sg::ErrorCategory::kResource,
       GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_NOT_FOUND},
      {[&] { sg::LoadBody(bad); }, sg::ErrorCategory::kConfiguration, GST_RESOURCE_ERROR,
       GST_RESOURCE_ERROR_SETTINGS},
      {[] { sg::LoadRsiConfig("/nonexistent/rsi.xml"); }, sg::ErrorCategory::kResource,
       GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_NOT_FOUND},
      {[] { sg::ParseRsiConfig("<ROOT><CONFIG>", "inline"); }, sg::ErrorCategory::kConfiguration,
       GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_SETTINGS},
      {[] { throw std::invalid_argument("bad id"); }, sg::ErrorCategory::kConfiguration,
       GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_SETTINGS},
  };
  int i = 0;
  for (const Case &c : cases) {
    bool thrown = false;
    try {
      c.load();
    } catch (const std::exception &e) {
      thrown = true;
      const auto category = sg::CategoryOf(e);
      ck_assert_msg(category && *category == c.category, "case %d (%s): category %s", i, e.what(),
                    category ? sg::ErrorCategoryName(*category) : "none");
      const SgGstError g = sg_gst_error_for(e);
      ck_assert_msg(g.domain == c.domain && g.code == c.code, "case %d (%s): %s %d", i, e.what(),
                    g_quark_to_string(g.domain), g.code);
    }
    ck_assert_msg(thrown, "case %d did not throw", i);
    ++i;
  }
  // Anything else is a bug: LIBRARY/FAILED.
  const SgGstError other = sg_gst_error_for(std::runtime_error("?"));
  ck_assert(other.domain == GST_LIBRARY_ERROR && other.code == GST_LIBRARY_ERROR_FAILED);
  // And on the bus: a missing calibration file is RESOURCE/NOT_FOUND, naming the file.
  GstElement *el = gst_element_factory_make("stereotriangulate", NULL);
  GstBus *bus = AttachBus(el);
  g_object_set(el, "calibration", "/nonexistent/calib.yml", NULL);
  ck_assert_int_eq(gst_element_set_state(el, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  ExpectNotFound(bus, "/nonexistent/calib.yml");
  gst_element_set_state(el, GST_STATE_NULL);
  Detach(el, bus);
  gst_object_unref(el);
  // SG_GUARDED's wrapper: the result passes through; an exception is the fail value and one
  // element error of the exception's category.
  GstFlowReturn (*vfunc)(GstElement *, int) = SgGuard<MayThrow>::kCall<GST_FLOW_ERROR>;
  el = gst_element_factory_make("fakesink", NULL);
  bus = AttachBus(el);
  ck_assert_int_eq(vfunc(el, 1), GST_FLOW_EOS);
  ck_assert_int_eq(vfunc(el, 0), GST_FLOW_OK);
  ck_assert(gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR) == NULL);
  ck_assert_int_eq(vfunc(el, -1), GST_FLOW_ERROR);
  ExpectNotFound(bus, "/nonexistent/x");
  Detach(el, bus);
  gst_object_unref(el);
  std::remove(bad.c_str());
  g_rmdir(dir.c_str());
}
GST_END_TEST;

// --- the chain upstream of rsisink -------------------------------------------------------------

namespace {

// Replaces every `every`-th buffer on a pad by garbage of the pad's type (timestamps kept).
struct Corrupter {
  Garbage garbage;
  int every = 3;
  std::atomic<int> seen{0}, replaced{0};
  std::atomic<bool> all{false};  // phase 2: every buffer
};

GstPadProbeReturn Corrupt(GstPad *, GstPadProbeInfo *info, gpointer data) {
  auto *c = static_cast<Corrupter *>(data);
  const int i = c->seen++;
  if (!c->all && i % c->every != 0) return GST_PAD_PROBE_OK;
  GstBuffer *in = GST_PAD_PROBE_INFO_BUFFER(info);
  const Bytes &g = c->garbage[size_t(c->replaced++) % c->garbage.size()].second;
  GstBuffer *out = Buffer(g, GST_BUFFER_PTS(in), GST_BUFFER_OFFSET(in));
  GST_BUFFER_DURATION(out) = GST_BUFFER_DURATION(in);
  gst_buffer_unref(in);
  GST_PAD_PROBE_INFO_DATA(info) = out;
  return GST_PAD_PROBE_OK;
}

}  // namespace

GST_START_TEST(test_chain_garbage_robot_halts_smoothly) {
  // Tracking, then garbage at every data pad; rsisink gets the filtered state (pose-at queries).
  const std::string desc =
      "appsrc name=src is-live=true do-timestamp=true format=time "
      "caps=\"application/x-aruco-stereo,width=1920,height=1200\" "
      "! stereotriangulate name=tri calibration=\"" +
      Calibration() +
      "\" marker-size=50 ! posefilter name=filter max-age=100 "
      "! rsisink name=rsi port=0 engaged=true stale-timeout=100 config=\"" +
      Config() + "\"";
  GError *err = nullptr;
  GstElement *pipe = gst_parse_launch(desc.c_str(), &err);
  ck_assert_msg(pipe && !err, "%s", err ? err->message : "?");
  auto get = [&](const char *name) { return gst_bin_get_by_name(GST_BIN(pipe), name); };
  GstElement *src = get("src"), *tri = get("tri"), *filter = get("filter"), *rsi = get("rsi");
  Corrupter at_tri, at_filter, at_rsi;  // what each element receives
  at_tri.garbage = ObservationGarbage();
  at_filter.garbage = PoseGarbage();
  at_rsi.garbage = StateGarbage();
  at_filter.every = 4;
  at_rsi.every = 5;
  struct {
    GstElement *el;
    Corrupter *c;
  } taps[] = {{src, &at_tri}, {tri, &at_filter}, {filter, &at_rsi}};
  for (auto &t : taps) {
    GstPad *pad = gst_element_get_static_pad(t.el, "src");
    gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_BUFFER, Corrupt, t.c, NULL);
    gst_object_unref(pad);
  }
  double max_speed = 0, max_accel = 0;
  g_object_get(rsi, "max-speed", &max_speed, "max-accel", &max_accel, NULL);
  ck_assert_int_ne(gst_element_set_state(pipe, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  int port = 0;
  g_object_get(rsi, "bound-port", &port, NULL);
  ck_assert_int_gt(port, 0);

  // The camera side: a pair every 20 ms on the wall clock, the marker moving.
  std::atomic<bool> stop{false};
  std::thread feeder([&] {
    for (int i = 0; !stop; ++i) {
      const Bytes b = sg::Encode(Observation(0.25 + i * 0.002));
      gst_app_src_push_buffer(GST_APP_SRC(src), Buffer(b, GST_CLOCK_TIME_NONE, guint64(i)));
      g_usleep(20000);
    }
  });

  // The controller: one telegram per 4 ms cycle, each must be answered with its IPOC.
  LoopbackController c(Config(), port);
  const double dt = 0.004;
  uint64_t ipoc = 4000;
  int unanswered = 0, cycles = 0;
  double prev[3] = {0, 0, 0}, prev_v[3] = {0, 0, 0}, moved = 0;
  const gint64 t0 = g_get_monotonic_time();
  const int kTracking = 500, kGarbage = 500;  // 2 s tracking with garbage mixed in, 2 s garbage
  for (int i = 0; i < kTracking + kGarbage; ++i) {
    if (i == kTracking) {
      for (auto &t : taps) t.c->all = true;
    }
    g_usleep(std::max<gint64>(0, t0 + gint64(i) * 4000 - g_get_monotonic_time()));
    c.Send(ipoc += 4);
    ++cycles;
    sg::RsiTelegram t;
    sg::RsiReject r = sg::RsiReject::kMalformed;
    // An answer arrives or not; a late one for an earlier IPOC is skipped.
    bool got = false;
    while (c.Recv(&t, 200, &r)) {
      ck_assert_int_eq(int(r), int(sg::RsiReject::kNone));
      if (t.ipoc == ipoc) {
        got = true;
        break;
      }
    }
    if (!got) {
      ++unanswered;
      continue;
    }
    const char *keys[3] = {"RKorr.X", "RKorr.Y", "RKorr.Z"};
    for (int k = 0; k < 3; ++k) {
      const double x = c.Get(t, keys[k]);
      ck_assert(std::isfinite(x));
      const double v = (x - prev[k]) / dt;
      // Within the limits on every cycle (a margin for rounding).
      ck_assert_msg(std::fabs(v) <= max_speed * 1.001 + 1e-6, "cycle %d: %s speed %g mm/s", i,
                    keys[k], v);
      ck_assert_msg(std::fabs(v - prev_v[k]) / dt <= max_accel * 1.001 + 1e-3,
                    "cycle %d: %s acceleration %g mm/s^2", i, keys[k], (v - prev_v[k]) / dt);
      if (i < kTracking) moved = std::max(moved, std::fabs(x));
      prev[k] = x;
      prev_v[k] = v;
    }
  }
  stop = true;
  feeder.join();
  ck_assert_int_eq(unanswered, 0);
  ck_assert_int_eq(cycles, kTracking + kGarbage);
  // It tracked (moved), and at the end it is halted: no motion over the last cycles.
  ck_assert_msg(moved > 1, "never moved (%g mm)", moved);
  for (int k = 0; k < 3; ++k) SG_ASSERT_NEAR(prev_v[k], 0, 1e-9);
  gchar *state = nullptr;
  g_object_get(rsi, "state", &state, NULL);
  ck_assert_str_eq(state, "halted");
  g_free(state);
  ck_assert(BadBuffers(tri) > 0 && BadBuffers(filter) > 0 && BadBuffers(rsi) > 0);
  ck_assert_uint_eq(BadBuffers(tri), guint64(at_tri.replaced));
  GstBus *bus = gst_element_get_bus(pipe);
  ck_assert(gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR) == NULL);
  gst_object_unref(bus);
  gst_element_set_state(pipe, GST_STATE_NULL);
  for (GstElement *e : {src, tri, filter, rsi}) gst_object_unref(e);
  gst_object_unref(pipe);
}
GST_END_TEST;

static Suite *garbage_suite(void) {
  Suite *s = suite_create("garbage");
  TCase *tc = tcase_create("general");
  tcase_set_timeout(tc, 120);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_stereotriangulate_garbage);
  tcase_add_test(tc, test_posefilter_garbage);
  tcase_add_test(tc, test_posesink_garbage);
  tcase_add_test(tc, test_rsisink_garbage);
  tcase_add_test(tc, test_stereopreview_garbage);
  tcase_add_test(tc, test_error_categories_and_domains);
  tcase_add_test(tc, test_chain_garbage_robot_halts_smoothly);
  return s;
}

GST_CHECK_MAIN(garbage);
