// The latency log format: rows written by sg-run read back by cell-report, malformed rows named.
#include <fstream>
#include <string>
#include <vector>

#include "core/latency_log.h"
#include "sgtest.h"

GST_START_TEST(test_round_trip) {
  const std::string path = SgTempDir() + "/latency.csv";
  {
    std::ofstream out(path);
    out << sg::LatencyFrameRow(1, 20000000, 1766367000123456789LL, 1766367000129000000LL) << "\n"
        << sg::LatencyStateRow(20000000, 1766367000140000000LL) << "\n"
        << sg::LatencyAnswerRow(20000000, 1766367000144000000LL) << "\n";
  }
  std::vector<std::string> kinds;
  std::vector<std::vector<long long>> rows;
  sg::ForEachLatencyRow(path, [&](const std::string &k, const std::vector<long long> &v) {
    kinds.push_back(k);
    rows.push_back(v);
  });
  ck_assert_int_eq(kinds.size(), 3);
  ck_assert_str_eq(kinds[0].c_str(), "frame");
  ck_assert(rows[0] ==
            std::vector<long long>({1, 20000000, 1766367000123456789LL, 1766367000129000000LL}));
  ck_assert_str_eq(kinds[1].c_str(), "state");
  ck_assert(rows[1] == std::vector<long long>({20000000, 1766367000140000000LL}));
  ck_assert_str_eq(kinds[2].c_str(), "answer");
  ck_assert(rows[2] == std::vector<long long>({20000000, 1766367000144000000LL}));
}
GST_END_TEST;

GST_START_TEST(test_bad_files_named) {
  const std::string dir = SgTempDir();
  std::ofstream(dir + "/bad.csv") << sg::LatencyStateRow(1, 2) << "\nstate,1\n";
  try {
    sg::ForEachLatencyRow(dir + "/bad.csv", [](const std::string &, const auto &) {});
    ck_abort_msg("a state row with one number was accepted");
  } catch (const sg::LatencyLogError &e) {
    ck_assert_msg(std::string(e.what()).find("bad.csv:2: not a latency row") != std::string::npos,
                  "%s", e.what());
    ck_assert(e.category() == sg::ErrorCategory::kData);
  }
  try {
    sg::ForEachLatencyRow(dir + "/missing.csv", [](const std::string &, const auto &) {});
    ck_abort_msg("a missing file was accepted");
  } catch (const sg::LatencyLogError &e) {
    ck_assert(e.category() == sg::ErrorCategory::kResource);
  }
}
GST_END_TEST;

static Suite *latency_log_suite(void) {
  Suite *s = suite_create("latency_log");
  TCase *tc = tcase_create("latency_log");
  tcase_add_test(tc, test_round_trip);
  tcase_add_test(tc, test_bad_files_named);
  suite_add_tcase(s, tc);
  return s;
}

GST_CHECK_MAIN(latency_log);
