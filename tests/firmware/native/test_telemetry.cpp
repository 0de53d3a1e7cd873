#include <cmath>
#include <cstring>
#include <vector>
#include "app.h"
#include "mavlink_fc.h"
#include "modes.h"
#include "telemetry.h"
#include "testing.h"

using namespace npulse;

namespace {
std::vector<uint8_t> bytes(const mavlink_message_t& m) {
  uint8_t buf[MAVLINK_MAX_PACKET_LEN];
  uint16_t n = mavlink_msg_to_send_buffer(buf, &m);
  return std::vector<uint8_t>(buf, buf + n);
}
std::vector<uint8_t> heartbeat(uint8_t autopilot = 3, uint8_t sys = 1, uint8_t comp = 1, uint8_t type = 2) {
  mavlink_message_t m;
  mavlink_msg_heartbeat_pack(sys, comp, &m, type /*2: quadrotor*/, autopilot, 0, 0, 4 /*active*/);
  return bytes(m);
}
std::vector<uint8_t> attitude(float r, float p, float y, uint8_t sys = 1, uint8_t comp = 1) {
  mavlink_message_t m;
  mavlink_msg_attitude_pack(sys, comp, &m, 1234, r, p, y, 0, 0, 0);
  return bytes(m);
}
void feed(Telemetry& t, const std::vector<uint8_t>& b) {
  for (uint8_t c : b) t.on_byte(c);
}
void feed(App& a, const std::vector<uint8_t>& b) {
  for (uint8_t c : b) a.on_mavlink_byte(c);
}
}  // namespace

TEST(telemetry_values_from_messages) {
  Telemetry t;
  t.init();
  feed(t, heartbeat());  // locks onto system 1, component 1
  feed(t, attitude(0.1f, -0.2f, 3.0f));
  mavlink_message_t m;
  mavlink_msg_global_position_int_pack(1, 1, &m, 0, 0, 0, 123450, 45670, 0, 0, -250, 0);
  feed(t, bytes(m));
  mavlink_msg_sys_status_pack(1, 1, &m, 0, 0, 0, 0, 12600, 1530, 87, 0, 0, 0, 0, 0, 0, 0, 0, 0);
  feed(t, bytes(m));
  mavlink_msg_scaled_imu_pack(1, 1, &m, 0, 100, -200, 1000, 10, 20, -30, 250, -120, 400, 0);
  feed(t, bytes(m));
  const FcValues& v = t.values();
  CHECK(v.attitude_ok && v.altitude_ok && v.battery_ok && v.imu_ok);
  CHECK(std::fabs(v.attitude[1] + 0.2f) < 1e-6f);
  CHECK(std::fabs(v.altitude[0] - 45.67f) < 1e-4f);
  CHECK(std::fabs(v.altitude[1] - 123.45f) < 1e-4f);
  CHECK(std::fabs(v.altitude[2] - 2.5f) < 1e-6f);  // vz down -> climb up
  CHECK(std::fabs(v.battery[0] - 12.6f) < 1e-4f);
  CHECK(std::fabs(v.battery[1] - 15.3f) < 1e-4f);
  CHECK(std::fabs(v.battery[2] - 87.0f) < 1e-6f);
  CHECK(std::fabs(v.accel[2] - 9.80665f) < 1e-4f);
  CHECK(std::fabs(v.gyro[2] + 0.03f) < 1e-6f);
  CHECK(std::fabs(v.mag[0] - 25.0f) < 1e-4f);
  CHECK_EQ(t.frames(), 5u);
  // BATTERY_STATUS (id 0) takes over from SYS_STATUS: cells summed
  uint16_t cells[10] = {4100, 4050, 4000, UINT16_MAX, UINT16_MAX, UINT16_MAX, UINT16_MAX, UINT16_MAX,
                        UINT16_MAX, UINT16_MAX};
  uint16_t ext[4] = {0, 0, 0, 0};
  mavlink_msg_battery_status_pack(1, 1, &m, 0, 0, 0, 2500, cells, 2000, 0, 0, 55, 0, 0, ext, 0, 0);
  feed(t, bytes(m));
  CHECK(std::fabs(v.battery[0] - 12.15f) < 1e-4f);
  CHECK(std::fabs(v.battery[1] - 20.0f) < 1e-4f);
  CHECK(std::fabs(v.battery[2] - 55.0f) < 1e-6f);
  mavlink_msg_sys_status_pack(1, 1, &m, 0, 0, 0, 0, 11000, 100, 10, 0, 0, 0, 0, 0, 0, 0, 0, 0);
  feed(t, bytes(m));
  CHECK(std::fabs(v.battery[0] - 12.15f) < 1e-4f);
}

TEST(telemetry_drops_bad_crc_and_garbage) {
  Telemetry t;
  t.init();
  feed(t, heartbeat());
  std::vector<uint8_t> a = attitude(1.0f, 1.0f, 1.0f);
  a[a.size() - 1] ^= 0x55;  // CRC
  feed(t, a);
  CHECK_EQ(t.bad_crc(), 1u);
  CHECK(!t.values().attitude_ok);
  std::vector<uint8_t> b = attitude(0.5f, 0.5f, 0.5f);
  b[12] ^= 0x01;  // payload
  feed(t, b);
  CHECK_EQ(t.bad_crc(), 2u);
  feed(t, {0x00, 0x11, 0x22, 0x33, 0xAA});
  CHECK_EQ(t.garbage(), 5u);
  feed(t, attitude(0.25f, 0.5f, 0.75f));  // still in sync
  CHECK(t.values().attitude_ok);
  CHECK(std::fabs(t.values().attitude[2] - 0.75f) < 1e-6f);
  // a header with an unknown incompat flag is broken off (one garbage count), then resync
  feed(t, {0xFD, 9, 0x04});
  feed(t, attitude(0.1f, 0.1f, 0.1f));
  CHECK(std::fabs(t.values().attitude[0] - 0.1f) < 1e-6f);
  CHECK_EQ(t.garbage(), 6u);
  // random bytes never crash nor produce values from nothing
  Telemetry u;
  u.init();
  uint32_t x = 12345;
  for (int i = 0; i < 200000; ++i) {
    x = x * 1103515245u + 12345u;
    u.on_byte((uint8_t)(x >> 16));
  }
  CHECK(u.garbage() + u.bad_crc() > 0);
}

TEST(telemetry_link_supervision) {
  Telemetry t;
  t.init();
  t.poll(0);
  CHECK_EQ(t.link(100), LINK_UNKNOWN);
  CHECK_EQ(t.link(3001), LINK_LOST);  // no heartbeat in the first 3 s
  feed(t, heartbeat());
  t.poll(3500);
  CHECK_EQ(t.link(3500), LINK_OK);
  CHECK_EQ(t.link(6500), LINK_OK);
  CHECK_EQ(t.link(6501), LINK_LOST);
  feed(t, heartbeat(8));  // a GCS heartbeat does not count
  t.poll(7000);
  CHECK_EQ(t.link(7000), LINK_LOST);
  feed(t, heartbeat());
  t.poll(7100);
  CHECK_EQ(t.link(7100), LINK_OK);
  CHECK_EQ(t.heartbeats(), 2u);
}

TEST(app_online_flight_controller_slots) {
  Scheduler s;
  s.init();
  s.start(0);
  App app;
  app.init(&s, nullptr, nullptr, 0, nullptr);  // default: IMU + FC; there is no IMU
  auto hand_over = [&]() {
    for (int i = 0; i < 100000 && s.pending(); ++i) {
      s.on_compare();
      s.refill(s.write_tick());
    }
  };
  app.poll(0);  // LED IDs
  hand_over();
  feed(app, heartbeat());
  feed(app, attitude(0.5f, -0.25f, 1.5f));
  Transmission* next = s.submit_buffer();
  app.poll(10);  // first reading: the IMU group -> "IMU fault"
  CHECK(s.pending());
  CHECK(next->n[0] == 1 && next->sym[0][0] == cb::SYM_MSG_IMU_FAULT);
  hand_over();
  const uint32_t due1 = 10 + kOnlineAnchorMs + 3000;
  next = s.submit_buffer();
  feed(app, heartbeat());
  app.poll(due1 - kOnlineAheadMs);  // attitude (battery, altitude never received: skipped)
  CHECK(s.pending());
  CHECK(next->n[3] == 1 && next->sym[3][0] == digit_symbol(cb::SENSOR_ATTITUDE));
  CHECK(next->n[0] == 6 && next->sym[0][0] == digit_symbol(1));
  hand_over();
  next = s.submit_buffer();
  feed(app, heartbeat());
  app.poll(due1 + 3000 - kOnlineAheadMs);  // IMU group again: fault
  CHECK(next->sym[0][0] == cb::SYM_MSG_IMU_FAULT);
  hand_over();
  next = s.submit_buffer();
  app.poll(due1 + 6000 - kOnlineAheadMs + 100);  // no heartbeat for > 3 s: link lost
  CHECK(s.pending());
  CHECK(next->n[2] == 1 && next->sym[2][0] == cb::SYM_MSG_TELEMETRY_LINK_LOST);
  CHECK_EQ(app.link_lost_sent(), 1u);
  CHECK_EQ(app.telemetry().frames(), 4u);
}

TEST(telemetry_imu_one_source_at_a_time) {
  // RAW_IMU and a second IMU's SCALED_IMU2 with zero accel/gyro, interleaved (as ArduSub sends them):
  // the IMU group keeps RAW_IMU's values while RAW_IMU is fresh, and takes SCALED_IMU2 only after
  // RAW_IMU has been silent for more than kValueMaxAgeMs.
  Telemetry t;
  t.init();
  t.poll(0);
  feed(t, heartbeat());
  mavlink_message_t m;
  const FcValues& v = t.values();
  uint32_t now = 0;
  for (int k = 0; k < 5; ++k) {
    mavlink_msg_raw_imu_pack(1, 1, &m, 0, 37, 24, -983, -15, 3, 4, -157, 20, 30, 0, 0);
    feed(t, bytes(m));
    t.poll(now += 100);
    mavlink_msg_scaled_imu2_pack(1, 1, &m, 0, 0, 0, 0, 0, 0, 0, -289, 10, 10, 0);
    feed(t, bytes(m));
    t.poll(now += 100);
    CHECK(std::fabs(v.accel[2] + 983 * 9.80665f / 1000) < 1e-4f);
    CHECK(std::fabs(v.gyro[0] + 0.015f) < 1e-6f);
    CHECK(std::fabs(v.mag[0] + 15.7f) < 1e-4f);
  }
  // SCALED_IMU ranks above RAW_IMU: it takes over at once
  mavlink_msg_scaled_imu_pack(1, 1, &m, 0, 0, 0, 1000, 1, 2, 3, 5, 6, 7, 0);
  feed(t, bytes(m));
  CHECK(std::fabs(v.accel[2] - 9.80665f) < 1e-4f);
  t.poll(now += 100);
  mavlink_msg_raw_imu_pack(1, 1, &m, 0, 37, 24, -983, -15, 3, 4, -157, 20, 30, 0, 0);
  feed(t, bytes(m));
  CHECK(std::fabs(v.accel[2] - 9.80665f) < 1e-4f);  // RAW_IMU ignored while SCALED_IMU is fresh
  // SCALED_IMU silent for longer than kValueMaxAgeMs: the next source in rank is taken
  t.poll(now += kValueMaxAgeMs + 1);
  mavlink_msg_scaled_imu2_pack(1, 1, &m, 0, 0, 0, 500, 0, 0, 0, -289, 10, 10, 0);
  feed(t, bytes(m));
  CHECK(std::fabs(v.accel[2] - 500 * 9.80665f / 1000) < 1e-4f);
}
