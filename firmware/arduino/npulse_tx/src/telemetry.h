// npulse transmitter: MAVLink telemetry from the flight controller (UART1). Pure C++: bytes in,
// values out; the MAVLink C headers (src/mavlink/, pymavlink mavgen, trimmed to the messages used)
// stay inside telemetry.cpp and mavlink_rx.cpp. Rules: firmware/README.md "MAVLink input".
//
// Frames (src/mavlink_rx.h): every frame is walked to its end by its length (up to 255 payload
// bytes); frames of messages outside the dialect are skipped unbuffered and counted as "unknown"
// (their CRC cannot be checked), frames of known messages with a wrong CRC as "bad CRC", bytes
// outside frames as garbage; "overrun" counts the bytes lost to a full UART receive ring (the board
// reports them, note_overrun(); src/byte_ring.h).
//
// Source filter: the values come from one system/component, the autopilot: by default the first
// whose HEARTBEAT has a real autopilot type (autopilot != MAV_AUTOPILOT_INVALID, type != GCS),
// or the one configured over the host link (set_source: sysid, compid; compid 0 = the first
// autopilot heartbeat of that system). The lock holds until the next set_source (or a reboot).
// Frames of used messages from any other system/component (and value frames before the lock) are
// counted in filtered() and change nothing; of the heartbeats only autopilot ones count there (a
// GCS's, camera's or gimbal's heartbeat is neither used nor counted).
//
// Values: HEARTBEAT (link supervision: none from the locked autopilot for kLinkTimeoutMs -> link
// lost), ATTITUDE (roll, pitch, yaw), SYS_STATUS and BATTERY_STATUS (voltage, current, remaining;
// BATTERY_STATUS id 0 preferred while it is fresh), GLOBAL_POSITION_INT (relative altitude, MSL
// altitude, climb rate), SCALED_IMU / SCALED_IMU2 / RAW_IMU (accel mG -> m/s^2, gyro mrad/s ->
// rad/s, mag mgauss -> µT; RAW_IMU taken with the same units, as ArduPilot sends it).
// One IMU message feeds the IMU group at a time, by rank SCALED_IMU < RAW_IMU < SCALED_IMU2 (the
// host bridge's order, host/bridge/schedule.py): a message of a higher rank is ignored while the
// current one is fresh (its last message at most kValueMaxAgeMs old). Autopilots send the second
// IMU's SCALED_IMU2 beside RAW_IMU with zero accel and gyro when none is fitted (ArduSub 4.1 in
// tests/data/mavlink/ardusub_rov_real.tlog: 528 of each, interleaved); taking both alternated the
// values between the real IMU and zeros.
// A field whose MAVLink "unknown" sentinel is set (SYS_STATUS voltage_battery UINT16_MAX,
// current_battery -1, battery_remaining -1; BATTERY_STATUS every cell UINT16_MAX (voltages_ext
// cells 0 = not supported), current_battery -1, battery_remaining -1) is NaN: unavailable, never
// sent as a number (SPEC Sect. 3 "Unavailable values"). A message whose used fields are all unknown
// updates nothing. A group of values older than kValueMaxAgeMs (from its last message, stamped at
// the next poll) is stale: fresh() is false and the app does not send it.
#pragma once
#include <stdint.h>
#include "mavlink_rx.h"

namespace npulse {

constexpr uint32_t kLinkTimeoutMs = 3000;
constexpr uint32_t kValueMaxAgeMs = 3000;  // a value older than this is not sent

enum FcGroup : uint8_t { FC_ATTITUDE = 0, FC_BATTERY = 1, FC_ALTITUDE = 2, FC_IMU = 3, FC_GROUPS = 4 };

struct FcValues {
  bool attitude_ok, battery_ok, altitude_ok, imu_ok;  // ever received (from the locked source)
  float attitude[3];  // roll, pitch, yaw (rad)
  float battery[3];   // voltage (V), current (A), remaining (%); NaN: unknown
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
  // Time bookkeeping (heartbeats, value ages): call often (every main-loop pass).
  void poll(uint32_t now_ms);
  // LINK_UNKNOWN during the first kLinkTimeoutMs after boot (or set_source) without a heartbeat of
  // the autopilot; LINK_OK while they arrive at most kLinkTimeoutMs apart; LINK_LOST otherwise.
  LinkState link(uint32_t now_ms) const;
  const FcValues& values() const { return v_; }
  // The group has been received and its last message is at most kValueMaxAgeMs old.
  bool fresh(FcGroup g, uint32_t now_ms) const;
  bool received(FcGroup g) const { return (seen_ >> g) & 1; }
  // Host link: lock onto (sysid, compid); sysid 0: automatic (the first autopilot heartbeat);
  // compid 0: any component of sysid whose heartbeat is an autopilot's. Clears the values and
  // restarts the link supervision.
  void set_source(uint8_t sysid, uint8_t compid);
  uint8_t locked_sysid() const { return lock_sys_; }   // 0: not locked yet
  uint8_t locked_compid() const { return lock_comp_; }
  uint8_t config_sysid() const { return cfg_sys_; }
  uint8_t config_compid() const { return cfg_comp_; }
  // The board found the UART receive buffer full (bytes may have been dropped there).
  void note_overrun(uint16_t n = 1) { overrun_ += n; }  // n bytes lost to a full receive ring

  uint32_t frames() const { return ok_; }            // frames of known messages, good CRC (any source)
  uint32_t unknown() const { return unknown_; }      // complete frames of messages outside the dialect
  uint32_t bad_crc() const { return bad_crc_; }      // frames of known messages with a wrong CRC
  uint32_t garbage() const { return garbage_; }      // bytes outside frames, broken-off headers
  uint32_t overrun() const { return overrun_; }      // bytes lost to a full UART receive ring
  uint32_t filtered() const { return filtered_; }    // good frames from other systems/components
  uint32_t heartbeats() const { return heartbeats_; }  // of the locked autopilot

 private:
  void handle(const mavlink_message_t* m);  // a good frame of a known message
  bool from_source(const mavlink_message_t* m);
  static constexpr uint8_t kImuRanks = 3;  // SCALED_IMU 0, RAW_IMU 1, SCALED_IMU2 2
  bool imu_takes(uint8_t rank);             // the IMU rule above; true: this message feeds the group
  void update(FcGroup g) { pending_ |= (uint8_t)(1u << g); seen_ |= (uint8_t)(1u << g); }
  MavFramer rx_;
  FcValues v_;
  uint32_t t_ms_[FC_GROUPS];
  uint8_t pending_, seen_;
  bool hb_pending_, hb_seen_, started_, bat_status_pending_, bat_status_seen_;
  uint8_t cfg_sys_, cfg_comp_, lock_sys_, lock_comp_;
  uint32_t last_hb_ms_, start_ms_, now_ms_, bat_status_ms_;
  uint8_t imu_rank_;  // rank of the message feeding the IMU group; kImuRanks: none yet
  bool imu_pending_;  // it arrived since the last poll
  uint32_t imu_ms_;   // poll time of its last arrival
  uint32_t ok_, unknown_, bad_crc_, garbage_, overrun_, filtered_, heartbeats_;
};

}  // namespace npulse
