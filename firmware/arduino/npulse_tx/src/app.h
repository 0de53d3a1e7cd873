// npulse transmitter: application logic. Offline scheme: a message script (EEPROM or the
// compiled-in default); online scheme: a sensor reading every period (default 3 s) in mode 1 or 2,
// "IMU fault" while the IMU does not answer; host-link commands (src/hostlink.h), whose
// transmissions go ahead of the script's and the readings. Keeps the scheduler fed. Pure C++ (no Arduino.h);
// src/board.cpp wires it to the hardware, time comes in as a parameter (ms).
#pragma once
#include <stdint.h>
#include "auth.h"
#include "hostlink.h"
#include "icm20948.h"
#include "imu_avg.h"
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
//   SRC_IMU     local ICM-20948: accelerometer, gyroscope, magnetometer ("IMU fault" while it fails);
//               each value is the mean of the 100 Hz samples since the previous reading (imu_avg.h)
//   SRC_FC      flight controller (MAVLink): attitude, battery, altitude ("Telemetry link lost"
//               when no HEARTBEAT came for 3 s; nothing before the first 3 s after boot)
//   SRC_FC_IMU  flight controller IMU (SCALED_IMU / SCALED_IMU2 / RAW_IMU): accel, gyro, mag
// Slots without data (no magnetometer, a message never received) are skipped. Flight-controller
// slots whose message is older than kValueMaxAgeMs are skipped and counted (stale_skipped).
// Unavailable values (NaN: a MAVLink "unknown" sentinel, or not finite; SPEC Sect. 3): mode 2
// leaves that axis's LED dark, mode 1 skips that channel; a reading with no value at all is
// skipped (unavailable_skipped).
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
  // Bytes from the host link (UART0, src/hostlink.h: frames executed at once, replies in
  // host().tx_*) and the flight controller (UART1, MAVLink). Main-loop context.
  void on_host_byte(uint8_t b);
  void on_mavlink_byte(uint8_t b);
  void on_mavlink_overrun(uint16_t n = 1) { telemetry_.note_overrun(n); }  // n bytes lost
  HostLink& host() { return host_; }
  const HostLink& host() const { return host_; }
  // ---- host commands (called by HostLink after validation) ----
  // SET_MODE 1 / 2: the online scheme's mode and the scheme (dynamic / fixed) of what follows.
  void host_set_mode(uint8_t mode, uint8_t scheme);
  // SET_TIMING: the link of what follows (script, online readings, host sends) and the online period.
  void host_set_timing(const LinkParams& lp, uint32_t online_period_ms);
  // SET_MAVLINK_SOURCE: the system/component the flight-controller values come from (0, 0: the
  // first autopilot heartbeat; Telemetry::set_source).
  void host_set_mavlink_source(uint8_t sysid, uint8_t compid) { telemetry_.set_source(sysid, compid); }
  // SET_AUTH_KEY: the authentication key (src/auth.h), stored in EEPROM.
  void host_set_auth_key(const uint8_t* key) { auth_.set_key(key); }
  // The authenticated framing (src/auth.h): every transmission is signed as it is handed to the
  // scheduler. init() leaves it without EEPROM; the board calls auth().init(store, base).
  AuthFor& auth() { return auth_; }
  // STATUS fields the app knows (mode, scheme, fingerprint, MAVLink counters, IMU, uptime,
  // transmissions); HostLink fills in its own counters and queue.
  void host_status(HostStatus& s) const;
  uint8_t mode() const { return online_mode_; }
  uint32_t online_period_ms() const { return online_period_ms_; }
  uint32_t host_transmissions() const { return host_tx_; }  // handed to the scheduler
  uint32_t host_bytes() const { return host_bytes_; }
  uint32_t mavlink_bytes() const { return mavlink_bytes_; }
  const Telemetry& telemetry() const { return telemetry_; }
  uint32_t readings() const { return readings_; }
  uint32_t imu_faults_sent() const { return imu_faults_; }
  uint32_t link_lost_sent() const { return link_lost_; }
  const ImuAverage& imu_average() const { return imu_avg_; }
  uint32_t stale_skipped() const { return stale_; }        // FC readings not sent: value too old
  uint32_t unavailable_skipped() const { return unavail_; }  // readings with no value to send
  LinkParams link;  // current timing (base of everything that follows; SET_TIMING / SET_MODE)

 private:
  enum Phase : uint8_t { PHASE_SCRIPT, PHASE_ONLINE, PHASE_DONE };
  enum HostSet : uint8_t { HOST_MODE = 1, HOST_TIMING = 2 };  // what the host has set (wins over the script)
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
  HostLink host_;
  uint8_t host_set_;
  uint32_t now_ms_;  // of the latest poll (host commands and STATUS uptime)
  uint32_t host_bytes_, mavlink_bytes_, readings_, imu_faults_, link_lost_, host_tx_, stale_, unavail_;
  ImuAverage imu_avg_;  // IMU samples since the previous online reading (src/imu_avg.h)
  uint32_t imu_sample_ms_;
  AuthFor auth_;
  void submit_signed(Transmission& tx);  // auth_.sign (no-op without link.auth), then the scheduler
};

}  // namespace npulse
