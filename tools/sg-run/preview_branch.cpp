#include "preview_branch.h"

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "gst_walk.h"

namespace sg {
namespace {

std::string Name(const char* part) { return std::string(kPreviewPrefix) + "-" + part; }

// Puts a tee after SRC (keeping its link) and returns the tee's pad for the preview (a new
// reference), or null.
GstPad* TeeAfter(GstBin* bin, GstPad* src, const char* part) {
  // Not named kPreviewPrefix*: the tee stays when the failed branch is removed.
  const std::string name = std::string("sgrun-tee-") + part;
  GstElement* tee = gst_element_factory_make("tee", name.c_str());
  if (!tee || !gst_bin_add(bin, tee)) return nullptr;
  GstPad* tee_sink = gst_element_get_static_pad(tee, "sink");
  GstPad* peer = gst_pad_get_peer(src);
  bool ok = true;
  if (peer) {
    gst_pad_unlink(src, peer);
    GstPad* keep = gst_element_request_pad_simple(tee, "src_%u");
    ok = gst_pad_link(keep, peer) == GST_PAD_LINK_OK;
    gst_object_unref(keep);
    gst_object_unref(peer);
  }
  ok = ok && gst_pad_link(src, tee_sink) == GST_PAD_LINK_OK;
  gst_object_unref(tee_sink);
  return ok ? gst_element_request_pad_simple(tee, "src_%u") : nullptr;
}

// SRC's tee pad -> a leaky queue of MAX buffers -> PREVIEW's pad PAD.
bool Feed(GstBin* bin, GstPad* src, GstElement* preview, const char* pad, const char* part,
          guint max) {
  GstPad* branch = TeeAfter(bin, src, part);
  if (!branch) return false;
  GstElement* q = gst_element_factory_make("queue", Name(part).append("-queue").c_str());
  g_object_set(q, "max-size-buffers", max, "max-size-bytes", 0u, "max-size-time", guint64(0),
               "leaky", 2 /* downstream: drop the oldest */, nullptr);
  gst_bin_add(bin, q);
  GstPad* q_sink = gst_element_get_static_pad(q, "sink");
  bool ok = gst_pad_link(branch, q_sink) == GST_PAD_LINK_OK;
  ok = ok && gst_element_link_pads(q, "src", preview, pad);
  gst_object_unref(q_sink);
  gst_object_unref(branch);
  return ok;
}

// The pad that feeds arucostereo's camera input NAME (the tee goes between the two).
GstPad* Upstream(GstElement* e, const char* name) {
  GstPad* sink = gst_element_get_static_pad(e, name);
  GstPad* peer = sink ? gst_pad_get_peer(sink) : nullptr;
  if (sink) gst_object_unref(sink);
  return peer;
}

}  // namespace

bool PreviewBranch::Add(GstBin* pipeline, const PreviewOptions& o, std::string* error) {
  path_ = o.path;
  GstElement* as = FindByFactory(pipeline, "arucostereo");
  if (!as) {
    *error = "--preview needs an arucostereo in the pipeline (it shows what the tracker sees)";
    return false;
  }
  GstBin* bin = GST_BIN(GST_ELEMENT_PARENT(as));
  GstElement* st = FindByFactory(pipeline, "stereotriangulate");
  GstElement* pv = gst_element_factory_make("stereopreview", Name("render").c_str());
  GstElement* conv = gst_element_factory_make("videoconvert", Name("convert").c_str());
  GstElement* enc = gst_element_factory_make("pngenc", Name("encode").c_str());
  GstElement* sink = gst_element_factory_make("appsink", Name("sink").c_str());
  bool ok = pv && conv && enc && sink;
  if (!ok) {
    *error = "--preview needs the stereopreview, videoconvert, pngenc and appsink elements";
    for (GstElement* e : {pv, conv, enc, sink})
      if (e) gst_object_unref(e);
  } else {
    double margin = 64;
    guint64 tolerance = 0;
    g_object_get(as, "roi-margin", &margin, "tolerance", &tolerance, nullptr);
    g_object_set(pv, "width", o.width, "interval", guint64(o.interval_s * GST_SECOND), "roi-margin",
                 margin, "tolerance", tolerance, nullptr);
    if (st) {
      gchar* calib = nullptr;
      g_object_get(st, "calibration", &calib, nullptr);
      g_object_set(pv, "calibration", calib, nullptr);
      g_free(calib);
    }
    g_object_set(enc, "snapshot", FALSE, nullptr);
    // Not synchronised and not part of the pipeline's latency: the snapshot never holds
    // anything up.
    g_object_set(sink, "sync", FALSE, "async", FALSE, "max-buffers", 1u, "drop", TRUE, nullptr);
    GstAppSinkCallbacks cb = {};
    cb.new_sample = OnSample;
    gst_app_sink_set_callbacks(GST_APP_SINK(sink), &cb, this, nullptr);
    gst_bin_add_many(bin, pv, conv, enc, sink, nullptr);
    ok = gst_element_link_many(pv, conv, enc, sink, nullptr);
    GstPad* left = Upstream(as, "sink_left");
    GstPad* right = Upstream(as, "sink_right");
    GstPad* pairs = gst_element_get_static_pad(as, "src");
    GstPad* poses = st ? gst_element_get_static_pad(st, "src") : nullptr;
    ok = ok && left && right && Feed(bin, left, pv, "sink_left", "left", 2) &&
         Feed(bin, right, pv, "sink_right", "right", 2) &&
         Feed(bin, pairs, pv, "sink_obs", "obs", 4) &&
         (!poses || Feed(bin, poses, pv, "sink_pose", "pose", 4));
    for (GstPad* p : {left, right, pairs, poses})
      if (p) gst_object_unref(p);
    if (!ok) *error = "--preview: cannot link the preview branch to the tracker";
  }
  if (st) gst_object_unref(st);
  gst_object_unref(as);
  return ok;
}

// The branch's streaming thread: the PNG goes to a temporary file renamed over the snapshot, so
// that a viewer never reads half a file.
GstFlowReturn PreviewBranch::OnSample(GstAppSink* sink, gpointer data) {
  auto* self = static_cast<PreviewBranch*>(data);
  GstSample* sample = gst_app_sink_pull_sample(sink);
  if (!sample) return GST_FLOW_OK;
  GstMapInfo map;
  GstBuffer* buf = gst_sample_get_buffer(sample);
  const std::string tmp = self->path_ + ".part";
  std::string error;
  if (buf && gst_buffer_map(buf, &map, GST_MAP_READ)) {
    FILE* f = std::fopen(tmp.c_str(), "wb");
    bool wrote = f && std::fwrite(map.data, 1, map.size, f) == map.size;
    int err = errno;  // of fopen or fwrite; fclose's own when only the final flush fails
    if (f && std::fclose(f) != 0 && wrote) {
      wrote = false;
      err = errno;
    }
    if (!wrote)
      error = "cannot write " + tmp + ": " + std::strerror(err);
    else if (std::rename(tmp.c_str(), self->path_.c_str()) != 0)
      error = "cannot replace " + self->path_ + ": " + std::strerror(errno);
    gst_buffer_unmap(buf, &map);
  }
  gst_sample_unref(sample);
  if (!error.empty()) {
    std::remove(tmp.c_str());
    if (!self->failing_) std::fprintf(stderr, "sg-run: preview: %s\n", error.c_str());
  } else {
    if (self->failing_) std::fprintf(stderr, "sg-run: preview: written again\n");
    ++self->written_;
  }
  self->failing_ = !error.empty();
  return GST_FLOW_OK;
}

}  // namespace sg
