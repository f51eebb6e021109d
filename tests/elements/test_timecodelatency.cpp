// timecodelatency: the latency it reports is the pipeline clock when a frame passes minus the
// time code drawn into it; frames without a time code are counted apart; frames pass untouched.
#include <gst/check/gstharness.h>

#include <vector>

#include "render/cell_view.h"
#include "sgtest.h"

namespace {

GstBuffer *Frame(uint64_t code, bool with_code = true) {
  std::vector<uint8_t> img(320 * 180);
  sg::CellViewFrame f;
  f.time_code_ns = code;
  sg::DrawCellView(f, sg::CellViewLayout{}, img.data(), 320, 180, 320);
  if (!with_code) std::fill(img.begin(), img.begin() + 320 * 20, 128);
  return gst_buffer_new_memdup(img.data(), img.size());
}

double Stat(GstHarness *h, const char *field) {
  GstStructure *s = nullptr;
  g_object_get(h->element, "stats", &s, NULL);
  double v = -1;
  guint64 n = 0;
  if (!gst_structure_get_double(s, field, &v) && gst_structure_get_uint64(s, field, &n)) v = n;
  gst_structure_free(s);
  return v;
}

}  // namespace

GST_START_TEST(test_latency_from_the_time_code) {
  GstHarness *h = gst_harness_new("timecodelatency");
  gst_harness_set_src_caps_str(h, "video/x-raw,format=GRAY8,width=320,height=180,framerate=25/1");
  GstClock *clock = gst_element_get_clock(h->element);
  ck_assert(clock != nullptr);
  for (int i = 0; i < 20; ++i) {
    gst_harness_set_time(h, GST_SECOND + i * 40 * GST_MSECOND);
    const GstClockTime now = gst_clock_get_time(clock);
    // 30 ms old, one frame in ten 80 ms.
    const GstClockTime age = (i % 10 == 9 ? 80 : 30) * GST_MSECOND;
    GstBuffer *in = Frame(now - age);
    ck_assert_int_eq(gst_harness_push(h, gst_buffer_ref(in)), GST_FLOW_OK);
    GstBuffer *out = gst_harness_pull(h);
    ck_assert(out == in);  // passed through, the same buffer
    gst_buffer_unref(out);
    gst_buffer_unref(in);
  }
  ck_assert_int_eq(gst_harness_push(h, Frame(0, false)), GST_FLOW_OK);
  gst_buffer_unref(gst_harness_pull(h));
  SG_ASSERT_NEAR(Stat(h, "frames"), 20, 0);
  SG_ASSERT_NEAR(Stat(h, "unreadable"), 1, 0);
  SG_ASSERT_NEAR(Stat(h, "latency-p50-ms"), 30, 1e-6);
  SG_ASSERT_NEAR(Stat(h, "latency-max-ms"), 80, 1e-6);
  gst_object_unref(clock);
  gst_harness_teardown(h);
}
GST_END_TEST;

static Suite *timecodelatency_suite(void) {
  Suite *s = suite_create("timecodelatency");
  TCase *tc = tcase_create("general");
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_latency_from_the_time_code);
  return s;
}

GST_CHECK_MAIN(timecodelatency);
