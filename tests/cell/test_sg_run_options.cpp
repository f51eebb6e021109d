// sg-run's command line (tools/sg-run/run_options.h): every option parsed, bad usage named.
#include <string>
#include <vector>

#include "run_options.h"
#include "sgtest.h"

namespace {

int Parse(std::vector<const char *> args, sg::RunOptions *o, std::string *error) {
  args.insert(args.begin(), "sg-run");
  return sg::ParseRunOptions(static_cast<int>(args.size()), args.data(), o, error);
}

// The one-line reason for ARGS, which must be refused (status 2).
std::string Refused(std::vector<const char *> args) {
  sg::RunOptions o;
  std::string error;
  const int rc = Parse(args, &o, &error);
  ck_assert_msg(rc == 2, "accepted (%d): %s", rc, args.empty() ? "" : args[0]);
  ck_assert(!error.empty());
  return error;
}

}  // namespace

GST_START_TEST(test_defaults_and_file) {
  sg::RunOptions o;
  std::string error;
  ck_assert_int_eq(Parse({"pipelines/virtual-cell.pipeline"}, &o, &error), 0);
  ck_assert_str_eq(o.file.c_str(), "pipelines/virtual-cell.pipeline");
  ck_assert(o.duration_s == 0 && o.eos_timeout_s == 10 && !o.quiet && !o.verbose);
  ck_assert(o.preview_interval_s == 1 && o.preview_width == 1280 && o.vars.empty());
  ck_assert_str_eq(o.rig_trajectory.c_str(), "figure8");
}
GST_END_TEST;

GST_START_TEST(test_every_option) {
  sg::RunOptions o;
  std::string error;
  const int rc = Parse({"--duration",
                        "20",
                        "--eos-timeout",
                        "3.5",
                        "--stats",
                        "s.txt",
                        "--latency",
                        "l.csv",
                        "--preview",
                        "p.png",
                        "--preview-interval",
                        "0.5",
                        "--preview-width",
                        "640",
                        "--rig-truth",
                        "t.csv",
                        "--rig-trajectory",
                        "hand",
                        "--rig-hide",
                        "2:1.5",
                        "--rig-hide",
                        "9:1",
                        "--print",
                        "--vars",
                        "--realtime-clock",
                        "-q",
                        "-v",
                        "cell.pipeline",
                        "OUT=/tmp/x",
                        "KEY=k"},
                       &o, &error);
  ck_assert_msg(rc == 0, "%s", error.c_str());
  ck_assert(o.duration_s == 20 && o.eos_timeout_s == 3.5);
  ck_assert_str_eq(o.stats_path.c_str(), "s.txt");
  ck_assert_str_eq(o.latency_path.c_str(), "l.csv");
  ck_assert_str_eq(o.preview_path.c_str(), "p.png");
  ck_assert(o.preview_interval_s == 0.5 && o.preview_width == 640);
  ck_assert_str_eq(o.rig_truth.c_str(), "t.csv");
  ck_assert_str_eq(o.rig_trajectory.c_str(), "hand");
  ck_assert_int_eq(o.rig_hidden.size(), 2);
  ck_assert(o.rig_hidden[0].first == 2 && o.rig_hidden[0].second == 3.5);
  ck_assert(o.rig_hidden[1].first == 9 && o.rig_hidden[1].second == 10);
  ck_assert(o.print && o.list_vars && o.realtime_clock && o.quiet && o.verbose);
  ck_assert_str_eq(o.file.c_str(), "cell.pipeline");
  ck_assert_int_eq(o.vars.size(), 2);
  ck_assert_str_eq(o.vars.at("OUT").c_str(), "/tmp/x");
  // "--" ends the options: a file name may start with a dash.
  sg::RunOptions d;
  ck_assert_int_eq(Parse({"--", "-odd.pipeline"}, &d, &error), 0);
  ck_assert_str_eq(d.file.c_str(), "-odd.pipeline");
  sg::RunOptions h;
  ck_assert_int_eq(Parse({"--help"}, &h, &error), 1);
  ck_assert(std::string(sg::RunUsage()).find("Exit status") != std::string::npos);
}
GST_END_TEST;

GST_START_TEST(test_bad_usage_named) {
  auto has = [](const std::string &e, const char *needle) {
    ck_assert_msg(e.find(needle) != std::string::npos, "'%s' lacks '%s'", e.c_str(), needle);
  };
  has(Refused({}), "no pipeline file");
  has(Refused({"--duration"}), "--duration needs a value");
  has(Refused({"--duration", "-1", "f"}), "invalid --duration '-1' (seconds)");
  has(Refused({"--duration", "1x", "f"}), "invalid --duration");
  has(Refused({"--eos-timeout", "0", "f"}), "invalid --eos-timeout");
  has(Refused({"--preview-width", "32", "f"}), "invalid --preview-width '32'");
  has(Refused({"--rig-hide", "5", "f"}), "START:SECONDS");
  has(Refused({"--rig-hide", "5:0", "f"}), "START:SECONDS");
  has(Refused({"--bogus", "f"}), "unknown option '--bogus'");
  has(Refused({"f", "A=1", "A=2"}), "variable A given twice");
  has(Refused({"f", "not-an-assignment"}), "not-an-assignment");
}
GST_END_TEST;

static Suite *sg_run_options_suite(void) {
  Suite *s = suite_create("sg_run_options");
  TCase *tc = tcase_create("options");
  tcase_add_test(tc, test_defaults_and_file);
  tcase_add_test(tc, test_every_option);
  tcase_add_test(tc, test_bad_usage_named);
  suite_add_tcase(s, tc);
  return s;
}

GST_CHECK_MAIN(sg_run_options);
