// The virtual cell's picture of the robot's tool, sent back to the welder's station: a front view
// (base y to the right, z up) of the workspace box and the tool at the robot's correction, the
// tool drawn larger the nearer it is along x, and a time code that survives video compression so
// the station can measure glass-to-glass latency on the clock both hosts share.
//
// Time code: a band across the top, 2 rows of 36 cells (each width / 36 by band / 2 pixels),
// white = 1, black = 0, row-major: 64 bits of the instant (ns, most significant first), then an
// 8-bit check (the instant's eight bytes added up, mod 256). Big cells and a check: a VP8 frame
// at deadline=1 keeps them, and a misread is refused rather than reported as a latency.
#pragma once

#include <cstdint>
#include <string>

namespace sg {

struct CellViewFrame {
  double x_mm = 0, y_mm = 0, z_mm = 0;  // the tool's correction in the base frame
  bool following = false;               // drawn filled when the robot follows, hollow when not
  uint64_t time_code_ns = 0;            // the instant the frame shows (shared clock)
  std::string caption;                  // one line of text under the band ("" = none)
};

struct CellViewLayout {
  // The workspace box drawn (rsisink's workspace-*; its defaults here), and the x range over which
  // the tool's size runs from 0.5x (x_min) to 1.5x (x_max).
  double y_min_mm = -250, y_max_mm = 250, z_min_mm = -150, z_max_mm = 150;
  double x_min_mm = -150, x_max_mm = 150;
};

// The height of the time-code band for an image WIDTH x HEIGHT (even, at least 8 rows of cells).
int TimeCodeBandHeight(int width, int height);

// Draws F into a GRAY8 image of WIDTH x HEIGHT (at least 144 x 96), rows STRIDE bytes apart.
void DrawCellView(const CellViewFrame& f, const CellViewLayout& layout, uint8_t* gray, int width,
                  int height, int stride);

// Reads the time code back; false when the band does not read or its check fails.
bool ReadTimeCode(const uint8_t* gray, int width, int height, int stride, uint64_t* t_ns);

}  // namespace sg
