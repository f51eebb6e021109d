// sg-run's status line and final figures: the counters its probes fill from the streaming
// threads, the elements' latest messages, and the line printed once a second from them
// (`sg-run --help` describes its fields). Unit-tested in tests/cell/test_sg_run_status.cpp.
#pragma once

#include <gst/gst.h>

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/wire.h"

namespace sg {

// A count written from a streaming thread, read once a second by the main loop.
struct Counter {
  std::string label;
  std::atomic<uint64_t> n{0};
  uint64_t last = 0;
  // Camera watchdog (main loop only): when the count last moved, and whether we said so.
  uint64_t seen = 0;
  gint64 moved_us = 0;
  bool reported = false;
};

// What the recording branch reports to the line (the caller reads its queues).
struct RecordingStatus {
  bool present = false;  // the pipeline has a recording branch
  uint64_t queued = 0;   // buffers in its queues now
  bool failed = false;
};

class StatusBoard {
 public:
  StatusBoard() = default;
  ~StatusBoard();
  StatusBoard(const StatusBoard&) = delete;
  StatusBoard& operator=(const StatusBoard&) = delete;

  // Counters (probes increment n; the have_* flags say the element is in the pipeline).
  std::vector<std::unique_ptr<Counter>> cams;
  Counter pairs, poses_in, poses_valid, states;
  Counter link;                                  // poses out of a poselinksrc (the gateway's input)
  Counter invalid_reason[kMarkerPoseFlagCount];  // per MarkerPoseFlags bit
  bool have_pairs = false, have_poses = false, have_states = false, have_link = false;
  Counter rec_in, rec_out;

  // An element message (bus thread): kept as that element's latest; arucostereo-stats also
  // adds to the run-long detection means.
  void TakeMessage(const std::string& element, const GstStructure* s);
  // Calls FN(structure) for each element's latest message, under the board's lock.
  template <typename Fn>
  void ForEachMessage(Fn fn) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& kv : last_msg_) fn(static_cast<const GstStructure*>(kv.second));
  }

  // The camera watchdog, once a second: a camera whose count has not moved for a second while
  // another's has (and the run is not ending) is named once, and again when it delivers anew.
  // Returns the messages to print.
  std::vector<std::string> WatchCameras(gint64 now_us, bool ending);

  // The status line at ELAPSED_S seconds. DT: seconds since the last line (rates over that
  // interval, and the counters' `last` move on); DT < 0: rates over the whole run. STATS, when
  // given, receives the final figures as NAME=VALUE pairs.
  std::string Line(double elapsed_s, double dt, const RecordingStatus& rec,
                   std::map<std::string, std::string>* stats);

 private:
  std::string DetectorPart(std::map<std::string, std::string>* stats);
  std::string RobotPart(std::map<std::string, std::string>* stats);
  std::string LinkPart(std::map<std::string, std::string>* stats);
  // The message of the last element (by name) whose message name starts with PREFIX (mutex_ held).
  const GstStructure* Latest(const char* prefix) const;

  std::mutex mutex_;
  std::map<std::string, GstStructure*> last_msg_;  // latest element message per element
  // arucostereo-stats means over the whole run (weighted by the pairs of each interval).
  double det_pairs_ = 0, det_last_pairs_ = 0;
  std::map<std::string, double> det_sum_;
};

// A numeric field of S as a double (any numeric GType); false when absent or not a number.
bool NumField(const GstStructure* s, const char* name, double* out);

}  // namespace sg
