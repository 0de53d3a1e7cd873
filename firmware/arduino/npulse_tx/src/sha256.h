// SHA-256 (FIPS 180-4) and HMAC-SHA-256 (RFC 2104) in plain C++ (no Arduino.h): the primitive of the
// authenticated framing (protocol/SPEC.md Sect. 1, Authentication; protocol/auth.py). Compiles for AVR
// (round constants in flash) and natively (tests/firmware/test_auth_native.py checks it against
// Python's hashlib/hmac, FIPS 180-4 examples and the RFC 4231 HMAC vectors).
#pragma once
#include <stdint.h>

namespace npulse {

constexpr uint8_t kSha256Bytes = 32;
constexpr uint8_t kSha256Block = 64;

// Streaming SHA-256 over at most 2^32 - 1 bytes.
class Sha256 {
 public:
  void init();
  // Continue from a saved chaining state after `bytes` (a multiple of 64) already hashed.
  void init_from(const uint32_t state[8], uint32_t bytes);
  void update(const uint8_t* p, uint16_t n);
  void finish(uint8_t out[kSha256Bytes]);  // the object must be init()ed again after this
  const uint32_t* state() const { return h_; }

 private:
  uint32_t h_[8];
  uint8_t buf_[kSha256Block];
  uint32_t total_;  // bytes hashed
  uint8_t fill_;    // bytes in buf_
};

// One compression of a 64-byte block into the chaining state h.
void sha256_compress(uint32_t h[8], const uint8_t block[kSha256Block]);

// HMAC-SHA-256 with the key's ipad and opad blocks already compressed (2 compressions per short
// message instead of 4). Keys longer than 64 bytes are hashed first (RFC 2104).
struct HmacSha256Key {
  uint32_t inner[8];  // state after (K ^ ipad)
  uint32_t outer[8];  // state after (K ^ opad)
};
void hmac_sha256_prepare(HmacSha256Key& k, const uint8_t* key, uint16_t key_len);
void hmac_sha256(const HmacSha256Key& k, const uint8_t* msg, uint16_t n, uint8_t out[kSha256Bytes]);

}  // namespace npulse
