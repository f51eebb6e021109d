// sg-run's pad probes: the status board's counters (frames per camera, pairs, poses and why
// they were invalid, filtered states) and the --latency timing events. They run on the
// streaming threads and only count or append; the main loop reads them.
// Unit-tested in tests/cell/test_sg_run_parts.cpp.
#pragma once

#include <gst/gst.h>

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "status_board.h"

namespace sg {

// Counts the buffers (lists: each buffer in them) that pass PAD into *C.
void CountBuffers(GstPad* pad, Counter* c);

// The board's counters on the tracker's pads: arucostereo's camera inputs and pairs (without
// an arucostereo: each source's output), stereotriangulate's poses, posefilter's states. The
// have_* flags say which of these the pipeline has.
void InstallCounters(GstBin* pipeline, StatusBoard* board);

// --latency: the timing events of lib/core/latency_log.h, kept in memory (a few rows per pair)
// and written at the end.
class LatencyRecorder {
 public:
  // Probes arucostereo's camera inputs (frames carrying the fake rig's stamp) and posefilter's
  // output (states pushed, pose-at queries answered). Call once, before PLAYING.
  void Install(GstBin* pipeline);
  // Writes the rows; false and *error when the file cannot be written.
  bool Write(const std::string& path, std::string* error);
  size_t rows();

 private:
  struct FrameProbe {
    LatencyRecorder* log;
    int cam;
  };
  static GstPadProbeReturn OnFrame(GstPad*, GstPadProbeInfo* info, gpointer data);
  static GstPadProbeReturn OnState(GstPad*, GstPadProbeInfo* info, gpointer data);
  static GstPadProbeReturn OnAnswer(GstPad*, GstPadProbeInfo* info, gpointer data);
  void Add(std::string row);

  std::mutex m_;
  std::vector<std::string> rows_;
  FrameProbe frame_probe_[2];
  std::atomic<int64_t> newest_state_pts_{-1};  // the pair the next pose-at answer is based on
  int64_t answered_pts_ = -1;                  // the answering thread only
};

// Which sinks have had their EOS: when the pipeline's EOS does not come, sg-run names the sinks
// still waiting for it (the branch that blocked). Install at READY, when bins have built their
// insides.
class EosWatch {
 public:
  void Install(GstBin* pipeline);
  // "path (pad), ..." of the sink pads without EOS yet; "" when all had it.
  std::string Waiting();

 private:
  struct Entry {
    EosWatch* watch;
    std::string name;
  };
  static GstPadProbeReturn OnEvent(GstPad*, GstPadProbeInfo* info, gpointer data);
  std::mutex m_;
  std::vector<std::unique_ptr<Entry>> entries_;
  std::vector<std::string> done_;
};

}  // namespace sg
