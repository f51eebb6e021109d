// libFuzzer target for the remote link's pose payload (lib/link/pose_rtp.h), what the gateway
// reads from the network once SRTP has authenticated it: DecodePoseRtpHeader and RetimeWireBody.
// Invariants: never a crash or sanitizer report; a rejection says why; an accepted header has a
// known kind and a non-zero denominator and encodes back to the same 28 bytes (reserved = 0); a
// body that re-times decodes as its kind with the asked time.
#include <cstdint>
#include <string>
#include <vector>

#include "core/wire.h"
#include "fuzz_check.h"
#include "link/pose_rtp.h"

using sg_fuzz::Check;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  sg::PoseRtpHeader h;
  std::string error;
  if (!sg::DecodePoseRtpHeader(data, size, &h, &error)) {
    Check(!error.empty());
    return 0;
  }
  Check(sg::PoseRtpCapsOfKind(h.kind) != nullptr && h.fps_d != 0);
  const std::vector<uint8_t> again = sg::EncodePoseRtp(h, nullptr, 0);
  Check(again.size() == sg::kPoseRtpHeaderBytes);
  for (size_t i = 0; i < again.size(); ++i) Check(i == 2 || i == 3 || again[i] == data[i]);
  const uint8_t* body = data + sg::kPoseRtpHeaderBytes;
  const size_t n = size - sg::kPoseRtpHeaderBytes;
  std::vector<uint8_t> out;
  const uint64_t pts = h.exposure_ns / 2;
  if (!sg::RetimeWireBody(h.kind, body, n, pts, &out, &error)) {
    Check(!error.empty());
    return 0;
  }
  switch (h.kind) {
    case 1: {
      sg::StereoObservation v;
      Check(sg::Decode(out.data(), out.size(), &v, &error) && v.pts_ns == pts);
      break;
    }
    case 2: {
      sg::MarkerPose v;
      Check(sg::Decode(out.data(), out.size(), &v, &error) && v.pts_ns == pts);
      break;
    }
    case 3: {
      sg::PoseState v;
      Check(sg::Decode(out.data(), out.size(), &v, &error) && v.t_ns == pts);
      break;
    }
  }
  return 0;
}
