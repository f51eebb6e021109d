// cell-report's latency figures from an sg-run --latency log: pairs matched by the left frame's
// PTS and the right frame's exposure, the first answer per pair, malformed rows rejected.
#include <fstream>

#include "cell_report.h"
#include "sgtest.h"

static std::string Write(const std::string &text) {
  const std::string path = SgTempDir() + "/latency.csv";
  std::ofstream(path) << text;
  return path;
}

GST_START_TEST(test_figures) {
  // Two pairs 20 ms apart. Pair 1: exposure 1000 ms, left at +5 ms, right at +6 ms, state out
  // at +8 ms, answer at +10 ms. Pair 2: right at +3, left at +4, state +5.5, answer +9.5.
  // A third pair has no right frame (not counted), a fourth no answer.
  const std::string path = Write(
      "frame,0,100000000,1000000000,1005000000\n"
      "frame,1,100500000,1000000000,1006000000\n"
      "state,100000000,1008000000\n"
      "answer,100000000,1010000000\n"
      "frame,1,120400000,1020000000,1023000000\n"
      "frame,0,120000000,1020000000,1024000000\n"
      "state,120000000,1025500000\n"
      "answer,120000000,1029500000\n"
      "frame,0,140000000,1040000000,1045000000\n"
      "state,140000000,1047000000\n"
      "frame,0,160000000,1060000000,1065000000\n"
      "frame,1,160000000,1060000000,1065000000\n"
      "state,160000000,1068000000\n");
  const sg::LatencyReport r = sg::AnalyseLatency(path);
  ck_assert_int_eq(r.frames, 7);
  ck_assert_int_eq(r.pairs, 3);
  ck_assert_int_eq(r.states, 4);
  ck_assert_int_eq(r.answered, 2);
  ck_assert_int_eq(r.answer_ms.n, 2);
  SG_ASSERT_NEAR(r.transfer_ms.max, 6.0, 1e-9);  // the later frame of pair 1
  SG_ASSERT_NEAR(r.answer_ms.max, 10.0, 1e-9);
  SG_ASSERT_NEAR(r.answer_ms.p50, 10.0, 1e-9);  // of {9.5, 10}: the upper middle
  SG_ASSERT_NEAR(r.beyond_ms.max, 5.5, 1e-9);   // pair 2: answer at 9.5 - frames in at 4
  SG_ASSERT_NEAR(r.processing_ms.max, 3.0, 1e-9);
  SG_ASSERT_NEAR(r.wait_ms.max, 4.0, 1e-9);
  // 4 states over 60 ms of push times.
  SG_ASSERT_NEAR(r.states_per_s, 3 / 0.060, 1e-6);
  const std::string text = sg::FormatLatencyReport(r);
  ck_assert(text.find("beyond transfer") != std::string::npos);
  // An operator station of the remote set-up logs frames but no states: no table of zeros.
  const std::string none = sg::FormatLatencyReport(sg::LatencyReport{});
  ck_assert(none.find("no pair reached a filtered state") != std::string::npos);
  ck_assert(none.find("median") == std::string::npos);
}
GST_END_TEST;

GST_START_TEST(test_malformed) {
  bool threw = false;
  try {
    sg::AnalyseLatency(Write("frame,0,1,2\n"));
  } catch (const std::runtime_error &e) {
    threw = std::string(e.what()).find(":1:") != std::string::npos;
  }
  ck_assert(threw);
  threw = false;
  try {
    sg::AnalyseLatency(SgTempDir() + "/missing.csv");
  } catch (const std::runtime_error &) {
    threw = true;
  }
  ck_assert(threw);
}
GST_END_TEST;

static Suite *latency_report_suite(void) {
  Suite *s = suite_create("latency_report");
  TCase *tc = tcase_create("general");
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_figures);
  tcase_add_test(tc, test_malformed);
  return s;
}

GST_CHECK_MAIN(latency_report);
