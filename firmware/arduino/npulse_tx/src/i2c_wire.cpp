#if defined(__AVR__)
#include "i2c_wire.h"

#include <Wire.h>

namespace npulse {

void WireBus::begin(uint32_t hz) {
  Wire.begin();
  Wire.setClock(hz);
  Wire.setWireTimeout(5000, true);  // 5 ms; a hung bus resets the TWI instead of blocking forever
}

bool WireBus::write(uint8_t addr7, const uint8_t* data, uint8_t n) {
  Wire.beginTransmission(addr7);
  if (Wire.write(data, n) != n) return false;
  return Wire.endTransmission(true) == 0;
}

bool WireBus::read(uint8_t addr7, uint8_t reg, uint8_t* out, uint8_t n) {
  Wire.beginTransmission(addr7);
  Wire.write(reg);
  if (Wire.endTransmission(false) != 0) return false;  // repeated START follows
  if (Wire.requestFrom(addr7, n, (uint8_t) true) != n) return false;
  for (uint8_t i = 0; i < n; ++i) {
    int c = Wire.read();
    if (c < 0) return false;
    out[i] = (uint8_t)c;
  }
  return true;
}

}  // namespace npulse
#endif  // __AVR__
