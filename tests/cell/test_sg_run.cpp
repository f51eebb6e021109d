// sg-run: variable substitution, exit codes and messages, Ctrl-C -> EOS (a Matroska recording is
// complete after SIGINT), a second Ctrl-C aborts, and a full disk stops only the recording branch.
#include <gst/app/gstappsink.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>

#include "cell_test_util.h"
#include "core/observation_csv.h"
#include "pipeline_file.h"
#include "sgtest.h"

namespace {

using sgtest::Slurp;

void WriteFile(const std::string& p, const std::string& text) { std::ofstream(p) << text; }

std::string SgRun() {
  const char* root = g_getenv("SG_BUILD_ROOT");
  return std::string(root ? root : ".") + "/tools/sg-run/sg-run";
}

using Proc = sgtest::Child;

Proc Start(const std::string& dir, const std::vector<std::string>& args) {
  static int n = 0;
  std::vector<std::string> argv = {SgRun()};
  argv.insert(argv.end(), args.begin(), args.end());
  const std::string id = std::to_string(n++);
  return sgtest::Spawn(argv, dir + "/out" + id + ".txt", dir + "/err" + id + ".txt");
}

int Wait(Proc* p, double timeout_s = 60) { return sgtest::WaitChild(p, timeout_s); }

int RunSync(const std::string& dir, const std::vector<std::string>& args, std::string* err) {
  Proc p = Start(dir, args);
  const int rc = Wait(&p);
  *err = Slurp(p.err);
  return rc;
}

// Waits until `path` has grown past `bytes` (the pipeline is running), up to 20 s.
bool WaitForFile(const std::string& path, off_t bytes) {
  for (int i = 0; i < 400; ++i) {
    struct stat st;
    if (stat(path.c_str(), &st) == 0 && st.st_size > bytes) return true;
    g_usleep(50000);
  }
  return false;
}

std::map<std::string, std::string> ReadStats(const std::string& path) {
  std::map<std::string, std::string> m;
  std::istringstream in(Slurp(path));
  std::string line;
  while (std::getline(in, line)) {
    const size_t eq = line.find('=');
    if (eq != std::string::npos) m[line.substr(0, eq)] = line.substr(eq + 1);
  }
  return m;
}

// Frames and duration of a Matroska file, read back through matroskademux.
struct MkvInfo {
  bool ok = false;
  int frames = 0;
  gint64 duration = -1;
  std::string error;
};

MkvInfo ReadMkv(const std::string& path) {
  MkvInfo info;
  gchar* desc = g_strdup_printf(
      "filesrc location=\"%s\" ! matroskademux ! appsink name=s sync=false", path.c_str());
  GError* err = nullptr;
  GstElement* p = gst_parse_launch(desc, &err);
  g_free(desc);
  if (!p) {
    info.error = err ? err->message : "?";
    return info;
  }
  GstAppSink* sink = GST_APP_SINK(gst_bin_get_by_name(GST_BIN(p), "s"));
  gst_element_set_state(p, GST_STATE_PAUSED);
  if (gst_element_get_state(p, nullptr, nullptr, 10 * GST_SECOND) == GST_STATE_CHANGE_SUCCESS)
    gst_element_query_duration(p, GST_FORMAT_TIME, &info.duration);
  gst_element_set_state(p, GST_STATE_PLAYING);
  while (GstSample* s = gst_app_sink_try_pull_sample(sink, 5 * GST_SECOND)) {
    ++info.frames;
    gst_sample_unref(s);
  }
  GstBus* bus = gst_element_get_bus(p);
  if (GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR)) {
    GError* e = nullptr;
    gst_message_parse_error(m, &e, nullptr);
    info.error = e ? e->message : "?";
    if (e) g_error_free(e);
    gst_message_unref(m);
  }
  info.ok = gst_app_sink_is_eos(sink) && info.error.empty();
  gst_object_unref(bus);
  gst_object_unref(sink);
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(p);
  return info;
}

const char* kRecordPipeline =
    "# a recording of a live test source\n"
    "videotestsrc is-live=true pattern=ball\n"
    "  ! video/x-raw,format=GRAY8,width=320,height=240,framerate=${FPS:-25}/1\n"
    "  ! matroskamux timecodescale=1 ! filesink location=\"${OUT}\"\n";

}  // namespace

GST_START_TEST(test_substitution) {
  auto t = sg::ParsePipelineTemplate(
      "# ${IGNORED} in a comment\n"
      "a name=${NAME} x=${N:-5}\n"
      "   # indented comment ${ALSO_IGNORED}\n"
      "b y=${N} z=\"${PATH_2:-/tmp/a b}\"\n",
      "t.pipeline");
  ck_assert_int_eq(t.variables.size(), 3);
  ck_assert_str_eq(t.variables[0].name.c_str(), "NAME");
  ck_assert(!t.variables[0].has_default);
  ck_assert_str_eq(t.variables[1].default_value.c_str(), "5");
  ck_assert_int_eq(t.variables[2].line, 4);
  std::string out = sg::Substitute(t, {{"NAME", "left"}});
  ck_assert_str_eq(out.c_str(), "\na name=left x=5\n\nb y=5 z=\"/tmp/a b\"\n");
  out = sg::Substitute(t, {{"NAME", "l"}, {"N", "7"}, {"PATH_2", "p"}});
  ck_assert(out.find("x=7") != std::string::npos && out.find("y=7") != std::string::npos);
  ck_assert(out.find("z=\"p\"") != std::string::npos);
}
GST_END_TEST

GST_START_TEST(test_substitution_errors) {
  auto t = sg::ParsePipelineTemplate("a x=${A} y=${B}\n", "f.pipeline");
  try {
    sg::Substitute(t, {{"A", "1"}, {"TYPO", "2"}});
    ck_abort_msg("no error");
  } catch (const sg::PipelineFileError& e) {
    const std::string m = e.what();
    ck_assert_msg(m.find("missing variable(s) B (line 1)") != std::string::npos, "%s", e.what());
    ck_assert_msg(m.find("TYPO") != std::string::npos, "%s", e.what());
    ck_assert_msg(m.find("f.pipeline") != std::string::npos, "%s", e.what());
  }
  for (const char* bad : {"a x=${A\n}", "a x=${lower}", "a x=${}", "a ${A:-1} ${A:-2}"}) {
    try {
      sg::ParsePipelineTemplate(bad, "b.pipeline");
      ck_abort_msg("accepted '%s'", bad);
    } catch (const sg::PipelineFileError& e) {
      ck_assert_msg(std::string(e.what()).find("b.pipeline:1") != std::string::npos, "%s",
                    e.what());
    }
  }
  ck_assert_str_eq(sg::ParseAssignment("X_1=a=b").second.c_str(), "a=b");
  ck_assert_str_eq(sg::ParseAssignment("EMPTY=").second.c_str(), "");
  for (const char* bad : {"novalue", "=x", "lower=1", "1X=2"}) {
    try {
      sg::ParseAssignment(bad);
      ck_abort_msg("accepted '%s'", bad);
    } catch (const sg::PipelineFileError&) {
    }
  }
}
GST_END_TEST

// Runs `desc` to `state` (PLAYING: also for a moment, or to EOS if `eos`); returns the first bus
// error or "" (a description that does not parse, or a state change that fails, is an error).
static std::string Launch(const std::string& desc, GstState state, bool eos) {
  GError* err = nullptr;
  GstElement* pipe = gst_parse_launch(desc.c_str(), &err);
  if (!pipe || err) {
    const std::string m = std::string("parse: ") + (err ? err->message : "?");
    if (err) g_error_free(err);
    if (pipe) gst_object_unref(pipe);
    return m;
  }
  std::string out;
  GstBus* bus = gst_element_get_bus(pipe);
  if (gst_element_set_state(pipe, state) == GST_STATE_CHANGE_FAILURE) out = "state change failed";
  gst_element_get_state(pipe, nullptr, nullptr, 20 * GST_SECOND);
  const GstMessageType types =
      static_cast<GstMessageType>(GST_MESSAGE_ERROR | (eos ? GST_MESSAGE_EOS : 0));
  // Errors posted while going up, then (PLAYING) a second of running or the end of stream.
  GstMessage* msg = gst_bus_timed_pop_filtered(
      bus, state == GST_STATE_PLAYING ? (eos ? 60 : 1) * GST_SECOND : 0, types);
  if (msg && GST_MESSAGE_TYPE(msg) == GST_MESSAGE_ERROR) {
    GError* e = nullptr;
    gst_message_parse_error(msg, &e, nullptr);
    out = std::string(GST_OBJECT_NAME(GST_MESSAGE_SRC(msg))) + ": " + (e ? e->message : "?");
    if (e) g_error_free(e);
  } else if (eos && !msg && out.empty()) {
    out = "no EOS";
  }
  if (msg) gst_message_unref(msg);
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(bus);
  gst_object_unref(pipe);
  return out;
}

// Every shipped pipeline file parses and documents its required variables; with its variables
// substituted each one builds (gst_parse_launch: every element and property exists), and each
// that needs no hardware runs: preview (virtual rig) plays, replay plays a recording made here to
// its end and logs every pair. The aravissrc pipelines go to READY (no camera is opened there).
GST_START_TEST(test_shipped_pipelines_parse) {
  gst_init(nullptr, nullptr);
  const std::string dir = SgTempDir();
  const std::string calib = SgSourcePath("data/virtual-cell/calibration.yml");
  const std::string body = SgSourcePath("data/virtual-cell/body.yml");
  // A five-pair recording as record.pipeline writes it (two GRAY8 tracks, ns timecodes).
  std::string rig;
  for (const char* cam : {"left", "right"})
    rig += std::string("virtualrigsrc camera=") + cam + " calibration=\"" + calib + "\" body=\"" +
           body + "\" num-buffers=5 ! queue ! mux.video_" + (cam[0] == 'l' ? "0 " : "1 ");
  const std::string rec = dir + "/rec.mkv";
  ck_assert_str_eq(
      Launch(rig + "matroskamux name=mux timecodescale=1 ! filesink location=\"" + rec + "\"",
             GST_STATE_PLAYING, true)
          .c_str(),
      "");
  const std::string key = dir + "/link.key";  // the remote link's, mode 0600 (lib/link/key_file.h)
  WriteFile(key, "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d\n");
  chmod(key.c_str(), 0600);
  const std::map<std::string, std::string> values = {
      {"OUT", dir},
      {"RECORDING", rec},
      {"CAMERA_LEFT", "Fake_1"},
      {"CAMERA_RIGHT", "Fake_1"},
      {"CALIBRATION", calib},
      {"BODY", body},
      {"RSI_CONFIG", SgSourcePath("rsi/sensorguide.xml")},
      {"RSI_PORT", std::to_string(20000 + g_random_int_range(0, 20000))},
      {"CONTROLLER", "127.0.0.1"},
      {"REGISTRATION", SgSourcePath("data/virtual-cell/registration.yml")},
      {"PREVIEW_SINK", "fakesink sync=false"},
      {"PICTURE_SINK", "fakesink sync=false"},
      {"KEY", key},
      {"CELL_HOST", "127.0.0.1"},
      {"POSE_PORT", std::to_string(20000 + 2 * g_random_int_range(0, 10000))},
      {"CLOCK_PORT", std::to_string(40001 + 2 * g_random_int_range(0, 10000))}};
  const std::map<std::string, GstState> run_to = {
      {"preview", GST_STATE_PLAYING},    {"replay", GST_STATE_PLAYING},
      {"virtual-cell", GST_STATE_READY}, {"cell", GST_STATE_READY},
      {"record", GST_STATE_READY},       {"calibration-capture", GST_STATE_READY},
      {"operator", GST_STATE_READY},     {"gateway", GST_STATE_READY}};
  for (const auto& f : run_to) {
    const std::string path = SgSourcePath("pipelines/" + f.first + ".pipeline");
    auto t = sg::LoadPipelineTemplate(path);
    ck_assert_msg(!t.variables.empty(), "%s has no variables", f.first.c_str());
    const std::string raw = Slurp(path);
    std::string comments;  // the file's comment lines
    std::istringstream in(raw);
    for (std::string line; std::getline(in, line);)
      if (line.rfind("#", 0) == 0) comments += line + "\n";
    std::map<std::string, std::string> vars;
    for (const auto& v : t.variables) {
      if (!v.has_default)
        ck_assert_msg(comments.find(" " + v.name + " ") != std::string::npos ||
                          comments.find(" " + v.name + ",") != std::string::npos,
                      "%s: required variable %s is not documented", f.first.c_str(),
                      v.name.c_str());
      const auto it = values.find(v.name);
      if (it != values.end()) vars[it->first] = it->second;
      // Each its own output: a later pipeline going to READY would empty the replay's CSVs.
      if (v.name == "RECORDING" && f.first != "replay") vars[v.name] = dir + "/" + f.first + ".mkv";
      if (v.name == "OUT") vars[v.name] = dir + "/" + f.first;
    }
    g_mkdir_with_parents((dir + "/" + f.first).c_str(), 0755);
    const std::string err = Launch(sg::Substitute(t, vars), f.second, f.first == "replay");
    std::printf("%s: %s %s\n", f.first.c_str(), gst_element_state_get_name(f.second),
                err.empty() ? "ok" : err.c_str());
    ck_assert_msg(err.empty(), "%s: %s", f.first.c_str(), err.c_str());
  }
  // The replay logged every recorded pair (header + 5 rows), both measured and filtered.
  for (const char* csv : {"/poses.csv", "/states.csv"}) {
    const std::string text = Slurp(dir + "/replay" + csv);
    ck_assert_msg(std::count(text.begin(), text.end(), '\n') == 6, "%s:\n%s", csv, text.c_str());
  }
  // ... and what the detector saw in each pair: both frames there, the body in view.
  const std::vector<sg::StereoObservation> seen =
      sg::ReadObservationCsv(dir + "/replay/observations.csv");
  ck_assert_uint_eq(seen.size(), 5);
  for (const auto& p : seen) {
    ck_assert(p.left.present && p.right.present);
    ck_assert(!p.left.markers.empty() && !p.right.markers.empty());
  }
}
GST_END_TEST

GST_START_TEST(test_exit_codes) {
  const std::string dir = SgTempDir();
  std::string err;
  WriteFile(dir + "/rec.pipeline", kRecordPipeline);
  // Missing variable: status 2, names the variable.
  ck_assert_int_eq(RunSync(dir, {dir + "/rec.pipeline"}, &err), 2);
  ck_assert_msg(err.find("missing variable(s) OUT") != std::string::npos, "%s", err.c_str());
  // Bad pipeline description: status 2.
  WriteFile(dir + "/bad.pipeline", "nosuchelement ! fakesink\n");
  ck_assert_int_eq(RunSync(dir, {dir + "/bad.pipeline"}, &err), 2);
  ck_assert_msg(err.find("nosuchelement") != std::string::npos, "%s", err.c_str());
  // Missing file.
  ck_assert_int_eq(RunSync(dir, {dir + "/none.pipeline"}, &err), 2);
  ck_assert_msg(err.find("none.pipeline") != std::string::npos, "%s", err.c_str());
  // An element error at run time: status 1, the element and the reason.
  WriteFile(dir + "/err.pipeline", "filesrc location=\"${IN}\" ! fakesink\n");
  ck_assert_int_eq(RunSync(dir, {dir + "/err.pipeline", "IN=" + dir + "/missing.bin"}, &err), 1);
  ck_assert_msg(
      err.find("filesrc0") != std::string::npos && err.find("missing.bin") != std::string::npos,
      "%s", err.c_str());
  // Bad options.
  ck_assert_int_eq(RunSync(dir, {"--duration", "soon", dir + "/rec.pipeline"}, &err), 2);
  ck_assert_int_eq(RunSync(dir, {dir + "/rec.pipeline", "OUT"}, &err), 2);
  // --print shows the substituted text.
  Proc p = Start(dir, {"--print", dir + "/rec.pipeline", "OUT=/x/y.mkv", "FPS=10"});
  ck_assert_int_eq(Wait(&p), 0);
  const std::string printed = Slurp(p.out);
  ck_assert_msg(printed.find("location=\"/x/y.mkv\"") != std::string::npos &&
                    printed.find("framerate=10/1") != std::string::npos,
                "%s", printed.c_str());
}
GST_END_TEST

// Ctrl-C ends with EOS: the Matroska file holds every frame the source made and is finalised.
GST_START_TEST(test_sigint_finalises_recording) {
  const std::string dir = SgTempDir();
  WriteFile(dir + "/rec.pipeline", kRecordPipeline);
  Proc p =
      Start(dir, {"--stats", dir + "/stats.txt", dir + "/rec.pipeline", "OUT=" + dir + "/rec.mkv"});
  ck_assert_msg(WaitForFile(dir + "/rec.mkv", 200000), "no recording grows");
  g_usleep(500000);
  kill(p.pid, SIGINT);
  ck_assert_int_eq(Wait(&p), 0);
  auto stats = ReadStats(dir + "/stats.txt");
  const int made = std::atoi(stats["frames_videotestsrc0"].c_str());
  MkvInfo mkv = ReadMkv(dir + "/rec.mkv");
  ck_assert_msg(mkv.ok, "recording unreadable after SIGINT: %s", mkv.error.c_str());
  ck_assert_int_ge(made, 5);
  ck_assert_int_eq(mkv.frames, made);  // nothing lost
  // A finalised file knows its duration (written at EOS).
  ck_assert_msg(
      mkv.duration > 0 && std::llabs(mkv.duration - made * GST_SECOND / 25) < 5 * GST_SECOND / 25,
      "duration %lld for %d frames", static_cast<long long>(mkv.duration), made);
  ck_assert_str_eq(stats["exit_code"].c_str(), "0");
}
GST_END_TEST

// A second Ctrl-C aborts at once while EOS is still working through queued data; without it
// --eos-timeout ends the wait with status 3.
GST_START_TEST(test_second_sigint_aborts) {
  const std::string dir = SgTempDir();
  // EOS waits behind a queue of frames that each take 200 ms.
  WriteFile(dir + "/slow.pipeline",
            "videotestsrc is-live=true ! video/x-raw,width=64,height=48,framerate=50/1\n"
            "  ! queue max-size-buffers=500 ! identity sleep-time=200000 ! fakesink\n");
  for (int pass = 0; pass < 2; ++pass) {
    Proc p = Start(dir, {"--eos-timeout", "1", "-q", dir + "/slow.pipeline"});
    g_usleep(1500000);
    kill(p.pid, SIGINT);
    if (pass == 0) {
      g_usleep(200000);
      kill(p.pid, SIGINT);
      ck_assert_int_eq(Wait(&p, 5), 130);
      ck_assert(Slurp(p.err).find("aborted") != std::string::npos);
    } else {
      ck_assert_int_eq(Wait(&p, 10), 3);
      ck_assert(Slurp(p.err).find("EOS did not arrive") != std::string::npos);
    }
  }
}
GST_END_TEST

// A full disk stops the recording branch (rec*) only: the rest keeps running until --duration,
// and sg-run says so (exit status 4).
GST_START_TEST(test_disk_full_stops_only_recording) {
  const std::string dir = SgTempDir();
  const std::string full = dir + "/tiny";
  ck_assert_int_eq(mkdir(full.c_str(), 0700), 0);
  ck_assert_msg(mount("tmpfs", full.c_str(), "tmpfs", 0, "size=512k") == 0,
                "cannot mount a tmpfs (the test needs root): %s", g_strerror(errno));
  WriteFile(dir + "/tee.pipeline",
            "videotestsrc is-live=true ! video/x-raw,format=GRAY8,width=320,height=240,"
            "framerate=25/1 ! tee name=t\n"
            "t. ! queue ! fakesink name=tracking\n"
            "t. ! queue name=recq leaky=downstream max-size-buffers=4 ! matroskamux name=recmux "
            "timecodescale=1 ! filesink name=recfile location=\"${OUT}\"\n");
  Proc p = Start(dir, {"--duration", "3", "--stats", dir + "/stats.txt", dir + "/tee.pipeline",
                       "OUT=" + full + "/rec.mkv"});
  const int rc = Wait(&p, 30);
  umount(full.c_str());
  const std::string err = Slurp(p.err);
  ck_assert_msg(rc == 4, "exit %d: %s", rc, err.c_str());
  ck_assert_msg(err.find("recording stopped") != std::string::npos &&
                    err.find("recfile") != std::string::npos,
                "%s", err.c_str());
  auto stats = ReadStats(dir + "/stats.txt");
  ck_assert_str_eq(stats["rec_failed"].c_str(), "1");
  // 512 kB hold ~6 frames: the source ran on for the whole 3 s (> 2 s of frames).
  ck_assert_int_ge(std::atoi(stats["frames_videotestsrc0"].c_str()), 50);
  ck_assert_int_le(std::atoi(stats["rec_frames"].c_str()), 10);
}
GST_END_TEST

static Suite* sg_run_suite() {
  Suite* s = suite_create("sg_run");
  TCase* tc = tcase_create("runner");
  tcase_set_timeout(tc, 60);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_substitution);
  tcase_add_test(tc, test_substitution_errors);
  tcase_add_test(tc, test_shipped_pipelines_parse);
  tcase_add_test(tc, test_exit_codes);
  tcase_add_test(tc, test_sigint_finalises_recording);
  tcase_add_test(tc, test_second_sigint_aborts);
  tcase_add_test(tc, test_disk_full_stops_only_recording);
  return s;
}

GST_CHECK_MAIN(sg_run)
