// Observation CSV: write/read round trip of every field, the exact text of each kind of row,
// byte-identical output, malformed files rejected with the line and the reason, a full disk.
#include <algorithm>
#include <fstream>

#include "core/observation_csv.h"
#include "observation_fixtures.h"
#include "sgtest.h"

static std::string Slurp(const std::string &p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

GST_START_TEST(test_round_trip) {
  const std::string dir = SgTempDir();
  std::vector<sg::StereoObservation> pairs;
  for (int n = 0; n < 40; ++n) pairs.push_back(SgSamplePair(n));
  for (int pass = 0; pass < 2; ++pass) {
    sg::ObservationCsvWriter w(dir + "/o" + std::to_string(pass) + ".csv");
    for (const auto &p : pairs) ck_assert(w.Write(p));
  }
  ck_assert(Slurp(dir + "/o0.csv") == Slurp(dir + "/o1.csv"));
  const std::vector<sg::StereoObservation> back = sg::ReadObservationCsv(dir + "/o0.csv");
  ck_assert_uint_eq(back.size(), pairs.size());
  for (size_t i = 0; i < pairs.size(); ++i) SgAssertSamePair(back[i], pairs[i]);
  // Rows: per pair of the 4 cases 2+1, 1+1, 1+1, 1+1 = 9, and the header.
  const std::string text = Slurp(dir + "/o0.csv");
  ck_assert_int_eq(std::count(text.begin(), text.end(), '\n'), 1 + 10 * 9);
}
GST_END_TEST;

// The text, written out by hand: what a user's script reads.
GST_START_TEST(test_row_text) {
  const std::string path = SgTempDir() + "/rows.csv";
  sg::StereoObservation p;
  p.pts_ns = 40000000;
  p.sequence = 2;
  p.width = 1920;
  p.height = 1200;
  p.left.present = true;
  p.left.pts_ns = 39999000;
  sg::MarkerObservation m;
  m.id = 7;
  m.corners = {{{10.5, 20.25}, {110.125, 20.0}, {110.0, 120.0625}, {10.0, 120.0}}};
  m.sharpness = 0.75f;
  p.left.markers = {m};
  p.right.present = true;  // a frame, no marker
  p.right.pts_ns = 40001000;
  sg::StereoObservation q = p;
  q.pts_ns = 60000000;
  q.sequence = 3;
  q.left.markers.clear();
  q.left.present = false;  // no frame at all
  q.left.pts_ns = 0;
  {
    sg::ObservationCsvWriter w(path);
    ck_assert(w.Write(p));
    ck_assert(w.Write(q));
  }
  const std::string want =
      "t_ns,view,present,id,x0,y0,x1,y1,x2,y2,x3,y3,sharpness,sequence,view_t_ns,width,height\n"
      "40000000,left,1,7,10.500000,20.250000,110.125000,20.000000,110.000000,120.062500,"
      "10.000000,120.000000,0.75,2,39999000,1920,1200\n"
      "40000000,right,1,,,,,,,,,,,2,40001000,1920,1200\n"
      "60000000,left,0,,,,,,,,,,,3,0,1920,1200\n"
      "60000000,right,1,,,,,,,,,,,3,40001000,1920,1200\n";
  const std::string got = Slurp(path);
  ck_assert_str_eq(got.c_str(), want.c_str());
  const std::vector<sg::StereoObservation> back = sg::ReadObservationCsv(path);
  ck_assert_uint_eq(back.size(), 2);
  SgAssertSamePair(back[0], p);
  SgAssertSamePair(back[1], q);
}
GST_END_TEST;

GST_START_TEST(test_malformed) {
  const std::string dir = SgTempDir();
  auto expect = [&](const std::string &text, const char *needle) {
    const std::string p = dir + "/bad.csv";
    std::ofstream(p) << text;
    try {
      sg::ReadObservationCsv(p);
    } catch (const sg::ObservationCsvError &e) {
      ck_assert_msg(std::string(e.what()).find(needle) != std::string::npos, "'%s' lacks '%s'",
                    e.what(), needle);
      ck_assert(e.category() == sg::ErrorCategory::kData);
      return;
    }
    ck_abort_msg("accepted: %s", text.c_str());
  };
  const std::string h =
      "t_ns,view,present,id,x0,y0,x1,y1,x2,y2,x3,y3,sharpness,sequence,view_t_ns,width,height\n";
  const std::string left = "5,left,1,,,,,,,,,,,1,5,640,480\n";
  const std::string right = "5,right,1,,,,,,,,,,,1,5,640,480\n";
  const std::string marker = "5,right,1,4,1,2,3,4,5,6,7,8,0.5,1,5,640,480\n";
  // The reference: a valid file, so that each case below fails for its own reason.
  {
    std::ofstream(dir + "/good.csv") << h + left + marker;
    ck_assert_uint_eq(sg::ReadObservationCsv(dir + "/good.csv").size(), 1);
  }
  expect("", "empty");
  expect("t_ns,view,present\n", "lacks column 'id'");
  expect(h + "5,left,1,,,,,,,,,,,1,5,640\n", ":2: 16 columns");
  expect(h + "5,middle,1,,,,,,,,,,,1,5,640,480\n" + right, ":2: view is 'middle'");
  expect(h + "5,left,2,,,,,,,,,,,1,5,640,480\n" + right, ":2: present is '2'");
  expect(h + "x,left,1,,,,,,,,,,,1,5,640,480\n" + right, ":2: bad t_ns 'x'");
  expect(h + left + "5,right,1,,1,,,,,,,,,1,5,640,480\n", ":3: x0 without a marker id");
  expect(h + left + "5,right,0,4,1,2,3,4,5,6,7,8,0.5,1,5,640,480\n", ":3: marker 4 in an absent");
  expect(h + left + "5,right,1,4,1,2,3,nan,5,6,7,8,0.5,1,5,640,480\n", ":3: bad y1 'nan'");
  expect(h + left + "5,right,1,4x,1,2,3,4,5,6,7,8,0.5,1,5,640,480\n", ":3: bad id '4x'");
  expect(h + left + "5,right,1,4,1,2,3,4,5,6,7,8,,1,5,640,480\n", ":3: bad sharpness ''");
  expect(h + left + right + marker, ":4: a view's row without a marker id must be its only row");
  expect(h + left + marker + "5,right,1,5,1,2,3,4,5,6,7,8,0.5,1,6,640,480\n",
         ":4: present or view_t_ns differs");
  expect(h + left + "5,right,1,,,,,,,,,,,1,5,640,481\n", ":3: image size differs");
  expect(h + left + "6,left,1,,,,,,,,,,,2,6,640,480\n" + right,
         ":3: the pair with t_ns 5 lacks its right");
  expect(h + right, "at the end: the pair with t_ns 5 lacks its left view");
  expect(h + left, "at the end: the pair with t_ns 5 lacks its right view");
  try {
    sg::ReadObservationCsv(dir + "/nope.csv");
    ck_abort_msg("missing file accepted");
  } catch (const sg::ObservationCsvError &e) {
    ck_assert(e.category() == sg::ErrorCategory::kResource);
  }
}
GST_END_TEST;

GST_START_TEST(test_write_errors) {
  try {
    sg::ObservationCsvWriter w("/nonexistent/dir/o.csv");
    ck_abort_msg("created a file in a missing folder");
  } catch (const sg::ObservationCsvError &e) {
    ck_assert(e.category() == sg::ErrorCategory::kResource);
    ck_assert_int_eq(e.os_error(), ENOENT);
    ck_assert(std::string(e.what()).find("/nonexistent/dir/o.csv") != std::string::npos);
  }
  ck_assert(access("/dev/full", W_OK) == 0);
  sg::ObservationCsvWriter full("/dev/full");
  ck_assert(!full.Write(SgSamplePair(0)));
  ck_assert_msg(full.error().find("write failed: No space left") != std::string::npos, "%s",
                full.error().c_str());
}
GST_END_TEST;

static Suite *observation_csv_suite(void) {
  Suite *s = suite_create("observation_csv");
  TCase *tc = tcase_create("general");
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_round_trip);
  tcase_add_test(tc, test_row_text);
  tcase_add_test(tc, test_malformed);
  tcase_add_test(tc, test_write_errors);
  return s;
}

GST_CHECK_MAIN(observation_csv);
