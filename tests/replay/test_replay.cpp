// Record/replay that cannot stall (issue 12): recordings with dropped frames, one track ahead of
// the other by up to 1 s, one track ending early, raw and FFV1, are made in-process
// (virtualrigsrc -> matroskamux timecodescale=1, as record.pipeline writes them). Each replays
// through the shipped pipelines/replay.pipeline (its text, variables substituted as sg-run does)
// to EOS, every pair is counted, and two replays give byte-identical pose and state logs.
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/observation_csv.h"
#include "geometry/calibration.h"
#include "pipeline_file.h"
#include "sgtest.h"

namespace {

constexpr GstClockTime kPeriod = 20 * GST_MSECOND;  // 50 fps
constexpr int kFrames = 100;                        // per camera, before drops

// A pattern: which frame indices each camera drops, and a PTS shift per camera.
struct Pattern {
  const char *name;
  std::set<int> drop[2];
  GstClockTime shift[2] = {0, 0};
  const char *encoder = nullptr;  // nullptr: raw GRAY8
};

std::set<int> Range(int from, int to) {
  std::set<int> s;
  for (int i = from; i < to; ++i) s.insert(i);
  return s;
}

std::set<int> Union(std::set<int> a, const std::set<int> &b) {
  a.insert(b.begin(), b.end());
  return a;
}

std::vector<Pattern> Patterns() {
  std::vector<Pattern> p;
  p.push_back({"clean", {}});
  p.push_back({"drops", {{3, 4, 5, 20, 41, 77}, {10, 11, 12, 13, 40, 41, 60}}});
  p.push_back({"right starts 1 s late", {{}, Range(0, 50)}});
  p.push_back({"left starts 0.5 s late, right ends 0.6 s early", {Range(0, 25), Range(70, 100)}});
  Pattern ahead{"right 1 s ahead in time, drops, left ends 0.4 s early", {}};
  ahead.shift[1] = GST_SECOND;  // right's PTS are 1 s later: the file carries it 1 s ahead
  ahead.drop[0] = Union({7, 8, 30}, Range(80, 100));
  ahead.drop[1] = {2, 9, 15, 16};
  p.push_back(ahead);
  Pattern ffv1{"FFV1, drops, right ends early", {{5, 6}, Union({12}, Range(80, 100))}};
  ffv1.encoder = "avenc_ffv1";
  p.push_back(ffv1);
  return p;
}

// The virtual cell scaled to 480x300: the same geometry, a quarter of the pixels' side.
std::string SmallCalibration(const std::string &dir) {
  sg::StereoCalibration c =
      sg::LoadStereoCalibration(SgSourcePath("data/virtual-cell/calibration.yml"));
  const double s = 0.25;
  c.image_width = int(c.image_width * s);
  c.image_height = int(c.image_height * s);
  for (cv::Matx33d *m : {&c.M1, &c.M2})
    for (int r = 0; r < 2; ++r)
      for (int k = 0; k < 3; ++k) (*m)(r, k) *= s;
  const std::string path = dir + "/calibration.yml";
  sg::SaveStereoCalibration(path, c);
  return path;
}

struct Tap {
  const Pattern *pattern;
  int camera;
  int index = 0;
  std::vector<GstClockTime> written;  // PTS of the frames that reach the muxer
};

GstPadProbeReturn DropAndShift(GstPad *, GstPadProbeInfo *info, gpointer data) {
  Tap *t = static_cast<Tap *>(data);
  const int i = t->index++;
  if (t->pattern->drop[t->camera].count(i)) return GST_PAD_PROBE_DROP;
  GstBuffer *buf = gst_buffer_make_writable(GST_PAD_PROBE_INFO_BUFFER(info));
  GST_BUFFER_PTS(buf) += t->pattern->shift[t->camera];
  GST_BUFFER_DTS(buf) = GST_CLOCK_TIME_NONE;
  t->written.push_back(GST_BUFFER_PTS(buf));
  GST_PAD_PROBE_INFO_DATA(info) = buf;
  return GST_PAD_PROBE_OK;
}

// Runs DESC to EOS (an ERROR or no EOS within the timeout fails the test).
void RunToEos(GstElement *pipe, const char *what, GstClockTime timeout = 120 * GST_SECOND) {
  ck_assert_int_ne(gst_element_set_state(pipe, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  GstBus *bus = gst_element_get_bus(pipe);
  GstMessage *m =
      gst_bus_timed_pop_filtered(bus, timeout, GstMessageType(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  std::string err;
  if (m && GST_MESSAGE_TYPE(m) == GST_MESSAGE_ERROR) {
    GError *e = nullptr;
    gchar *dbg = nullptr;
    gst_message_parse_error(m, &e, &dbg);
    err = std::string(e->message) + " | " + (dbg ? dbg : "");
    g_error_free(e);
    g_free(dbg);
  }
  const bool eos = m && GST_MESSAGE_TYPE(m) == GST_MESSAGE_EOS;
  if (m) gst_message_unref(m);
  gst_object_unref(bus);
  gst_element_set_state(pipe, GST_STATE_NULL);
  ck_assert_msg(eos, "%s: %s", what, m ? err.c_str() : "no EOS: the pipeline stalled");
}

// Writes the recording; returns the PTS each camera's track holds.
std::vector<GstClockTime> Record(const Pattern &p, const std::string &calib, const std::string &mkv,
                                 std::vector<GstClockTime> *right) {
  const std::string body = SgSourcePath("data/virtual-cell/body.yml");
  std::string desc;
  for (int cam = 0; cam < 2; ++cam) {
    const char *name = cam ? "right" : "left";
    desc += std::string("virtualrigsrc name=") + name + " camera=" + name + " calibration=\"" +
            calib + "\" body=\"" + body + "\" num-buffers=" + std::to_string(kFrames) +
            " ! video/x-raw,framerate=50/1 ! " + (p.encoder ? std::string(p.encoder) + " ! " : "") +
            "mux.video_" + std::to_string(cam) + " ";
  }
  desc += "matroskamux name=mux timecodescale=1 ! filesink location=\"" + mkv + "\"";
  GError *err = nullptr;
  GstElement *pipe = gst_parse_launch(desc.c_str(), &err);
  ck_assert_msg(pipe && !err, "%s: %s", desc.c_str(), err ? err->message : "?");
  Tap taps[2] = {{&p, 0, 0, {}}, {&p, 1, 0, {}}};
  for (int cam = 0; cam < 2; ++cam) {
    GstElement *src = gst_bin_get_by_name(GST_BIN(pipe), cam ? "right" : "left");
    GstPad *pad = gst_element_get_static_pad(src, "src");
    gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_BUFFER, DropAndShift, &taps[cam], nullptr);
    gst_object_unref(pad);
    gst_object_unref(src);
  }
  RunToEos(pipe, "recording");
  gst_object_unref(pipe);
  *right = taps[1].written;
  return taps[0].written;
}

// What arucostereo's documented pairing makes of the two tracks (docs/architecture.md): a pair
// for each instant in both; an unpartnered frame is dropped, except after the other track's
// last frame (its EOS), where frames go alone.
size_t ExpectedPairs(const std::vector<GstClockTime> &l, const std::vector<GstClockTime> &r) {
  const std::set<GstClockTime> ls(l.begin(), l.end()), rs(r.begin(), r.end());
  size_t n = 0;
  for (GstClockTime t : ls) n += rs.count(t) || t > *rs.rbegin();
  for (GstClockTime t : rs) n += !ls.count(t) && t > *ls.rbegin();
  return n;
}

std::string Slurp(const std::string &path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

size_t Rows(const std::string &csv) {
  return size_t(std::count(csv.begin(), csv.end(), '\n')) - 1;  // minus the header
}

// The shipped replay pipeline, substituted as sg-run does, run to EOS.
void Replay(const std::string &mkv, const std::string &calib, const std::string &out) {
  sg::PipelineTemplate t = sg::LoadPipelineTemplate(SgSourcePath("pipelines/replay.pipeline"));
  const std::string text =
      sg::Substitute(t, {{"RECORDING", mkv},
                         {"OUT", out},
                         {"CALIBRATION", calib},
                         {"BODY", SgSourcePath("data/virtual-cell/body.yml")}});
  GError *err = nullptr;
  GstElement *pipe = gst_parse_launch(text.c_str(), &err);
  ck_assert_msg(pipe && !err, "replay.pipeline: %s", err ? err->message : "?");
  RunToEos(pipe, "replay");
  gst_object_unref(pipe);
}

}  // namespace

GST_START_TEST(test_replay_matrix) {
  ck_assert_msg(gst_element_factory_find("avenc_ffv1") != nullptr,
                "avenc_ffv1 missing: install gstreamer1.0-libav (scripts/bootstrap.sh)");
  const std::string dir = SgTempDir();
  const std::string calib = SmallCalibration(dir);
  for (const Pattern &p : Patterns()) {
    const std::string mkv = dir + "/stereo.mkv";
    std::vector<GstClockTime> right;
    const std::vector<GstClockTime> left = Record(p, calib, mkv, &right);
    ck_assert(!left.empty() && !right.empty());
    const size_t expected = ExpectedPairs(left, right);
    std::string poses[2], states[2], observations[2];
    size_t observed_pairs = 0;
    for (int run = 0; run < 2; ++run) {
      const std::string out = dir + "/replay" + std::to_string(run);
      ck_assert_int_eq(g_mkdir_with_parents(out.c_str(), 0700), 0);
      Replay(mkv, calib, out);
      poses[run] = Slurp(out + "/poses.csv");
      states[run] = Slurp(out + "/states.csv");
      observations[run] = Slurp(out + "/observations.csv");
      observed_pairs = sg::ReadObservationCsv(out + "/observations.csv").size();
      for (const char *csv : {"/poses.csv", "/states.csv", "/observations.csv"})
        unlink((out + csv).c_str());
    }
    g_print("replay '%s': %zu + %zu frames, %zu pairs expected, %zu poses\n", p.name, left.size(),
            right.size(), expected, Rows(poses[0]));
    ck_assert_msg(Rows(poses[0]) == expected, "'%s': %zu poses, expected %zu pairs", p.name,
                  Rows(poses[0]), expected);
    ck_assert_msg(Rows(states[0]) == expected, "'%s': %zu states, expected %zu", p.name,
                  Rows(states[0]), expected);
    ck_assert_msg(observed_pairs == expected, "'%s': %zu observed pairs, expected %zu", p.name,
                  observed_pairs, expected);
    ck_assert_msg(poses[0] == poses[1], "'%s': two replays differ (poses.csv)", p.name);
    ck_assert_msg(observations[0] == observations[1], "'%s': two replays differ (observations.csv)",
                  p.name);
    ck_assert_msg(states[0] == states[1], "'%s': two replays differ (states.csv)", p.name);
    // The pairs were tracked, not just counted (the clean recording sees the body throughout).
    if (std::string(p.name) == "clean")
      ck_assert_msg(poses[0].find(",1,") != std::string::npos, "no valid pose in the replay");
    unlink(mkv.c_str());
  }
  unlink(calib.c_str());
  for (int run = 0; run < 2; ++run) rmdir((dir + "/replay" + std::to_string(run)).c_str());
  rmdir(dir.c_str());
}
GST_END_TEST;

static Suite *replay_suite(void) {
  Suite *s = suite_create("replay");
  TCase *tc = tcase_create("general");
  tcase_set_timeout(tc, 600);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_replay_matrix);
  return s;
}

GST_CHECK_MAIN(replay);
