// sg-run: runs a pipelines/*.pipeline file (a gst-launch description with ${NAME} variables) the
// way a cell needs it: Ctrl-C ends with EOS (recordings finalised, CSVs flushed), one status line
// a second, a clear message and a non-zero exit on any element error, and a recording branch that
// may fail (disk full) without stopping tracking or the robot answers.
#include <glib-unix.h>
#include <gst/gst.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <gst/video/video.h>

#include "core/latency_log.h"
#include "core/wire.h"
#include "geometry/calibration.h"
#include "pipeline_file.h"
#include "render/frame_stamp.h"
#include "run_options.h"
#include "sgposequery.h"
#include "status_board.h"
#include "vision/preview.h"
#ifdef SG_HAVE_ARAVIS
#include <arv.h>

#include "render/rig_scene.h"
#endif

namespace {

// --latency: timing events, kept in memory (a few rows per pair) and written at the end.
struct LatencyLog {
  std::mutex m;
  std::vector<std::string> rows;
  std::atomic<int64_t> newest_state_pts{-1};  // the pair the next pose-at answer is based on
  int64_t answered_pts = -1;                  // rsisink's thread only
  void Add(std::string row) {                 // a lib/core/latency_log.h row
    std::lock_guard<std::mutex> lock(m);
    rows.push_back(std::move(row));
  }
};

int64_t RealtimeNs() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return int64_t(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

struct LatencyFrameProbe {
  LatencyLog* log;
  int cam;
};

// Frames carrying the fake rig's stamp (row 0 starts the buffer: no stride needed).
GstPadProbeReturn LatencyFrame(GstPad*, GstPadProbeInfo* info, gpointer data) {
  const int64_t now = RealtimeNs();
  auto* p = static_cast<LatencyFrameProbe*>(data);
  GstBuffer* buf = GST_PAD_PROBE_INFO_BUFFER(info);
  uint8_t row[sg::kFrameStampPixels];
  sg::FrameStamp st;
  if (buf && GST_BUFFER_PTS_IS_VALID(buf) &&
      gst_buffer_extract(buf, 0, row, sizeof row) == sizeof row &&
      sg::ReadFrameStamp(row, sizeof row, &st))
    p->log->Add(sg::LatencyFrameRow(p->cam, GST_BUFFER_PTS(buf), st.exposure_ns, now));
  return GST_PAD_PROBE_OK;
}

GstPadProbeReturn LatencyState(GstPad*, GstPadProbeInfo* info, gpointer data) {
  auto* log = static_cast<LatencyLog*>(data);
  GstBuffer* buf = GST_PAD_PROBE_INFO_BUFFER(info);
  if (!buf || !GST_BUFFER_PTS_IS_VALID(buf)) return GST_PAD_PROBE_OK;
  const int64_t pts = GST_BUFFER_PTS(buf);
  log->Add(sg::LatencyStateRow(pts, RealtimeNs()));
  log->newest_state_pts = pts;
  return GST_PAD_PROBE_OK;
}

// After posefilter answered a pose-at query (rsisink sends its answer right after).
GstPadProbeReturn LatencyAnswer(GstPad*, GstPadProbeInfo* info, gpointer data) {
  auto* log = static_cast<LatencyLog*>(data);
  GstQuery* q = GST_PAD_PROBE_INFO_QUERY(info);
  GstClockTime rt;
  if (!q || !sg_pose_at_query_parse_request(q, &rt)) return GST_PAD_PROBE_OK;
  const int64_t pts = log->newest_state_pts;
  if (pts >= 0 && pts != log->answered_pts) {
    log->answered_pts = pts;
    log->Add(sg::LatencyAnswerRow(pts, RealtimeNs()));
  }
  return GST_PAD_PROBE_OK;
}

struct Run {
  sg::RunOptions opt;
  LatencyLog latency;
  GstElement* pipeline = nullptr;
  GMainLoop* loop = nullptr;
  int exit_code = 0;
  bool eos_sent = false;
  bool finished = false;
  gint64 start_us = 0, last_status_us = 0;
  guint eos_timer = 0;

  sg::StatusBoard board;  // the counters, the elements' latest messages, the status line
  std::vector<GstElement*> rec_queues;

  bool playing = false;
  // Preview capture: the streaming threads fill `preview` only while `want_preview` is set.
  std::mutex preview_mutex;
  std::atomic<bool> want_preview{false};
  sg::PreviewInput preview;
  bool got_view[2] = {false, false}, got_obs = false, got_pose = false;
  bool have_detector = false;
  gint64 last_preview_us = 0;
  std::unique_ptr<sg::StereoCalibration> calib;
  std::string last_status;
  std::vector<std::string> failed_cameras;  // camera sources that failed during the run
  std::atomic<bool> rec_failed{false};
  std::string rec_error;
  bool rec_removed = false;
#ifdef SG_HAVE_ARAVIS
  std::unique_ptr<sg::RigScene> scene;
  struct RigCam {
    sg::RigScene* scene;
    int index;
  } rig_cams[2];
#endif
};

bool IsRecordingElement(GstObject* o) {
  for (; o; o = GST_OBJECT_PARENT(o)) {
    if (GST_IS_PIPELINE(o)) return false;
    const gchar* name = GST_OBJECT_NAME(o);
    if (name && g_str_has_prefix(name, "rec")) return true;
  }
  return false;
}

std::string FactoryName(GstElement* e) {
  GstElementFactory* f = gst_element_get_factory(e);
  return f ? GST_OBJECT_NAME(f) : "";
}

GstPadProbeReturn CountProbe(GstPad*, GstPadProbeInfo* info, gpointer data) {
  auto* c = static_cast<sg::Counter*>(data);
  if (GST_PAD_PROBE_INFO_TYPE(info) & GST_PAD_PROBE_TYPE_BUFFER_LIST)
    c->n += gst_buffer_list_length(GST_PAD_PROBE_INFO_BUFFER_LIST(info));
  else
    c->n++;
  return GST_PAD_PROBE_OK;
}

struct PoseProbe {
  sg::Counter* all;
  sg::Counter* valid;
  sg::Counter* reason;  // why invalid: one counter per MarkerPoseFlags bit
};

// Names of the MarkerPoseFlags bits, for the status line.
GstPadProbeReturn PoseCountProbe(GstPad*, GstPadProbeInfo* info, gpointer data) {
  auto* p = static_cast<PoseProbe*>(data);
  GstBuffer* buf = GST_PAD_PROBE_INFO_BUFFER(info);
  GstMapInfo map;
  if (buf && gst_buffer_map(buf, &map, GST_MAP_READ)) {
    sg::MarkerPose pose;
    std::string err;
    p->all->n++;
    if (sg::Decode(map.data, map.size, &pose, &err)) {
      if (pose.valid) p->valid->n++;
      for (int b = 0; b < sg::kMarkerPoseFlagCount; ++b)
        if (!pose.valid && (pose.flags & (1u << b))) p->reason[b].n++;
    }
    gst_buffer_unmap(buf, &map);
  }
  return GST_PAD_PROBE_OK;
}

struct ViewProbe {
  Run* run;
  int view;
};

GstPadProbeReturn PreviewViewProbe(GstPad* pad, GstPadProbeInfo* info, gpointer data);
GstPadProbeReturn PreviewObsProbe(GstPad*, GstPadProbeInfo* info, gpointer data);
GstPadProbeReturn PreviewPoseProbe(GstPad*, GstPadProbeInfo* info, gpointer data);

void AddCount(GstPad* pad, sg::Counter* c) {
  gst_pad_add_probe(
      pad, static_cast<GstPadProbeType>(GST_PAD_PROBE_TYPE_BUFFER | GST_PAD_PROBE_TYPE_BUFFER_LIST),
      CountProbe, c, nullptr);
}

GstElement* FindByFactory(GstBin* bin, const char* factory) {
  GstElement* found = nullptr;
  GstIterator* it = gst_bin_iterate_recurse(bin);
  GValue v = G_VALUE_INIT;
  while (!found && gst_iterator_next(it, &v) == GST_ITERATOR_OK) {
    auto* e = GST_ELEMENT(g_value_get_object(&v));
    if (FactoryName(e) == factory) found = GST_ELEMENT(gst_object_ref(e));
    g_value_unset(&v);
  }
  gst_iterator_free(it);
  return found;
}

std::vector<GstElement*> AllElements(GstBin* bin) {
  std::vector<GstElement*> out;
  GstIterator* it = gst_bin_iterate_recurse(bin);
  GValue v = G_VALUE_INIT;
  while (gst_iterator_next(it, &v) == GST_ITERATOR_OK) {
    out.push_back(GST_ELEMENT(gst_object_ref(g_value_get_object(&v))));
    g_value_unset(&v);
  }
  gst_iterator_free(it);
  std::reverse(out.begin(), out.end());  // roughly the order of the description
  return out;
}

GstPadProbeReturn PreviewViewProbe(GstPad* pad, GstPadProbeInfo* info, gpointer data) {
  auto* vp = static_cast<ViewProbe*>(data);
  Run* r = vp->run;
  if (!r->want_preview) return GST_PAD_PROBE_OK;
  std::lock_guard<std::mutex> lock(r->preview_mutex);
  if (r->got_view[vp->view]) return GST_PAD_PROBE_OK;
  GstBuffer* buf = GST_PAD_PROBE_INFO_BUFFER(info);
  GstCaps* caps = gst_pad_get_current_caps(pad);
  GstVideoInfo vi;
  if (caps && gst_video_info_from_caps(&vi, caps) &&
      GST_VIDEO_INFO_FORMAT(&vi) == GST_VIDEO_FORMAT_GRAY8) {
    GstVideoFrame frame;
    if (gst_video_frame_map(&frame, &vi, buf, GST_MAP_READ)) {
      sg::PreviewFrame& f = r->preview.view[vp->view];
      f.width = GST_VIDEO_INFO_WIDTH(&vi);
      f.height = GST_VIDEO_INFO_HEIGHT(&vi);
      f.pts_ns = GST_BUFFER_PTS(buf);
      f.pixels.resize(size_t(f.width) * f.height);
      const int stride = GST_VIDEO_FRAME_PLANE_STRIDE(&frame, 0);
      const auto* src = static_cast<const uint8_t*>(GST_VIDEO_FRAME_PLANE_DATA(&frame, 0));
      for (int y = 0; y < f.height; ++y)
        std::memcpy(&f.pixels[size_t(y) * f.width], src + size_t(y) * stride, f.width);
      gst_video_frame_unmap(&frame);
      r->got_view[vp->view] = true;
    }
  }
  if (caps) gst_caps_unref(caps);
  return GST_PAD_PROBE_OK;
}

// Decodes the buffer into *out once `ready` and not yet `*got` (while a snapshot is wanted).
template <typename T, typename Ready>
void PreviewTake(Run* r, GstPadProbeInfo* info, Ready ready, bool* got, bool* have, T* out) {
  if (!r->want_preview) return;
  std::lock_guard<std::mutex> lock(r->preview_mutex);
  if (*got || !ready()) return;
  GstMapInfo map;
  GstBuffer* buf = GST_PAD_PROBE_INFO_BUFFER(info);
  if (gst_buffer_map(buf, &map, GST_MAP_READ)) {
    std::string err;
    *have = *got = sg::Decode(map.data, map.size, out, &err);
    gst_buffer_unmap(buf, &map);
  }
}

// The first pair made after both frames were taken (it contains them, or their successors).
GstPadProbeReturn PreviewObsProbe(GstPad*, GstPadProbeInfo* info, gpointer data) {
  auto* r = static_cast<Run*>(data);
  PreviewTake(
      r, info, [r] { return r->got_view[0] && r->got_view[1]; }, &r->got_obs, &r->preview.have_obs,
      &r->preview.obs);
  return GST_PAD_PROBE_OK;
}

// The pose of that pair.
GstPadProbeReturn PreviewPoseProbe(GstPad*, GstPadProbeInfo* info, gpointer data) {
  auto* r = static_cast<Run*>(data);
  PreviewTake(
      r, info, [r] { return r->got_obs; }, &r->got_pose, &r->preview.have_pose, &r->preview.pose);
  return GST_PAD_PROBE_OK;
}

// Main loop: writes the snapshot once its parts are in, then asks for the next.
void MaybePreview(Run* r, gint64 now) {
  if (r->opt.preview_path.empty() || !r->have_detector) return;
  if (!r->want_preview) {
    if (now - r->last_preview_us >= gint64(r->opt.preview_interval_s * 1e6)) {
      std::lock_guard<std::mutex> lock(r->preview_mutex);
      r->got_view[0] = r->got_view[1] = r->got_obs = r->got_pose = false;
      r->preview.have_obs = r->preview.have_pose = false;
      r->want_preview = true;
    }
    return;
  }
  std::lock_guard<std::mutex> lock(r->preview_mutex);
  const bool complete =
      r->got_view[0] && r->got_view[1] && r->got_obs && (r->got_pose || !r->board.have_poses);
  if (!complete) return;
  r->want_preview = false;
  r->last_preview_us = now;
  r->preview.status = r->last_status;
  std::string err;
  if (!sg::WritePreview(r->preview, r->opt.preview_width, r->opt.preview_path, &err))
    std::fprintf(stderr, "sg-run: preview: %s\n", err.c_str());
}

void InstallProbes(Run* r) {
  GstBin* bin = GST_BIN(r->pipeline);
  if (GstElement* as = FindByFactory(bin, "arucostereo")) {
    r->have_detector = true;
    static ViewProbe vp[2];
    int v = 0;
    for (const char* pad : {"sink_left", "sink_right"}) {
      if (GstPad* p = gst_element_get_static_pad(as, pad)) {
        r->board.cams.push_back(std::make_unique<sg::Counter>());
        r->board.cams.back()->label = pad + 5;
        AddCount(p, r->board.cams.back().get());
        if (!r->opt.latency_path.empty()) {
          static LatencyFrameProbe lp[2];
          lp[v] = {&r->latency, v};
          gst_pad_add_probe(p, GST_PAD_PROBE_TYPE_BUFFER, LatencyFrame, &lp[v], nullptr);
        }
        if (!r->opt.preview_path.empty()) {
          vp[v] = {r, v};
          gst_pad_add_probe(p, GST_PAD_PROBE_TYPE_BUFFER, PreviewViewProbe, &vp[v], nullptr);
        }
        gst_object_unref(p);
      }
      ++v;
    }
    if (GstPad* p = gst_element_get_static_pad(as, "src")) {
      AddCount(p, &r->board.pairs);
      r->board.have_pairs = true;
      if (!r->opt.preview_path.empty())
        gst_pad_add_probe(p, GST_PAD_PROBE_TYPE_BUFFER, PreviewObsProbe, r, nullptr);
      gst_object_unref(p);
    }
    if (g_object_class_find_property(G_OBJECT_GET_CLASS(as), "roi-margin"))
      g_object_get(as, "roi-margin", &r->preview.roi_margin_px, nullptr);
    gst_object_unref(as);
  }
  std::vector<GstElement*> all = AllElements(bin);
  if (r->board.cams.empty()) {  // no tracker: count what each source makes
    for (GstElement* e : all) {
      if (GST_IS_BIN(e) || e->numsinkpads > 0 || e->numsrcpads == 0 ||
          !(GST_OBJECT_FLAG_IS_SET(e, GST_ELEMENT_FLAG_SOURCE)))
        continue;
      if (GstPad* p = gst_element_get_static_pad(e, "src")) {
        r->board.cams.push_back(std::make_unique<sg::Counter>());
        r->board.cams.back()->label = GST_OBJECT_NAME(e);
        AddCount(p, r->board.cams.back().get());
        gst_object_unref(p);
      }
    }
  }
  if (GstElement* st = FindByFactory(bin, "stereotriangulate")) {
    if (GstPad* p = gst_element_get_static_pad(st, "src")) {
      static PoseProbe probe;
      probe = {&r->board.poses_in, &r->board.poses_valid, r->board.invalid_reason};
      gst_pad_add_probe(p, GST_PAD_PROBE_TYPE_BUFFER, PoseCountProbe, &probe, nullptr);
      if (!r->opt.preview_path.empty()) {
        gst_pad_add_probe(p, GST_PAD_PROBE_TYPE_BUFFER, PreviewPoseProbe, r, nullptr);
        gchar* path = nullptr;
        g_object_get(st, "calibration", &path, nullptr);
        if (path && *path) {
          try {
            r->calib = std::make_unique<sg::StereoCalibration>(sg::LoadStereoCalibration(path));
            r->preview.calib = r->calib.get();
          } catch (const std::exception& e) {
            std::fprintf(stderr, "sg-run: preview without pose axes: %s\n", e.what());
          }
        }
        g_free(path);
      }
      r->board.have_poses = true;
      gst_object_unref(p);
    }
    gst_object_unref(st);
  }
  if (GstElement* pf = FindByFactory(bin, "posefilter")) {
    if (GstPad* p = gst_element_get_static_pad(pf, "src")) {
      AddCount(p, &r->board.states);
      r->board.have_states = true;
      if (!r->opt.latency_path.empty()) {
        gst_pad_add_probe(p, GST_PAD_PROBE_TYPE_BUFFER, LatencyState, &r->latency, nullptr);
        gst_pad_add_probe(p,
                          static_cast<GstPadProbeType>(GST_PAD_PROBE_TYPE_QUERY_UPSTREAM |
                                                       GST_PAD_PROBE_TYPE_PULL),
                          LatencyAnswer, &r->latency, nullptr);
      }
      gst_object_unref(p);
    }
    gst_object_unref(pf);
  }
  for (GstElement* e : all) {
    if (FactoryName(e) == "queue" && IsRecordingElement(GST_OBJECT(e))) {
      GstPad* sink = gst_element_get_static_pad(e, "sink");
      GstPad* src = gst_element_get_static_pad(e, "src");
      AddCount(sink, &r->board.rec_in);
      AddCount(src, &r->board.rec_out);
      gst_object_unref(sink);
      gst_object_unref(src);
      r->rec_queues.push_back(GST_ELEMENT(gst_object_ref(e)));
    }
    gst_object_unref(e);
  }
}

double Elapsed(Run* r) { return (g_get_monotonic_time() - r->start_us) / 1e6; }

// The status line (StatusBoard) with the recording queues' current level.
std::string StatusLine(Run* r, double dt, std::map<std::string, std::string>* stats) {
  sg::RecordingStatus rec;
  rec.present = !r->rec_queues.empty();
  rec.failed = r->rec_failed;
  if (!rec.failed)
    for (GstElement* q : r->rec_queues) {
      guint level = 0;
      g_object_get(q, "current-level-buffers", &level, nullptr);
      rec.queued += level;
    }
  return r->board.Line(Elapsed(r), dt, rec, stats);
}

// Reads a field of any numeric type as a double.
void Quit(Run* r, int code) {
  if (r->finished) return;
  r->finished = true;
  r->exit_code = code;
  g_main_loop_quit(r->loop);
}

gboolean OnEosTimeout(gpointer data) {
  auto* r = static_cast<Run*>(data);
  std::fprintf(stderr,
               "sg-run: EOS did not arrive within %.0f s (a source that does not stop, or a "
               "blocked branch); stopping anyway: recordings may be incomplete\n",
               r->opt.eos_timeout_s);
  r->eos_timer = 0;
  Quit(r, 3);
  return G_SOURCE_REMOVE;
}

void SendEos(Run* r, const char* why) {
  if (r->eos_sent) return;
  r->eos_sent = true;
  std::fprintf(stderr, "sg-run: %s: sending EOS (Ctrl-C again to abort)\n", why);
  gst_element_send_event(r->pipeline, gst_event_new_eos());
  r->eos_timer = g_timeout_add(static_cast<guint>(r->opt.eos_timeout_s * 1000), OnEosTimeout, r);
}

gboolean OnSignal(gpointer data) {
  auto* r = static_cast<Run*>(data);
  if (r->eos_sent) {
    std::fprintf(stderr, "sg-run: aborted; recordings may be unreadable\n");
    Quit(r, 130);
  } else {
    SendEos(r, "interrupted");
  }
  return G_SOURCE_CONTINUE;
}

gboolean OnTick(gpointer data) {
  auto* r = static_cast<Run*>(data);
  const gint64 now = g_get_monotonic_time();
  const double dt = (now - r->last_status_us) / 1e6;
  r->last_status_us = now;
  const std::string line = StatusLine(r, dt, nullptr);
  r->last_status = line;
  // A stereopreview in the pipeline shows the status line too.
  if (GstElement* pv = FindByFactory(GST_BIN(r->pipeline), "stereopreview")) {
    g_object_set(pv, "status", line.c_str(), nullptr);
    gst_object_unref(pv);
  }
  if (!r->opt.quiet) {
    std::printf("%s\n", line.c_str());
    std::fflush(stdout);
  }
  // A camera that stops while the others go on: say so once (tracking halts and rsisink holds
  // the robot by itself; this names the cause).
  bool any_moving = false;
  for (auto& c : r->board.cams) any_moving |= c->n.load() != c->seen;
  for (auto& c : r->board.cams) {
    const uint64_t n = c->n.load();
    if (n != c->seen || !c->moved_us) {
      if (c->reported && n != c->seen)
        std::fprintf(stderr, "sg-run: camera %s delivers frames again\n", c->label.c_str());
      c->seen = n;
      c->moved_us = now;
      c->reported = false;
    } else if (!c->reported && any_moving && !r->eos_sent && now - c->moved_us > 1000000) {
      c->reported = true;
      std::fprintf(stderr,
                   "sg-run: camera %s: no frames for %.1f s while the other camera runs "
                   "(camera stopped, cable or network?); tracking halts, the robot holds\n",
                   c->label.c_str(), (now - c->moved_us) / 1e6);
    }
  }
  if (r->opt.duration_s > 0 && Elapsed(r) >= r->opt.duration_s) SendEos(r, "duration reached");
  return G_SOURCE_CONTINUE;
}

// Stops the recording branch: a DROP probe at the entry of each recording queue, so the failed
// branch returns nothing to the tees (this runs in the failing element's streaming thread, before
// the error flows back upstream).
void BlockRecording(Run* r) {
  if (r->rec_failed.exchange(true)) return;
  for (GstElement* q : r->rec_queues) {
    GstPad* sink = gst_element_get_static_pad(q, "sink");
    gst_pad_add_probe(
        sink, static_cast<GstPadProbeType>(GST_PAD_PROBE_TYPE_DATA_DOWNSTREAM),
        [](GstPad*, GstPadProbeInfo* info, gpointer) {
          // Keep flushes; drop buffers and serialized events (EOS included).
          if (GST_PAD_PROBE_INFO_TYPE(info) & GST_PAD_PROBE_TYPE_EVENT_FLUSH)
            return GST_PAD_PROBE_PASS;
          return GST_PAD_PROBE_DROP;
        },
        nullptr, nullptr);
    gst_object_unref(sink);
  }
}

// Main thread: take the failed recording branch out of the pipeline so that EOS no longer waits
// for its sink.
void RemoveRecording(Run* r) {
  if (r->rec_removed) return;
  r->rec_removed = true;
  std::vector<GstElement*> rec;
  GstIterator* it = gst_bin_iterate_elements(GST_BIN(r->pipeline));
  GValue v = G_VALUE_INIT;
  while (gst_iterator_next(it, &v) == GST_ITERATOR_OK) {
    auto* e = GST_ELEMENT(g_value_get_object(&v));
    if (IsRecordingElement(GST_OBJECT(e))) rec.push_back(GST_ELEMENT(gst_object_ref(e)));
    g_value_unset(&v);
  }
  gst_iterator_free(it);
  for (GstElement* q : r->rec_queues) {  // release the tee pads that fed the branch
    GstPad* sink = gst_element_get_static_pad(q, "sink");
    if (GstPad* peer = gst_pad_get_peer(sink)) {
      GstElement* up = gst_pad_get_parent_element(peer);
      gst_pad_unlink(peer, sink);
      if (up && GST_PAD_TEMPLATE_PRESENCE(GST_PAD_PAD_TEMPLATE(peer)) == GST_PAD_REQUEST)
        gst_element_release_request_pad(up, peer);
      if (up) gst_object_unref(up);
      gst_object_unref(peer);
    }
    gst_object_unref(sink);
  }
  for (GstElement* e : rec) {
    gst_element_set_locked_state(e, TRUE);
    gst_element_set_state(e, GST_STATE_NULL);
    gst_bin_remove(GST_BIN(r->pipeline), e);
    gst_object_unref(e);
  }
}

GstBusSyncReply SyncHandler(GstBus*, GstMessage* m, gpointer data) {
  auto* r = static_cast<Run*>(data);
  if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_ERROR && IsRecordingElement(GST_MESSAGE_SRC(m)))
    BlockRecording(r);
  return GST_BUS_PASS;
}

bool IsCamera(GstObject* o) {
  return GST_IS_ELEMENT(o) && FactoryName(GST_ELEMENT(o)) == "aravissrc";
}

std::string Hint(GstMessage* m, const GError* e) {
  GstObject* src = GST_MESSAGE_SRC(m);
  const std::string fac = GST_IS_ELEMENT(src) ? FactoryName(GST_ELEMENT(src)) : "";
  if (fac == "aravissrc")
    return "check camera-name (for the virtual cell: is fake-rig running, and does this run in "
           "its client namespace, `ip netns exec sgcell-client ...`?)";
  if (e && e->domain == GST_RESOURCE_ERROR && e->code == GST_RESOURCE_ERROR_NO_SPACE_LEFT)
    return "the disk is full";
  return "";
}

void PrintError(GstMessage* m, const char* prefix) {
  GError* err = nullptr;
  gchar* dbg = nullptr;
  gst_message_parse_error(m, &err, &dbg);
  gchar* path = gst_object_get_path_string(GST_MESSAGE_SRC(m));
  std::fprintf(stderr, "sg-run: %s %s: %s\n", prefix, path, err ? err->message : "?");
  if (dbg && *dbg) std::fprintf(stderr, "sg-run:   details: %s\n", dbg);
  const std::string hint = Hint(m, err);
  if (!hint.empty()) std::fprintf(stderr, "sg-run:   hint: %s\n", hint.c_str());
  g_free(path);
  g_free(dbg);
  if (err) g_error_free(err);
}

gboolean OnBus(GstBus*, GstMessage* m, gpointer data) {
  auto* r = static_cast<Run*>(data);
  switch (GST_MESSAGE_TYPE(m)) {
    case GST_MESSAGE_ERROR:
      if (IsRecordingElement(GST_MESSAGE_SRC(m))) {
        PrintError(m, "recording stopped, tracking goes on: error from");
        if (r->rec_error.empty()) r->rec_error = "recording failed";
        RemoveRecording(r);
        break;
      }
      if (r->playing && IsCamera(GST_MESSAGE_SRC(m))) {
        // A camera lost during the run: its branch ends (basesrc sends EOS downstream), the
        // tracker sees one view, rsisink halts the robot smoothly and holds it while answering
        // every telegram. Stopping the pipeline instead would stop RSI (RSITimeout).
        GError* err = nullptr;
        gst_message_parse_error(m, &err, nullptr);
        std::fprintf(stderr,
                     "sg-run: camera %s failed during the run: %s\n"
                     "sg-run:   tracking halts and the robot holds (rsisink keeps answering); "
                     "check the camera, its cable and network, then restart (Ctrl-C ends)\n",
                     GST_OBJECT_NAME(GST_MESSAGE_SRC(m)), err ? err->message : "?");
        if (err) g_error_free(err);
        r->failed_cameras.push_back(GST_OBJECT_NAME(GST_MESSAGE_SRC(m)));
        break;
      }
      PrintError(m, "error from");
      Quit(r, 1);
      break;
    case GST_MESSAGE_WARNING: {
      GError* err = nullptr;
      gchar* dbg = nullptr;
      gst_message_parse_warning(m, &err, &dbg);
      gchar* path = gst_object_get_path_string(GST_MESSAGE_SRC(m));
      std::fprintf(stderr, "sg-run: warning from %s: %s\n", path, err ? err->message : "?");
      if (r->opt.verbose && dbg) std::fprintf(stderr, "sg-run:   details: %s\n", dbg);
      g_free(path);
      g_free(dbg);
      if (err) g_error_free(err);
      break;
    }
    case GST_MESSAGE_EOS:
      Quit(r, !r->failed_cameras.empty() ? 5 : r->rec_failed ? 4 : 0);
      break;
    case GST_MESSAGE_ELEMENT: {
      const GstStructure* s = gst_message_get_structure(m);
      if (!s) break;
      if (r->opt.verbose) {
        gchar* str = gst_structure_to_string(s);
        std::fprintf(stderr, "sg-run: message from %s: %s\n", GST_OBJECT_NAME(GST_MESSAGE_SRC(m)),
                     str);
        g_free(str);
      }
      r->board.TakeMessage(GST_OBJECT_NAME(GST_MESSAGE_SRC(m)), s);
      break;
    }
    case GST_MESSAGE_STATE_CHANGED:
      if (GST_MESSAGE_SRC(m) == GST_OBJECT(r->pipeline)) {
        GstState news;
        gst_message_parse_state_changed(m, nullptr, &news, nullptr);
        if (news == GST_STATE_PLAYING) r->playing = true;
        if (news == GST_STATE_PLAYING &&
            r->opt.realtime_clock)  // the base time is chosen on the way to PLAYING
          std::printf("sg-run: realtime clock, base-time %llu ns\n",
                      static_cast<unsigned long long>(gst_element_get_base_time(r->pipeline)));
      }
      break;
    default:
      break;
  }
  return G_SOURCE_CONTINUE;
}

#ifdef SG_HAVE_ARAVIS
// Aravis 0.8.26 sends a frame drawn by a custom fill pattern of an in-process Fake camera with
// size 0 (only its built-in pattern sets the received size, a private field), so the rig draws
// into each frame as it leaves aravissrc instead: the same scene, on the same 50 fps grid of the
// wall clock (the frame arrives within a period of its exposure).
GstPadProbeReturn RigDrawProbe(GstPad*, GstPadProbeInfo* info, gpointer data) {
  auto* c = static_cast<Run::RigCam*>(data);
  GstBuffer* buf = GST_PAD_PROBE_INFO_BUFFER(info);
  if (!buf) return GST_PAD_PROBE_OK;
  buf = gst_buffer_make_writable(buf);
  GST_PAD_PROBE_INFO_DATA(info) = buf;
  GstMapInfo map;
  const int w = c->scene->width(), h = c->scene->height();
  bool shown = true;
  if (gst_buffer_map(buf, &map, GST_MAP_WRITE)) {
    if (map.size == size_t(w) * h)
      shown = c->scene->Draw(c->index, uint64_t(g_get_real_time()) * 1000, map.data, w, h, w);
    gst_buffer_unmap(buf, &map);
  }
  // A render that was late: the frame is skipped, as a triggered camera skips a trigger.
  return shown ? GST_PAD_PROBE_OK : GST_PAD_PROBE_DROP;
}

// The fake cameras exist once aravissrc has started: attach the rig's drawing to each.
bool AttachFakeRig(Run* r) {
  sg::RigSceneOptions so;
  so.truth_path = r->opt.rig_truth;
  so.trajectory = r->opt.rig_trajectory;
  so.hidden = r->opt.rig_hidden;
  try {
    r->scene = std::make_unique<sg::RigScene>(so);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sg-run: --fake-rig: %s\n", e.what());
    return false;
  }
  int attached = 0;
  for (GstElement* e : AllElements(GST_BIN(r->pipeline))) {
    if (FactoryName(e) == "aravissrc") {
      ArvCamera* cam = nullptr;
      g_object_get(e, "camera", &cam, nullptr);
      ArvDevice* dev = cam ? arv_camera_get_device(cam) : nullptr;
      if (dev && ARV_IS_FAKE_DEVICE(dev)) {
        const int idx = g_strstr_len(GST_OBJECT_NAME(e), -1, "right") ? 1 : 0;
        r->rig_cams[idx] = {r->scene.get(), idx};
        GstPad* src = gst_element_get_static_pad(e, "src");
        gst_pad_add_probe(src, GST_PAD_PROBE_TYPE_BUFFER, RigDrawProbe, &r->rig_cams[idx], nullptr);
        gst_object_unref(src);
        ++attached;
      }
      if (cam) g_object_unref(cam);
    }
    gst_object_unref(e);
  }
  if (!attached) {
    std::fprintf(stderr,
                 "sg-run: --fake-rig: no aravissrc with a Fake camera (camera-name="
                 "Fake_1) in the pipeline\n");
    return false;
  }
  std::fprintf(stderr,
               "sg-run: --fake-rig: in-process Aravis Fake interface (no network namespaces); "
               "drawing into %d camera(s)\n",
               attached);
  return true;
}
#endif

void WriteLatency(Run* r) {
  if (r->opt.latency_path.empty()) return;
  FILE* f = std::fopen(r->opt.latency_path.c_str(), "w");
  if (!f) {
    std::fprintf(stderr, "sg-run: cannot write --latency file '%s'\n", r->opt.latency_path.c_str());
    return;
  }
  std::lock_guard<std::mutex> lock(r->latency.m);
  for (const std::string& row : r->latency.rows) std::fprintf(f, "%s\n", row.c_str());
  std::fclose(f);
}

void WriteStats(Run* r) {
  if (r->opt.stats_path.empty()) return;
  std::map<std::string, std::string> stats;
  StatusLine(r, -1, &stats);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3f", Elapsed(r));
  stats["seconds"] = buf;
  stats["exit_code"] = std::to_string(r->exit_code);
  // PTS + base time = the pipeline clock (CLOCK_MONOTONIC, or CLOCK_REALTIME with
  // --realtime-clock) at that instant.
  stats["base_time_ns"] = std::to_string(gst_element_get_base_time(r->pipeline));
  stats["clock"] = r->opt.realtime_clock ? "realtime" : "monotonic";
  {
    // Every field of each element's latest message ("rsisink-stats.late-host=0"): all counters.
    r->board.ForEachMessage([&stats](const GstStructure* m) {
      for (int i = 0; i < gst_structure_n_fields(m); ++i) {
        const gchar* field = gst_structure_nth_field_name(m, i);
        gchar* value = gst_value_serialize(gst_structure_get_value(m, field));
        if (value) stats[std::string(gst_structure_get_name(m)) + "." + field] = value;
        g_free(value);
      }
    });
  }
  if (FILE* f = std::fopen(r->opt.stats_path.c_str(), "w")) {
    for (auto& kv : stats) std::fprintf(f, "%s=%s\n", kv.first.c_str(), kv.second.c_str());
    std::fclose(f);
  } else {
    std::fprintf(stderr, "sg-run: cannot write --stats file '%s'\n", r->opt.stats_path.c_str());
  }
}

}  // namespace

int main(int argc, char** argv) {
  Run r;
  {
    std::string error;
    const int rc = sg::ParseRunOptions(argc, argv, &r.opt, &error);
    if (rc == 1) {
      std::fputs(sg::RunUsage(), stdout);
      return 0;
    }
    if (rc) {
      std::fprintf(stderr, "sg-run: %s\n", error.c_str());
      return rc;
    }
  }

  std::string desc;
  try {
    sg::PipelineTemplate t = sg::LoadPipelineTemplate(r.opt.file);
    if (r.opt.list_vars) {
      for (auto& v : t.variables)
        std::printf("%s%s%s\n", v.name.c_str(), v.has_default ? "=" : " (required)",
                    v.has_default ? v.default_value.c_str() : "");
      return 0;
    }
    desc = sg::Substitute(t, r.opt.vars);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sg-run: %s\n", e.what());
    return 2;
  }
  if (r.opt.print) {
    std::fputs(desc.c_str(), stdout);
    return 0;
  }

  gst_init(nullptr, nullptr);
#ifdef SG_HAVE_ARAVIS
  if (r.opt.fake_rig) arv_enable_interface("Fake");
#endif
  GError* err = nullptr;
  GstElement* top = gst_parse_launch_full(desc.c_str(), nullptr, GST_PARSE_FLAG_FATAL_ERRORS, &err);
  if (!top) {
    std::fprintf(stderr, "sg-run: %s: invalid pipeline: %s\n", r.opt.file.c_str(),
                 err ? err->message : "?");
    if (err) g_error_free(err);
    return 2;
  }
  if (!GST_IS_PIPELINE(top)) {  // a single element
    r.pipeline = gst_pipeline_new(nullptr);
    gst_bin_add(GST_BIN(r.pipeline), top);
  } else {
    r.pipeline = top;
  }
  if (r.opt.realtime_clock) {
    GstClock* clock = GST_CLOCK(
        g_object_new(GST_TYPE_SYSTEM_CLOCK, "clock-type", GST_CLOCK_TYPE_REALTIME, nullptr));
    gst_pipeline_use_clock(GST_PIPELINE(r.pipeline), clock);
    gst_object_unref(clock);
  }
  InstallProbes(&r);

  r.loop = g_main_loop_new(nullptr, FALSE);
  GstBus* bus = gst_element_get_bus(r.pipeline);
  gst_bus_set_sync_handler(bus, SyncHandler, &r, nullptr);
  gst_bus_add_watch(bus, OnBus, &r);
  g_unix_signal_add(SIGINT, OnSignal, &r);
  g_unix_signal_add(SIGTERM, OnSignal, &r);

  r.start_us = r.last_status_us = g_get_monotonic_time();
  if (gst_element_set_state(r.pipeline, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE) {
    // The element posted why on the bus.
    bool printed = false;
    while (GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR)) {
      PrintError(m, "error from");
      printed = true;
      gst_message_unref(m);
    }
    if (!printed) std::fprintf(stderr, "sg-run: the pipeline failed to start\n");
    gst_element_set_state(r.pipeline, GST_STATE_NULL);
    return 1;
  }
#ifdef SG_HAVE_ARAVIS
  if (r.opt.fake_rig && !AttachFakeRig(&r)) {
    gst_element_set_state(r.pipeline, GST_STATE_NULL);
    return 2;
  }
#endif
  g_timeout_add(1000, OnTick, &r);
  if (!r.opt.preview_path.empty())
    g_timeout_add(
        50,
        [](gpointer d) -> gboolean {
          MaybePreview(static_cast<Run*>(d), g_get_monotonic_time());
          return G_SOURCE_CONTINUE;
        },
        &r);
  g_main_loop_run(r.loop);

  const std::string last = StatusLine(&r, -1, nullptr);
  std::printf("sg-run: end (averages) %s\n", last.c_str());
  WriteStats(&r);
  WriteLatency(&r);
  gst_element_set_state(r.pipeline, GST_STATE_NULL);
  if (r.exit_code == 4) std::fprintf(stderr, "sg-run: finished, but the recording failed\n");
  for (GstElement* q : r.rec_queues) gst_object_unref(q);
  gst_object_unref(bus);
  gst_object_unref(r.pipeline);
  g_main_loop_unref(r.loop);
  return r.exit_code;
}
