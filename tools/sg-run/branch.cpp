#include "branch.h"

#include "gst_walk.h"
#include "probes.h"

namespace sg {

DetachableBranch::~DetachableBranch() {
  for (GstElement* q : queues_) gst_object_unref(q);
}

bool DetachableBranch::Contains(GstObject* o) const {
  for (; o; o = GST_OBJECT_PARENT(o)) {
    if (GST_IS_PIPELINE(o)) return false;
    const gchar* name = GST_OBJECT_NAME(o);
    if (name && g_str_has_prefix(name, prefix_.c_str())) return true;
  }
  return false;
}

void DetachableBranch::Attach(GstBin* pipeline, Counter* in, Counter* out) {
  for (GstElement* e : AllElements(pipeline)) {
    if (FactoryName(e) == "queue" && Contains(GST_OBJECT(e))) {
      GstPad* sink = gst_element_get_static_pad(e, "sink");
      GstPad* src = gst_element_get_static_pad(e, "src");
      if (in) CountBuffers(sink, in);
      if (out) CountBuffers(src, out);
      gst_object_unref(sink);
      gst_object_unref(src);
      queues_.push_back(GST_ELEMENT(gst_object_ref(e)));
    }
    gst_object_unref(e);
  }
}

bool DetachableBranch::OnSyncMessage(GstMessage* m) {
  if (GST_MESSAGE_TYPE(m) != GST_MESSAGE_ERROR || !Contains(GST_MESSAGE_SRC(m))) return false;
  Block();
  return true;
}

// A DROP probe at the entry of each recording queue, so the failed branch returns nothing to the
// tees.
void DetachableBranch::Block() {
  if (failed_.exchange(true)) return;
  for (GstElement* q : queues_) {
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

void DetachableBranch::Remove(GstBin* pipeline) {
  if (removed_) return;
  removed_ = true;
  std::vector<GstElement*> rec;
  GstIterator* it = gst_bin_iterate_elements(pipeline);
  GValue v = G_VALUE_INIT;
  while (gst_iterator_next(it, &v) == GST_ITERATOR_OK) {
    auto* e = GST_ELEMENT(g_value_get_object(&v));
    if (Contains(GST_OBJECT(e))) rec.push_back(GST_ELEMENT(gst_object_ref(e)));
    g_value_unset(&v);
  }
  gst_iterator_free(it);
  for (GstElement* q : queues_) {  // release the tee pads that fed the branch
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
    gst_bin_remove(pipeline, e);
    gst_object_unref(e);
  }
}

RecordingStatus DetachableBranch::Status() const {
  RecordingStatus rec;
  rec.present = !queues_.empty();
  rec.failed = failed_;
  if (!rec.failed)
    for (GstElement* q : queues_) {
      guint level = 0;
      g_object_get(q, "current-level-buffers", &level, nullptr);
      rec.queued += level;
    }
  return rec;
}

}  // namespace sg
