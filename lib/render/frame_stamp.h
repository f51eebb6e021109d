// The fake rig's frame stamp: the first 16 pixels of row 0 of every frame carry the frame's
// exposure instant, so a receiver (test, replay check) can match the two cameras' frames and the
// ground truth without trusting arrival times. A real camera would send this as chunk data.
//   px 0..7   exposure instant, CLOCK_REALTIME ns, little-endian u64
//   px 8..11  frame index since the rig started, little-endian u32
//   px 12     camera (0 = left, 1 = right)
//   px 13..15 'S' 'G' '1'
#pragma once

#include <cstddef>
#include <cstdint>

namespace sg {

struct FrameStamp {
  uint64_t exposure_ns = 0;
  uint32_t frame = 0;
  uint8_t camera = 0;
};

inline constexpr size_t kFrameStampPixels = 16;

inline void WriteFrameStamp(uint8_t* row0, const FrameStamp& s) {
  for (int i = 0; i < 8; ++i) row0[i] = static_cast<uint8_t>(s.exposure_ns >> (8 * i));
  for (int i = 0; i < 4; ++i) row0[8 + i] = static_cast<uint8_t>(s.frame >> (8 * i));
  row0[12] = s.camera;
  row0[13] = 'S';
  row0[14] = 'G';
  row0[15] = '1';
}

// False when the row carries no stamp (e.g. an image not drawn by the fake rig).
inline bool ReadFrameStamp(const uint8_t* row0, size_t row_bytes, FrameStamp* s) {
  if (row_bytes < kFrameStampPixels || row0[13] != 'S' || row0[14] != 'G' || row0[15] != '1')
    return false;
  s->exposure_ns = 0;
  for (int i = 0; i < 8; ++i) s->exposure_ns |= static_cast<uint64_t>(row0[i]) << (8 * i);
  s->frame = 0;
  for (int i = 0; i < 4; ++i) s->frame |= static_cast<uint32_t>(row0[8 + i]) << (8 * i);
  s->camera = row0[12];
  return true;
}

// The placeholder scene (--scene pattern): a moving diagonal ramp, different per camera, that a
// receiver can check pixel by pixel.
inline uint8_t PatternPixel(int x, int y, uint32_t frame, int camera) {
  return static_cast<uint8_t>((x + 2 * y + 3 * frame + 97 * camera) & 0xff);
}

}  // namespace sg
