#include "sha256.h"

#include <string.h>

#if defined(__AVR__)
#include <avr/pgmspace.h>
#define SHA_K(i) pgm_read_dword(&kK[i])
#define SHA_PROGMEM PROGMEM
#else
#define SHA_K(i) (kK[i])
#define SHA_PROGMEM
#endif

namespace npulse {

// FIPS 180-4 Sect. 4.2.2: the first 32 bits of the fractional parts of the cube roots of the first 64 primes
static const uint32_t kK[64] SHA_PROGMEM = {
    0x428a2f98UL, 0x71374491UL, 0xb5c0fbcfUL, 0xe9b5dba5UL, 0x3956c25bUL, 0x59f111f1UL, 0x923f82a4UL, 0xab1c5ed5UL,
    0xd807aa98UL, 0x12835b01UL, 0x243185beUL, 0x550c7dc3UL, 0x72be5d74UL, 0x80deb1feUL, 0x9bdc06a7UL, 0xc19bf174UL,
    0xe49b69c1UL, 0xefbe4786UL, 0x0fc19dc6UL, 0x240ca1ccUL, 0x2de92c6fUL, 0x4a7484aaUL, 0x5cb0a9dcUL, 0x76f988daUL,
    0x983e5152UL, 0xa831c66dUL, 0xb00327c8UL, 0xbf597fc7UL, 0xc6e00bf3UL, 0xd5a79147UL, 0x06ca6351UL, 0x14292967UL,
    0x27b70a85UL, 0x2e1b2138UL, 0x4d2c6dfcUL, 0x53380d13UL, 0x650a7354UL, 0x766a0abbUL, 0x81c2c92eUL, 0x92722c85UL,
    0xa2bfe8a1UL, 0xa81a664bUL, 0xc24b8b70UL, 0xc76c51a3UL, 0xd192e819UL, 0xd6990624UL, 0xf40e3585UL, 0x106aa070UL,
    0x19a4c116UL, 0x1e376c08UL, 0x2748774cUL, 0x34b0bcb5UL, 0x391c0cb3UL, 0x4ed8aa4aUL, 0x5b9cca4fUL, 0x682e6ff3UL,
    0x748f82eeUL, 0x78a5636fUL, 0x84c87814UL, 0x8cc70208UL, 0x90befffaUL, 0xa4506cebUL, 0xbef9a3f7UL, 0xc67178f2UL,
};

// Sect. 5.3.3: the initial hash value
static const uint32_t kH0[8] = {0x6a09e667UL, 0xbb67ae85UL, 0x3c6ef372UL, 0xa54ff53aUL,
                                0x510e527fUL, 0x9b05688cUL, 0x1f83d9abUL, 0x5be0cd19UL};

static inline uint32_t rotr(uint32_t x, uint8_t n) { return (x >> n) | (x << (32 - n)); }

// Sect. 6.2.2, with the message schedule W kept as a rolling window of 16 words (64 bytes of RAM)
__attribute__((optimize("O2"))) void sha256_compress(uint32_t h[8], const uint8_t block[kSha256Block]) {
  uint32_t w[16];
  for (uint8_t i = 0; i < 16; ++i)
    w[i] = ((uint32_t)block[4 * i] << 24) | ((uint32_t)block[4 * i + 1] << 16) | ((uint32_t)block[4 * i + 2] << 8) |
           (uint32_t)block[4 * i + 3];
  uint32_t a = h[0], b = h[1], c = h[2], d = h[3], e = h[4], f = h[5], g = h[6], hh = h[7];
  for (uint8_t t = 0; t < 64; ++t) {
    uint32_t wt;
    if (t < 16) {
      wt = w[t];
    } else {
      const uint32_t w15 = w[(t - 15) & 15], w2 = w[(t - 2) & 15];
      const uint32_t s0 = rotr(w15, 7) ^ rotr(w15, 18) ^ (w15 >> 3);
      const uint32_t s1 = rotr(w2, 17) ^ rotr(w2, 19) ^ (w2 >> 10);
      wt = w[t & 15] = w[t & 15] + s0 + w[(t - 7) & 15] + s1;
    }
    const uint32_t t1 = hh + (rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25)) + ((e & f) ^ (~e & g)) + SHA_K(t) + wt;
    const uint32_t t2 = (rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22)) + ((a & b) ^ (a & c) ^ (b & c));
    hh = g;
    g = f;
    f = e;
    e = d + t1;
    d = c;
    c = b;
    b = a;
    a = t1 + t2;
  }
  h[0] += a;
  h[1] += b;
  h[2] += c;
  h[3] += d;
  h[4] += e;
  h[5] += f;
  h[6] += g;
  h[7] += hh;
}

void Sha256::init() { init_from(kH0, 0); }

void Sha256::init_from(const uint32_t state[8], uint32_t bytes) {
  for (uint8_t i = 0; i < 8; ++i) h_[i] = state[i];
  total_ = bytes;
  fill_ = 0;
}

void Sha256::update(const uint8_t* p, uint16_t n) {
  while (n--) {
    buf_[fill_++] = *p++;
    ++total_;
    if (fill_ == kSha256Block) {
      sha256_compress(h_, buf_);
      fill_ = 0;
    }
  }
}

// Sect. 5.1.1: 0x80, zeros, the length in bits as 64 bits big-endian
void Sha256::finish(uint8_t out[kSha256Bytes]) {
  const uint32_t bits_hi = total_ >> 29, bits_lo = total_ << 3;
  buf_[fill_++] = 0x80;
  if (fill_ > kSha256Block - 8) {
    while (fill_ < kSha256Block) buf_[fill_++] = 0;
    sha256_compress(h_, buf_);
    fill_ = 0;
  }
  while (fill_ < kSha256Block - 8) buf_[fill_++] = 0;
  for (uint8_t i = 0; i < 4; ++i) {
    buf_[56 + i] = (uint8_t)(bits_hi >> (24 - 8 * i));
    buf_[60 + i] = (uint8_t)(bits_lo >> (24 - 8 * i));
  }
  sha256_compress(h_, buf_);
  for (uint8_t i = 0; i < 8; ++i)
    for (uint8_t j = 0; j < 4; ++j) out[4 * i + j] = (uint8_t)(h_[i] >> (24 - 8 * j));
  fill_ = 0;
}

void hmac_sha256_prepare(HmacSha256Key& k, const uint8_t* key, uint16_t key_len) {
  uint8_t block[kSha256Block];
  memset(block, 0, sizeof block);
  if (key_len > kSha256Block) {
    Sha256 s;
    s.init();
    s.update(key, key_len);
    s.finish(block);
  } else {
    memcpy(block, key, key_len);
  }
  for (uint8_t i = 0; i < kSha256Block; ++i) block[i] ^= 0x36;
  for (uint8_t i = 0; i < 8; ++i) k.inner[i] = kH0[i];
  sha256_compress(k.inner, block);
  for (uint8_t i = 0; i < kSha256Block; ++i) block[i] ^= (uint8_t)(0x36 ^ 0x5c);
  for (uint8_t i = 0; i < 8; ++i) k.outer[i] = kH0[i];
  sha256_compress(k.outer, block);
  memset(block, 0, sizeof block);
}

void hmac_sha256(const HmacSha256Key& k, const uint8_t* msg, uint16_t n, uint8_t out[kSha256Bytes]) {
  Sha256 s;
  s.init_from(k.inner, kSha256Block);
  s.update(msg, n);
  s.finish(out);
  s.init_from(k.outer, kSha256Block);
  s.update(out, kSha256Bytes);
  s.finish(out);
}

}  // namespace npulse
