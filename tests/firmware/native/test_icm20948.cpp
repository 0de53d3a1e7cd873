#include <cmath>
#include "app.h"
#include "icm20948.h"
#include "model_bus.h"
#include "modes.h"
#include "testing.h"

using namespace npulse;

TEST(icm_begin_configures_and_reads_si_values) {
  ModelBus bus;
  bus.m.accel[0] = 1.5; bus.m.accel[1] = -2.25; bus.m.accel[2] = 9.80665;
  bus.m.gyro[0] = 0.5; bus.m.gyro[1] = -1.0; bus.m.gyro[2] = 0.01;
  bus.m.mag[0] = 25.0; bus.m.mag[1] = -40.5; bus.m.mag[2] = 12.3;
  Icm20948 imu;
  imu.init(&bus);
  CHECK(imu.begin());
  CHECK(imu.ok());
  CHECK(imu.mag_ok());
  CHECK_EQ(icm_model_peek(&bus.m, 0, 0x06), 0x01);  // awake
  CHECK_EQ(icm_model_peek(&bus.m, 2, 0x01) >> 1 & 3, 1);  // +/-500 dps
  CHECK_EQ(icm_model_peek(&bus.m, 2, 0x14) >> 1 & 3, 1);  // +/-4 g
  CHECK_EQ(icm_model_peek(&bus.m, 0, 0x7F), 0x00);  // left in bank 0
  ImuReading r;
  CHECK(imu.read(r));
  CHECK(r.mag_ok);
  const double a_lsb = 9.80665 / 8192, g_lsb = 3.14159265358979 / 180 / 65.5;
  for (int i = 0; i < 3; ++i) {
    CHECK(std::fabs(r.accel[i] - bus.m.accel[i]) <= a_lsb);
    CHECK(std::fabs(r.gyro[i] - bus.m.gyro[i]) <= g_lsb);
    CHECK(std::fabs(r.mag[i] - bus.m.mag[i]) <= 0.15);
  }
}

TEST(icm_saturates_at_full_scale) {
  ModelBus bus;
  bus.m.accel[0] = 100.0;  // > 4 g
  Icm20948 imu;
  imu.init(&bus);
  CHECK(imu.begin());
  ImuReading r;
  CHECK(imu.read(r));
  CHECK(std::fabs(r.accel[0] - 32767 * 9.80665 / 8192) < 1e-3);
}

TEST(icm_absent_wrong_id_and_recovery) {
  ModelBus bus;
  Icm20948 imu;
  imu.init(&bus);
  bus.m.present = 0;
  CHECK(!imu.begin());
  CHECK(!imu.ok());
  ImuReading r;
  CHECK(!imu.read(r));
  // poll retries once per kRetryMs
  int before = bus.transfers;
  imu.poll(0);
  int after_first = bus.transfers;
  CHECK(after_first > before);
  imu.poll(500);
  CHECK_EQ(bus.transfers, after_first);
  bus.m.present = 1;
  imu.poll(999);
  CHECK(!imu.ok());
  imu.poll(1000);
  CHECK(imu.ok());
  CHECK(imu.read(r));
  // stops answering: fault, counted once
  bus.m.present = 0;
  CHECK(!imu.read(r));
  CHECK(!imu.ok());
  CHECK_EQ(imu.failures(), 1);
  // a device that reset itself (asleep again) is reconfigured by the next begin
  bus.m.present = 1;
  imu.poll(5000);
  CHECK(imu.ok());
  uint8_t reset[2] = {0x06, 0x80};
  CHECK(bus.write(0x68, reset, 2));
  CHECK(!imu.read(r));
  imu.poll(7000);
  CHECK(imu.read(r));
  // another chip at the address
  ModelBus other;
  other.m.regs[0][0] = 0x71;
  Icm20948 imu2;
  imu2.init(&other);
  CHECK(!imu2.begin());
}

TEST(icm_without_magnetometer) {
  ModelBus bus;
  Icm20948 imu;
  imu.init(&bus);
  bus.m.ak[0x01] = 0x00;  // AK09916 does not identify
  CHECK(imu.begin());
  CHECK(imu.ok());
  CHECK(!imu.mag_ok());
  ImuReading r;
  CHECK(imu.read(r));
  CHECK(!r.mag_ok);
}

namespace {
struct Bytes {
  std::vector<uint8_t> b;
};
uint8_t rd(uint16_t a, const void* ctx) {
  const Bytes* x = (const Bytes*)ctx;
  return a < x->b.size() ? x->b[a] : 0xFF;
}
Bytes make_script(const std::vector<uint8_t>& rec) {
  Bytes s;
  s.b = {'N', 'P', 1, 0, (uint8_t)rec.size()};
  s.b.insert(s.b.end(), rec.begin(), rec.end());
  uint16_t crc = 0xFFFF;
  for (uint8_t c : s.b) crc = crc16_ccitt(crc, c);
  s.b.push_back((uint8_t)crc);
  s.b.push_back((uint8_t)(crc >> 8));
  return s;
}
std::vector<uint8_t> led(const Transmission& tx, int l) {
  return std::vector<uint8_t>(tx.sym[l], tx.sym[l] + tx.n[l]);
}
// let the "ISR" take the pending transmission (compares + refills until the slot is free)
void hand_over(Scheduler& s) {
  for (int i = 0; i < 100000 && s.pending(); ++i) {
    s.on_compare();
    s.refill(s.write_tick());
  }
}
}  // namespace

TEST(app_online_mode2_period_and_imu_fault) {
  ModelBus bus;
  Icm20948 imu;
  imu.init(&bus);
  Scheduler s;
  s.init();
  s.start(0);
  App app;
  // LED IDs, then online (mode 2, 3 s, local IMU only)
  Bytes script = make_script({REC_MODE3, REC_ONLINE, 2, 0xB8, 0x0B, 0, 0, SRC_IMU});
  app.init(&s, rd, &script, (uint16_t)script.b.size(), &imu);
  CHECK(app.user_script());
  app.poll(0);
  CHECK(s.pending());  // LED IDs
  CHECK(!app.online());
  hand_over(s);
  CHECK(!s.pending());
  app.poll(1);  // the first online reading at once
  CHECK(app.online());
  CHECK(s.pending());
  CHECK_EQ(app.readings(), 1u);
  hand_over(s);
  app.poll(1000);  // not due yet
  CHECK(!s.pending());
  // the grid is anchored kOnlineAnchorMs after the first reading; each reading goes
  // kOnlineAheadMs before it is due
  const uint32_t due1 = 1 + kOnlineAnchorMs + 3000;
  app.poll(due1 - kOnlineAheadMs - 1);
  CHECK(!s.pending());
  app.poll(due1 - kOnlineAheadMs);
  CHECK(s.pending());
  CHECK_EQ(app.readings(), 2u);
  hand_over(s);
  bus.m.present = 0;  // IMU unplugged: "IMU fault" instead of a value
  Transmission* next = s.submit_buffer();
  app.poll(due1 + 3000 - kOnlineAheadMs);
  CHECK_EQ(app.imu_faults_sent(), 1u);
  CHECK_EQ(app.readings(), 2u);
  for (int l = 0; l < kLeds; ++l) CHECK(led(*next, l) == (std::vector<uint8_t>{cb::SYM_MSG_IMU_FAULT}));
  CHECK_EQ(next->min_period_us, 3000000u);
  hand_over(s);
  // back: the driver retries (kRetryMs) and values flow again
  bus.m.present = 1;
  app.poll(due1 + 6000 - kOnlineAheadMs);
  CHECK_EQ(app.readings(), 3u);
}

TEST(app_online_transmission_contents) {
  // the symbols of the online transmissions, checked on the submit buffer before the ISR takes it
  ModelBus bus;
  bus.m.accel[0] = 0.25; bus.m.accel[1] = -0.5; bus.m.accel[2] = 9.81;
  bus.m.gyro[0] = 0.0; bus.m.gyro[1] = 0.0; bus.m.gyro[2] = 0.0;
  Icm20948 imu;
  imu.init(&bus);
  Scheduler s;
  s.init();
  App app;
  app.init(&s, nullptr, nullptr, 0, &imu);
  app.poll(0);  // LED IDs pending
  // hand it to the "ISR" without running the timer: the pending buffer becomes active
  s.start(0);
  for (int i = 0; i < 4 && s.pending(); ++i) {
    s.on_compare();
    s.refill(s.write_tick());
  }
  CHECK(!s.pending());
  Transmission* next = s.submit_buffer();
  app.poll(10);
  CHECK(s.pending());
  // mode 2 accelerometer: LED 1..3 axis + float5, LED 4 the sensor digit
  CHECK(led(*next, 3) == (std::vector<uint8_t>{digit_symbol(cb::SENSOR_ACCELEROMETER)}));
  CHECK(led(*next, 0) == (std::vector<uint8_t>{digit_symbol(1), digit_symbol(4), digit_symbol(2),
                                               digit_symbol(5), digit_symbol(0), digit_symbol(1)}));
  CHECK(led(*next, 1) == (std::vector<uint8_t>{digit_symbol(2), digit_symbol(3), digit_symbol(5),
                                               digit_symbol(0), digit_symbol(0), digit_symbol(1)}));
  CHECK(led(*next, 2) == (std::vector<uint8_t>{digit_symbol(3), digit_symbol(1), digit_symbol(9),
                                               digit_symbol(8), digit_symbol(1), digit_symbol(0)}));
  CHECK_EQ(next->min_period_us, 0u);  // the first reading follows the LED IDs directly
}

// Issue 15.1: breakouts with AD0 high answer at 0x69; the driver probes both (begin and every retry)
TEST(icm_probes_0x68_and_0x69) {
  for (uint8_t addr : {(uint8_t)0x68, (uint8_t)0x69}) {
    ModelBus bus(addr);
    bus.m.accel[2] = 9.80665;
    Icm20948 imu;
    imu.init(&bus);
    CHECK(imu.begin());
    CHECK_EQ(imu.addr(), addr);
    ImuReading r;
    CHECK(imu.read(r));
    CHECK(std::fabs(r.accel[2] - 9.80665) < 0.01);
  }
  // nothing at either address: addr() 0; then the chip appears at 0x69: found by the retry
  ModelBus bus(0x69);
  bus.m.present = 0;
  Icm20948 imu;
  imu.init(&bus);
  imu.poll(0);
  CHECK(!imu.ok());
  CHECK_EQ(imu.addr(), 0);
  bus.m.present = 1;
  imu.poll(1000);
  CHECK(imu.ok());
  CHECK_EQ(imu.addr(), 0x69);
}

TEST(icm_configures_dlpf) {
  ModelBus bus;
  Icm20948 imu;
  imu.init(&bus);
  CHECK(imu.begin());
  CHECK_EQ(icm_model_peek(&bus.m, 2, 0x01), (4 << 3) | (1 << 1) | 1);  // GYRO_DLPFCFG 4, FS 500 dps, FCHOICE
  CHECK_EQ(icm_model_peek(&bus.m, 2, 0x14), (4 << 3) | (1 << 1) | 1);  // ACCEL_DLPFCFG 4, FS 4 g, FCHOICE
}

// Issue 15.7: a sample counts only with DRDY = 1 and HOFL = 0; nothing before the first sample
TEST(icm_mag_drdy_and_overflow) {
  ModelBus bus;
  bus.m.mag_manual = 1;  // DRDY only when the model made a sample
  bus.m.mag[0] = 30.0; bus.m.mag[1] = -12.0; bus.m.mag[2] = 45.0;
  Icm20948 imu;
  imu.init(&bus);
  CHECK(imu.begin());
  ImuReading r;
  CHECK(imu.read(r));
  CHECK(!r.mag_ok);  // before the first sample: no value (was 0,0,0 as valid)
  icm_model_mag_sample(&bus.m);
  CHECK(imu.read(r));
  CHECK(r.mag_ok);
  CHECK(std::fabs(r.mag[0] - 30.0) <= 0.15 && std::fabs(r.mag[2] - 45.0) <= 0.15);
  bus.m.mag[0] = -5.0;
  CHECK(imu.read(r));
  CHECK(!r.mag_ok);  // DRDY = 0 (ST2 read consumed the sample): not the last value again
  icm_model_mag_sample(&bus.m);
  bus.m.mag_hofl = 1;
  CHECK(imu.read(r));
  CHECK(!r.mag_ok);  // overflow: not a measurement
  CHECK_EQ(imu.mag_overflows(), 1);
  bus.m.mag_hofl = 0;
  icm_model_mag_sample(&bus.m);
  CHECK(imu.read(r));
  CHECK(r.mag_ok);
  CHECK(std::fabs(r.mag[0] + 5.0) <= 0.15);
}

namespace {
// the float5 value a mode-2 LED message carries (axis digit, then the five float5 digits)
bool mode2_value(const Transmission& tx, int l, float* v) {
  if (tx.n[l] != 6) return false;
  uint8_t d[5];
  for (int i = 0; i < 5; ++i) {
    int found = -1;
    for (int k = 0; k < 10; ++k)
      if (digit_symbol((uint8_t)k) == tx.sym[l][1 + i]) found = k;
    if (found < 0) return false;
    d[i] = (uint8_t)found;
  }
  return float5_decode(d, v);
}
}  // namespace

// Issue 15.10: a reading sends the mean of the 100 Hz samples since the previous reading
TEST(app_online_imu_values_are_averaged) {
  ModelBus bus;
  bus.m.mag_manual = 1;  // the magnetometer has a sample only when the test makes one
  Icm20948 imu;
  imu.init(&bus);
  Scheduler s;
  s.init();
  s.start(0);
  App app;
  Bytes script = make_script({REC_MODE3, REC_ONLINE, 2, 0xB8, 0x0B, 0, 0, SRC_IMU});
  app.init(&s, rd, &script, (uint16_t)script.b.size(), &imu);
  app.poll(0);
  hand_over(s);
  app.poll(1);  // first reading (accelerometer) at once: one sample
  CHECK(app.online());
  hand_over(s);
  const uint32_t due1 = 1 + kOnlineAnchorMs + 3000;
  // vibration: accel x alternates 1 and 3 m/s^2, gyro z alternates -0.5 and 1.5 rad/s
  int polls = 0;
  Transmission* next = s.submit_buffer();
  for (uint32_t t = 11; t < due1 - kOnlineAheadMs; t += 10, ++polls) {
    bus.m.accel[0] = polls % 2 ? 3.0 : 1.0;
    bus.m.gyro[2] = polls % 2 ? 1.5 : -0.5;
    app.poll(t);
  }
  CHECK(!s.pending());
  CHECK_EQ(app.imu_average().samples(), (uint16_t)polls);
  bus.m.gyro[2] = 1.5;  // the sample at the reading itself (the mean's last one)
  app.poll(due1 - kOnlineAheadMs);
  CHECK(s.pending());  // the gyroscope reading (slot 2)
  float v;
  CHECK(mode2_value(*next, 2, &v));
  CHECK(std::fabs(v - 0.5f) <= 0.005f + 0.005f);  // mean of -0.5 / 1.5 (+ one 1.5): ~0.5, not 1.5
  CHECK_EQ(app.imu_average().samples(), 0);  // restarted for the next reading
  hand_over(s);
  // next reading: the magnetometer, only its new samples count (none: the slot is skipped)
  next = s.submit_buffer();
  polls = 0;
  for (uint32_t t = due1 - kOnlineAheadMs + 10; t < due1 + 3000 - kOnlineAheadMs; t += 10, ++polls) {
    bus.m.accel[0] = polls % 2 ? 3.0 : 1.0;
    bus.m.mag[0] = polls % 2 ? 20.0 : 40.0;
    if (polls < 20) icm_model_mag_sample(&bus.m);
    app.poll(t);
  }
  CHECK_EQ(app.imu_average().mag_samples(), 20);
  app.poll(due1 + 3000 - kOnlineAheadMs);
  CHECK(s.pending());
  CHECK(mode2_value(*next, 0, &v));
  CHECK(std::fabs(v - 30.0f) <= 0.05f + 0.15f);  // mean of the 20 samples
  hand_over(s);
  // accelerometer: the mean of everything since the magnetometer reading
  next = s.submit_buffer();
  for (uint32_t t = due1 + 3000 - kOnlineAheadMs + 10; t < due1 + 6000 - kOnlineAheadMs; t += 10, ++polls) {
    bus.m.accel[0] = polls % 2 ? 3.0 : 1.0;
    app.poll(t);
  }
  app.poll(due1 + 6000 - kOnlineAheadMs);
  CHECK(s.pending());
  CHECK(mode2_value(*next, 0, &v));
  CHECK(std::fabs(v - 2.0f) <= 0.005f + 0.005f);
}
