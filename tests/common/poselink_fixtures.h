// The remote link's test fixtures (tests/elements/test_poselinksrc.cpp, test_poselinksink.cpp):
// the gateway (poselinksrc ! appsink) and the operator (appsrc ! poselinksink) as two pipelines
// of one process on loopback, free port pairs, key files, a UDP relay that keeps copies of what
// it forwards (for replays and tampering).
#pragma once

#include <arpa/inet.h>
#include <gst/app/gstappsink.h>
#include <gst/app/gstappsrc.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <fstream>
#include <mutex>
#include <random>
#include <set>
#include <thread>
#include <vector>

#include "core/wire.h"
#include "sgtest.h"

namespace sgtest_link {

inline int BindUdp(int port) {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (bind(fd, reinterpret_cast<sockaddr *>(&a), sizeof a) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

// An even port P with P and P + 1 free on loopback (RTP and RTCP).
inline int FreePortPair() {
  static std::mt19937 rng(static_cast<unsigned>(getpid()) * 7919u +
                          static_cast<unsigned>(time(nullptr)));
  for (int i = 0; i < 200; ++i) {
    const int p = 20000 + 2 * static_cast<int>(rng() % 20000);
    const int a = BindUdp(p), b = BindUdp(p + 1);
    if (a >= 0) close(a);
    if (b >= 0) close(b);
    if (a >= 0 && b >= 0) return p;
  }
  ck_abort_msg("no free UDP port pair on loopback");
  return -1;
}

inline void SendTo(int fd, int port, const std::vector<uint8_t> &bytes) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  sendto(fd, bytes.data(), bytes.size(), 0, reinterpret_cast<sockaddr *>(&a), sizeof a);
}

inline std::string KeyFile(const std::string &hex, mode_t mode = 0600) {
  const std::string path = SgTempDir() + "/link.key";
  std::ofstream(path) << hex << "\n";
  chmod(path.c_str(), mode);
  return path;
}
inline const std::string kKey = "5f3a0c9e1b2d4f6a8c0e1f2a3b4c5d6e7f8091a2b3c4d5e6f708192a3b4c";
inline const std::string kWrongKey = "5f3a0c9e1b2d4f6a8c0e1f2a3b4c5d6e7f8091a2b3c4d5e6f708192a3b4d";

inline GstElement *Launch(const std::string &desc) {
  GError *err = nullptr;
  GstElement *p = gst_parse_launch(desc.c_str(), &err);
  ck_assert_msg(p && !err, "%s: %s", desc.c_str(), err ? err->message : "?");
  return p;
}

// The first error on P's bus ("" if none).
inline std::string BusError(GstElement *p) {
  GstBus *bus = gst_element_get_bus(p);
  std::string text;
  if (GstMessage *m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR)) {
    GError *e = nullptr;
    gchar *dbg = nullptr;
    gst_message_parse_error(m, &e, &dbg);
    text = std::string(e ? e->message : "") + " | " + (dbg ? dbg : "");
    g_clear_error(&e);
    g_free(dbg);
    gst_message_unref(m);
  }
  gst_object_unref(bus);
  return text;
}

inline void Play(GstElement *p) {
  gst_element_set_state(p, GST_STATE_PLAYING);
  const GstStateChangeReturn r = gst_element_get_state(p, nullptr, nullptr, 20 * GST_SECOND);
  ck_assert_msg(r != GST_STATE_CHANGE_FAILURE, "did not start: %s", BusError(p).c_str());
}

struct Gateway {
  GstElement *pipe;
  GstElement *link;
  GstAppSink *out;
  explicit Gateway(int port, int clock_port, const std::string &key) {
    pipe = Launch("poselinksrc name=link port=" + std::to_string(port) +
                  " clock-port=" + std::to_string(clock_port) + " key-file=" + key +
                  " ! appsink name=out sync=false async=false max-buffers=0");
    link = gst_bin_get_by_name(GST_BIN(pipe), "link");
    out = GST_APP_SINK(gst_bin_get_by_name(GST_BIN(pipe), "out"));
    Play(pipe);
  }
  ~Gateway() {
    gst_element_set_state(pipe, GST_STATE_NULL);
    gst_object_unref(link);
    gst_object_unref(out);
    gst_object_unref(pipe);
  }
  guint64 Stat(const char *field) {
    GstStructure *s = nullptr;
    g_object_get(link, "stats", &s, NULL);
    guint64 v = 0;
    ck_assert(gst_structure_get_uint64(s, field, &v));
    gst_structure_free(s);
    return v;
  }
};

struct Received {
  GstClockTime pts;
  sg::MarkerPose pose;
};

// Everything the gateway has put out, waiting up to WAIT_MS for the first and 300 ms for each
// further one.
inline std::vector<Received> Drain(Gateway *g, int wait_ms) {
  std::vector<Received> out;
  GstClockTime timeout = wait_ms * GST_MSECOND;
  while (GstSample *s = gst_app_sink_try_pull_sample(g->out, timeout)) {
    GstBuffer *b = gst_sample_get_buffer(s);
    GstMapInfo map;
    gst_buffer_map(b, &map, GST_MAP_READ);
    Received r{GST_BUFFER_PTS(b), {}};
    std::string error;
    ck_assert_msg(sg::Decode(map.data, map.size, &r.pose, &error), "%s", error.c_str());
    gst_buffer_unmap(b, &map);
    if (out.empty()) {
      const GstStructure *st = gst_caps_get_structure(gst_sample_get_caps(s), 0);
      gint n = 0, d = 0;
      ck_assert_str_eq(gst_structure_get_name(st), "application/x-marker-pose");
      ck_assert(gst_structure_get_fraction(st, "framerate", &n, &d) && n == 50 && d == 1);
    }
    gst_sample_unref(s);
    out.push_back(r);
    timeout = 300 * GST_MSECOND;
  }
  return out;
}

struct Operator {
  GstElement *pipe;
  GstAppSrc *src;
  Operator(int port, int clock_port, const std::string &key, const char *emulation = "off") {
    pipe = Launch(
        "appsrc name=in is-live=true format=time caps=application/x-marker-pose,framerate=50/1 "
        "! poselinksink host=127.0.0.1 port=" +
        std::to_string(port) + " clock-port=" + std::to_string(clock_port) + " key-file=" + key +
        " emulation=" + emulation + " clock-timeout=10000");
    src = GST_APP_SRC(gst_bin_get_by_name(GST_BIN(pipe), "in"));
    Play(pipe);
  }
  ~Operator() {
    gst_element_set_state(pipe, GST_STATE_NULL);
    gst_object_unref(src);
    gst_object_unref(pipe);
  }
  // Pushes a pose exposed now (running time); returns its PTS.
  GstClockTime Push(uint64_t seq, double x) {
    GstClock *clock = gst_pipeline_get_clock(GST_PIPELINE(pipe));
    const GstClockTime pts = gst_clock_get_time(clock) - gst_element_get_base_time(pipe);
    gst_object_unref(clock);
    sg::MarkerPose m;
    m.pts_ns = pts;
    m.sequence = seq;
    m.valid = true;
    m.position_mm = {x, 2, 800};
    const std::vector<uint8_t> bytes = sg::Encode(m);
    GstBuffer *b = gst_buffer_new_memdup(bytes.data(), bytes.size());
    GST_BUFFER_PTS(b) = pts;
    GST_BUFFER_OFFSET(b) = seq;
    ck_assert_int_eq(gst_app_src_push_buffer(src, b), GST_FLOW_OK);
    return pts;
  }
};

// A UDP relay from FROM to TO on loopback that keeps a copy of the first 200 packets.
class Relay {
 public:
  Relay(int from, int to) : to_(to) {
    in_ = BindUdp(from);
    out_ = socket(AF_INET, SOCK_DGRAM, 0);
    ck_assert(in_ >= 0 && out_ >= 0);
    thread_ = std::thread([this] { Run(); });
  }
  ~Relay() {
    stop_ = true;
    thread_.join();
    close(in_);
    close(out_);
  }
  std::vector<std::vector<uint8_t>> Captured() {
    std::lock_guard<std::mutex> l(mutex_);
    return captured_;
  }

 private:
  void Run() {
    std::vector<uint8_t> buf(65536);
    while (!stop_) {
      pollfd p{in_, POLLIN, 0};
      if (poll(&p, 1, 50) <= 0) continue;
      const ssize_t n = recv(in_, buf.data(), buf.size(), 0);
      if (n <= 0) continue;
      std::vector<uint8_t> packet(buf.begin(), buf.begin() + n);
      SendTo(out_, to_, packet);
      std::lock_guard<std::mutex> l(mutex_);
      if (captured_.size() < 200) captured_.push_back(packet);
    }
  }
  int to_, in_, out_;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::vector<std::vector<uint8_t>> captured_;
  std::thread thread_;
};

}  // namespace sgtest_link
