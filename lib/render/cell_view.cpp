#include "render/cell_view.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace sg {
namespace {

constexpr int kCellsPerRow = 36;
constexpr int kBits = 72;  // 64 + 8

uint8_t Check(uint64_t t) {
  unsigned s = 0;
  for (int i = 0; i < 8; ++i) s += (t >> (8 * i)) & 0xff;
  return static_cast<uint8_t>(s);
}

bool Bit(uint64_t t, int i) {
  if (i < 64) return (t >> (63 - i)) & 1;
  return (Check(t) >> (7 - (i - 64))) & 1;
}

cv::Rect Cell(int i, int width, int band) {
  const int row = i / kCellsPerRow, col = i % kCellsPerRow;
  const int x0 = col * width / kCellsPerRow, x1 = (col + 1) * width / kCellsPerRow;
  return cv::Rect(x0, row * band / 2, x1 - x0, band / 2);
}

}  // namespace

int TimeCodeBandHeight(int width, int height) {
  (void)width;
  return std::max(16, (height / 12) & ~1);
}

void DrawCellView(const CellViewFrame& f, const CellViewLayout& layout, uint8_t* gray, int width,
                  int height, int stride) {
  cv::Mat img(height, width, CV_8UC1, gray, stride);
  img.setTo(60);
  const int band = TimeCodeBandHeight(width, height);
  for (int i = 0; i < kBits; ++i) img(Cell(i, width, band)).setTo(Bit(f.time_code_ns, i) ? 255 : 0);
  // The view below the band: the box, a grid every 50 mm, the tool.
  const int top = band + (f.caption.empty() ? 4 : 24);
  const double wy = std::max(1.0, layout.y_max_mm - layout.y_min_mm);
  const double wz = std::max(1.0, layout.z_max_mm - layout.z_min_mm);
  const double scale = std::min((width - 8) / (wy * 1.1), (height - top - 4) / (wz * 1.1));
  const cv::Point2d c(width / 2.0, top + (height - top) / 2.0);
  const double my = 0.5 * (layout.y_min_mm + layout.y_max_mm);
  const double mz = 0.5 * (layout.z_min_mm + layout.z_max_mm);
  auto at = [&](double y, double z) {
    return cv::Point(int(c.x + (y - my) * scale), int(c.y - (z - mz) * scale));
  };
  for (double g = std::ceil(layout.y_min_mm / 50) * 50; g <= layout.y_max_mm + 1e-9; g += 50)
    cv::line(img, at(g, layout.z_min_mm), at(g, layout.z_max_mm), 90, 1);
  for (double g = std::ceil(layout.z_min_mm / 50) * 50; g <= layout.z_max_mm + 1e-9; g += 50)
    cv::line(img, at(layout.y_min_mm, g), at(layout.y_max_mm, g), 90, 1);
  cv::rectangle(img, at(layout.y_min_mm, layout.z_max_mm), at(layout.y_max_mm, layout.z_min_mm),
                200, 2);
  const double wx = std::max(1.0, layout.x_max_mm - layout.x_min_mm);
  const double near = std::clamp(2 * (f.x_mm - layout.x_min_mm) / wx - 1, -1.0, 1.0);
  const int r = std::max(3, int(std::lround(12 * scale * (1 + 0.5 * near))));
  const cv::Point tool = at(f.y_mm, f.z_mm);
  cv::circle(img, tool, r, 240, f.following ? cv::FILLED : 2, cv::LINE_AA);
  cv::line(img, tool - cv::Point(r + 6, 0), tool + cv::Point(r + 6, 0), 20, 1);
  cv::line(img, tool - cv::Point(0, r + 6), tool + cv::Point(0, r + 6), 20, 1);
  if (!f.caption.empty())
    cv::putText(img, f.caption, cv::Point(4, band + 17), cv::FONT_HERSHEY_SIMPLEX, 0.5, 230, 1,
                cv::LINE_AA);
}

bool ReadTimeCode(const uint8_t* gray, int width, int height, int stride, uint64_t* t_ns) {
  if (width < kCellsPerRow * 2 || height < 32) return false;
  const cv::Mat img(height, width, CV_8UC1, const_cast<uint8_t*>(gray), stride);
  const int band = TimeCodeBandHeight(width, height);
  uint64_t t = 0;
  unsigned check = 0;
  for (int i = 0; i < kBits; ++i) {
    const cv::Rect cell = Cell(i, width, band);
    // The cell's middle, away from its edges where compression smears.
    const cv::Rect mid(cell.x + cell.width / 4, cell.y + cell.height / 4,
                       std::max(1, cell.width / 2), std::max(1, cell.height / 2));
    const double v = cv::mean(img(mid))[0];
    if (v > 70 && v < 185) return false;  // neither black nor white: not a time code
    const bool one = v >= 128;
    if (i < 64)
      t = t << 1 | uint64_t(one);
    else
      check = check << 1 | unsigned(one);
  }
  if (Check(t) != check) return false;
  *t_ns = t;
  return true;
}

}  // namespace sg
