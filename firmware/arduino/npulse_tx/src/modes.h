// npulse transmitter: messages and modes (protocol/SPEC.md Sect. 3) -> per-LED symbol lists.
// Pure C++ (no Arduino.h).
#pragma once
#include <stdint.h>
#include "float5.h"
#include "timeline.h"

namespace npulse {

// Mode 1 value: `sensor axis S d d d e` on all LEDs. Returns the Float5 status (INVALID: the value is
// not finite, i.e. unavailable: tx untouched, nothing to send).
Float5Status build_mode1_value(Transmission& tx, const LinkParams& link, uint8_t sensor, uint8_t axis,
                               float value);
// Mode 2 value: LEDs 1..3 `axis S d d d e` for x, y, z; LED 4 `sensor`. Unavailable rule (SPEC
// Sect. 3): a component that is not finite (NaN: unavailable, or +/-inf) is not sent, its LED stays
// dark. Returns the worst status of the components sent; FLOAT5_INVALID when none is finite (tx
// then holds nothing: do not submit it).
Float5Status build_mode2_value(Transmission& tx, const LinkParams& link, uint8_t sensor,
                               const float xyz[3]);
// Mode 3: LED k sends its LED-ID symbol.
void build_mode3(Transmission& tx, const LinkParams& link);
// Predefined message symbols: mode 1: syms[0] on all LEDs; mode 2: syms[k] on LED k (k < n).
void build_predefined(Transmission& tx, const LinkParams& link, uint8_t mode, const uint8_t* syms,
                      uint8_t n);
// Text (letters A-Z, case-insensitive; other characters are skipped) on all LEDs (mode 1).
void build_text(Transmission& tx, const LinkParams& link, const char* text);
// Digit -> symbol (d in 0..9).
uint8_t digit_symbol(uint8_t d);

}  // namespace npulse
