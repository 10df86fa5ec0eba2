#include "protocol/crypto.h"

#include <openssl/core_names.h>
#include <openssl/evp.h>
#include <openssl/params.h>

#include <cstdlib>

namespace posecast::protocol {

namespace {

// libcrypto fails these calls only when it is itself unusable (no memory, no SHA-256 provider);
// no other hash can stand in for the real one then.
[[noreturn]] void CryptoUnavailable() { std::abort(); }

// Fetched once: EVP_sha256() and HMAC() look the algorithm up in the provider on every call,
// which costs more than hashing a short message.
const EVP_MD* Sha256Algorithm() {
  static EVP_MD* const md = EVP_MD_fetch(nullptr, "SHA256", nullptr);
  if (md == nullptr) CryptoUnavailable();
  return md;
}

// One HMAC-SHA256 context per thread, re-keyed by every call: after a thread's first MAC no
// call allocates (the daemon checks one per received UDP frame ack).
class MacContext {
 public:
  MacContext() {
    static EVP_MAC* const mac = EVP_MAC_fetch(nullptr, "HMAC", nullptr);
    ctx_ = mac == nullptr ? nullptr : EVP_MAC_CTX_new(mac);
    char digest[] = "SHA256";
    const OSSL_PARAM params[] = {OSSL_PARAM_construct_utf8_string(OSSL_MAC_PARAM_DIGEST, digest, 0),
                                 OSSL_PARAM_construct_end()};
    if (ctx_ == nullptr || EVP_MAC_CTX_set_params(ctx_, params) != 1) CryptoUnavailable();
  }
  ~MacContext() { EVP_MAC_CTX_free(ctx_); }
  MacContext(const MacContext&) = delete;
  MacContext& operator=(const MacContext&) = delete;

  Sha256Digest Mac(std::span<const uint8_t> key, std::span<const uint8_t> message) {
    // A null key would mean "the previous key" to EVP_MAC_init; an empty one is a real key.
    static const uint8_t kEmpty = 0;
    Sha256Digest mac{};
    size_t length = 0;
    if (EVP_MAC_init(ctx_, key.empty() ? &kEmpty : key.data(), key.size(), nullptr) != 1 ||
        EVP_MAC_update(ctx_, message.data(), message.size()) != 1 ||
        EVP_MAC_final(ctx_, mac.data(), &length, mac.size()) != 1 || length != mac.size()) {
      CryptoUnavailable();
    }
    return mac;
  }

 private:
  EVP_MAC_CTX* ctx_ = nullptr;
};

}  // namespace

Sha256Digest Sha256(std::span<const uint8_t> bytes) {
  Sha256Digest digest{};
  unsigned int length = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest.data(), &length, Sha256Algorithm(), nullptr) !=
          1 ||
      length != digest.size()) {
    CryptoUnavailable();
  }
  return digest;
}

Sha256Digest HmacSha256(std::span<const uint8_t> key, std::span<const uint8_t> message) {
  thread_local MacContext context;
  return context.Mac(key, message);
}

std::string HexString(std::span<const uint8_t> bytes) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string out;
  out.reserve(2 * bytes.size());
  for (const uint8_t b : bytes) {
    out.push_back(kDigits[b >> 4]);
    out.push_back(kDigits[b & 15]);
  }
  return out;
}

}  // namespace posecast::protocol
