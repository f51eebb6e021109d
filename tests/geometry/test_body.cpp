// Marker bodies: the shipped body file, single markers, and broken files with clear errors.
#include <fstream>

#include "geometry/body.h"
#include "sgtest.h"

GST_START_TEST(test_shipped_body) {
  sg::Body b = sg::LoadBody(SgSourcePath("data/virtual-cell/body.yml"));
  ck_assert_int_eq(b.markers.size(), 3);
  ck_assert_str_eq(b.dictionary.c_str(), "DICT_4X4_50");
  // Every face marker's normal points out of the cube (away from the body origin).
  for (const auto &m : b.markers) {
    Eigen::Vector3d normal = m.body_from_marker.linear().col(2);
    Eigen::Vector3d centre = m.body_from_marker.translation();
    ck_assert_msg(normal.dot(centre) > 29.9, "marker %d faces inward", m.id);
    auto c = m.CornersInBody();
    SG_ASSERT_NEAR((c[0] - c[1]).norm(), 40.0, 1e-9);
    SG_ASSERT_NEAR((c[0] + c[1] + c[2] + c[3]).norm() / 4, centre.norm(), 1e-9);
  }
  ck_assert(b.Find(2) != nullptr);
  ck_assert(b.Find(9) == nullptr);
}
GST_END_TEST;

GST_START_TEST(test_single_marker) {
  sg::Body b = sg::SingleMarkerBody(7, 50.0);
  auto c = b.markers[0].CornersInBody();
  SG_ASSERT_NEAR(c[0].x(), -25, 0);
  SG_ASSERT_NEAR(c[0].y(), 25, 0);
  SG_ASSERT_NEAR(c[2].x(), 25, 0);
  SG_ASSERT_NEAR(c[2].y(), -25, 0);
  ck_assert_int_ge(sg::ArucoDictionaryId("DICT_6X6_250"), 0);
}
GST_END_TEST;

GST_START_TEST(test_bad_bodies) {
  std::string dir = SgTempDir();
  auto expect = [&](const std::string &text, const char *needle) {
    std::string p = dir + "/b.yml";
    std::ofstream(p) << "%YAML:1.0\n---\n" << text;
    try {
      sg::LoadBody(p);
    } catch (const sg::BodyError &e) {
      ck_assert_msg(std::string(e.what()).find(needle) != std::string::npos, "%s", e.what());
      ck_assert_msg(std::string(e.what()).rfind(p + ": ", 0) == 0, "no file name: %s", e.what());
      return;
    }
    ck_abort_msg("accepted: %s", text.c_str());
  };
  expect("dictionary: DICT_9X9_1\nmarkers:\n  - { id: 1, size: 40 }\n", "unknown ArUco dictionary");
  expect("markers: []\n", "non-empty");
  expect("markers:\n  - { id: 1 }\n", "'size'");
  expect("markers:\n  - { id: 1, size: -4 }\n", "positive");
  expect("markers:\n  - { id: 1, size: 4 }\n  - { id: 1, size: 5 }\n", "duplicate marker id 1");
  expect("markers:\n  - { id: 1, size: 4, xyz: [1, 2] }\n", "'xyz'");
  // Out of any hand-held range, and overflowing on the way to radians (a fuzz_yaml finding:
  // abc 1e308 gave a NaN rotation) or to the corners.
  expect("markers:\n  - { id: 1, size: 4, abc: [1.e+308, 0, 0] }\n",
         "'abc' must be finite and within +-720 deg");
  expect("markers:\n  - { id: 1, size: 4, xyz: [0, 2.e+4, 0] }\n",
         "'xyz' must be finite and within +-10000 mm");
  expect("markers:\n  - { id: 1, size: 1.e+300 }\n", "at most 10000");
  expect("markers:\n  - { id: 1, size: .nan }\n", "positive");
  try {
    sg::LoadBody(dir + "/none.yml");
    ck_abort_msg("missing file accepted");
  } catch (const sg::BodyError &e) {
    ck_assert(std::string(e.what()).find("cannot open") != std::string::npos);
  }
  try {
    sg::SingleMarkerBody(1, 0);
    ck_abort_msg("zero size accepted");
  } catch (const sg::BodyError &) {
  }
}
GST_END_TEST;

static Suite *body_suite(void) {
  Suite *s = suite_create("body");
  TCase *tc = tcase_create("general");
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_shipped_body);
  tcase_add_test(tc, test_single_marker);
  tcase_add_test(tc, test_bad_bodies);
  return s;
}

GST_CHECK_MAIN(body);
