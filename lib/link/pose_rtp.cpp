#include "link/pose_rtp.h"

#include "core/wire.h"

namespace sg {
namespace {

void Put(std::vector<uint8_t>* out, uint64_t v, int bytes) {
  for (int i = bytes - 1; i >= 0; --i) out->push_back(static_cast<uint8_t>(v >> (8 * i)));
}

uint64_t Get(const uint8_t* p, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v = v << 8 | p[i];
  return v;
}

}  // namespace

int PoseRtpKindOfCaps(const std::string& media_type) {
  if (media_type == kArucoStereoCaps) return 1;
  if (media_type == kMarkerPoseCaps) return 2;
  if (media_type == kPoseStateCaps) return 3;
  return 0;
}

const char* PoseRtpCapsOfKind(int kind) {
  switch (kind) {
    case 1:
      return kArucoStereoCaps;
    case 2:
      return kMarkerPoseCaps;
    case 3:
      return kPoseStateCaps;
  }
  return nullptr;
}

std::vector<uint8_t> EncodePoseRtp(const PoseRtpHeader& h, const uint8_t* body, size_t size) {
  std::vector<uint8_t> out;
  out.reserve(kPoseRtpHeaderBytes + size);
  Put(&out, kPoseRtpVersion, 1);
  Put(&out, static_cast<uint64_t>(h.kind), 1);
  Put(&out, 0, 2);
  Put(&out, h.exposure_ns, 8);
  Put(&out, h.sequence, 8);
  Put(&out, h.fps_n, 4);
  Put(&out, h.fps_d, 4);
  out.insert(out.end(), body, body + size);
  return out;
}

bool DecodePoseRtpHeader(const uint8_t* data, size_t size, PoseRtpHeader* out, std::string* error) {
  if (size < kPoseRtpHeaderBytes) {
    *error = "payload of " + std::to_string(size) + " bytes, shorter than the " +
             std::to_string(kPoseRtpHeaderBytes) + "-byte header";
    return false;
  }
  if (data[0] != kPoseRtpVersion) {
    *error = "payload version " + std::to_string(data[0]) + ", this build reads version " +
             std::to_string(kPoseRtpVersion);
    return false;
  }
  PoseRtpHeader h;
  h.kind = data[1];
  if (!PoseRtpCapsOfKind(h.kind)) {
    *error = "unknown payload kind " + std::to_string(h.kind);
    return false;
  }
  h.exposure_ns = Get(data + 4, 8);
  h.sequence = Get(data + 12, 8);
  h.fps_n = static_cast<uint32_t>(Get(data + 20, 4));
  h.fps_d = static_cast<uint32_t>(Get(data + 24, 4));
  if (h.fps_d == 0) {
    *error = "framerate denominator 0";
    return false;
  }
  *out = h;
  return true;
}

namespace {

uint64_t Shift(uint64_t t, uint64_t from, uint64_t to) { return t - from + to; }

}  // namespace

bool RetimeWireBody(int kind, const uint8_t* body, size_t size, uint64_t pts_ns,
                    std::vector<uint8_t>* out, std::string* error) {
  switch (kind) {
    case 1: {
      StereoObservation v;
      if (!Decode(body, size, &v, error)) return false;
      const uint64_t from = v.pts_ns;
      v.pts_ns = pts_ns;
      for (ViewObservation* view : {&v.left, &v.right})
        if (view->pts_ns) view->pts_ns = Shift(view->pts_ns, from, pts_ns);
      *out = Encode(v);
      return true;
    }
    case 2: {
      MarkerPose v;
      if (!Decode(body, size, &v, error)) return false;
      v.pts_ns = pts_ns;
      *out = Encode(v);
      return true;
    }
    case 3: {
      PoseState v;
      if (!Decode(body, size, &v, error)) return false;
      const uint64_t from = v.t_ns;
      v.t_ns = pts_ns;
      if (v.measurement_ns) v.measurement_ns = Shift(v.measurement_ns, from, pts_ns);
      *out = Encode(v);
      return true;
    }
  }
  *error = "unknown payload kind " + std::to_string(kind);
  return false;
}

}  // namespace sg
