// SHA-256 and HMAC-SHA256 through OpenSSL's libcrypto, the one place the project reaches it:
// content hashes name assets on the wire (PROTOCOL.md: a rig's identity is the SHA-256 of its
// bytes) and the daemon's UDP cookies and address tokens are HMACs. Pure functions of bytes.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>

namespace posecast::protocol {

using Sha256Digest = std::array<uint8_t, 32>;  // protocol::ContentHash is this type

Sha256Digest Sha256(std::span<const uint8_t> bytes);

// HMAC (RFC 2104) with SHA-256; any key length (keys longer than 64 bytes are hashed first).
Sha256Digest HmacSha256(std::span<const uint8_t> key, std::span<const uint8_t> message);

// Lower-case hex, two digits per byte (how content hashes appear in logs, caches and tools).
std::string HexString(std::span<const uint8_t> bytes);

}  // namespace posecast::protocol
