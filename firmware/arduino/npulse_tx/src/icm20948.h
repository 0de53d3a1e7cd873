// npulse transmitter: InvenSense ICM-20948 driver (I2C): accelerometer and gyroscope, and the
// AK09916 magnetometer through the ICM's I2C bypass. Pure C++ over I2cBus; time is a parameter.
//
// begin(): probes 0x68 (AD0 low) then 0x69 (AD0 high) for WHO_AM_I == 0xEA (addr() tells which,
// 0 = none; every retry probes both again), bank 0, wake (PWR_MGMT_1 = 0x01: sleep off, auto clock), all axes on,
// bank 2: gyro +/-500 dps, accel +/-4 g, both DLPF on with DLPFCFG 4 (3 dB at ~24 Hz: the 100 Hz
// sampling of src/app.h averages them without aliasing motor vibration), read back; bank 0: I2C
// master off, bypass on, AK09916 WIA2 == 0x09 -> continuous mode 4 (100 Hz). read(): checks the
// device is still awake and configured, bursts ACCEL_XOUT_H..GYRO_ZOUT_L (0x2D..0x38) and the
// AK09916 ST1..ST2, scales to SI. Magnetometer: a sample counts only when ST1.DRDY = 1 (a new
// measurement) and ST2.HOFL = 0 (no magnetic overflow: counted in mag_overflows()); otherwise
// ImuReading::mag_ok is false (no value before the first sample, never the last one again).
// A failed transfer (absent IMU, NACK, timeout) or a device that lost its configuration puts the
// driver in fault; poll() retries begin() every kRetryMs.
#pragma once
#include <stdint.h>
#include "i2c.h"

namespace npulse {

struct ImuReading {
  float accel[3];  // m/s^2
  float gyro[3];   // rad/s
  float mag[3];    // µT (AK09916 axes)
  bool mag_ok;     // mag holds a new, valid AK09916 sample (DRDY = 1, HOFL = 0) from this read
};

class Icm20948 {
 public:
  static constexpr uint8_t kAddrLow = 0x68;   // AD0 low
  static constexpr uint8_t kAddrHigh = 0x69;  // AD0 high (most breakouts)
  static constexpr uint8_t kWhoAmI = 0xEA;
  static constexpr uint8_t kMagAddr = 0x0C;
  static constexpr uint32_t kRetryMs = 1000;
  static constexpr float kAccelLsbPerG = 8192.0f;    // +/-4 g
  static constexpr float kGyroLsbPerDps = 65.5f;     // +/-500 dps
  static constexpr float kMagUtPerLsb = 0.15f;

  void init(I2cBus* bus);
  bool begin();
  bool read(ImuReading& r);
  // While in fault: retry begin() when kRetryMs have passed since the last attempt.
  void poll(uint32_t now_ms);
  bool ok() const { return ok_; }
  bool mag_ok() const { return mag_ok_; }
  uint16_t failures() const { return failures_; }
  uint16_t begins() const { return begins_; }
  uint8_t addr() const { return addr_; }  // where WHO_AM_I answered at the latest begin(); 0: none
  uint16_t mag_overflows() const { return mag_hofl_; }  // samples dropped for ST2.HOFL

 private:
  bool write_reg(uint8_t reg, uint8_t v);
  bool read_regs(uint8_t reg, uint8_t* out, uint8_t n);
  bool select_bank(uint8_t b);
  void fail();
  bool configure();
  I2cBus* bus_;
  uint8_t addr_;
  bool ok_, mag_ok_, tried_;
  uint16_t failures_, begins_, mag_hofl_;
  uint32_t last_try_ms_;
};

}  // namespace npulse
