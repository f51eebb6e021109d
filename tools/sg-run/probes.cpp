#include "probes.h"

#include <algorithm>
#include <cstdio>
#include <ctime>

#include "core/latency_log.h"
#include "core/wire.h"
#include "gst_walk.h"
#include "render/frame_stamp.h"
#include "sgposequery.h"

namespace sg {
namespace {

GstPadProbeReturn CountProbe(GstPad*, GstPadProbeInfo* info, gpointer data) {
  auto* c = static_cast<Counter*>(data);
  if (GST_PAD_PROBE_INFO_TYPE(info) & GST_PAD_PROBE_TYPE_BUFFER_LIST)
    c->n += gst_buffer_list_length(GST_PAD_PROBE_INFO_BUFFER_LIST(info));
  else
    c->n++;
  return GST_PAD_PROBE_OK;
}

// Every pose, the valid ones, and each invalid one's reasons (one counter per MarkerPoseFlags
// bit).
GstPadProbeReturn PoseCountProbe(GstPad*, GstPadProbeInfo* info, gpointer data) {
  auto* board = static_cast<StatusBoard*>(data);
  GstBuffer* buf = GST_PAD_PROBE_INFO_BUFFER(info);
  GstMapInfo map;
  if (buf && gst_buffer_map(buf, &map, GST_MAP_READ)) {
    MarkerPose pose;
    std::string err;
    board->poses_in.n++;
    if (Decode(map.data, map.size, &pose, &err)) {
      if (pose.valid) board->poses_valid.n++;
      for (int b = 0; b < kMarkerPoseFlagCount; ++b)
        if (!pose.valid && (pose.flags & (1u << b))) board->invalid_reason[b].n++;
    }
    gst_buffer_unmap(buf, &map);
  }
  return GST_PAD_PROBE_OK;
}

Counter* NewCamera(StatusBoard* board, const char* label) {
  board->cams.push_back(std::make_unique<Counter>());
  board->cams.back()->label = label;
  return board->cams.back().get();
}

int64_t RealtimeNs() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return int64_t(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

}  // namespace

void CountBuffers(GstPad* pad, Counter* c) {
  gst_pad_add_probe(
      pad, static_cast<GstPadProbeType>(GST_PAD_PROBE_TYPE_BUFFER | GST_PAD_PROBE_TYPE_BUFFER_LIST),
      CountProbe, c, nullptr);
}

void InstallCounters(GstBin* bin, StatusBoard* board) {
  if (GstElement* as = FindByFactory(bin, "arucostereo")) {
    for (const char* pad : {"sink_left", "sink_right"}) {
      if (GstPad* p = gst_element_get_static_pad(as, pad)) {
        CountBuffers(p, NewCamera(board, pad + 5));
        gst_object_unref(p);
      }
    }
    if (GstPad* p = gst_element_get_static_pad(as, "src")) {
      CountBuffers(p, &board->pairs);
      board->have_pairs = true;
      gst_object_unref(p);
    }
    gst_object_unref(as);
  }
  if (GstElement* link = FindByFactory(bin, "poselinksrc")) {  // a gateway: the link is its input
    if (GstPad* p = gst_element_get_static_pad(link, "src")) {
      CountBuffers(p, &board->link);
      board->have_link = true;
      gst_object_unref(p);
    }
    gst_object_unref(link);
  }
  if (board->cams.empty() && !board->have_link) {  // no tracker: count what each source makes
    for (GstElement* e : AllElements(bin)) {
      if (!GST_IS_BIN(e) && e->numsinkpads == 0 && e->numsrcpads > 0 &&
          GST_OBJECT_FLAG_IS_SET(e, GST_ELEMENT_FLAG_SOURCE)) {
        if (GstPad* p = gst_element_get_static_pad(e, "src")) {
          CountBuffers(p, NewCamera(board, GST_OBJECT_NAME(e)));
          gst_object_unref(p);
        }
      }
      gst_object_unref(e);
    }
  }
  if (GstElement* st = FindByFactory(bin, "stereotriangulate")) {
    if (GstPad* p = gst_element_get_static_pad(st, "src")) {
      gst_pad_add_probe(p, GST_PAD_PROBE_TYPE_BUFFER, PoseCountProbe, board, nullptr);
      board->have_poses = true;
      gst_object_unref(p);
    }
    gst_object_unref(st);
  }
  if (GstElement* pf = FindByFactory(bin, "posefilter")) {
    if (GstPad* p = gst_element_get_static_pad(pf, "src")) {
      CountBuffers(p, &board->states);
      board->have_states = true;
      gst_object_unref(p);
    }
    gst_object_unref(pf);
  }
}

void LatencyRecorder::Add(std::string row) {
  std::lock_guard<std::mutex> lock(m_);
  rows_.push_back(std::move(row));
}

size_t LatencyRecorder::rows() {
  std::lock_guard<std::mutex> lock(m_);
  return rows_.size();
}

// Frames carrying the fake rig's stamp (row 0 starts the buffer: no stride needed).
GstPadProbeReturn LatencyRecorder::OnFrame(GstPad*, GstPadProbeInfo* info, gpointer data) {
  const int64_t now = RealtimeNs();
  auto* p = static_cast<FrameProbe*>(data);
  GstBuffer* buf = GST_PAD_PROBE_INFO_BUFFER(info);
  uint8_t row[kFrameStampPixels];
  FrameStamp st;
  if (buf && GST_BUFFER_PTS_IS_VALID(buf) &&
      gst_buffer_extract(buf, 0, row, sizeof row) == sizeof row &&
      ReadFrameStamp(row, sizeof row, &st))
    p->log->Add(LatencyFrameRow(p->cam, GST_BUFFER_PTS(buf), st.exposure_ns, now));
  return GST_PAD_PROBE_OK;
}

GstPadProbeReturn LatencyRecorder::OnState(GstPad*, GstPadProbeInfo* info, gpointer data) {
  auto* log = static_cast<LatencyRecorder*>(data);
  GstBuffer* buf = GST_PAD_PROBE_INFO_BUFFER(info);
  if (!buf || !GST_BUFFER_PTS_IS_VALID(buf)) return GST_PAD_PROBE_OK;
  const int64_t pts = GST_BUFFER_PTS(buf);
  log->Add(LatencyStateRow(pts, RealtimeNs()));
  log->newest_state_pts_ = pts;
  return GST_PAD_PROBE_OK;
}

// After posefilter answered a pose-at query (rsisink sends its answer right after).
GstPadProbeReturn LatencyRecorder::OnAnswer(GstPad*, GstPadProbeInfo* info, gpointer data) {
  auto* log = static_cast<LatencyRecorder*>(data);
  GstQuery* q = GST_PAD_PROBE_INFO_QUERY(info);
  GstClockTime rt;
  if (!q || !sg_pose_at_query_parse_request(q, &rt)) return GST_PAD_PROBE_OK;
  const int64_t pts = log->newest_state_pts_;
  if (pts >= 0 && pts != log->answered_pts_) {
    log->answered_pts_ = pts;
    log->Add(LatencyAnswerRow(pts, RealtimeNs()));
  }
  return GST_PAD_PROBE_OK;
}

void LatencyRecorder::Install(GstBin* bin) {
  if (GstElement* as = FindByFactory(bin, "arucostereo")) {
    int v = 0;
    for (const char* pad : {"sink_left", "sink_right"}) {
      if (GstPad* p = gst_element_get_static_pad(as, pad)) {
        frame_probe_[v] = {this, v};
        gst_pad_add_probe(p, GST_PAD_PROBE_TYPE_BUFFER, OnFrame, &frame_probe_[v], nullptr);
        gst_object_unref(p);
      }
      ++v;
    }
    gst_object_unref(as);
  }
  if (GstElement* pf = FindByFactory(bin, "posefilter")) {
    if (GstPad* p = gst_element_get_static_pad(pf, "src")) {
      gst_pad_add_probe(p, GST_PAD_PROBE_TYPE_BUFFER, OnState, this, nullptr);
      gst_pad_add_probe(
          p,
          static_cast<GstPadProbeType>(GST_PAD_PROBE_TYPE_QUERY_UPSTREAM | GST_PAD_PROBE_TYPE_PULL),
          OnAnswer, this, nullptr);
      gst_object_unref(p);
    }
    gst_object_unref(pf);
  }
}

bool LatencyRecorder::Write(const std::string& path, std::string* error) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) {
    *error = "cannot write --latency file '" + path + "'";
    return false;
  }
  std::lock_guard<std::mutex> lock(m_);
  for (const std::string& row : rows_) std::fprintf(f, "%s\n", row.c_str());
  if (std::fclose(f) != 0) {
    *error = "cannot write --latency file '" + path + "' (disk full?)";
    return false;
  }
  return true;
}

void EosWatch::Install(GstBin* pipeline) {
  for (GstElement* e : AllElements(pipeline)) {
    if (!GST_IS_BIN(e) && GST_OBJECT_FLAG_IS_SET(e, GST_ELEMENT_FLAG_SINK)) {
      for (GList* l = GST_ELEMENT_PADS(e); l; l = l->next) {
        GstPad* pad = GST_PAD(l->data);
        if (GST_PAD_DIRECTION(pad) != GST_PAD_SINK) continue;
        gchar* path = gst_object_get_path_string(GST_OBJECT(e));
        entries_.push_back(std::make_unique<Entry>(
            Entry{this, std::string(path) + " (" + GST_PAD_NAME(pad) + ")"}));
        g_free(path);
        gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM, OnEvent, entries_.back().get(),
                          nullptr);
      }
    }
    gst_object_unref(e);
  }
}

GstPadProbeReturn EosWatch::OnEvent(GstPad*, GstPadProbeInfo* info, gpointer data) {
  auto* entry = static_cast<Entry*>(data);
  if (GST_EVENT_TYPE(GST_PAD_PROBE_INFO_EVENT(info)) == GST_EVENT_EOS) {
    std::lock_guard<std::mutex> lock(entry->watch->m_);
    entry->watch->done_.push_back(entry->name);
  }
  return GST_PAD_PROBE_OK;
}

std::string EosWatch::Waiting() {
  std::lock_guard<std::mutex> lock(m_);
  std::string out;
  for (const auto& e : entries_) {
    if (std::find(done_.begin(), done_.end(), e->name) != done_.end()) continue;
    out += (out.empty() ? "" : ", ") + e->name;
  }
  return out;
}

}  // namespace sg
