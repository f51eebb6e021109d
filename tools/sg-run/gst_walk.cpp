#include "gst_walk.h"

#include <algorithm>

namespace sg {

std::string FactoryName(GstElement* e) {
  GstElementFactory* f = gst_element_get_factory(e);
  return f ? GST_OBJECT_NAME(f) : "";
}

bool IsCameraSource(GstElement* e) {
  const std::string f = FactoryName(e);
  return f == "gigecamsrc" || f == "aravissrc";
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
  std::reverse(out.begin(), out.end());  // the bin iterates the newest child first
  return out;
}

}  // namespace sg
