// The two camera inputs of a stereo GstAggregator (arucostereo, stereopreview), in one place:
// the sink_left / sink_right pads and their GRAY8 template, the caps checks (format, equal sizes,
// the calibration's image size), the calibration file, pairing by running time
// (sg::StereoPairer, lib/vision/stereo_pairing.h) and the frame period with its fall-backs. The
// element keeps what it does with a pair.
#pragma once

#include <gst/base/gstaggregator.h>
#include <gst/video/video.h>

#include <atomic>
#include <optional>
#include <string>

#include "geometry/calibration.h"
#include "vision/stereo_pairing.h"

// Moves AGG's output position forward to TO (never back), so a live aggregator's next deadline
// follows the stream.
void sg_aggregator_advance_position(GstAggregator *agg, GstClockTime to);

// One pair to emit: the views' buffers (null = view absent; owned until Consume or Release) and
// their running times.
struct SgStereoPair {
  GstBuffer *buf[2] = {nullptr, nullptr};
  GstClockTime t[2] = {GST_CLOCK_TIME_NONE, GST_CLOCK_TIME_NONE};
  // The view whose time stamps the output: the left one when present.
  int ref() const { return buf[0] ? 0 : 1; }
  bool both() const { return buf[0] && buf[1]; }
};

enum class SgStereoStep {
  kWait,     // nothing to emit yet: return GST_FLOW_OK
  kEos,      // both inputs ended: return GST_FLOW_EOS
  kTimeout,  // live deadline passed with no frame: the output position moved one period on
  kPair,     // emit the pair, then Consume it
};

class SgStereoInput {
 public:
  static constexpr GstClockTime kDefaultTolerance = 5 * GST_MSECOND;

  // class_init: the sink_left and sink_right pad templates (GRAY8, always).
  static void AddPadTemplates(GstElementClass *klass);
  static const char *ViewName(int v) { return v == 0 ? "sink_left" : "sink_right"; }

  // instance init: creates and adds the two pads; no live deadline before the first frame.
  void Init(GstAggregator *agg);
  // 0 = left, 1 = right, -1 = another pad of the element.
  int ViewOf(GstAggregatorPad *pad) const;
  GstAggregatorPad *pad(int v) const { return pads_[v]; }

  // Properties: under the element's object lock.
  GstClockTime tolerance = kDefaultTolerance;
  std::string calibration_path;

  // start: loads the calibration (when a path is set) and forgets the last stream. False: an
  // error naming the file was posted; HINT says what the property should name.
  bool Start(GstAggregator *agg, const char *hint);
  void Stop() { calibration_.reset(); }
  void Flush();

  // A caps event on a view pad: checks and stores it. True when it was refused (the event is
  // consumed and an error posted): the element returns FALSE. Other events: false, untouched.
  bool RefuseCapsEvent(GstAggregator *agg, GstAggregatorPad *pad, GstEvent *event);
  // An accept-caps query on a view pad: answered (true) with the same checks; else false.
  bool AnswerAcceptCaps(GstAggregator *agg, GstAggregatorPad *pad, GstQuery *query);
  // Refused caps reached the element: it stops the stream (GST_FLOW_NOT_NEGOTIATED).
  bool caps_failed() const { return caps_failed_; }

  // aggregate: runs the pairing rules on the pads' heads until there is something to do.
  // Unmatched, late and untimed frames are dropped and counted; a live timeout is counted.
  SgStereoStep Next(GstAggregator *agg, gboolean timeout, SgStereoPair *pair);
  // After the pair was emitted: the pairer records it, the frames leave their pads.
  void Consume(SgStereoPair *pair);
  // The pair cannot be emitted yet (the element waits for something else): frames stay queued.
  static void Release(SgStereoPair *pair);

  // The frame period: the caps' framerate, else the shortest interval seen between frames of
  // one view, else the tolerance (at least 1 ms).
  GstClockTime Period() const;
  // A view's negotiated video info, or null before its caps.
  const GstVideoInfo *info(int v) const { return have_info_[v] ? &info_[v] : nullptr; }
  // The first view with caps (-1: none yet), preferring PREFER.
  int SizedView(int prefer = 0) const;
  const sg::StereoCalibration *calibration() const {
    return calibration_ ? &*calibration_ : nullptr;
  }

  // Counters since start (read by property getters from any thread).
  std::atomic<guint64> dropped[2]{{0}, {0}}, timeouts{0};

 private:
  std::string CapsProblem(GstAggregator *agg, int v, GstCaps *caps, GstVideoInfo *info) const;

  GstAggregatorPad *pads_[2] = {nullptr, nullptr};
  // Streaming thread (info_ also read under the object lock by accept-caps).
  std::optional<sg::StereoCalibration> calibration_;
  sg::StereoPairer pairer_;
  GstVideoInfo info_[2];
  bool have_info_[2] = {false, false};
  bool reported_caps_[2] = {false, false};
  bool caps_failed_ = false;
  bool warned_tolerance_ = false;
  GstClockTime last_t_[2] = {GST_CLOCK_TIME_NONE, GST_CLOCK_TIME_NONE};
  GstClockTime observed_period_ = GST_CLOCK_TIME_NONE;
};
