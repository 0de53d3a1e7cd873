// npulse Float5 (protocol/SPEC.md "Float5"): five digits S d1 d2 d3 e,
// value = sign_m * d1.d2d3 * 10^(sign_e * e); S: 1=(+m,+e) 2=(-m,+e) 3=(-m,-e) 4=(+m,-e); zero = 10000.
// Encoding rounds the float32's exact binary value to 3 significant digits, to nearest, ties to even
// (SPEC's one rule), in integer arithmetic: the same digits as Python's float5.encode of that value.
#pragma once
#include <stdint.h>

namespace npulse {

enum Float5Status : uint8_t {
  FLOAT5_OK = 0,
  FLOAT5_SATURATED = 1,  // |x| rounds above 9.99e9 -> +/-9.99e9, or 0 < |x| rounds below 1.00e-9 -> zero
  FLOAT5_INVALID = 2,    // NaN or +/-inf: digits are zero's (10000); do not send as a value
};

// Encode x into digits[0..4] (each 0..9).
Float5Status float5_encode(float x, uint8_t digits[5]);
// Decode (any S in 1..4, non-normalised mantissas accepted); false for S = 0 or 5..9 or a digit > 9.
bool float5_decode(const uint8_t digits[5], float* out);

}  // namespace npulse
