// sg-run's status line (tools/sg-run/status_board.h): what the counters and the elements'
// messages make of it, and the final figures (--stats).
#include <map>
#include <string>
#include <vector>

#include "sgtest.h"
#include "status_board.h"

namespace {

void Has(const std::string &line, const char *needle) {
  ck_assert_msg(line.find(needle) != std::string::npos, "'%s' lacks '%s'", line.c_str(), needle);
}

GstStructure *Parse(const char *text) {
  GstStructure *s = gst_structure_from_string(text, nullptr);
  ck_assert_msg(s != nullptr, "cannot parse %s", text);
  return s;
}

}  // namespace

GST_START_TEST(test_counters_and_rates) {
  sg::StatusBoard b;
  b.cams.push_back(std::make_unique<sg::Counter>());
  b.cams[0]->label = "left";
  b.cams[0]->n = 100;
  b.have_pairs = b.have_poses = b.have_states = true;
  b.pairs.n = 98;
  b.poses_in.n = 98;
  b.poses_valid.n = 49;
  b.invalid_reason[0].n = 40;  // no marker
  b.invalid_reason[5].n = 9;   // one view
  b.states.n = 98;
  std::string line = b.Line(2.0, 2.0, {}, nullptr);
  Has(line, "[    2.0 s]");
  Has(line, "cam left 50.0 fps");
  Has(line, "pairs 49.0/s (98)");
  Has(line, "tracked 50.0 % (49), lost mostly: no marker");
  Has(line, "poses 49.0/s");
  ck_assert_msg(line.find("rec ") == std::string::npos, "%s", line.c_str());
  // The next interval's rate counts only what came since.
  b.pairs.n = 148;
  line = b.Line(3.0, 1.0, {}, nullptr);
  Has(line, "pairs 50.0/s (148)");
  // Whole-run averages and the final figures.
  std::map<std::string, std::string> stats;
  line = b.Line(4.0, -1, {}, &stats);
  Has(line, "pairs 37.0/s (148)");
  ck_assert_str_eq(stats.at("pairs").c_str(), "148");
  ck_assert_str_eq(stats.at("poses_valid").c_str(), "49");
  ck_assert_str_eq(stats.at("invalid_no_marker").c_str(), "40");
  ck_assert_str_eq(stats.at("invalid_one_view").c_str(), "9");
  ck_assert_str_eq(stats.at("frames_left").c_str(), "100");
}
GST_END_TEST;

GST_START_TEST(test_recording_part) {
  sg::StatusBoard b;
  b.rec_in.n = 100;
  b.rec_out.n = 90;
  sg::RecordingStatus rec;
  rec.present = true;
  rec.queued = 4;  // 100 in, 90 written, 4 queued: 6 dropped by the leaky queues
  std::map<std::string, std::string> stats;
  Has(b.Line(1, 1, rec, &stats), "rec 90 frames, 6 dropped");
  ck_assert_str_eq(stats.at("rec_failed").c_str(), "0");
  rec.failed = true;  // a failed branch's queues no longer count
  Has(b.Line(1, 1, rec, &stats), "rec 90 frames, 10 dropped (STOPPED)");
  ck_assert_str_eq(stats.at("rec_failed").c_str(), "1");
}
GST_END_TEST;

GST_START_TEST(test_element_messages) {
  sg::StatusBoard b;
  GstStructure *det1 = Parse(
      "arucostereo-stats, pairs=(guint64)50, pair-ms=(double)2.0, pair-cpu-ms=(double)3.0, "
      "dropped-left=(guint64)1, dropped-right=(guint64)2, timeouts=(guint64)0");
  GstStructure *det2 = Parse(
      "arucostereo-stats, pairs=(guint64)150, pair-ms=(double)4.0, pair-cpu-ms=(double)5.0, "
      "dropped-left=(guint64)1, dropped-right=(guint64)3, timeouts=(guint64)7");
  GstStructure *rsi = Parse(
      "rsisink-stats, state=(string)tracking, answered=(guint64)1234, late=(guint64)2, "
      "answer-p999-us=(double)361.4");
  b.TakeMessage("det", det1);
  b.TakeMessage("det", det2);
  b.TakeMessage("rsi", rsi);
  std::map<std::string, std::string> stats;
  const std::string line = b.Line(1, 1, {}, &stats);
  Has(line, "detect 4.0 ms, unpaired 1/3, 7 camera timeouts");  // the latest message
  Has(line, "robot tracking | RSI 1234 answered, 2 late, p99.9 361 us");
  // Run-long means weighted by each interval's pairs: (50 * 2 + 100 * 4) / 150.
  SG_ASSERT_NEAR(std::stod(stats.at("detect_pair_ms")), 500.0 / 150, 1e-3);
  SG_ASSERT_NEAR(std::stod(stats.at("detect_pair_cpu_ms")), 650.0 / 150, 1e-3);
  ck_assert_str_eq(stats.at("robot_state").c_str(), "tracking");
  ck_assert_str_eq(stats.at("rsi_late").c_str(), "2");
  int messages = 0;
  b.ForEachMessage([&messages](const GstStructure *) { ++messages; });
  ck_assert_int_eq(messages, 2);  // one per element
  gst_structure_free(det1);
  gst_structure_free(det2);
  gst_structure_free(rsi);
}
GST_END_TEST;

// A gateway: the poses out of poselinksrc, and what the link lost and SRTP rejected.
GST_START_TEST(test_link_part) {
  sg::StatusBoard b;
  b.have_link = true;
  b.link.n = 100;
  GstStructure *link = Parse(
      "poselinksrc-stats, packets=(guint64)420, rejected=(guint64)300, poses=(guint64)100, "
      "lost=(guint64)3, out-of-order=(guint64)0, senders=(guint64)1");
  std::map<std::string, std::string> stats;
  Has(b.Line(2, 2, {}, &stats), "link 50.0 poses/s");
  b.TakeMessage("link", link);
  b.link.n = 150;
  Has(b.Line(3, 1, {}, &stats), "link 50.0 poses/s, 3 lost, 300 rejected");
  ck_assert_str_eq(stats.at("link_rejected").c_str(), "300");
  ck_assert_str_eq(stats.at("link_poses").c_str(), "150");
  gst_structure_free(link);
}
GST_END_TEST;

// The camera watchdog: a camera still for over a second while the other runs is named once; it is
// named again when it delivers anew; nothing is said while both are still, or once the run ends.
GST_START_TEST(test_camera_watchdog) {
  sg::StatusBoard b;
  for (const char *label : {"left", "right"}) {
    b.cams.push_back(std::make_unique<sg::Counter>());
    b.cams.back()->label = label;
  }
  gint64 t = 1000000;
  ck_assert(b.WatchCameras(t, false).empty());  // first look: both start now
  auto tick = [&](int left, int right, bool ending = false) {
    b.cams[0]->n += left;
    b.cams[1]->n += right;
    t += 600000;
    return b.WatchCameras(t, ending);
  };
  ck_assert(tick(30, 30).empty());
  ck_assert(tick(30, 0).empty());               // right still for 0.6 s
  std::vector<std::string> said = tick(30, 0);  // 1.2 s
  ck_assert_uint_eq(said.size(), 1);
  Has(said[0], "camera right: no frames for 1.2 s");
  ck_assert(tick(30, 0).empty());  // said once
  said = tick(30, 5);
  ck_assert_uint_eq(said.size(), 1);
  Has(said[0], "camera right delivers frames again");
  ck_assert(tick(0, 0).empty() && tick(0, 0).empty());  // both still: no camera to blame
  // Left resumes: right has been still since its last frames, 1.8 s ago.
  said = tick(30, 0);
  ck_assert_uint_eq(said.size(), 1);
  Has(said[0], "camera right: no frames for 1.8 s");
  // Left stops at the end of the run: EOS is on its way, nothing to say.
  ck_assert_uint_eq(tick(30, 30).size(), 1);  // right again
  ck_assert(tick(0, 30, true).empty() && tick(0, 30, true).empty());
}
GST_END_TEST

static Suite *sg_run_status_suite(void) {
  Suite *s = suite_create("sg_run_status");
  TCase *tc = tcase_create("status");
  tcase_add_test(tc, test_counters_and_rates);
  tcase_add_test(tc, test_recording_part);
  tcase_add_test(tc, test_element_messages);
  tcase_add_test(tc, test_link_part);
  tcase_add_test(tc, test_camera_watchdog);
  suite_add_tcase(s, tc);
  return s;
}

GST_CHECK_MAIN(sg_run_status);
