// Test side of the fake GigE rig: start tools/fake-rig (its own network namespaces), join its
// client namespace, receive both cameras (gigecamsrc, or any source description) and check what
// arrives.
#pragma once

#include <fcntl.h>
#include <gst/app/gstappsink.h>
#include <gst/gst.h>
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <ctime>
#include <string>
#include <vector>

#include "render/frame_stamp.h"

namespace sgtest {

struct RigProcess {
  pid_t pid = -1;
  std::string prefix;
  std::string ready_file;
};

inline std::string BuildPath(const std::string& rel) {
  const char* root = g_getenv("SG_BUILD_ROOT");
  return std::string(root ? root : ".") + "/" + rel;
}

// Starts fake-rig with `args` and waits (up to 20 s) until its cameras are up. pid < 0 on failure.
inline RigProcess StartRig(const std::string& prefix, const std::vector<std::string>& args) {
  RigProcess rig;
  rig.prefix = prefix;
  rig.ready_file = g_get_tmp_dir() + std::string("/") + prefix + ".ready";
  unlink(rig.ready_file.c_str());
  std::vector<std::string> argv = {BuildPath("tools/fake-rig/fake-rig"),
                                   "--prefix",
                                   prefix,
                                   "--ready-file",
                                   rig.ready_file,
                                   "--quiet"};
  argv.insert(argv.end(), args.begin(), args.end());
  rig.pid = fork();
  if (rig.pid == 0) {
    std::vector<char*> a;
    for (auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
    a.push_back(nullptr);
    execv(a[0], a.data());
    _exit(127);
  }
  for (int i = 0; i < 200; ++i) {
    if (access(rig.ready_file.c_str(), F_OK) == 0) return rig;
    int status;
    if (waitpid(rig.pid, &status, WNOHANG) == rig.pid) break;
    g_usleep(100000);
  }
  kill(rig.pid, SIGTERM);
  waitpid(rig.pid, nullptr, 0);
  rig.pid = -1;
  return rig;
}

// SIGTERM, then the rig's exit status (it removes its namespaces before exiting).
inline int StopRig(RigProcess* rig) {
  if (rig->pid <= 0) return -1;
  kill(rig->pid, SIGTERM);
  int status = 0;
  waitpid(rig->pid, &status, 0);
  rig->pid = -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Moves the calling thread (and every thread it creates later) into `ns`.
inline bool JoinNetns(const std::string& ns) {
  int fd = open(("/run/netns/" + ns).c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool ok = setns(fd, CLONE_NEWNET) == 0;
  close(fd);
  return ok;
}

struct Frame {
  uint64_t pts = 0;
  // The PTS on CLOCK_REALTIME, the frame stamp's clock: PTS + base time on the pipeline's
  // clock, shifted by that clock's offset from CLOCK_REALTIME at the pull (0 without a PTS or
  // before the pipeline has a clock). gigecamsrc: the exposure; aravissrc do-timestamp: arrival.
  int64_t pts_realtime_ns = 0;
  int64_t pulled_realtime_ns = 0;  // CLOCK_REALTIME when the test pulled it (after arrival)
  sg::FrameStamp stamp;
  bool stamped = false;
  uint64_t bad_pixels = 0;  // pixels that differ from the rig's pattern
};

// The project's camera source on the fake rig (whose cameras' clock is CLOCK_REALTIME).
constexpr char kRigSource[] = "gigecamsrc camera-clock=realtime num-arv-buffers=8";

// Receives `seconds` of both cameras through SOURCE (an element description without
// camera-name and packet-size) into appsinks; checks each frame's pixels against the pattern
// scene as they arrive. Returns false (and *error) if the pipeline fails.
inline bool ReceivePair(int width, int height, int fps, int packet_size, double seconds,
                        std::vector<Frame>* left, std::vector<Frame>* right, std::string* error,
                        int check_every = 1, const char* source = kRigSource) {
  char desc[2048];
  const std::string fmt_s = std::string(source) +
                            " camera-name=Aravis-Fake-%s packet-size=%d "
                            "! video/x-raw,format=GRAY8,width=%d,height=%d,framerate=%d/1 "
                            "! appsink name=%s sync=false max-buffers=4 drop=false "
                            "emit-signals=false ";
  const char* fmt = fmt_s.c_str();
  std::string d;
  std::snprintf(desc, sizeof desc, fmt, "LEFT", packet_size, width, height, fps, "l");
  d += desc;
  std::snprintf(desc, sizeof desc, fmt, "RIGHT", packet_size, width, height, fps, "r");
  d += desc;
  GError* err = nullptr;
  GstElement* p = gst_parse_launch(d.c_str(), &err);
  if (!p) {
    *error = err ? err->message : "parse failed";
    return false;
  }
  GstAppSink* sinks[2] = {GST_APP_SINK(gst_bin_get_by_name(GST_BIN(p), "l")),
                          GST_APP_SINK(gst_bin_get_by_name(GST_BIN(p), "r"))};
  std::vector<Frame>* out[2] = {left, right};
  bool ok = gst_element_set_state(p, GST_STATE_PLAYING) != GST_STATE_CHANGE_FAILURE;
  const gint64 end = g_get_monotonic_time() + static_cast<gint64>(seconds * 1e6);
  GstBus* bus = gst_element_get_bus(p);
  while (ok && g_get_monotonic_time() < end) {
    for (int c = 0; c < 2; ++c) {
      GstSample* s = gst_app_sink_try_pull_sample(sinks[c], 2 * GST_MSECOND);
      if (!s) continue;
      GstBuffer* b = gst_sample_get_buffer(s);
      GstMapInfo map;
      Frame f;
      f.pts = GST_BUFFER_PTS(b);
      timespec real;
      clock_gettime(CLOCK_REALTIME, &real);
      f.pulled_realtime_ns = real.tv_sec * 1000000000ll + real.tv_nsec;
      GstClock* clock = GST_BUFFER_PTS_IS_VALID(b) ? gst_element_get_clock(p) : nullptr;
      if (clock) {
        const int64_t now = static_cast<int64_t>(gst_clock_get_time(clock));
        gst_object_unref(clock);
        f.pts_realtime_ns = static_cast<int64_t>(f.pts + gst_element_get_base_time(p)) +
                            (f.pulled_realtime_ns - now);
      }
      if (gst_buffer_map(b, &map, GST_MAP_READ)) {
        if (map.size == static_cast<size_t>(width) * height) {
          f.stamped = sg::ReadFrameStamp(map.data, width, &f.stamp);
          if (out[c]->size() % check_every == 0)
            for (int y = 0; y < height; ++y)
              for (int x = (y == 0 ? sg::kFrameStampPixels : 0); x < width; ++x)
                if (map.data[y * width + x] != sg::PatternPixel(x, y, f.stamp.frame, c))
                  ++f.bad_pixels;
        } else {
          f.bad_pixels = map.size + 1;
        }
        gst_buffer_unmap(b, &map);
      }
      out[c]->push_back(f);
      gst_sample_unref(s);
    }
    if (GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR)) {
      GError* e = nullptr;
      gst_message_parse_error(m, &e, nullptr);
      *error = std::string(GST_OBJECT_NAME(GST_MESSAGE_SRC(m))) + ": " + (e ? e->message : "?");
      if (e) g_error_free(e);
      gst_message_unref(m);
      ok = false;
    }
  }
  if (!ok && error->empty()) *error = "the pipeline did not start";
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(bus);
  gst_object_unref(sinks[0]);
  gst_object_unref(sinks[1]);
  gst_object_unref(p);
  return ok;
}

}  // namespace sgtest
