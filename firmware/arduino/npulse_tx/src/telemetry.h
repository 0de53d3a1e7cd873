// npulse transmitter: MAVLink 2 telemetry from the flight controller (Serial1). Pure C++: bytes in,
// values out; the MAVLink C headers (src/mavlink/, pymavlink mavgen, trimmed to the messages used)
// stay inside telemetry.cpp.
//
// Used: HEARTBEAT (link supervision: none for kLinkTimeoutMs -> link lost), ATTITUDE (roll, pitch,
// yaw), SYS_STATUS and BATTERY_STATUS (voltage, current, remaining; BATTERY_STATUS id 0 preferred),
// GLOBAL_POSITION_INT (relative altitude, MSL altitude, climb rate), SCALED_IMU / SCALED_IMU2 /
// RAW_IMU (accel mG -> m/s^2, gyro mrad/s -> rad/s, mag mgauss -> µT; RAW_IMU taken with the same
// units, as ArduPilot sends it). Frames with a bad CRC and bytes outside frames are dropped and
// counted; other (valid) messages are ignored and counted.
#pragma once
#include <stdint.h>

namespace npulse {

constexpr uint32_t kLinkTimeoutMs = 3000;

struct FcValues {
  bool attitude_ok, battery_ok, altitude_ok, imu_ok;
  float attitude[3];  // roll, pitch, yaw (rad)
  float battery[3];   // voltage (V), current (A), remaining (%)
  float altitude[3];  // relative (m), MSL (m), climb (m/s, up positive)
  float accel[3];     // m/s^2
  float gyro[3];      // rad/s
  float mag[3];       // µT
};

enum LinkState : uint8_t { LINK_UNKNOWN = 0, LINK_OK = 1, LINK_LOST = 2 };

class Telemetry {
 public:
  void init();
  void on_byte(uint8_t c);
  // Heartbeat bookkeeping with the time: call often (every main-loop pass).
  void poll(uint32_t now_ms);
  // LINK_UNKNOWN during the first kLinkTimeoutMs after boot without any heartbeat; LINK_OK while
  // heartbeats arrive at most kLinkTimeoutMs apart; LINK_LOST otherwise.
  LinkState link(uint32_t now_ms) const;
  const FcValues& values() const { return v_; }

  uint32_t frames() const { return frames_; }          // valid frames (any message)
  uint32_t bad_crc() const { return bad_crc_; }        // frames dropped for their CRC
  uint32_t garbage() const { return garbage_; }        // bytes outside frames, broken frames
  uint32_t ignored() const { return ignored_; }        // valid frames of messages not used
  uint32_t heartbeats() const { return heartbeats_; }

 private:
  void handle();  // the frame just completed in the parser's buffer
  FcValues v_;
  bool hb_pending_, hb_seen_, have_bat_status_, started_;
  uint32_t last_hb_ms_, start_ms_;
  uint32_t frames_, bad_crc_, garbage_, ignored_, heartbeats_;
};

}  // namespace npulse
