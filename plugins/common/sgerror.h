// The one mapping from the project's error categories (lib/core/error.h) to GStreamer error
// domains, and the one policy for bad input on the data path.
//
//   category        element error                 why (GStreamer's conventions)
//   configuration   RESOURCE / SETTINGS           a settings file or property the element was
//                                                 given cannot be used, as udpsrc or v4l2src
//                                                 report bad settings; LIBRARY/SETTINGS is for a
//                                                 library refusing its own parameters
//   resource        RESOURCE / NOT_FOUND (ENOENT),  as filesrc and filesink report them
//                   NO_SPACE_LEFT (ENOSPC),
//                   OPEN_READ (anything else)
//   protocol        RESOURCE / READ               what came from the peer cannot be read
//   data            STREAM / DECODE               only outside streaming: on the data path bad
//                                                 input is counted (sg_bad_input), not an error
//   anything else   LIBRARY / FAILED              a bug, not an input problem
#pragma once

#include <gst/gst.h>

#include <exception>
#include <string>

#include "core/error.h"

struct SgGstError {
  GQuark domain;
  gint code;
};

SgGstError sg_gst_error_for(const std::exception &e);

// Posts E as an element error on ELEMENT with the domain and code of its category. The text is
// "CONTEXT: what()" (CONTEXT may be NULL: what() alone); DEBUG (may be NULL) says what to check.
void sg_element_post_exception(GstElement *element, const std::exception &e, const char *context,
                               const char *debug, const char *file, const char *function, int line);
#define SG_ELEMENT_EXCEPTION(element, e, context, debug)                                     \
  sg_element_post_exception(GST_ELEMENT(element), e, context, debug, __FILE__, GST_FUNCTION, \
                            __LINE__)

// Wraps a C++ call inside a GStreamer vfunc: any exception becomes an element error on ELEMENT
// (domain by category, above) and the expression evaluates to false.
#define SG_TRY_ELEMENT(element, code)                                                 \
  ([&]() -> bool {                                                                    \
    try {                                                                             \
      code;                                                                           \
      return true;                                                                    \
    } catch (const std::exception &sg_e) {                                            \
      SG_ELEMENT_EXCEPTION(element, sg_e, NULL, NULL);                                \
    } catch (...) {                                                                   \
      GST_ELEMENT_ERROR(element, LIBRARY, FAILED, ("unknown C++ exception"), (NULL)); \
    }                                                                                 \
    return false;                                                                     \
  }())

// A vfunc that calls FN(self, args...) under SG_TRY_ELEMENT and returns FAIL when it threw, so
// that an element writes its vfuncs as plain C++ functions of the vfunc's own signature:
//   agg_class->aggregate = SG_GUARDED(Aggregate, GST_FLOW_ERROR);
template <auto Fn>
struct SgGuard;
template <typename R, typename Self, typename... Args, R (*Fn)(Self *, Args...)>
struct SgGuard<Fn> {
  template <R Fail>
  static R Call(Self *self, Args... args) {
    R ret = Fail;
    return SG_TRY_ELEMENT(self, ret = Fn(self, args...)) ? ret : Fail;
  }
  // The function pointer, typed (GST_DEBUG_FUNCPTR casts it, which cannot pick a template).
  template <R Fail>
  static constexpr R (*kCall)(Self *, Args...) = &Call<Fail>;
};
#define SG_GUARDED(fn, fail) GST_DEBUG_FUNCPTR((SgGuard<fn>::kCall<fail>))

// The data-path policy. Counts one bad input buffer (*COUNT, under ELEMENT's object lock; the
// element's `bad-buffers` property reads it). The first one posts an element WARNING
// (STREAM/DECODE) so the application hears of it once; the log says the 1st to 10th, then every
// 100th, in CAT (the element's debug category). WHAT names the input ("application/x-aruco-stereo
// buffer"), WHY the decoder's reason. The caller turns the buffer into an invalid pose or skips
// it: never an element error.
void sg_bad_input(GstElement *element, GstDebugCategory *cat, guint64 *count, const char *what,
                  const std::string &why, GstBuffer *buf);
#define SG_BAD_INPUT(element, count, what, why, buf) \
  sg_bad_input(GST_ELEMENT(element), GST_CAT_DEFAULT, count, what, why, buf)
