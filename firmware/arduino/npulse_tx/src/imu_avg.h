// npulse transmitter: the mean of the IMU samples between two online readings (issue 15.10).
// Rule (firmware/README.md "Online scheme"): while the online scheme includes the local IMU, the app
// samples it every kImuSampleMs (100 Hz, the AK09916's rate; accel and gyro behind the ICM's 24 Hz
// DLPF); a reading sends the arithmetic mean of every sample since the previous online reading, per
// axis, plus one sample taken at the reading itself (so there is always at least one). Magnetometer:
// only new, valid samples (DRDY, no HOFL) count; none since the previous reading -> no mag value.
// The counts saturate at 65535 (almost 11 minutes at 100 Hz), later samples are then not added.
// Pure C++.
#pragma once
#include <stdint.h>
#include "icm20948.h"

namespace npulse {

constexpr uint32_t kImuSampleMs = 10;

class ImuAverage {
 public:
  void reset();
  void add(const ImuReading& r);
  // The mean of the samples added since reset(); false when there were none. out.mag_ok: at least
  // one magnetometer sample.
  bool mean(ImuReading& out) const;
  uint16_t samples() const { return n_; }
  uint16_t mag_samples() const { return n_mag_; }

 private:
  float accel_[3], gyro_[3], mag_[3];
  uint16_t n_, n_mag_;
};

}  // namespace npulse
