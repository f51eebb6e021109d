// The RTP payload of the pose stream between the operator station and the cell gateway
// (encoding-name X-SG-POSE, clock-rate 90000): one buffer of the project's custom caps per
// packet, with its exposure instant on the clock the two hosts share.
//
// Why not rtpgstpay: it carries caps and events but not the buffer's timestamp, which the
// receiver re-derives from the RTP timestamp and its own arrival times (the jitter buffer). The
// filter on the gateway must fuse each pose at its exposure, to the microsecond, whatever the
// network did; so the exposure travels in the payload, as an absolute time of the shared clock
// (PTS + the sender's base time). The receiver subtracts its own base time: the two pipelines
// need one clock, not one base time.
//
// Layout, version 1, network byte order (as RTP's own header):
//    0  u8   version (1)
//    1  u8   kind: 1 application/x-aruco-stereo, 2 application/x-marker-pose,
//            3 application/x-pose-state
//    2  u16  reserved, 0
//    4  u64  exposure: the instant on the shared clock (ns)
//   12  u64  sequence: the buffer's OFFSET (the stereo pair's number)
//   20  u32  framerate numerator, 24 u32 denominator (0/1: unknown) of the caps
//   28  ...  the buffer, in the caps' wire format (lib/core/wire.h), to the end of the packet
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace sg {

inline constexpr char kPoseRtpEncodingName[] = "X-SG-POSE";
inline constexpr int kPoseRtpVersion = 1;
inline constexpr size_t kPoseRtpHeaderBytes = 28;

struct PoseRtpHeader {
  int kind = 0;  // PoseRtpKind*
  uint64_t exposure_ns = 0;
  uint64_t sequence = 0;
  uint32_t fps_n = 0, fps_d = 1;
};

// 1..3 for the project's three caps names, 0 for anything else.
int PoseRtpKindOfCaps(const std::string& media_type);
// The caps name of KIND, nullptr when unknown.
const char* PoseRtpCapsOfKind(int kind);

// The header followed by BODY.
std::vector<uint8_t> EncodePoseRtp(const PoseRtpHeader& h, const uint8_t* body, size_t size);

// Reads the header of a payload of SIZE bytes; the body starts at kPoseRtpHeaderBytes. false, and
// *error says why, for a short payload, another version, an unknown kind or a zero denominator.
bool DecodePoseRtpHeader(const uint8_t* data, size_t size, PoseRtpHeader* out, std::string* error);

// Decodes BODY (SIZE bytes, the wire format of KIND), moves every time in it (the pair's PTS, each
// view's, a state's measurement time) so that its PTS becomes PTS_NS, and encodes it again into
// *out: the buffer then agrees with its own PTS in the receiver's running time. false, and *error
// says why, when BODY does not decode.
bool RetimeWireBody(int kind, const uint8_t* body, size_t size, uint64_t pts_ns,
                    std::vector<uint8_t>* out, std::string* error);

}  // namespace sg
