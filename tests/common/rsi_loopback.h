// A minimal controller for tests: sends <Rob> telegrams from a loopback socket, reads <Sen>.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <string>

#include "rsi/rsi_config.h"
#include "rsi/telegram.h"

struct LoopbackController {
  int sock = -1;
  sockaddr_in sink{};
  sg::RsiConfig cfg;
  sg::RsiCodec rob, sen;
  std::string last_raw;

  LoopbackController(const std::string& config_path, int port)
      : cfg(sg::LoadRsiConfig(config_path)), rob(sg::RobCodec(cfg)), sen(sg::SenCodec(cfg)) {
    sock = socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in me{};
    me.sin_family = AF_INET;
    me.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    bind(sock, reinterpret_cast<sockaddr*>(&me), sizeof me);
    sink.sin_family = AF_INET;
    sink.sin_port = htons(uint16_t(port));
    sink.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  }
  ~LoopbackController() { close(sock); }

  void SendRaw(const std::string& bytes) {
    sendto(sock, bytes.data(), bytes.size(), 0, reinterpret_cast<sockaddr*>(&sink), sizeof sink);
  }
  // A <Rob> telegram; `field`/`value` set one SEND field (e.g. "Engage").
  void Send(uint64_t ipoc, const char* field = nullptr, double value = 0) {
    sg::RsiValues v;
    v.Reset(cfg.send);
    if (field) v.num[cfg.send.Require(field, "test")] = value;
    std::string out;
    rob.Build(v, ipoc, &out);
    SendRaw(out);
  }
  // Waits up to timeout_ms for an answer; parses it strictly (as RSI would).
  bool Recv(sg::RsiTelegram* tel, int timeout_ms, sg::RsiReject* reject = nullptr) {
    pollfd p{sock, POLLIN, 0};
    if (poll(&p, 1, timeout_ms) <= 0) return false;
    char buf[65536];
    const ssize_t n = recv(sock, buf, sizeof buf, 0);
    if (n <= 0) return false;
    last_raw.assign(buf, size_t(n));
    sg::RsiParseOptions strict;
    strict.strict = true;
    std::string reason;
    const sg::RsiReject r = sen.Parse(last_raw, tel, &reason, strict);
    if (reject) *reject = r;
    return true;
  }
  double Get(const sg::RsiTelegram& t, const char* key) const {
    return t.values.num[cfg.receive.Require(key, "test")];
  }
};
