#include "link_shaping.h"

#include <arpa/inet.h>
#include <dirent.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>

namespace sg {

bool ParseLinkRate(const std::string& s, uint64_t* bits_per_s) {
  if (s == "off") {
    *bits_per_s = 0;
    return true;
  }
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (errno != 0 || end == s.c_str() || !(v > 0)) return false;
  const std::string unit(end);
  double scale = 0;
  if (unit == "bit")
    scale = 1;
  else if (unit == "kbit")
    scale = 1e3;
  else if (unit == "mbit")
    scale = 1e6;
  else if (unit == "gbit")
    scale = 1e9;
  else
    return false;
  const double bps = v * scale;
  if (bps < 1e6 || bps > 100e9) return false;
  *bits_per_s = static_cast<uint64_t>(std::llround(bps));
  return true;
}

TbfParams ChooseTbf(uint64_t rate_bps, int mtu, int width, int height) {
  TbfParams p;
  p.rate_bps = rate_bps;
  p.burst_bytes = static_cast<uint32_t>(2 * (mtu + 14));
  // A frame's bytes as the queue counts them (from the MAC header on) at the smaller of the
  // MTU and 1500: the most packets, so the most header bytes, a client can ask for. GVSP data
  // packets carry MTU - 36 bytes of payload (IP 20, UDP 8, GVSP 8); plus leader and trailer.
  const int packet = mtu < 1500 ? mtu : 1500;
  const uint64_t payload = static_cast<uint64_t>(width) * height;
  const uint64_t packets = (payload + (packet - 36) - 1) / (packet - 36) + 2;
  const uint64_t frame = packets * (packet + 14);
  p.limit_bytes = static_cast<uint32_t>(2 * frame + p.burst_bytes);
  return p;
}

std::vector<std::string> TbfCommand(const std::string& ns, const std::string& dev,
                                    const TbfParams& p) {
  std::vector<std::string> a = {"tc", "-n", ns, "qdisc", "replace", "dev", dev, "root", "tbf"};
  for (const auto& [key, value] :
       {std::pair<const char*, std::string>{"rate", std::to_string(p.rate_bps) + "bit"},
        {"burst", std::to_string(p.burst_bytes)},
        {"limit", std::to_string(p.limit_bytes)},
        {"overhead", std::to_string(p.overhead_bytes)}}) {
    a.push_back(key);
    a.push_back(value);
  }
  return a;
}

bool SetGvspSendBuffer(const std::string& ipv4, int bytes, std::string* error) {
  in_addr want{};
  if (inet_pton(AF_INET, ipv4.c_str(), &want) != 1) {
    *error = "bad address " + ipv4;
    return false;
  }
  DIR* d = opendir("/proc/self/fd");
  if (!d) {
    *error = std::string("/proc/self/fd: ") + std::strerror(errno);
    return false;
  }
  int found = -1;
  while (dirent* e = readdir(d)) {
    char* end;
    const long fd = std::strtol(e->d_name, &end, 10);
    if (*end != '\0' || fd < 0) continue;
    struct stat st;
    if (fstat(static_cast<int>(fd), &st) != 0 || !S_ISSOCK(st.st_mode)) continue;
    int type = 0;
    socklen_t tl = sizeof type;
    if (getsockopt(static_cast<int>(fd), SOL_SOCKET, SO_TYPE, &type, &tl) != 0 ||
        type != SOCK_DGRAM)
      continue;
    sockaddr_in a{};
    socklen_t al = sizeof a;
    if (getsockname(static_cast<int>(fd), reinterpret_cast<sockaddr*>(&a), &al) != 0 ||
        a.sin_family != AF_INET || a.sin_addr.s_addr != want.s_addr || ntohs(a.sin_port) == 3956)
      continue;
    found = static_cast<int>(fd);
    break;
  }
  closedir(d);
  if (found < 0) {
    *error = "no GVSP socket bound to " + ipv4;
    return false;
  }
  if (setsockopt(found, SOL_SOCKET, SO_SNDBUFFORCE, &bytes, sizeof bytes) != 0) {
    *error = std::string("SO_SNDBUFFORCE: ") + std::strerror(errno);
    return false;
  }
  return true;
}

std::string CommandOutput(const std::string& cmd) {
  std::string out;
  if (FILE* f = popen(cmd.c_str(), "r")) {
    char buf[4096];
    size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) out.append(buf, n);
    pclose(f);
  }
  return out;
}

LinkStats ReadLinkStats(const std::string& ns, const std::string& dev) {
  // ns and dev are fake-rig's own names (a-z, 0-9, _ and -): safe in a shell command.
  LinkStats s;
  const std::string tc =
      CommandOutput("tc -s -n " + ns + " qdisc show dev " + dev + " 2>/dev/null");
  // " Sent 123 bytes 45 pkt (dropped 0, overlimits 12 requeues 0)"
  const size_t at = tc.find(" Sent ");
  unsigned long long b, p, d, o;
  if (at != std::string::npos &&
      std::sscanf(tc.c_str() + at, " Sent %llu bytes %llu pkt (dropped %llu, overlimits %llu", &b,
                  &p, &d, &o) == 4) {
    s.sent_bytes = b;
    s.sent_packets = p;
    s.dropped = d;
    s.overlimits = o;
    s.ok = true;
  }
  // /proc/net/snmp: a "Udp:" line of names, then one of values.
  std::istringstream snmp(CommandOutput("ip netns exec " + ns + " cat /proc/net/snmp 2>/dev/null"));
  std::string names, values, line;
  while (std::getline(snmp, line)) {
    if (line.rfind("Udp:", 0) != 0) continue;
    if (names.empty())
      names = line;
    else {
      values = line;
      break;
    }
  }
  std::istringstream n(names), v(values);
  std::string name, value;
  while (n >> name && v >> value)
    if (name == "SndbufErrors") s.sndbuf_errors = std::strtoull(value.c_str(), nullptr, 10);
  return s;
}

}  // namespace sg
