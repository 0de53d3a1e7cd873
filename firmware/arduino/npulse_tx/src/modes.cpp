#include "modes.h"

namespace npulse {

uint8_t digit_symbol(uint8_t d) { return cb::kDigitSymbol[d > 9 ? 0 : d]; }

static void float5_symbols(const uint8_t digits[5], uint8_t* out) {
  for (uint8_t i = 0; i < 5; ++i) out[i] = digit_symbol(digits[i]);
}

Float5Status build_mode1_value(Transmission& tx, const LinkParams& link, uint8_t sensor, uint8_t axis,
                               float value) {
  uint8_t digits[5];
  Float5Status st = float5_encode(value, digits);
  if (st == FLOAT5_INVALID) return st;
  uint8_t syms[7];
  syms[0] = digit_symbol(sensor);
  syms[1] = digit_symbol(axis);
  float5_symbols(digits, syms + 2);
  tx_clear(tx, link);
  tx_set_all(tx, syms, 7);
  return st;
}

Float5Status build_mode2_value(Transmission& tx, const LinkParams& link, uint8_t sensor,
                               const float xyz[3]) {
  static_assert(kLeds >= 4, "mode 2 needs 4 LEDs");
  Float5Status worst = FLOAT5_OK;
  uint8_t sent = 0;
  tx_clear(tx, link);
  for (uint8_t k = 0; k < 3; ++k) {
    uint8_t digits[5];
    Float5Status st = float5_encode(xyz[k], digits);
    if (st == FLOAT5_INVALID) continue;  // unavailable: this axis's LED stays dark
    if (st > worst) worst = st;
    ++sent;
    uint8_t syms[6];
    syms[0] = digit_symbol((uint8_t)(k + 1));  // axis codes 1..3 = x, y, z
    float5_symbols(digits, syms + 1);
    tx_set_led(tx, k, syms, 6);
  }
  if (!sent) {  // nothing to send
    tx_clear(tx, link);
    return FLOAT5_INVALID;
  }
  uint8_t s = digit_symbol(sensor);
  tx_set_led(tx, 3, &s, 1);
  return worst;
}

void build_mode3(Transmission& tx, const LinkParams& link) {
  tx_clear(tx, link);
  for (uint8_t k = 0; k < kLeds; ++k) {
    uint8_t s = cb::kLedIdSymbol[k];
    tx_set_led(tx, k, &s, 1);
  }
}

void build_predefined(Transmission& tx, const LinkParams& link, uint8_t mode, const uint8_t* syms,
                      uint8_t n) {
  tx_clear(tx, link);
  if (n == 0) return;
  if (mode == 2) {
    for (uint8_t k = 0; k < kLeds && k < n; ++k) tx_set_led(tx, k, &syms[k], 1);
  } else {
    tx_set_all(tx, syms, 1);
  }
}

static_assert(cb::SYM_LETTER_Z - cb::SYM_LETTER_A == 25, "letters must be contiguous");

void build_text(Transmission& tx, const LinkParams& link, const char* text) {
  uint8_t syms[kMaxSymbols];
  uint8_t n = 0;
  for (const char* c = text; *c && n < kMaxSymbols; ++c) {
    char ch = *c;
    if (ch >= 'a' && ch <= 'z') ch = (char)(ch - 'a' + 'A');
    if (ch < 'A' || ch > 'Z') continue;
    syms[n++] = (uint8_t)(cb::SYM_LETTER_A + (ch - 'A'));
  }
  tx_clear(tx, link);
  tx_set_all(tx, syms, n);
}

}  // namespace npulse
