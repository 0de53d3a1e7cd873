#include "float5.h"

#include <string.h>

namespace npulse {

// 10^0 .. 10^10 are exact in binary32 (5^10 < 2^24); used by the decoder only.
static const float kPow10[11] = {1e0f, 1e1f, 1e2f, 1e3f, 1e4f, 1e5f,
                                 1e6f, 1e7f, 1e8f, 1e9f, 1e10f};

static uint64_t pow10u(uint8_t n) {
  uint64_t p = 1;
  while (n--) p *= 10;
  return p;
}

// The exact value of a finite, positive float32 in the range handled here: m * 2^k, m < 2^24.
struct Exact {
  uint32_t m;
  int16_t k;
};

// round(a / 10^q) for a = m * 2^k, to nearest, ties to even, in exact integer arithmetic:
// a / 10^q = num / den with num = m * 2^max(k,0) * 10^max(-q,0), den = 2^max(-k,0) * 10^max(q,0).
// Range used (a in [2^-30, 2^34), q in -12..9): num < 2^24 * 10^12 < 2^64, den <= 2^53. The
// quotient is found bit by bit (no 64-bit division: short on the AVR); a quotient of 2^16 or more
// returns 0xFFFFFFFF (the caller only needs to know it is >= 1000).
static uint32_t round_scaled(const Exact& a, int8_t q) {
  uint64_t num = a.m, den = 1;
  if (a.k >= 0) num <<= a.k; else den <<= -a.k;
  if (q >= 0) den *= pow10u((uint8_t)q); else num *= pow10u((uint8_t)-q);
  if ((num >> 16) >= den) return 0xFFFFFFFFUL;
  uint32_t n = 0;
  for (int8_t i = 15; i >= 0; --i) {
    if ((num >> i) >= den) {  // num >= den * 2^i (den * 2^i <= num: no overflow)
      num -= den << i;
      n |= (uint32_t)1 << i;
    }
  }
  // num is now the remainder r < den: round up when 2r > den, or 2r == den and n is odd
  const uint64_t rest = den - num;
  if (num > rest || (num == rest && (n & 1))) ++n;
  return n;
}

static void put(uint8_t d[5], bool neg, uint16_t m, int8_t e) {
  bool eneg = e < 0;
  d[0] = neg ? (eneg ? 3 : 2) : (eneg ? 4 : 1);
  d[1] = (uint8_t)(m / 100);
  d[2] = (uint8_t)((m / 10) % 10);
  d[3] = (uint8_t)(m % 10);
  d[4] = (uint8_t)(eneg ? -e : e);
}

Float5Status float5_encode(float x, uint8_t d[5]) {
  d[0] = 1; d[1] = 0; d[2] = 0; d[3] = 0; d[4] = 0;
  uint32_t bits;
  memcpy(&bits, &x, 4);
  const bool neg = (bits >> 31) != 0;
  const uint16_t be = (uint16_t)((bits >> 23) & 0xFF);
  const uint32_t frac = bits & 0x7FFFFFUL;
  if (be == 0xFF) return FLOAT5_INVALID;  // NaN, +/-inf
  if (be == 0 && frac == 0) return FLOAT5_OK;  // +/-0
  // Coarse range tests on the binary exponent (a = 1.f * 2^(be - 127)); exact decisions below.
  // a < 2^-30 (9.31e-10) rounds below 1.00e-9 at any rounding; a >= 2^34 (1.72e10) above 9.99e9.
  if (be < 127 - 30) return FLOAT5_SATURATED;  // zero (also every subnormal)
  if (be >= 127 + 34) {
    put(d, neg, 999, 9);
    return FLOAT5_SATURATED;
  }
  Exact a;
  a.m = frac | 0x800000UL;
  a.k = (int16_t)(be - 150);
  // decimal exponent estimate from the binary one: floor(log10(2^(be-127))) = floor(b * 0.30103)
  const int16_t b2 = (int16_t)(be - 127);
  int8_t e = (int8_t)(((int32_t)b2 * 1233) >> 12);  // 1233/4096 = 0.30103; floor for negative b2 too
  // mantissa N = round(a / 10^(e-2)) must end in 100..999; a carry to 1000 means the next decade
  uint32_t n = round_scaled(a, (int8_t)(e - 2));
  while (n >= 1000) {
    ++e;
    n = round_scaled(a, (int8_t)(e - 2));
  }
  while (n < 100) {
    --e;
    n = round_scaled(a, (int8_t)(e - 2));
  }
  if (n >= 1000) {  // a rounded up into the decade again (cannot happen after the loops, but exact)
    ++e;
    n = 100;
  }
  if (e > 9) {
    put(d, neg, 999, 9);
    return FLOAT5_SATURATED;
  }
  if (e < -9) return FLOAT5_SATURATED;  // zero
  put(d, neg, (uint16_t)n, e);
  return FLOAT5_OK;
}

bool float5_decode(const uint8_t d[5], float* out) {
  for (uint8_t i = 0; i < 5; ++i)
    if (d[i] > 9) return false;
  if (d[0] < 1 || d[0] > 4) return false;
  bool mneg = d[0] == 2 || d[0] == 3;
  bool eneg = d[0] == 3 || d[0] == 4;
  float m = (float)(d[1] * 100 + d[2] * 10 + d[3]);
  int8_t k = (int8_t)((eneg ? -(int8_t)d[4] : (int8_t)d[4]) - 2);  // value = m * 10^k
  float v = k >= 0 ? m * kPow10[k] : (k >= -10 ? m / kPow10[-k] : m / kPow10[10] / kPow10[-10 - k]);
  *out = mneg ? -v : v;
  return true;
}

}  // namespace npulse
