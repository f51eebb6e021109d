// poselinksrc, with poselinksink as its peer (two pipelines of one process on loopback,
// tests/common/poselink_fixtures.h): each pose arrives with its exposure instant (on the shared
// clock) to the nanosecond, also through the wan emulation; forged (wrong key), replayed,
// tampered and garbage packets never reach downstream and are counted; a key file that others
// can read is refused by both ends.
#include <gst/app/gstappsrc.h>

#include <set>

#include "poselink_fixtures.h"

using namespace sgtest_link;

// Each pose arrives once, in order, with its exposure: received PTS + the gateway's base time =
// sent PTS + the operator's base time, to the nanosecond; the payload agrees with its PTS. The
// operator's pipeline runs on the gateway's clock.
GST_START_TEST(test_exposure_crosses_the_link) {
  const int port = FreePortPair(), clock_port = FreePortPair();
  const std::string key = KeyFile(kKey);
  Gateway g(port, clock_port, key);
  Operator op(port, clock_port, key);
  GstClock *clock = gst_pipeline_get_clock(GST_PIPELINE(op.pipe));
  ck_assert_str_eq(GST_OBJECT_NAME(clock), "poselink-clock");
  gst_object_unref(clock);
  std::vector<GstClockTime> sent;
  for (int i = 0; i < 50; ++i) {
    sent.push_back(op.Push(i, i));
    g_usleep(10000);
  }
  const std::vector<Received> got = Drain(&g, 3000);
  ck_assert_uint_eq(got.size(), sent.size());
  const GstClockTime base_op = gst_element_get_base_time(op.pipe);
  const GstClockTime base_gw = gst_element_get_base_time(g.pipe);
  for (size_t i = 0; i < got.size(); ++i) {
    ck_assert_uint_eq(got[i].pts + base_gw, sent[i] + base_op);
    ck_assert_uint_eq(got[i].pose.pts_ns, got[i].pts);
    ck_assert_uint_eq(got[i].pose.sequence, i);
    SG_ASSERT_NEAR(got[i].pose.position_mm.x, i, 0);
  }
  ck_assert_uint_eq(g.Stat("poses"), 50);
  ck_assert_uint_eq(g.Stat("lost"), 0);
  ck_assert_uint_eq(g.Stat("rejected"), 0);
}
GST_END_TEST;

// Through netsim's wan profile (17-33 ms, 1 % loss, duplicates): every pose that arrives still
// carries its exact exposure, the output is in strict time order, losses are counted.
GST_START_TEST(test_exposure_survives_the_wan) {
  const int port = FreePortPair(), clock_port = FreePortPair();
  const std::string key = KeyFile(kKey);
  Gateway g(port, clock_port, key);
  Operator op(port, clock_port, key, "wan");
  std::vector<GstClockTime> sent;
  for (int i = 0; i < 400; ++i) {
    sent.push_back(op.Push(i, i));
    g_usleep(5000);
  }
  const std::vector<Received> got = Drain(&g, 3000);
  const GstClockTime base_op = gst_element_get_base_time(op.pipe);
  const GstClockTime base_gw = gst_element_get_base_time(g.pipe);
  for (size_t i = 0; i < got.size(); ++i) {
    const uint64_t seq = got[i].pose.sequence;
    ck_assert_uint_lt(seq, sent.size());
    ck_assert_uint_eq(got[i].pts + base_gw, sent[seq] + base_op);
    if (i > 0) ck_assert_uint_gt(got[i].pts, got[i - 1].pts);
  }
  // 1 % loss and what a 5 ms spacing under +-8 ms of jitter overtakes: most arrive.
  ck_assert_msg(got.size() >= 300 && got.size() < sent.size(), "%zu of %zu arrived", got.size(),
                sent.size());
  const guint64 lost = g.Stat("lost"), late = g.Stat("out-of-order");
  std::printf("wan: %zu of %zu poses arrived, %" G_GUINT64_FORMAT " lost, %" G_GUINT64_FORMAT
              " out of order or duplicated (dropped)\n",
              got.size(), sent.size(), lost, late);
  ck_assert_uint_eq(g.Stat("poses"), got.size());
  ck_assert_uint_ge(lost + late, 1);
}
GST_END_TEST;

// Nothing but the key holder reaches downstream: 10,000 poses sent with a wrong key, replays and
// tampered copies of genuine packets, garbage on both ports. The genuine stream goes on through
// it, every one of its poses arrives once; the others are counted as rejected.
GST_START_TEST(test_forged_replayed_tampered_are_dropped) {
  const int port = FreePortPair(), clock_port = FreePortPair(), relay = FreePortPair();
  const std::string key = KeyFile(kKey), wrong = KeyFile(kWrongKey);
  Gateway g(port, clock_port, key);
  Relay rtp(relay, port), rtcp(relay + 1, port + 1);
  Operator op(relay, clock_port, key);
  uint64_t seq = 0;
  for (; seq < 100; ++seq) {
    op.Push(seq, seq);
    g_usleep(5000);
  }
  g_usleep(200000);
  const std::vector<std::vector<uint8_t>> captured = rtp.Captured();
  ck_assert_uint_ge(captured.size(), 90);
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  guint64 injected = 0;
  // Replays: genuine packets, sent again.
  for (const auto &p : captured) {
    SendTo(fd, port, p);
    ++injected;
    g_usleep(100);
  }
  // Tampered: one bit flipped in the encrypted payload, or in the header, or in the tag.
  std::mt19937 rng(7);
  for (const auto &p : captured) {
    std::vector<uint8_t> t = p;
    t[rng() % t.size()] ^= static_cast<uint8_t>(1u << (rng() % 8));
    SendTo(fd, port, t);
    ++injected;
    g_usleep(100);
  }
  // Garbage, on the RTP and the RTCP port.
  for (int i = 0; i < 400; ++i) {
    std::vector<uint8_t> t(1 + rng() % 1200);
    for (auto &b : t) b = static_cast<uint8_t>(rng());
    SendTo(fd, i % 2 ? port + 1 : port, t);
    ++injected;
    g_usleep(100);
  }
  close(fd);
  // A sender with the wrong key: well-formed SRTP, 10,000 poses at x = 999.
  {
    Operator forger(port, 0, wrong);
    for (int i = 0; i < 10000; ++i) {
      forger.Push(1000000 + i, 999);
      injected++;
      g_usleep(100);
    }
    g_usleep(200000);
  }
  // The genuine stream again: it still gets through, and settles the counts.
  for (; seq < 200; ++seq) {
    op.Push(seq, seq);
    g_usleep(5000);
  }
  const std::vector<Received> got = Drain(&g, 3000);
  std::set<uint64_t> seen;
  for (const Received &r : got) {
    ck_assert_msg(r.pose.position_mm.x < 999, "a forged pose reached downstream");
    ck_assert_msg(seen.insert(r.pose.sequence).second, "pose %" G_GUINT64_FORMAT " twice",
                  r.pose.sequence);
  }
  ck_assert_uint_eq(got.size(), 200);
  const guint64 rejected = g.Stat("rejected");
  std::printf("forgery: %" G_GUINT64_FORMAT " packets injected, %" G_GUINT64_FORMAT
              " rejected, 0 accepted; %zu genuine poses of 200 arrived\n",
              injected, rejected, got.size());
  // All of them, but for what the loopback socket buffer may have dropped under the flood; the
  // forger's own RTCP reports come on top.
  ck_assert_uint_ge(rejected, injected * 98 / 100);
  ck_assert_uint_le(rejected, injected + 50);
  ck_assert_uint_eq(g.Stat("senders"), 1);
}
GST_END_TEST;

// The cell's picture back to the station on the same key: VP8 frames of cellviewsrc through
// poselinksrc's video_sink reach poselinksink's video_src once the station's poses have told the
// gateway where it is, and their time codes read back as a latency on the shared clock.
GST_START_TEST(test_picture_back_to_the_station) {
  const int port = FreePortPair(), clock_port = FreePortPair(), video_port = FreePortPair();
  const std::string key = KeyFile(kKey);
  GstElement *gw = Launch("poselinksrc name=link port=" + std::to_string(port) +
                          " clock-port=" + std::to_string(clock_port) + " key-file=" + key +
                          " video-port=" + std::to_string(video_port) +
                          " ! fakesink sync=false async=false "
                          "cellviewsrc ! video/x-raw,width=320,height=180,framerate=25/1 ! "
                          "videoconvert ! vp8enc deadline=1 lag-in-frames=0 ! link.video_sink");
  Play(gw);
  GstElement *op = Launch(
      "appsrc name=in is-live=true format=time caps=application/x-marker-pose,framerate=50/1 "
      "! poselinksink name=link host=127.0.0.1 port=" +
      std::to_string(port) + " clock-port=" + std::to_string(clock_port) + " key-file=" + key +
      " video-port=" + std::to_string(video_port) +
      " link.video_src ! vp8dec ! timecodelatency name=tl ! fakesink sync=false async=false");
  Play(op);
  GstAppSrc *src = GST_APP_SRC(gst_bin_get_by_name(GST_BIN(op), "in"));
  for (int i = 0; i < 150; ++i) {  // 3 s of poses: the gateway learns where the station is
    GstClock *clock = gst_pipeline_get_clock(GST_PIPELINE(op));
    const GstClockTime pts = gst_clock_get_time(clock) - gst_element_get_base_time(op);
    gst_object_unref(clock);
    sg::MarkerPose m;
    m.pts_ns = pts;
    m.sequence = i;
    const std::vector<uint8_t> bytes = sg::Encode(m);
    GstBuffer *b = gst_buffer_new_memdup(bytes.data(), bytes.size());
    GST_BUFFER_PTS(b) = pts;
    gst_app_src_push_buffer(src, b);
    g_usleep(20000);
  }
  GstElement *tl = gst_bin_get_by_name(GST_BIN(op), "tl");
  GstStructure *st = nullptr;
  g_object_get(tl, "stats", &st, NULL);
  guint64 frames = 0;
  double p50 = -1;
  ck_assert(gst_structure_get_uint64(st, "frames", &frames));
  ck_assert(gst_structure_get_double(st, "latency-p50-ms", &p50));
  gst_structure_free(st);
  std::printf("picture: %" G_GUINT64_FORMAT " frames, glass-to-glass p50 %.1f ms (loopback)\n",
              frames, p50);
  ck_assert_uint_ge(frames, 25);    // at 25 fps, from when the gateway knew the station
  ck_assert(p50 > 0 && p50 < 500);  // read, on one clock, not stale
  gst_object_unref(tl);
  gst_object_unref(src);
  gst_element_set_state(op, GST_STATE_NULL);
  gst_element_set_state(gw, GST_STATE_NULL);
  gst_object_unref(op);
  gst_object_unref(gw);
}
GST_END_TEST;

// The station restarts (a crash, a new run): it comes back with a new SSRC, the gateway follows
// it, and the silence between counts as an outage (rsisink then waits for a fresh engage).
GST_START_TEST(test_station_restart_is_followed) {
  const int port = FreePortPair(), clock_port = FreePortPair();
  const std::string key = KeyFile(kKey);
  Gateway g(port, clock_port, key);
  for (int run = 0; run < 2; ++run) {
    Operator op(port, clock_port, key);
    for (int i = 0; i < 20; ++i) {
      op.Push(100 * run + i, i);
      g_usleep(10000);
    }
    g_usleep(300000);  // beyond link-timeout (200 ms)
  }
  const std::vector<Received> got = Drain(&g, 2000);
  int first = 0, second = 0;
  for (const Received &r : got) (r.pose.sequence < 100 ? first : second)++;
  ck_assert_msg(first >= 18 && second >= 18, "%d poses of the first run, %d of the second", first,
                second);
  ck_assert_uint_eq(g.Stat("senders"), 2);
  ck_assert_uint_eq(g.Stat("outages"), 1);
}
GST_END_TEST;

// A key file that others can read is refused by both ends, with the fix in the message.
GST_START_TEST(test_readable_key_file_is_refused) {
  const std::string key = KeyFile(kKey, 0644);
  for (const char *desc : {"poselinksrc clock-port=0 key-file=%s ! fakesink",
                           "fakesrc ! poselinksink clock-port=0 key-file=%s"}) {
    gchar *d = g_strdup_printf(desc, key.c_str());
    GstElement *p = Launch(d);
    g_free(d);
    ck_assert_int_eq(gst_element_set_state(p, GST_STATE_READY), GST_STATE_CHANGE_FAILURE);
    const std::string e = BusError(p);
    ck_assert_msg(e.find("chmod 600") != std::string::npos && e.find("0644") != std::string::npos,
                  "%s", e.c_str());
    gst_element_set_state(p, GST_STATE_NULL);
    gst_object_unref(p);
  }
}
GST_END_TEST;

static Suite *poselinksrc_suite(void) {
  Suite *s = suite_create("poselinksrc");
  TCase *tc = tcase_create("general");
  tcase_set_timeout(tc, 120);
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_exposure_crosses_the_link);
  tcase_add_test(tc, test_exposure_survives_the_wan);
  tcase_add_test(tc, test_forged_replayed_tampered_are_dropped);
  tcase_add_test(tc, test_picture_back_to_the_station);
  tcase_add_test(tc, test_station_restart_is_followed);
  tcase_add_test(tc, test_readable_key_file_is_refused);
  return s;
}

GST_CHECK_MAIN(poselinksrc);
