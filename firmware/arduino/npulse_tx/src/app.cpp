#include "app.h"
#if defined(NPULSE_RING_REPORT) && defined(__AVR__)
#include "board.h"
#endif

#include "modes.h"

#if defined(__AVR__)
#include <avr/interrupt.h>
#include <avr/io.h>
#endif

#ifndef NPULSE_DEFAULT_FLAGS
#define NPULSE_DEFAULT_FLAGS 0
#endif
#ifndef NPULSE_DEFAULT_RECORDS
// LED IDs (mode 3), then the online scheme: mode 2, one reading every 3000 ms (0x00000BB8), from
// the local IMU and the flight controller
#define NPULSE_DEFAULT_RECORDS \
  npulse::REC_MODE3, npulse::REC_ONLINE, 2, 0xB8, 0x0B, 0x00, 0x00, npulse::kDefaultSources
#endif

namespace npulse {

namespace {
constexpr uint8_t kRecords[] = {NPULSE_DEFAULT_RECORDS};
}

const uint8_t kDefaultScript[] NPULSE_PROGMEM = {'N', 'P', 1, NPULSE_DEFAULT_FLAGS, sizeof(kRecords),
                                                 NPULSE_DEFAULT_RECORDS, 0, 0};
const uint16_t kDefaultScriptLen = sizeof(kDefaultScript);

uint8_t read_default_script(uint16_t addr, const void*) {
  return addr < sizeof(kDefaultScript) ? NPULSE_READ_U8(&kDefaultScript[addr]) : 0;
}

void App::init(Scheduler* sched, ByteReader user_rd, const void* user_ctx, uint16_t user_max_len,
               Icm20948* imu) {
  sched_ = sched;
  imu_ = imu;
  link = default_link_params();
  user_script_ = user_rd && script_.open(user_rd, user_ctx, user_max_len, true);
  if (!user_script_) script_.open(read_default_script, nullptr, kDefaultScriptLen, false);
  telemetry_.init();
  phase_ = PHASE_SCRIPT;
  anchored_ = false;
  online_mode_ = 2;
  online_sources_ = kDefaultSources;
  slot_ = chan_ = 0;
  online_period_ms_ = kDefaultOnlinePeriodMs;
  next_due_ms_ = 0;
  online_link_ = link;
  host_.init();
  host_set_ = 0;
  now_ms_ = 0;
  host_bytes_ = mavlink_bytes_ = readings_ = imu_faults_ = link_lost_ = host_tx_ = stale_ = unavail_ = 0;
  imu_avg_.reset();
  imu_sample_ms_ = 0;
  auth_.init(nullptr, 0);
}

void App::on_host_byte(uint8_t b) {
  ++host_bytes_;
  host_.on_byte(b, *this);
}

void App::host_set_mode(uint8_t mode, uint8_t scheme) {
  host_set_ |= HOST_MODE;
  link.scheme = scheme;
  online_link_.scheme = scheme;
  if (mode != online_mode_) chan_ = 0;
  online_mode_ = mode;
}

void App::host_set_timing(const LinkParams& lp, uint32_t online_period_ms) {
  host_set_ |= HOST_TIMING;
  link = lp;
  const uint8_t scheme = online_link_.scheme;
  online_link_ = lp;
  online_link_.scheme = scheme;
  if (online_period_ms != online_period_ms_) {
    online_period_ms_ = online_period_ms;
    if (phase_ == PHASE_ONLINE) {  // the reading grid restarts with the new period
      anchored_ = false;
      next_due_ms_ = now_ms_;
    }
  }
}

void App::host_status(HostStatus& s) const {
  s.mode = online_mode_;
  s.scheme = link.scheme;
  s.fingerprint = cb::kFingerprint;
  s.mavlink_ok = (uint16_t)telemetry_.frames();
  s.mavlink_bad = (uint16_t)(telemetry_.bad_crc() + telemetry_.garbage());
  s.imu_ok = imu_ && imu_->ok() ? 1 : 0;
  s.uptime_ms = now_ms_;
#if defined(__AVR__)
  const uint8_t sreg = SREG;  // the scheduler's counter changes in the timer interrupt
  cli();
#endif
  s.transmissions = (uint16_t)sched_->tx_started();
  s.late_aborts = sched_->late_aborts();
#if defined(__AVR__)
  SREG = sreg;
#endif
  s.imu_addr = imu_ ? imu_->addr() : 0;
  s.mag_overflows = imu_ ? imu_->mag_overflows() : 0;
  s.frames_ok = s.frames_rejected = 0;  // HostLink's
  s.queue = 0;
  s.mav_unknown = (uint16_t)telemetry_.unknown();
  s.mav_bad_crc = (uint16_t)telemetry_.bad_crc();
  s.mav_garbage = (uint16_t)telemetry_.garbage();
  s.mav_overrun = (uint16_t)telemetry_.overrun();
  s.mav_filtered = (uint16_t)telemetry_.filtered();
  s.fc_stale = (uint16_t)stale_;
  s.fc_sysid = telemetry_.locked_sysid();
  s.fc_compid = telemetry_.locked_compid();
  s.fc_link = (uint8_t)telemetry_.link(now_ms_);
#if defined(NPULSE_RING_REPORT) && defined(__AVR__)  // test build: the receive rings' high-water marks
  s.mag_overflows = board_host_rx_max_fill();      // instead of these two counters (firmware/README.md)
  s.fc_stale = board_mav_rx_max_fill();
  s.mav_filtered = board_host_rx_lost();  // UART0 bytes lost to a full ring
#endif
}
void App::on_mavlink_byte(uint8_t b) {
  ++mavlink_bytes_;
  telemetry_.on_byte(b);
}

namespace {
enum Slot : uint8_t {
  S_ACCEL, S_GYRO, S_MAG,          // local IMU
  S_ATT, S_BAT, S_ALT,             // flight controller
  S_FC_ACCEL, S_FC_GYRO, S_FC_MAG, // flight controller IMU
  S_COUNT
};
const uint8_t kSlotSensor[S_COUNT] = {
    cb::SENSOR_ACCELEROMETER, cb::SENSOR_GYROSCOPE, cb::SENSOR_MAGNETOMETER,
    cb::SENSOR_ATTITUDE,      cb::SENSOR_BATTERY,   cb::SENSOR_ALTITUDE,
    cb::SENSOR_ACCELEROMETER, cb::SENSOR_GYROSCOPE, cb::SENSOR_MAGNETOMETER};
uint8_t slot_source(uint8_t s) { return s <= S_MAG ? SRC_IMU : (s <= S_ALT ? SRC_FC : SRC_FC_IMU); }
}  // namespace

void App::next_slot() {
  chan_ = 0;
  slot_ = (uint8_t)((slot_ + 1) % S_COUNT);
}

bool App::build_online(Transmission& tx, uint32_t now_ms) {
  ImuReading r;
  bool imu_read = false;
  for (uint8_t tries = 0; tries < 4 * S_COUNT; ++tries) {  // every slot and channel once, and a wrap
    const uint8_t s = slot_;
    const uint8_t src = slot_source(s);
    if (!(online_sources_ & src)) {
      next_slot();
      continue;
    }
    const float* v = nullptr;
    if (src == SRC_IMU) {
      if (!imu_read) {
        imu_read = true;
        ImuReading now_r;  // one more sample at the reading, then the mean since the previous one
        if (!imu_ || !imu_->read(now_r)) {  // one "IMU fault" for the whole local group
          uint8_t sym = cb::SYM_MSG_IMU_FAULT;
          build_predefined(tx, online_link_, 1, &sym, 1);
          ++imu_faults_;
          slot_ = S_ATT;
          chan_ = 0;
          return true;
        }
        imu_avg_.add(now_r);
        imu_avg_.mean(r);
      }
      if (s == S_MAG && !r.mag_ok) {
        next_slot();
        continue;
      }
      v = s == S_ACCEL ? r.accel : (s == S_GYRO ? r.gyro : r.mag);
    } else {
      const LinkState ls = telemetry_.link(now_ms);
      if (ls == LINK_UNKNOWN) {  // not yet known: skip all flight controller slots
        slot_ = 0;
        chan_ = 0;
        continue;
      }
      if (ls == LINK_LOST) {  // one "Telemetry link lost" for all flight controller slots
        uint8_t sym = cb::SYM_MSG_TELEMETRY_LINK_LOST;
        build_predefined(tx, online_link_, 1, &sym, 1);
        ++link_lost_;
        slot_ = 0;
        chan_ = 0;
        return true;
      }
      const FcValues& fc = telemetry_.values();
      const FcGroup g = s == S_ATT ? FC_ATTITUDE : s == S_BAT ? FC_BATTERY : s == S_ALT ? FC_ALTITUDE : FC_IMU;
      if (!telemetry_.received(g)) {
        next_slot();
        continue;
      }
      if (!telemetry_.fresh(g, now_ms)) {  // its message stopped: not sent
        ++stale_;
        next_slot();
        continue;
      }
      v = s == S_ATT ? fc.attitude : s == S_BAT ? fc.battery : s == S_ALT ? fc.altitude
                     : s == S_FC_ACCEL ? fc.accel : s == S_FC_GYRO ? fc.gyro : fc.mag;
    }
    if (online_mode_ == 2) {
      if (build_mode2_value(tx, online_link_, kSlotSensor[s], v) == FLOAT5_INVALID) {
        ++unavail_;  // no axis available: nothing to send
        next_slot();
        continue;
      }
      next_slot();
    } else {
      const uint8_t c = chan_;
      if (++chan_ >= 3) next_slot();
      if (build_mode1_value(tx, online_link_, kSlotSensor[s], (uint8_t)(c + 1), v[c]) == FLOAT5_INVALID) {
        ++unavail_;  // this channel is unavailable: the next one
        continue;
      }
    }
    ++readings_;
    return true;
  }
  return false;
}

void App::poll(uint32_t now_ms) {
  now_ms_ = now_ms;
  telemetry_.poll(now_ms);
  if (imu_) imu_->poll(now_ms);
  if (imu_ && phase_ == PHASE_ONLINE && (online_sources_ & SRC_IMU) && imu_->ok() &&
      (uint32_t)(now_ms - imu_sample_ms_) >= kImuSampleMs) {  // src/imu_avg.h: 100 Hz samples
    imu_sample_ms_ = now_ms;
    ImuReading r;
    if (imu_->read(r)) imu_avg_.add(r); else imu_avg_.reset();
  }
  Transmission* tx = sched_->submit_buffer();
  if (!tx) return;
  if (host_.queued()) {  // host transmissions go first; the reading grid restarts after them
    host_tx_build(host_.front(), *tx);
    host_.pop();
    ++host_tx_;
    anchored_ = false;
    submit_signed(*tx);
    return;
  }
  if (phase_ == PHASE_DONE) return;
  if (phase_ == PHASE_SCRIPT) {
    ScriptStep st = script_.step(*tx, link);
    if (st == STEP_TX) {
      submit_signed(*tx);
      return;
    }
    if (st == STEP_END) {
      phase_ = PHASE_DONE;
      return;
    }
    phase_ = PHASE_ONLINE;  // STEP_ONLINE (what the host has set wins over the script)
    if (!(host_set_ & HOST_MODE)) online_mode_ = script_.online_mode();
    if (!(host_set_ & HOST_TIMING)) online_period_ms_ = script_.online_period_ms();
    online_sources_ = script_.online_sources();
    online_link_ = script_.link(link);
    if (host_set_ & HOST_MODE) online_link_.scheme = link.scheme;
    if (host_set_ & HOST_TIMING) online_link_.r = link.r;
    anchored_ = false;
    next_due_ms_ = now_ms;
    slot_ = chan_ = 0;
    imu_avg_.reset();
    imu_sample_ms_ = now_ms;
  }
  // online: the next reading kOnlineAheadMs before it is due. Anchored (the previous reading was
  // sent on the grid): due one period after the previous due, and chained by the scheduler
  // (min_period). Not anchored (the first reading, or after a period with nothing to send or a
  // stall): at once, without a period constraint, and the grid restarts from it.
  if (anchored_) {
    int32_t early = (int32_t)(now_ms - (next_due_ms_ - kOnlineAheadMs));
    if (early < 0) return;
    if ((uint32_t)early > online_period_ms_) anchored_ = false;  // fell behind
  } else if ((int32_t)(now_ms - next_due_ms_) < 0) {
    return;  // after a period with nothing to send: wait for the retry time
  }
  if (!build_online(*tx, now_ms)) {  // nothing to send: try again in a period
    anchored_ = false;
    next_due_ms_ = now_ms + online_period_ms_;
    return;
  }
  imu_avg_.reset();  // the next reading averages the samples from here on
  if (anchored_) {
    tx->min_period_us = online_period_ms_ * 1000UL;
    next_due_ms_ += online_period_ms_;
  } else {
    tx->min_period_us = 0;
    next_due_ms_ = now_ms + kOnlineAnchorMs + online_period_ms_;
    anchored_ = true;
  }
  submit_signed(*tx);
}

void App::submit_signed(Transmission& tx) {
  auth_.sign(tx);
  sched_->submit();
}

}  // namespace npulse
