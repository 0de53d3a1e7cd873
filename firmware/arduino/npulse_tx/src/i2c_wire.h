// npulse transmitter: I2cBus on the Arduino Wire library (AVR only; blocking, with Wire's timeout).
#pragma once
#include <stdint.h>
#include "i2c.h"

namespace npulse {

class WireBus : public I2cBus {
 public:
  void begin(uint32_t hz);
  bool write(uint8_t addr7, const uint8_t* data, uint8_t n) override;
  bool read(uint8_t addr7, uint8_t reg, uint8_t* out, uint8_t n) override;
};

}  // namespace npulse
