// A branch of the pipeline that may fail without stopping the rest: sg-run's recording (every
// element named rec*, or inside a bin so named) and its --preview snapshots. When an element of
// the branch posts an error (a full disk), the branch is cut off at its queues and removed, and
// tracking and the robot answers go on. Unit-tested in tests/cell/test_sg_run_parts.cpp.
#pragma once

#include <gst/gst.h>

#include <atomic>
#include <string>
#include <utility>
#include <vector>

#include "status_board.h"

namespace sg {

class DetachableBranch {
 public:
  // The branch: the elements whose name, or a parent bin's name, starts with PREFIX.
  explicit DetachableBranch(std::string prefix) : prefix_(std::move(prefix)) {}
  ~DetachableBranch();
  DetachableBranch(const DetachableBranch&) = delete;
  DetachableBranch& operator=(const DetachableBranch&) = delete;

  bool Contains(GstObject* o) const;

  // Finds the branch's queues (factory `queue`: where it is cut off) in PIPELINE and counts what
  // enters (*in) and leaves (*out) them; null counters: not counted. Before PLAYING.
  void Attach(GstBin* pipeline, Counter* in = nullptr, Counter* out = nullptr);

  // Bus sync handler (the failing element's streaming thread): an error from the branch blocks
  // it at once, before the error flows back upstream to the tees. True if M was such an error.
  bool OnSyncMessage(GstMessage* m);
  // Main loop: after such an error, takes the branch out of PIPELINE (so that EOS no longer
  // waits for its sink) and releases the tee pads that fed it. Idempotent.
  void Remove(GstBin* pipeline);

  bool failed() const { return failed_; }
  // For the status line: present, buffers queued now, failed.
  RecordingStatus Status() const;

 private:
  void Block();

  std::string prefix_;
  std::vector<GstElement*> queues_;
  std::atomic<bool> failed_{false};
  bool removed_ = false;
};

}  // namespace sg
