#include "icm20948.h"

namespace npulse {

namespace {
// bank 0
constexpr uint8_t WHO_AM_I = 0x00, USER_CTRL = 0x03, PWR_MGMT_1 = 0x06, PWR_MGMT_2 = 0x07,
                  INT_PIN_CFG = 0x0F, ACCEL_XOUT_H = 0x2D;
// bank 2
constexpr uint8_t GYRO_CONFIG_1 = 0x01, ACCEL_CONFIG = 0x14;
constexpr uint8_t REG_BANK_SEL = 0x7F;
// DLPFCFG 4 (bits 5:3): gyro 3 dB at 23.9 Hz, accel 23.9 Hz (ICM-20948 datasheet, tables 16/18)
constexpr uint8_t kDlpfCfg = 4;
constexpr uint8_t kGyroConfig = (kDlpfCfg << 3) | (1 << 1) | 1;   // FS_SEL 1 (+/-500 dps), FCHOICE 1
constexpr uint8_t kAccelConfig = (kDlpfCfg << 3) | (1 << 1) | 1;  // FS_SEL 1 (+/-4 g), FCHOICE 1
constexpr uint8_t kPwr1 = 0x01;                 // sleep off, auto clock
// AK09916
constexpr uint8_t AK_WIA2 = 0x01, AK_ST1 = 0x10, AK_CNTL2 = 0x31;
constexpr uint8_t kAkDrdy = 0x01;  // ST1: data ready
constexpr uint8_t kAkHofl = 0x08;  // ST2: magnetic sensor overflow
constexpr uint8_t kAkMode = 0x08;  // continuous measurement mode 4 (100 Hz)

constexpr float kG = 9.80665f;
constexpr float kDegToRad = 0.017453292519943295f;

inline int16_t be16(const uint8_t* p) { return (int16_t)(((uint16_t)p[0] << 8) | p[1]); }
inline int16_t le16(const uint8_t* p) { return (int16_t)(((uint16_t)p[1] << 8) | p[0]); }
}  // namespace

void Icm20948::init(I2cBus* bus) {
  bus_ = bus;
  addr_ = 0;
  ok_ = mag_ok_ = tried_ = false;
  failures_ = begins_ = mag_hofl_ = 0;
  last_try_ms_ = 0;
}

bool Icm20948::write_reg(uint8_t reg, uint8_t v) {
  uint8_t b[2] = {reg, v};
  return bus_->write(addr_, b, 2);
}

bool Icm20948::read_regs(uint8_t reg, uint8_t* out, uint8_t n) { return bus_->read(addr_, reg, out, n); }

bool Icm20948::select_bank(uint8_t b) { return write_reg(REG_BANK_SEL, (uint8_t)(b << 4)); }

void Icm20948::fail() {
  if (ok_) ++failures_;
  ok_ = false;
}

bool Icm20948::begin() {
  ++begins_;
  ok_ = false;
  mag_ok_ = false;
  static const uint8_t kAddrs[2] = {kAddrLow, kAddrHigh};
  for (uint8_t i = 0; i < 2; ++i) {
    addr_ = kAddrs[i];
    uint8_t v = 0;
    if (select_bank(0) && read_regs(WHO_AM_I, &v, 1) && v == kWhoAmI) return configure();
  }
  addr_ = 0;
  return false;
}

bool Icm20948::configure() {
  uint8_t v = 0;
  if (!write_reg(PWR_MGMT_1, kPwr1) || !write_reg(PWR_MGMT_2, 0x00)) return false;
  uint8_t g = 0, a = 0;
  if (!select_bank(2) || !write_reg(GYRO_CONFIG_1, kGyroConfig) || !write_reg(ACCEL_CONFIG, kAccelConfig) ||
      !read_regs(GYRO_CONFIG_1, &g, 1) || !read_regs(ACCEL_CONFIG, &a, 1) || !select_bank(0))
    return false;
  if (g != kGyroConfig || a != kAccelConfig) return false;
  if (!write_reg(USER_CTRL, 0x00) || !write_reg(INT_PIN_CFG, 0x02)) return false;  // bypass to AK09916
  if (!read_regs(PWR_MGMT_1, &v, 1) || v != kPwr1) return false;
  ok_ = true;
  uint8_t wia = 0;
  uint8_t cmd[2] = {AK_CNTL2, kAkMode};
  mag_ok_ = bus_->read(kMagAddr, AK_WIA2, &wia, 1) && wia == 0x09 && bus_->write(kMagAddr, cmd, 2);
  return true;
}

bool Icm20948::read(ImuReading& r) {
  r.mag_ok = false;
  if (!ok_) return false;
  uint8_t b[12];
  // still awake and in bank 0 with our configuration? (a power glitch resets it to sleep)
  if (!read_regs(PWR_MGMT_1, b, 1) || b[0] != kPwr1) {
    fail();
    return false;
  }
  if (!read_regs(ACCEL_XOUT_H, b, 12)) {
    fail();
    return false;
  }
  for (uint8_t i = 0; i < 3; ++i) {
    r.accel[i] = (float)be16(b + 2 * i) * (kG / kAccelLsbPerG);
    r.gyro[i] = (float)be16(b + 6 + 2 * i) * (kDegToRad / kGyroLsbPerDps);
  }
  if (mag_ok_) {
    uint8_t m[9];  // ST1, HXL..HZH, TMPS, ST2 (reading ST2 releases the data registers)
    if (bus_->read(kMagAddr, AK_ST1, m, 9)) {
      if ((m[0] & kAkDrdy) && (m[8] & kAkHofl)) {
        ++mag_hofl_;  // overflow: the sample is not a measurement
      } else if (m[0] & kAkDrdy) {
        for (uint8_t i = 0; i < 3; ++i) r.mag[i] = (float)le16(m + 1 + 2 * i) * kMagUtPerLsb;
        r.mag_ok = true;
      }
    } else {
      mag_ok_ = false;  // retried with the next begin()
    }
  }
  if (!r.mag_ok)
    for (uint8_t i = 0; i < 3; ++i) r.mag[i] = 0.0f;  // not a value (mag_ok false)
  return true;
}

void Icm20948::poll(uint32_t now_ms) {
  if (ok_ && mag_ok_) return;
  if (tried_ && (uint32_t)(now_ms - last_try_ms_) < kRetryMs) return;
  tried_ = true;
  last_try_ms_ = now_ms;
  begin();
}

}  // namespace npulse
