#include "sgstereoinput.h"

#include "sgerror.h"

#define VIEW_CAPS                       \
  "video/x-raw, format=(string)GRAY8, " \
  "width=(int)[1, MAX], height=(int)[1, MAX], framerate=(fraction)[0/1, MAX]"

static GstStaticPadTemplate sink_left_template =
    GST_STATIC_PAD_TEMPLATE("sink_left", GST_PAD_SINK, GST_PAD_ALWAYS, GST_STATIC_CAPS(VIEW_CAPS));
static GstStaticPadTemplate sink_right_template =
    GST_STATIC_PAD_TEMPLATE("sink_right", GST_PAD_SINK, GST_PAD_ALWAYS, GST_STATIC_CAPS(VIEW_CAPS));

// The frame period the caps' framerate gives; GST_CLOCK_TIME_NONE without one.
static GstClockTime CapsPeriod(const GstVideoInfo &info) {
  if (GST_VIDEO_INFO_FPS_N(&info) <= 0) return GST_CLOCK_TIME_NONE;
  return gst_util_uint64_scale_int(GST_SECOND, GST_VIDEO_INFO_FPS_D(&info),
                                   GST_VIDEO_INFO_FPS_N(&info));
}

void sg_aggregator_advance_position(GstAggregator *agg, GstClockTime to) {
  GstAggregatorPad *srcpad = GST_AGGREGATOR_PAD(GST_AGGREGATOR_SRC_PAD(agg));
  GST_OBJECT_LOCK(agg);
  if (!GST_CLOCK_TIME_IS_VALID(srcpad->segment.position) || to > srcpad->segment.position)
    srcpad->segment.position = to;
  GST_OBJECT_UNLOCK(agg);
}

void SgStereoInput::AddPadTemplates(GstElementClass *klass) {
  gst_element_class_add_static_pad_template_with_gtype(klass, &sink_left_template,
                                                       GST_TYPE_AGGREGATOR_PAD);
  gst_element_class_add_static_pad_template_with_gtype(klass, &sink_right_template,
                                                       GST_TYPE_AGGREGATOR_PAD);
}

void SgStereoInput::Init(GstAggregator *agg) {
  GstStaticPadTemplate *templs[2] = {&sink_left_template, &sink_right_template};
  for (int v = 0; v < 2; ++v) {
    GstPadTemplate *templ = gst_static_pad_template_get(templs[v]);
    pads_[v] =
        GST_AGGREGATOR_PAD(g_object_new(GST_TYPE_AGGREGATOR_PAD, "name", templs[v]->name_template,
                                        "direction", GST_PAD_SINK, "template", templ, nullptr));
    gst_object_unref(templ);
    gst_element_add_pad(GST_ELEMENT(agg), GST_PAD(pads_[v]));
  }
  // No live deadline before the first frame: the first frame's time starts the output (and an
  // optional input that never delivers still times out after it).
  g_object_set(agg, "start-time-selection", GST_AGGREGATOR_START_TIME_SELECTION_FIRST, nullptr);
}

int SgStereoInput::ViewOf(GstAggregatorPad *pad) const {
  return pad == pads_[0] ? 0 : pad == pads_[1] ? 1 : -1;
}

bool SgStereoInput::Start(GstAggregator *agg, const char *hint) {
  GST_OBJECT_LOCK(agg);
  const std::string path = calibration_path;
  GST_OBJECT_UNLOCK(agg);
  calibration_.reset();
  if (!path.empty()) {
    try {
      calibration_ = sg::LoadStereoCalibration(path);
    } catch (const std::exception &e) {
      SG_ELEMENT_EXCEPTION(agg, e, NULL, hint);
      return false;
    }
  }
  GST_OBJECT_LOCK(agg);
  have_info_[0] = have_info_[1] = false;
  GST_OBJECT_UNLOCK(agg);
  reported_caps_[0] = reported_caps_[1] = false;
  caps_failed_ = warned_tolerance_ = false;
  pairer_.Reset();
  last_t_[0] = last_t_[1] = observed_period_ = GST_CLOCK_TIME_NONE;
  dropped[0] = dropped[1] = timeouts = 0;
  return true;
}

void SgStereoInput::Flush() {
  pairer_.Reset();
  last_t_[0] = last_t_[1] = GST_CLOCK_TIME_NONE;
}

// What is wrong with CAPS on view V ("" if nothing); fills INFO.
std::string SgStereoInput::CapsProblem(GstAggregator *agg, int v, GstCaps *caps,
                                       GstVideoInfo *info) const {
  if (!gst_video_info_from_caps(info, caps) ||
      GST_VIDEO_INFO_FORMAT(info) != GST_VIDEO_FORMAT_GRAY8) {
    gchar *c = gst_caps_to_string(caps);
    std::string why = std::string(ViewName(v)) + ": " +
                      GST_OBJECT_NAME(gst_element_get_factory(GST_ELEMENT(agg))) +
                      " needs video/x-raw,format=GRAY8, got " + c +
                      " (insert 'videoconvert ! video/x-raw,format=GRAY8' before the pad)";
    g_free(c);
    return why;
  }
  const int w = GST_VIDEO_INFO_WIDTH(info), h = GST_VIDEO_INFO_HEIGHT(info);
  const int o = 1 - v;
  GST_OBJECT_LOCK(agg);
  const bool other = have_info_[o];
  const int ow = GST_VIDEO_INFO_WIDTH(&info_[o]), oh = GST_VIDEO_INFO_HEIGHT(&info_[o]);
  const std::string path = calibration_path;
  GST_OBJECT_UNLOCK(agg);
  if (other && (ow != w || oh != h)) {
    return std::string("the cameras differ in size: ") + ViewName(o) + " is " + std::to_string(ow) +
           "x" + std::to_string(oh) + ", " + ViewName(v) + " is " + std::to_string(w) + "x" +
           std::to_string(h) + " (both views of a stereo pair must have the calibrated image size)";
  }
  if (calibration_) {
    const std::string why = sg::CheckImageSize(*calibration_, w, h);
    if (!why.empty())
      return std::string(ViewName(v)) + ": calibration " + path +
             " does not fit the video: " + why +
             " (use the calibration of these cameras at this resolution)";
  }
  return "";
}

bool SgStereoInput::RefuseCapsEvent(GstAggregator *agg, GstAggregatorPad *pad, GstEvent *event) {
  const int v = ViewOf(pad);
  if (GST_EVENT_TYPE(event) != GST_EVENT_CAPS || v < 0) return false;
  GstCaps *caps;
  gst_event_parse_caps(event, &caps);
  GstVideoInfo info;
  const std::string why = CapsProblem(agg, v, caps, &info);
  if (!why.empty()) {
    // Normally refused at accept-caps already; this is the serialized path's backstop.
    if (!reported_caps_[v]) GST_ELEMENT_ERROR(agg, STREAM, FORMAT, ("%s", why.c_str()), (NULL));
    reported_caps_[v] = true;
    caps_failed_ = true;
    gst_event_unref(event);
    return true;
  }
  GST_OBJECT_LOCK(agg);
  info_[v] = info;
  have_info_[v] = true;
  const GstClockTime tol = tolerance;
  GST_OBJECT_UNLOCK(agg);
  GST_INFO_OBJECT(agg, "%s: %dx%d GRAY8", ViewName(v), GST_VIDEO_INFO_WIDTH(&info),
                  GST_VIDEO_INFO_HEIGHT(&info));
  const GstClockTime period = CapsPeriod(info);
  if (GST_CLOCK_TIME_IS_VALID(period) && 2 * tol >= period && !warned_tolerance_) {
    // Then a frame could pair with its partner's neighbour.
    warned_tolerance_ = true;
    GST_ELEMENT_WARNING(agg, STREAM, FORMAT,
                        ("tolerance %" GST_TIME_FORMAT " is not below half the frame period "
                         "%" GST_TIME_FORMAT ": frames of different exposures may pair",
                         GST_TIME_ARGS(tol), GST_TIME_ARGS(period)),
                        ("set tolerance below %" G_GUINT64_FORMAT " ns", period / 2));
  }
  return false;
}

bool SgStereoInput::AnswerAcceptCaps(GstAggregator *agg, GstAggregatorPad *pad, GstQuery *query) {
  const int v = ViewOf(pad);
  if (GST_QUERY_TYPE(query) != GST_QUERY_ACCEPT_CAPS || v < 0) return false;
  GstCaps *caps;
  gst_query_parse_accept_caps(query, &caps);
  GstCaps *templ = gst_pad_get_pad_template_caps(GST_PAD(pad));
  gboolean ok = gst_caps_is_subset(caps, templ);
  gst_caps_unref(templ);
  if (gst_caps_is_fixed(caps)) {
    GstVideoInfo info;
    const std::string why = CapsProblem(agg, v, caps, &info);
    ok = ok && why.empty();
    if (!ok && !reported_caps_[v]) {
      // Upstream insists on caps we cannot use: say so once, clearly.
      reported_caps_[v] = true;
      GST_ELEMENT_ERROR(agg, STREAM, FORMAT, ("%s", why.c_str()), (NULL));
    }
  }
  gst_query_set_accept_caps_result(query, ok);
  return true;
}

GstClockTime SgStereoInput::Period() const {
  for (int v = 0; v < 2; ++v) {
    const GstClockTime caps_period = have_info_[v] ? CapsPeriod(info_[v]) : GST_CLOCK_TIME_NONE;
    if (GST_CLOCK_TIME_IS_VALID(caps_period)) return caps_period;
  }
  if (GST_CLOCK_TIME_IS_VALID(observed_period_)) return observed_period_;
  return MAX(pairer_.tolerance(), GST_MSECOND);
}

int SgStereoInput::SizedView(int prefer) const {
  return have_info_[prefer] ? prefer : have_info_[1 - prefer] ? 1 - prefer : -1;
}

// Peeks both heads into HEADS (running times) and HEAD (references). A head without a running
// time (no PTS, or outside the segment) cannot pair: it is dropped from its pad and the result
// is that view, so the caller counts it and peeks again. Otherwise -1.
static int PeekHeads(GstAggregatorPad *const pads[2], gboolean timeout, sg::PairHeads *heads,
                     GstBuffer *head[2]) {
  *heads = sg::PairHeads();
  heads->timeout = timeout;
  head[0] = head[1] = nullptr;
  for (int v = 0; v < 2; ++v) {
    GstAggregatorPad *pad = pads[v];
    heads->eos[v] = gst_aggregator_pad_is_eos(pad);
    head[v] = gst_aggregator_pad_peek_buffer(pad);
    if (!head[v]) continue;
    GstClockTime rt = GST_CLOCK_TIME_NONE;
    if (GST_BUFFER_PTS_IS_VALID(head[v]))
      rt = gst_segment_to_running_time(&pad->segment, GST_FORMAT_TIME, GST_BUFFER_PTS(head[v]));
    if (!GST_CLOCK_TIME_IS_VALID(rt)) {
      gst_aggregator_pad_drop_buffer(pad);
      for (int u = 0; u <= v; ++u)
        if (head[u]) gst_buffer_unref(head[u]);
      head[0] = head[1] = nullptr;
      return v;
    }
    heads->has[v] = true;
    heads->t[v] = rt;
  }
  return -1;
}

SgStereoStep SgStereoInput::Next(GstAggregator *agg, gboolean timeout, SgStereoPair *pair) {
  GST_OBJECT_LOCK(agg);
  pairer_.set_tolerance(tolerance);
  GST_OBJECT_UNLOCK(agg);
  *pair = SgStereoPair();
  for (;;) {
    sg::PairHeads heads;
    GstBuffer *head[2];
    const int untimed = PeekHeads(pads_, timeout, &heads, head);
    if (untimed >= 0) {  // no time (or outside the segment): cannot pair, dropped
      GST_DEBUG_OBJECT(agg, "%s: dropped a buffer without a running time", ViewName(untimed));
      dropped[untimed]++;
      continue;
    }
    const sg::PairDecision d = pairer_.Decide(heads);
    if (d.action != sg::PairAction::kPair && d.action != sg::PairAction::kSingle) {
      for (GstBuffer *b : head)
        if (b) gst_buffer_unref(b);
    }
    switch (d.action) {
      case sg::PairAction::kWait:
        return SgStereoStep::kWait;
      case sg::PairAction::kEos:
        return SgStereoStep::kEos;
      case sg::PairAction::kAdvance: {
        // Live deadline passed with no frame at all: emit nothing, move the deadline on.
        timeouts++;
        GstAggregatorPad *srcpad = GST_AGGREGATOR_PAD(GST_AGGREGATOR_SRC_PAD(agg));
        GST_OBJECT_LOCK(agg);
        const GstClockTime pos = srcpad->segment.position;
        GST_OBJECT_UNLOCK(agg);
        GST_DEBUG_OBJECT(agg, "timeout without frames at %" GST_TIME_FORMAT, GST_TIME_ARGS(pos));
        sg_aggregator_advance_position(agg, (GST_CLOCK_TIME_IS_VALID(pos) ? pos : 0) + Period());
        return SgStereoStep::kTimeout;
      }
      case sg::PairAction::kDrop:
        GST_DEBUG_OBJECT(agg, "%s: dropping unmatched frame at %" GST_TIME_FORMAT, ViewName(d.view),
                         GST_TIME_ARGS(heads.t[d.view]));
        gst_aggregator_pad_drop_buffer(pads_[d.view]);
        dropped[d.view]++;
        continue;
      case sg::PairAction::kPair:
      case sg::PairAction::kSingle:
        break;
    }
    pair->buf[0] = head[0];
    pair->buf[1] = head[1];
    if (d.action == sg::PairAction::kSingle) {
      const int other = 1 - d.view;
      if (pair->buf[other]) gst_buffer_unref(pair->buf[other]);
      pair->buf[other] = nullptr;
      if (timeout) timeouts++;
    }
    for (int v = 0; v < 2; ++v) {
      pair->t[v] = heads.t[v];
      if (!pair->buf[v]) continue;
      if (GST_CLOCK_TIME_IS_VALID(last_t_[v]) && pair->t[v] > last_t_[v]) {
        const GstClockTime dt = pair->t[v] - last_t_[v];
        if (!GST_CLOCK_TIME_IS_VALID(observed_period_) || dt < observed_period_)
          observed_period_ = dt;
      }
      last_t_[v] = pair->t[v];
    }
    return SgStereoStep::kPair;
  }
}

void SgStereoInput::Consume(SgStereoPair *pair) {
  const bool present[2] = {pair->buf[0] != nullptr, pair->buf[1] != nullptr};
  const uint64_t times[2] = {pair->t[0], pair->t[1]};
  pairer_.Emitted(present, times);
  for (int v = 0; v < 2; ++v)
    if (pair->buf[v]) gst_aggregator_pad_drop_buffer(pads_[v]);
  Release(pair);
}

void SgStereoInput::Release(SgStereoPair *pair) {
  for (GstBuffer *&b : pair->buf) {
    if (b) gst_buffer_unref(b);
    b = nullptr;
  }
}
