// The SRTP master key of the link between the operator station and the cell gateway: a file that
// holds 30 bytes (AES-128 key 16 + salt 14, the SRTP default suite AES_CM_128_HMAC_SHA1_80) as 60
// hexadecimal digits, made with
//   umask 077; head -c 30 /dev/urandom | xxd -p -c 30 > link.key
// Whoever holds it can move the robot, so a file that its group or others may read (or write) is
// refused: the same rule ssh applies to a private key.
#pragma once

#include <array>
#include <cstdint>
#include <string>

namespace sg {

inline constexpr size_t kSrtpKeyBytes = 30;
using SrtpKey = std::array<uint8_t, kSrtpKeyBytes>;

// Reads and checks PATH. Throws sg::Error: configuration when the file's mode lets its group or
// others read or write it, or its content is not 60 hexadecimal digits (surrounding white space
// is allowed); resource when it cannot be read. The messages say what to do.
SrtpKey LoadKeyFile(const std::string& path);

// Lower-case hexadecimal, 60 digits: what srtpenc's `key` and srtpdec's caps take.
std::string KeyHex(const SrtpKey& key);

}  // namespace sg
