#if defined(__AVR__)
#include "i2c_wire.h"

#include <Arduino.h>
#include <Wire.h>

namespace npulse {

// Wire's twi_init() (in Wire.begin() and in the reset after a timeout) turns on the AVR's internal
// pull-ups on SDA/SCL (pins 20/21), which pull the bus to 5 V: a 3.3 V ICM-20948 breakout must not
// see that. The bus relies on external pull-ups to 3.3 V (firmware/README.md, wiring); these clear
// the port bits again (TWI keeps driving the pins).
static void internal_pullups_off() {
  digitalWrite(SDA, LOW);
  digitalWrite(SCL, LOW);
}

void WireBus::begin(uint32_t hz) {
  Wire.begin();
  internal_pullups_off();
  Wire.setClock(hz);
  Wire.setWireTimeout(5000, true);  // 5 ms; a hung bus resets the TWI instead of blocking forever
}

// after a failed transfer: a timeout reset re-ran twi_init() (pull-ups on again)
static bool checked(bool ok) {
  if (!ok && Wire.getWireTimeoutFlag()) {
    Wire.clearWireTimeoutFlag();
    internal_pullups_off();
  }
  return ok;
}

bool WireBus::write(uint8_t addr7, const uint8_t* data, uint8_t n) {
  Wire.beginTransmission(addr7);
  if (Wire.write(data, n) != n) return false;
  return checked(Wire.endTransmission(true) == 0);
}

bool WireBus::read(uint8_t addr7, uint8_t reg, uint8_t* out, uint8_t n) {
  Wire.beginTransmission(addr7);
  Wire.write(reg);
  if (!checked(Wire.endTransmission(false) == 0)) return false;  // repeated START follows
  if (!checked(Wire.requestFrom(addr7, n, (uint8_t) true) == n)) return false;
  for (uint8_t i = 0; i < n; ++i) {
    int c = Wire.read();
    if (c < 0) return false;
    out[i] = (uint8_t)c;
  }
  return true;
}

}  // namespace npulse
#endif  // __AVR__
