#include "in_process_rig.h"

#include <arv.h>

#include "gst_walk.h"

namespace sg {

void InProcessRig::EnableFakeInterface() { arv_enable_interface("Fake"); }

// Aravis 0.8.26 sends a frame drawn by a custom fill pattern of an in-process Fake camera with
// size 0 (only its built-in pattern sets the received size, a private field), so the rig draws
// into each frame as it leaves aravissrc instead: the same scene, on the same 50 fps grid of the
// wall clock (the frame arrives within a period of its exposure).
GstPadProbeReturn InProcessRig::Draw(GstPad*, GstPadProbeInfo* info, gpointer data) {
  auto* c = static_cast<Cam*>(data);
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

bool InProcessRig::Attach(GstBin* pipeline, const RigSceneOptions& options, std::string* error) {
  try {
    scene_ = std::make_unique<RigScene>(options);
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
  for (GstElement* e : AllElements(pipeline)) {
    if (IsCameraSource(e)) {
      ArvCamera* cam = nullptr;
      g_object_get(e, "camera", &cam, nullptr);
      ArvDevice* dev = cam ? arv_camera_get_device(cam) : nullptr;
      if (dev && ARV_IS_FAKE_DEVICE(dev)) {
        const int idx = g_strstr_len(GST_OBJECT_NAME(e), -1, "right") ? 1 : 0;
        cams_[idx] = {scene_.get(), idx};
        GstPad* src = gst_element_get_static_pad(e, "src");
        gst_pad_add_probe(src, GST_PAD_PROBE_TYPE_BUFFER, Draw, &cams_[idx], nullptr);
        gst_object_unref(src);
        ++attached_;
      }
      if (cam) g_object_unref(cam);
    }
    gst_object_unref(e);
  }
  if (!attached_) {
    *error = "no gigecamsrc or aravissrc with a Fake camera (camera-name=Fake_1) in the pipeline";
    return false;
  }
  return true;
}

}  // namespace sg
