// Finding elements in a parsed pipeline (sg-run's parts look for the tracker's elements by
// factory, whatever the user named them).
#pragma once

#include <gst/gst.h>

#include <string>
#include <vector>

namespace sg {

// The factory name of E ("" for an element made without a factory).
std::string FactoryName(GstElement* e);
// The first element made by FACTORY anywhere in BIN (a new reference), or null.
GstElement* FindByFactory(GstBin* bin, const char* factory);
// A camera source: gigecamsrc, or aravissrc.
bool IsCameraSource(GstElement* e);
// Every element in BIN, nested bins included, roughly in the order of the description (each a
// new reference).
std::vector<GstElement*> AllElements(GstBin* bin);

}  // namespace sg
