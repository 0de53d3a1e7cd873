// npulse transmitter: the I2C bus as the drivers see it (pure C++; src/i2c_wire.cpp implements it
// with the Arduino Wire library, the native tests with a register model).
#pragma once
#include <stdint.h>

namespace npulse {

class I2cBus {
 public:
  // One transaction: START, SLA+W, the n bytes, STOP. False on NACK or timeout.
  virtual bool write(uint8_t addr7, const uint8_t* data, uint8_t n) = 0;
  // START, SLA+W, reg, repeated START, SLA+R, n bytes, STOP. False on NACK, timeout or a short read.
  virtual bool read(uint8_t addr7, uint8_t reg, uint8_t* out, uint8_t n) = 0;

 protected:
  ~I2cBus() {}
};

}  // namespace npulse
