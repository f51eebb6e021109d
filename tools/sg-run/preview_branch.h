// sg-run --preview FILE.png: a stereopreview branch teed off the tracker, one PNG snapshot every
// --preview-interval seconds of running time. The branch is made of elements named
// kPreviewPrefix*: a DetachableBranch of that prefix cuts it off when it fails (say a
// calibration that does not fit the cameras), and tracking goes on.
// Unit-tested in tests/cell/test_sg_run_parts.cpp.
#pragma once

#include <gst/app/gstappsink.h>
#include <gst/gst.h>

#include <atomic>
#include <cstdint>
#include <string>

namespace sg {

inline constexpr const char* kPreviewPrefix = "sgrun-preview";

struct PreviewOptions {
  std::string path;         // the PNG, replaced at each snapshot
  double interval_s = 1.0;  // running time between snapshots
  int width = 1280;         // both views side by side
};

class PreviewBranch {
 public:
  // Adds the branch to PIPELINE (before PLAYING): tees after arucostereo's two camera inputs,
  // its output and stereotriangulate's output, each through a leaky queue (a slow disk drops
  // preview input, never a camera frame) into a stereopreview that renders one pair per
  // interval, with arucostereo's roi-margin and tolerance and stereotriangulate's calibration
  // for the pose axes; then videoconvert ! pngenc ! appsink. False and *error when the
  // pipeline has no arucostereo, or the branch cannot be linked.
  bool Add(GstBin* pipeline, const PreviewOptions& options, std::string* error);

  uint64_t written() const { return written_; }

 private:
  static GstFlowReturn OnSample(GstAppSink* sink, gpointer data);

  std::string path_;
  std::atomic<uint64_t> written_{0};
  bool failing_ = false;  // the streaming thread only: the last write failed (said once)
};

}  // namespace sg
