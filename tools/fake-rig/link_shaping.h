// fake-rig --link-rate: each camera's veth shaped to a GigE link's rate in the camera -> client
// direction (a tbf qdisc on the camera side's cam0, inside the camera's namespace), so a frame
// takes as long to arrive as on a real link (1920x1200 Mono8 at 1 Gbit/s: ~18.6 ms).
//
// Why tbf, and its numbers:
// - rate: the line rate; `overhead 24` adds each Ethernet frame's preamble, FCS and
//   inter-frame gap (8 + 4 + 12 bytes), which the veth's packet length (from the MAC header on)
//   does not count, so "1gbit" is a 1 GbE wire.
// - burst: two of the largest packets (MTU + 14-byte MAC header). tbf needs one packet to fit
//   in the bucket (a longer one is dropped); anything above that leaves at memory speed after an
//   idle gap, which a real link does not do. With two jumbo packets a frame arrives within 1 %
//   of its wire time.
// - limit (bytes queued): two frames with their packet headers at MTU 1500 (the most there
//   are). ArvGvFakeCamera writes a whole frame into the socket at memory speed; the queue must
//   hold it while it drains at the line rate, as a real camera's frame buffer does (50 fps at
//   1 Gbit/s leaves the link idle 1.4 ms a period; the second frame is the margin for a camera
//   thread that wakes late).
// htb would do the same with one class; its extra (classes, borrowing) buys nothing here.
//
// ArvGvFakeCamera's GVSP socket is non-blocking and a datagram that finds its send buffer full
// is dropped (g_socket_send_to's EAGAIN is logged at debug level only). A queued packet counts
// against the sending socket until the qdisc lets it go, so the default send buffer (~200 KB)
// would drop most of every shaped frame: SetGvspSendBuffer raises it to hold the qdisc's limit.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace sg {

// "off" (0) or tc's bit-rate syntax: a number with bit, kbit, mbit or gbit (SI: 1gbit = 1e9
// bit/s). False on anything else, or outside 1 mbit .. 100 gbit.
bool ParseLinkRate(const std::string& s, uint64_t* bits_per_s);

struct TbfParams {
  uint64_t rate_bps = 0;
  uint32_t burst_bytes = 0, limit_bytes = 0;
  int overhead_bytes = 24;
};
TbfParams ChooseTbf(uint64_t rate_bps, int mtu, int width, int height);

// tc's arguments (after "tc") that put `p` on `dev` in network namespace `ns`.
std::vector<std::string> TbfCommand(const std::string& ns, const std::string& dev,
                                    const TbfParams& p);

// Finds this process's UDP socket bound to `ipv4` on a port other than GVCP's 3956 (the fake
// camera's GVSP socket) and sets its send buffer to `bytes` (SO_SNDBUFFORCE: root). False (with
// *error) if there is no such socket or the kernel refuses.
bool SetGvspSendBuffer(const std::string& ipv4, int bytes, std::string* error);

struct LinkStats {
  bool ok = false;
  uint64_t sent_bytes = 0, sent_packets = 0, dropped = 0, overlimits = 0;
  uint64_t sndbuf_errors = 0;  // the namespace's Udp SndbufErrors: datagrams the camera lost
};
// What the shell command CMD prints on its standard output ("" if it cannot run).
std::string CommandOutput(const std::string& cmd);

// The qdisc's counters on `dev` (tc -s) and the namespace's UDP send-buffer errors.
LinkStats ReadLinkStats(const std::string& ns, const std::string& dev);

}  // namespace sg
