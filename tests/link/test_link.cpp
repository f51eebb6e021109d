// lib/link: the key file's checks (mode, content), the pose RTP header and the re-timing of the
// wire payloads, the WAN profiles.
#include <sys/stat.h>

#include <fstream>

#include "core/error.h"
#include "core/wire.h"
#include "link/key_file.h"
#include "link/link_profile.h"
#include "link/pose_rtp.h"
#include "sgtest.h"

namespace {

std::string WriteKey(const std::string &text, mode_t mode) {
  const std::string path = SgTempDir() + "/link.key";
  std::ofstream(path) << text;
  chmod(path.c_str(), mode);
  return path;
}

constexpr char kHex[] = "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d";

// The message of the sg::Error that loading PATH throws ("" if none), and its category.
std::string LoadError(const std::string &path, sg::ErrorCategory *category = nullptr) {
  try {
    sg::LoadKeyFile(path);
  } catch (const sg::Error &e) {
    if (category) *category = e.category();
    return e.what();
  }
  return "";
}

}  // namespace

GST_START_TEST(test_key_file_loads) {
  const sg::SrtpKey key = sg::LoadKeyFile(WriteKey(std::string(kHex) + "\n", 0600));
  for (size_t i = 0; i < key.size(); ++i) ck_assert_uint_eq(key[i], i);
  const std::string hex = sg::KeyHex(key);
  ck_assert_str_eq(hex.c_str(), kHex);
  // Upper case and surrounding white space are fine; owner read-only is fine.
  std::string upper = kHex;
  for (char &c : upper) c = static_cast<char>(toupper(c));
  ck_assert(sg::LoadKeyFile(WriteKey("  " + upper + " \n", 0400)) == key);
}
GST_END_TEST;

GST_START_TEST(test_key_file_others_may_read_is_refused) {
  for (mode_t mode : {0644, 0640, 0604, 0660, 0602}) {
    sg::ErrorCategory c = sg::ErrorCategory::kData;
    const std::string what = LoadError(WriteKey(kHex, mode), &c);
    ck_assert_msg(what.find("chmod 600") != std::string::npos, "mode %o: '%s'", mode, what.c_str());
    ck_assert(c == sg::ErrorCategory::kConfiguration);
  }
}
GST_END_TEST;

GST_START_TEST(test_key_file_bad_content_is_refused) {
  const std::string short_key(kHex, 58);
  ck_assert(LoadError(WriteKey(short_key, 0600)).find("58 characters") != std::string::npos);
  std::string bad = kHex;
  bad[7] = 'g';
  ck_assert(LoadError(WriteKey(bad, 0600)).find("character 8") != std::string::npos);
  ck_assert(LoadError(WriteKey("", 0600)).find("0 characters") != std::string::npos);
  sg::ErrorCategory c = sg::ErrorCategory::kData;
  ck_assert(LoadError(SgTempDir() + "/none.key", &c).find("No such file") != std::string::npos);
  ck_assert(c == sg::ErrorCategory::kResource);
  ck_assert(LoadError("").find("no key file") != std::string::npos);
  ck_assert(LoadError(SgTempDir()).find("not a regular file") != std::string::npos);
}
GST_END_TEST;

GST_START_TEST(test_pose_rtp_header) {
  sg::PoseRtpHeader h;
  h.kind = sg::PoseRtpKindOfCaps(sg::kMarkerPoseCaps);
  h.exposure_ns = 0x0123456789abcdefull;
  h.sequence = 4242;
  h.fps_n = 50;
  h.fps_d = 1;
  const uint8_t body[3] = {7, 8, 9};
  std::vector<uint8_t> p = sg::EncodePoseRtp(h, body, sizeof body);
  ck_assert_uint_eq(p.size(), sg::kPoseRtpHeaderBytes + 3);
  ck_assert_uint_eq(p[4], 0x01);  // network byte order
  ck_assert_uint_eq(p[11], 0xef);
  sg::PoseRtpHeader d;
  std::string error;
  ck_assert(sg::DecodePoseRtpHeader(p.data(), p.size(), &d, &error));
  ck_assert_int_eq(d.kind, 2);
  ck_assert_uint_eq(d.exposure_ns, h.exposure_ns);
  ck_assert_uint_eq(d.sequence, 4242);
  ck_assert_uint_eq(d.fps_n, 50);
  ck_assert_uint_eq(p[sg::kPoseRtpHeaderBytes + 2], 9);
  // Refusals.
  ck_assert(!sg::DecodePoseRtpHeader(p.data(), sg::kPoseRtpHeaderBytes - 1, &d, &error));
  ck_assert(error.find("shorter") != std::string::npos);
  std::vector<uint8_t> q = p;
  q[0] = 2;
  ck_assert(!sg::DecodePoseRtpHeader(q.data(), q.size(), &d, &error));
  ck_assert(error.find("version 2") != std::string::npos);
  q = p;
  q[1] = 9;
  ck_assert(!sg::DecodePoseRtpHeader(q.data(), q.size(), &d, &error));
  q = p;
  q[27] = 0;
  ck_assert(!sg::DecodePoseRtpHeader(q.data(), q.size(), &d, &error));
  ck_assert_ptr_eq(sg::PoseRtpCapsOfKind(0), nullptr);
  ck_assert_int_eq(sg::PoseRtpKindOfCaps("video/x-raw"), 0);
  for (int k = 1; k <= 3; ++k) ck_assert_int_eq(sg::PoseRtpKindOfCaps(sg::PoseRtpCapsOfKind(k)), k);
}
GST_END_TEST;

GST_START_TEST(test_retime_moves_every_time) {
  std::vector<uint8_t> out;
  std::string error;
  sg::MarkerPose m;
  m.pts_ns = 1000;
  m.sequence = 3;
  m.valid = true;
  m.position_mm = {1, 2, 3};
  std::vector<uint8_t> in = sg::Encode(m);
  ck_assert(sg::RetimeWireBody(2, in.data(), in.size(), 5000, &out, &error));
  sg::MarkerPose m2;
  ck_assert(sg::Decode(out.data(), out.size(), &m2, &error));
  ck_assert_uint_eq(m2.pts_ns, 5000);
  ck_assert_uint_eq(m2.sequence, 3);
  SG_ASSERT_NEAR(m2.position_mm.y, 2, 0);

  sg::PoseState s;
  s.t_ns = 2000;
  s.measurement_ns = 1500;
  in = sg::Encode(s);
  ck_assert(sg::RetimeWireBody(3, in.data(), in.size(), 10000, &out, &error));
  sg::PoseState s2;
  ck_assert(sg::Decode(out.data(), out.size(), &s2, &error));
  ck_assert_uint_eq(s2.t_ns, 10000);
  ck_assert_uint_eq(s2.measurement_ns, 9500);

  sg::StereoObservation o;
  o.pts_ns = 3000;
  o.left.pts_ns = 2999;
  o.left.present = true;
  o.right.pts_ns = 3001;
  o.right.present = true;
  in = sg::Encode(o);
  ck_assert(sg::RetimeWireBody(1, in.data(), in.size(), 7000, &out, &error));
  sg::StereoObservation o2;
  ck_assert(sg::Decode(out.data(), out.size(), &o2, &error));
  ck_assert_uint_eq(o2.pts_ns, 7000);
  ck_assert_uint_eq(o2.left.pts_ns, 6999);
  ck_assert_uint_eq(o2.right.pts_ns, 7001);

  // A body that does not decode as its kind.
  ck_assert(!sg::RetimeWireBody(3, in.data(), in.size(), 1, &out, &error));
  ck_assert(!error.empty());
  in.resize(in.size() - 1);
  ck_assert(!sg::RetimeWireBody(1, in.data(), in.size(), 1, &out, &error));
}
GST_END_TEST;

GST_START_TEST(test_link_profiles) {
  ck_assert(!sg::LinkProfileByName("off").emulated);
  const sg::LinkProfile lan = sg::LinkProfileByName("lan");
  ck_assert(lan.emulated);
  ck_assert_int_eq(lan.max_delay_ms, 0);
  const sg::LinkProfile metro = sg::LinkProfileByName("metro");
  SG_ASSERT_NEAR(metro.mean_delay_ms(), 5, 0);
  SG_ASSERT_NEAR(metro.max_delay_ms - metro.mean_delay_ms(), 1, 0);
  SG_ASSERT_NEAR(metro.drop, 0.001, 0);
  const sg::LinkProfile wan = sg::LinkProfileByName("wan");
  SG_ASSERT_NEAR(wan.mean_delay_ms(), 25, 0);
  SG_ASSERT_NEAR(wan.max_delay_ms - wan.mean_delay_ms(), 8, 0);
  SG_ASSERT_NEAR(wan.drop, 0.01, 0);
  ck_assert(wan.duplicate > 0);
  try {
    sg::LinkProfileByName("moon");
    ck_abort_msg("no error for an unknown profile");
  } catch (const sg::Error &e) {
    ck_assert(std::string(e.what()).find("lan, metro, wan") != std::string::npos);
  }
}
GST_END_TEST;

static Suite *link_suite(void) {
  Suite *s = suite_create("link");
  TCase *tc = tcase_create("general");
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_key_file_loads);
  tcase_add_test(tc, test_key_file_others_may_read_is_refused);
  tcase_add_test(tc, test_key_file_bad_content_is_refused);
  tcase_add_test(tc, test_pose_rtp_header);
  tcase_add_test(tc, test_retime_moves_every_time);
  tcase_add_test(tc, test_link_profiles);
  return s;
}

GST_CHECK_MAIN(link);
