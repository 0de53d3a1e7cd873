#include "float5.h"

namespace npulse {

// 10^0 .. 10^10 are exact in binary32 (5^10 < 2^24).
static const float kPow10[11] = {1e0f, 1e1f, 1e2f, 1e3f, 1e4f, 1e5f,
                                 1e6f, 1e7f, 1e8f, 1e9f, 1e10f};

// round(a * 10^(2 - e)) for a > 0, e in -10..10, with at most two roundings of the product.
static uint32_t scaled_mantissa(float a, int8_t e) {
  int8_t k = (int8_t)(2 - e);
  float v;
  if (k >= 0) {
    v = k > 10 ? a * kPow10[10] * kPow10[k - 10] : a * kPow10[k];
  } else {
    v = a / kPow10[-k];
  }
  if (v >= 4.0e9f) return 0xFFFFFFFFUL;
  return (uint32_t)(v + 0.5f);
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
  if (x != x) return FLOAT5_INVALID;  // NaN
  bool neg = x < 0.0f;
  float a = neg ? -x : x;
  if (a > 3.4028235e38f) return FLOAT5_INVALID;  // inf (FLT_MAX itself is finite)
  if (a == 0.0f) return FLOAT5_OK;
  if (a >= 9.995e9f) {  // rounds to >= 1.00e10: saturate (cheap early test; exact check below)
    put(d, neg, 999, 9);
    return FLOAT5_SATURATED;
  }
  if (a < 0.9e-9f) {  // certainly below 1.00e-9 after rounding
    return FLOAT5_SATURATED;
  }
  // decimal exponent estimate: largest e with 10^e <= a (exact powers for e >= 0)
  int8_t e = 0;
  if (a >= 1.0f) {
    while (e < 10 && a >= kPow10[e + 1]) ++e;
  } else {
    while (e > -10 && a * kPow10[-e] < 1.0f) --e;
  }
  uint32_t m = scaled_mantissa(a, e);
  if (m >= 1000) {  // rounding carried into the next decade (9.995 -> 10.0), or e was low
    ++e;
    m = scaled_mantissa(a, e);
  } else if (m < 100) {
    --e;
    m = scaled_mantissa(a, e);
  }
  if (m >= 1000) { ++e; m = 100; }
  if (e > 9) {
    put(d, neg, 999, 9);
    return FLOAT5_SATURATED;
  }
  if (e < -9) {
    return FLOAT5_SATURATED;  // zero
  }
  put(d, neg, (uint16_t)m, e);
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
