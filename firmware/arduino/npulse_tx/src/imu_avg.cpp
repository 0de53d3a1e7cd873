#include "imu_avg.h"

namespace npulse {

void ImuAverage::reset() {
  for (uint8_t i = 0; i < 3; ++i) accel_[i] = gyro_[i] = mag_[i] = 0.0f;
  n_ = n_mag_ = 0;
}

void ImuAverage::add(const ImuReading& r) {
  if (n_ == 0xFFFF) return;
  ++n_;
  for (uint8_t i = 0; i < 3; ++i) {
    accel_[i] += r.accel[i];
    gyro_[i] += r.gyro[i];
  }
  if (r.mag_ok && n_mag_ != 0xFFFF) {
    ++n_mag_;
    for (uint8_t i = 0; i < 3; ++i) mag_[i] += r.mag[i];
  }
}

bool ImuAverage::mean(ImuReading& out) const {
  if (n_ == 0) return false;
  for (uint8_t i = 0; i < 3; ++i) {
    out.accel[i] = accel_[i] / (float)n_;
    out.gyro[i] = gyro_[i] / (float)n_;
    out.mag[i] = n_mag_ ? mag_[i] / (float)n_mag_ : 0.0f;
  }
  out.mag_ok = n_mag_ != 0;
  return true;
}

}  // namespace npulse
