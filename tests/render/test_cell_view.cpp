// lib/render/cell_view.h: the time code reads back what was drawn, through a blur and noise
// such as a video codec adds; a misread is refused, not reported; the tool is drawn where the
// correction puts it in the box, filled only while the robot follows.
#include <opencv2/imgproc.hpp>
#include <random>

#include "render/cell_view.h"
#include "sgtest.h"

namespace {

constexpr int kW = 640, kH = 360;

cv::Mat Draw(const sg::CellViewFrame &f, const sg::CellViewLayout &layout = {}) {
  cv::Mat img(kH, kW, CV_8UC1);
  sg::DrawCellView(f, layout, img.data, kW, kH, static_cast<int>(img.step));
  return img;
}

bool Read(const cv::Mat &img, uint64_t *t) {
  return sg::ReadTimeCode(img.data, img.cols, img.rows, static_cast<int>(img.step), t);
}

}  // namespace

GST_START_TEST(test_time_code_round_trip) {
  std::mt19937_64 rng(3);
  for (int i = 0; i < 200; ++i) {
    sg::CellViewFrame f;
    f.time_code_ns = rng();
    f.caption = "robot tracking";
    cv::Mat img = Draw(f);
    uint64_t t = 0;
    ck_assert(Read(img, &t));
    ck_assert_uint_eq(t, f.time_code_ns);
    // What a codec does to it: blur and noise.
    cv::GaussianBlur(img, img, cv::Size(5, 5), 1.5);
    cv::Mat noise(img.size(), CV_8SC1);
    cv::randn(noise, 0, 12);
    cv::add(img, noise, img, cv::noArray(), CV_8U);
    ck_assert(Read(img, &t));
    ck_assert_uint_eq(t, f.time_code_ns);
  }
}
GST_END_TEST;

GST_START_TEST(test_misread_is_refused) {
  sg::CellViewFrame f;
  f.time_code_ns = 0x0123456789abcdefull;
  const cv::Mat img = Draw(f);
  const int band = sg::TimeCodeBandHeight(kW, kH);
  uint64_t t = 0;
  // One cell flipped (a bit of the instant): the check fails.
  cv::Mat one = img.clone();
  cv::Mat cell = one(cv::Rect(3 * kW / 36, 0, kW / 36, band / 2));
  cell = 255 - cell;
  ck_assert(!Read(one, &t));
  // A grey band (no time code at all), and a frame too small.
  cv::Mat grey = img.clone();
  grey(cv::Rect(0, 0, kW, band)).setTo(128);
  ck_assert(!Read(grey, &t));
  ck_assert(!sg::ReadTimeCode(img.data, 40, 20, static_cast<int>(img.step), &t));
}
GST_END_TEST;

GST_START_TEST(test_tool_where_the_correction_puts_it) {
  sg::CellViewLayout layout;  // y -250..250, z -150..150
  sg::CellViewFrame f;
  f.following = true;
  cv::Mat centre = Draw(f, layout);
  f.y_mm = 200;
  f.z_mm = -100;
  cv::Mat moved = Draw(f, layout);
  // The bright disc's centroid moved right and down, by the scale of the box.
  auto centroid = [](const cv::Mat &m) {
    const cv::Moments mo = cv::moments(m > 235, true);
    return cv::Point2d(mo.m10 / mo.m00, mo.m01 / mo.m00);
  };
  const int band = sg::TimeCodeBandHeight(kW, kH);
  const cv::Rect view(0, band + 2, kW, kH - band - 2);
  const cv::Point2d a = centroid(centre(view)), b = centroid(moved(view));
  ck_assert_msg(b.x - a.x > 150 && b.y - a.y > 60, "from (%.0f, %.0f) to (%.0f, %.0f)", a.x, a.y,
                b.x, b.y);
  SG_ASSERT_NEAR((b.x - a.x) / (b.y - a.y), 2.0, 0.15);  // 200 mm right, 100 mm down
  // Not following: the disc is hollow, its centre the background's.
  f.following = false;
  f.y_mm = f.z_mm = 0;
  const cv::Mat hollow = Draw(f, layout);
  const cv::Point c(int(a.x), int(a.y) + view.y);
  ck_assert_int_gt(centre.at<uint8_t>(c + cv::Point(3, 3)), 200);  // off the cross hair
  ck_assert_int_lt(hollow.at<uint8_t>(c + cv::Point(3, 3)), 120);
}
GST_END_TEST;

static Suite *cell_view_suite(void) {
  Suite *s = suite_create("cell_view");
  TCase *tc = tcase_create("general");
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_time_code_round_trip);
  tcase_add_test(tc, test_misread_is_refused);
  tcase_add_test(tc, test_tool_where_the_correction_puts_it);
  return s;
}

GST_CHECK_MAIN(cell_view);
