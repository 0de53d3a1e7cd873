// npulse transmitter: application logic. Offline scheme: a message script (EEPROM or the
// compiled-in default); online scheme: a sensor reading every period (default 3 s) in mode 1 or 2,
// "IMU fault" while the IMU does not answer. Keeps the scheduler fed. Pure C++ (no Arduino.h);
// src/board.cpp wires it to the hardware, time comes in as a parameter (ms).
#pragma once
#include <stdint.h>
#include "icm20948.h"
#include "scheduler.h"
#include "script.h"
#include "telemetry.h"

namespace npulse {

// The compiled-in default script (flash): LED IDs (mode 3), then the online scheme (mode 2, 3 s,
// local IMU and flight controller).
// Override the records at build time with -DNPULSE_DEFAULT_RECORDS=<comma-separated bytes> and
// -DNPULSE_DEFAULT_FLAGS=<0|1>.
extern const uint8_t kDefaultScript[] NPULSE_PROGMEM;
extern const uint16_t kDefaultScriptLen;
uint8_t read_default_script(uint16_t addr, const void* ctx);

constexpr uint32_t kDefaultOnlinePeriodMs = 3000;

// Online sources (bit mask of the script's online record) and the reading cycle they give, one
// slot per reading in mode 2 (x, y, z together), one (slot, channel) per reading in mode 1:
//   SRC_IMU     local ICM-20948: accelerometer, gyroscope, magnetometer ("IMU fault" while it fails)
//   SRC_FC      flight controller (MAVLink): attitude, battery, altitude ("Telemetry link lost"
//               when no HEARTBEAT came for 3 s; nothing before the first 3 s after boot)
//   SRC_FC_IMU  flight controller IMU (SCALED_IMU / SCALED_IMU2 / RAW_IMU): accel, gyro, mag
// Slots without data (no magnetometer, a message never received) are skipped.
enum OnlineSource : uint8_t { SRC_IMU = 1, SRC_FC = 2, SRC_FC_IMU = 4 };
constexpr uint8_t kDefaultSources = SRC_IMU | SRC_FC;
// An online reading is taken and handed over this long before its transmission is due, so that the
// scheduler starts it exactly one period after the previous one (SPEC Sect. 4 rule 3): this covers
// a start from idle (up to ~43 ms: the idle wake-up plus kStartLeadTicks) and main-loop delays.
constexpr uint32_t kOnlineAheadMs = 250;
// The reading grid is anchored this long after the first reading was handed over, which is never
// before that reading's start, so that the later readings always come in time for the chain.
constexpr uint32_t kOnlineAnchorMs = 50;

class App {
 public:
  // user_rd: the EEPROM script (nullptr: none), used when valid, the default otherwise.
  // imu: nullptr when the board has none (online readings are then "IMU fault").
  void init(Scheduler* sched, ByteReader user_rd, const void* user_ctx, uint16_t user_max_len,
            Icm20948* imu = nullptr);
  // Main-loop step: drives the IMU retries and hands the next transmission to the scheduler.
  void poll(uint32_t now_ms);
  bool user_script() const { return user_script_; }
  bool online() const { return phase_ == PHASE_ONLINE; }
  // Bytes from the host link (UART0) and the flight controller (UART1, MAVLink). The frame parsers
  // come later (issue 3); for now they are counted and dropped.
  void on_host_byte(uint8_t b);
  void on_mavlink_byte(uint8_t b);
  uint32_t host_bytes() const { return host_bytes_; }
  uint32_t mavlink_bytes() const { return mavlink_bytes_; }
  const Telemetry& telemetry() const { return telemetry_; }
  uint32_t readings() const { return readings_; }
  uint32_t imu_faults_sent() const { return imu_faults_; }
  uint32_t link_lost_sent() const { return link_lost_; }
  LinkParams link;  // current timing (host-settable later)

 private:
  enum Phase : uint8_t { PHASE_SCRIPT, PHASE_ONLINE, PHASE_DONE };
  // Fill tx with the next reading of the cycle; false when no source has anything to send.
  bool build_online(Transmission& tx, uint32_t now_ms);
  void next_slot();
  Scheduler* sched_;
  Icm20948* imu_;
  Script script_;
  Telemetry telemetry_;
  Phase phase_;
  bool user_script_;
  bool anchored_;
  uint8_t online_mode_, online_sources_, slot_, chan_;
  uint32_t online_period_ms_, next_due_ms_;
  LinkParams online_link_;
  uint32_t host_bytes_, mavlink_bytes_, readings_, imu_faults_, link_lost_;
};

}  // namespace npulse
