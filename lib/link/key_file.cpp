#include "link/key_file.h"

#include <sys/stat.h>

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace sg {
namespace {

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

constexpr char kMakeOne[] = "umask 077; head -c 30 /dev/urandom | xxd -p -c 30 > FILE";

}  // namespace

SrtpKey LoadKeyFile(const std::string& path) {
  if (path.empty())
    throw Error(ErrorCategory::kConfiguration,
                std::string("no key file given: the link is always encrypted; make one with `") +
                    kMakeOne + "` and copy it to both hosts");
  struct stat st {};
  if (stat(path.c_str(), &st) != 0)
    throw Error(ErrorCategory::kResource, "key file '" + path + "': " + std::strerror(errno),
                errno);
  if (!S_ISREG(st.st_mode))
    throw Error(ErrorCategory::kConfiguration, "key file '" + path + "' is not a regular file");
  if (st.st_mode & (S_IRWXG | S_IRWXO)) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    throw Error(ErrorCategory::kConfiguration,
                "key file '" + path + "' has mode " + mode +
                    ": its group or others may read it, and whoever reads it can move the robot; "
                    "`chmod 600 " +
                    path + "` (refused, as ssh refuses such a private key)");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw Error(ErrorCategory::kResource,
                "key file '" + path + "': cannot read it: " + std::strerror(errno), errno);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  size_t b = 0, e = text.size();
  while (b < e && std::isspace(static_cast<unsigned char>(text[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(text[e - 1]))) --e;
  text = text.substr(b, e - b);
  const std::string expected =
      "60 hexadecimal digits (a 30-byte SRTP master key and salt): make one with `" +
      std::string(kMakeOne) + "`";
  if (text.size() != 2 * kSrtpKeyBytes)
    throw Error(ErrorCategory::kConfiguration, "key file '" + path + "' holds " +
                                                   std::to_string(text.size()) +
                                                   " characters, not " + expected);
  SrtpKey key{};
  for (size_t i = 0; i < kSrtpKeyBytes; ++i) {
    const int hi = HexDigit(text[2 * i]), lo = HexDigit(text[2 * i + 1]);
    if (hi < 0 || lo < 0)
      throw Error(ErrorCategory::kConfiguration,
                  "key file '" + path + "': character " + std::to_string(2 * i + (hi < 0 ? 1 : 2)) +
                      " is not a hexadecimal digit; expected " + expected);
    key[i] = static_cast<uint8_t>(hi << 4 | lo);
  }
  return key;
}

std::string KeyHex(const SrtpKey& key) {
  static const char kDigits[] = "0123456789abcdef";
  std::string s;
  s.reserve(2 * key.size());
  for (uint8_t v : key) {
    s += kDigits[v >> 4];
    s += kDigits[v & 15];
  }
  return s;
}

}  // namespace sg
