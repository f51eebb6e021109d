// Wire formats: round trips, and every malformed buffer rejected with a reason.
#include <random>
#include <set>

#include "core/wire.h"
#include "sgtest.h"

static sg::StereoObservation SampleObservation() {
  sg::StereoObservation o;
  o.pts_ns = 123456789;
  o.sequence = 42;
  o.width = 1920;
  o.height = 1200;
  o.left.pts_ns = 123456000;
  o.left.present = true;
  o.right.pts_ns = 123457000;
  o.right.present = true;
  for (int i = 0; i < 3; ++i) {
    sg::MarkerObservation m;
    m.id = 7 + i;
    for (int k = 0; k < 4; ++k) m.corners[k] = {100.25 + k + i, 200.5 - k};
    m.sharpness = 0.5f * i;
    o.left.markers.push_back(m);
  }
  o.right.markers.push_back(o.left.markers[1]);
  return o;
}

GST_START_TEST(test_observation_round_trip) {
  sg::StereoObservation o = SampleObservation(), back;
  auto bytes = sg::Encode(o);
  std::string err;
  ck_assert_msg(sg::Decode(bytes.data(), bytes.size(), &back, &err), "%s", err.c_str());
  ck_assert_uint_eq(back.pts_ns, o.pts_ns);
  ck_assert_uint_eq(back.sequence, 42);
  ck_assert_uint_eq(back.width, 1920);
  ck_assert_int_eq(back.left.markers.size(), 3);
  ck_assert_int_eq(back.right.markers.size(), 1);
  ck_assert_int_eq(back.right.markers[0].id, 8);
  SG_ASSERT_NEAR(back.left.markers[2].corners[3].x, o.left.markers[2].corners[3].x, 0);
  SG_ASSERT_NEAR(back.left.markers[2].sharpness, 1.0, 0);
  ck_assert(back.left.present && back.right.present);
}
GST_END_TEST;

GST_START_TEST(test_pose_round_trip) {
  sg::MarkerPose p, back;
  p.pts_ns = 5;
  p.sequence = 6;
  p.valid = true;
  p.flags = sg::kPoseOneViewOnly;
  p.position_mm = {1.5, -2.25, 750.125};
  p.orientation = {0.5, 0.5, -0.5, 0.5};
  p.covariance[0] = 0.01;
  p.covariance[35] = 0.02;
  p.residual_mm = 0.003;
  p.reproj_px = 0.05;
  p.ids = {3, 9};
  auto bytes = sg::Encode(p);
  std::string err;
  ck_assert_msg(sg::Decode(bytes.data(), bytes.size(), &back, &err), "%s", err.c_str());
  ck_assert(back.valid);
  ck_assert_uint_eq(back.flags, sg::kPoseOneViewOnly);
  SG_ASSERT_NEAR(back.position_mm.z, 750.125, 0);
  SG_ASSERT_NEAR(back.orientation.y, -0.5, 0);
  SG_ASSERT_NEAR(back.covariance[35], 0.02, 0);
  ck_assert_int_eq(back.ids.size(), 2);
  ck_assert_int_eq(back.ids[1], 9);

  sg::PoseState s, sback;
  s.t_ns = 99;
  s.measurement_ns = 90;
  s.status = sg::PoseStatus::kPredicted;
  s.flags = sg::kStateHorizonCapped;
  s.velocity_mm_s = {10, 20, 30};
  s.angular_velocity_deg_s = {1, 2, 3};
  bytes = sg::Encode(s);
  ck_assert_msg(sg::Decode(bytes.data(), bytes.size(), &sback, &err), "%s", err.c_str());
  ck_assert(sback.status == sg::PoseStatus::kPredicted);
  ck_assert(sback.usable());
  SG_ASSERT_NEAR(sback.angular_velocity_deg_s.z, 3, 0);
  ck_assert_str_eq(sg::PoseStatusName(sback.status), "predicted");

  // Version 2 carries the accelerations; a version 1 payload (recorded before) still decodes,
  // with zero accelerations; version 3 does not.
  s.acceleration_mm_s2 = {-4, 5, 6.5};
  s.angular_acceleration_deg_s2 = {7, 8, -9};
  bytes = sg::Encode(s);
  ck_assert_int_eq(bytes[4], 2);
  ck_assert_msg(sg::Decode(bytes.data(), bytes.size(), &sback, &err), "%s", err.c_str());
  SG_ASSERT_NEAR(sback.acceleration_mm_s2.z, 6.5, 0);
  SG_ASSERT_NEAR(sback.angular_acceleration_deg_s2.z, -9, 0);
  std::vector<uint8_t> v1(bytes.begin(), bytes.end() - 48);
  v1[4] = 1;
  const uint32_t body = static_cast<uint32_t>(v1.size() - 12);
  for (int i = 0; i < 4; ++i) v1[8 + i] = static_cast<uint8_t>(body >> (8 * i));
  ck_assert_msg(sg::Decode(v1.data(), v1.size(), &sback, &err), "%s", err.c_str());
  SG_ASSERT_NEAR(sback.acceleration_mm_s2.z, 0, 0);
  SG_ASSERT_NEAR(sback.velocity_mm_s.z, 30, 0);
  bytes[4] = 3;
  ck_assert(!sg::Decode(bytes.data(), bytes.size(), &sback, &err));
  ck_assert(err.find("version") != std::string::npos);
}
GST_END_TEST;

GST_START_TEST(test_malformed_rejected) {
  auto good = sg::Encode(SampleObservation());
  sg::StereoObservation o;
  sg::MarkerPose p;
  std::string err;
  // Every truncation fails, with a reason, and never reads past the end.
  for (size_t n = 0; n < good.size(); ++n) {
    err.clear();
    ck_assert(!sg::Decode(good.data(), n, &o, &err));
    ck_assert(!err.empty());
  }
  // Trailing garbage.
  auto longer = good;
  longer.push_back(0);
  ck_assert(!sg::Decode(longer.data(), longer.size(), &o, &err));
  // Wrong type of payload.
  ck_assert(!sg::Decode(good.data(), good.size(), &p, &err));
  ck_assert(err.find("magic") != std::string::npos);
  // Unknown version.
  auto v2 = good;
  v2[4] = 2;
  ck_assert(!sg::Decode(v2.data(), v2.size(), &o, &err));
  ck_assert(err.find("version") != std::string::npos);
  // A NaN in a corner.
  sg::StereoObservation nan_obs = SampleObservation();
  nan_obs.left.markers[0].corners[0].x = std::nan("");
  auto nan_bytes = sg::Encode(nan_obs);
  ck_assert(!sg::Decode(nan_bytes.data(), nan_bytes.size(), &o, &err));
  ck_assert(err.find("non-finite") != std::string::npos);
  // A huge marker count must not allocate without bound.
  auto huge = good;
  const size_t count_at = 12 + 8 + 8 + 4 + 4 + 8 + 1;
  huge[count_at + 3] = 0x7f;
  ck_assert(!sg::Decode(huge.data(), huge.size(), &o, &err));
  // Random bytes never crash the decoders.
  std::mt19937 rng(7);
  for (int i = 0; i < 5000; ++i) {
    auto mutated = good;
    mutated[rng() % mutated.size()] = static_cast<uint8_t>(rng());
    sg::Decode(mutated.data(), mutated.size(), &o, &err);
  }
  ck_assert(!sg::Decode(nullptr, 0, &p, &err));
}
GST_END_TEST;

GST_START_TEST(test_pose_flag_names) {
  // One name per reason bit (sg-run's "lost mostly", cell reports), all different.
  std::set<std::string> names;
  for (int b = 0; b < sg::kMarkerPoseFlagCount; ++b) {
    const std::string name = sg::MarkerPoseFlagName(b);
    ck_assert_str_ne(name.c_str(), "unknown");
    names.insert(name);
  }
  ck_assert_int_eq(names.size(), sg::kMarkerPoseFlagCount);
  ck_assert_str_eq(sg::MarkerPoseFlagName(5), "one view");  // kPoseOneViewOnly = 1 << 5
  ck_assert_str_eq(sg::MarkerPoseFlagName(sg::kMarkerPoseFlagCount), "unknown");
  ck_assert_str_eq(sg::MarkerPoseFlagName(-1), "unknown");
}
GST_END_TEST;

static Suite *wire_suite(void) {
  Suite *s = suite_create("wire");
  TCase *tc = tcase_create("general");
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_observation_round_trip);
  tcase_add_test(tc, test_pose_round_trip);
  tcase_add_test(tc, test_malformed_rejected);
  tcase_add_test(tc, test_pose_flag_names);
  return s;
}

GST_CHECK_MAIN(wire);
