// The one crypto wrapper (protocol/crypto.h) against FIPS 180-4 / NIST and RFC 4231 vectors.
#include "protocol/crypto.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace posecast::protocol {
namespace {

std::vector<uint8_t> Bytes(const std::string& s) {
  return std::vector<uint8_t>(s.begin(), s.end());
}
std::vector<uint8_t> Repeat(uint8_t b, size_t n) { return std::vector<uint8_t>(n, b); }
std::vector<uint8_t> Unhex(const std::string& hex) {
  std::vector<uint8_t> out;
  for (size_t i = 0; i + 1 < hex.size(); i += 2) {
    out.push_back(static_cast<uint8_t>(std::stoi(hex.substr(i, 2), nullptr, 16)));
  }
  return out;
}

TEST(Crypto, Sha256KnownVectors) {
  EXPECT_EQ(HexString(Sha256(Bytes("abc"))),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(HexString(Sha256({})),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(HexString(Sha256(Bytes("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"))),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(HexString(Sha256(Repeat('a', 1000000))),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

// RFC 4231 test cases 1-4, 6 and 7 (5 is a truncated output).
TEST(Crypto, HmacSha256Rfc4231) {
  EXPECT_EQ(HexString(HmacSha256(Repeat(0x0b, 20), Bytes("Hi There"))),
            "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7");
  EXPECT_EQ(HexString(HmacSha256(Bytes("Jefe"), Bytes("what do ya want for nothing?"))),
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843");
  EXPECT_EQ(HexString(HmacSha256(Repeat(0xaa, 20), Repeat(0xdd, 50))),
            "773ea91e36800e46854db8ebd09181a72959098b3ef8c122d9635514ced565fe");
  EXPECT_EQ(HexString(HmacSha256(Unhex("0102030405060708090a0b0c0d0e0f10111213141516171819"),
                                 Repeat(0xcd, 50))),
            "82558a389a443c0ea4cc819899f2083a85f0faa3e578f8077a2e3ff46729665b");
  EXPECT_EQ(HexString(HmacSha256(Repeat(0xaa, 131),
                                 Bytes("Test Using Larger Than Block-Size Key - Hash Key First"))),
            "60e431591ee0b67f0d8a26aacbf5b77f8e0bc6213728c5140546040f0ee37f54");
  EXPECT_EQ(HexString(HmacSha256(
                Repeat(0xaa, 131),
                Bytes("This is a test using a larger than block-size key and a larger than "
                      "block-size data. The key needs to be hashed before being used by the "
                      "HMAC algorithm."))),
            "9b09ffa71b942fcb27635fbcd5b0e944bfdc63644f0713938a7f51535c3a35e2");
}

// The daemon's case: a 32-byte secret and a short message; an empty key and message are valid.
TEST(Crypto, HmacSha256EdgeCases) {
  const Sha256Digest a = HmacSha256(Repeat(7, 32), Bytes("C12345678abcd"));
  EXPECT_EQ(a, HmacSha256(Repeat(7, 32), Bytes("C12345678abcd")));
  EXPECT_NE(a, HmacSha256(Repeat(8, 32), Bytes("C12345678abcd")));
  EXPECT_NE(a, HmacSha256(Repeat(7, 32), Bytes("C12345678abce")));
  EXPECT_EQ(HexString(HmacSha256({}, {})),
            "b613679a0814d9ec772f95d778c35fc5ff1697c493715653c6c712144292c5ad");
}

TEST(Crypto, HexString) {
  EXPECT_EQ(HexString({}), "");
  const std::vector<uint8_t> bytes = {0x00, 0x0f, 0xa0, 0xff};
  EXPECT_EQ(HexString(bytes), "000fa0ff");
}

}  // namespace
}  // namespace posecast::protocol
