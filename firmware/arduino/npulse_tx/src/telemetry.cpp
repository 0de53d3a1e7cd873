#include "telemetry.h"

#include <math.h>
#include <string.h>

#include "mavlink_fc.h"

namespace npulse {

namespace {
constexpr float kG = 9.80665f;
constexpr uint8_t kAutopilotInvalid = 8;  // MAV_AUTOPILOT_INVALID: not a flight controller
constexpr uint8_t kTypeGcs = 6;           // MAV_TYPE_GCS
const float kNaN = NAN;
}  // namespace

void Telemetry::init() {
  rx_.reset();
  cfg_sys_ = cfg_comp_ = 0;
  ok_ = unknown_ = bad_crc_ = garbage_ = overrun_ = filtered_ = heartbeats_ = 0;
  now_ms_ = 0;
  set_source(0, 0);
}

void Telemetry::set_source(uint8_t sysid, uint8_t compid) {
  memset(&v_, 0, sizeof v_);
  memset(t_ms_, 0, sizeof t_ms_);
  pending_ = seen_ = 0;
  hb_pending_ = hb_seen_ = started_ = bat_status_pending_ = bat_status_seen_ = false;
  last_hb_ms_ = start_ms_ = bat_status_ms_ = 0;
  imu_rank_ = kImuRanks;
  imu_pending_ = false;
  imu_ms_ = 0;
  cfg_sys_ = sysid;
  cfg_comp_ = sysid ? compid : 0;
  lock_sys_ = lock_comp_ = 0;
  if (cfg_sys_ && cfg_comp_) {  // fully configured: locked from the start
    lock_sys_ = cfg_sys_;
    lock_comp_ = cfg_comp_;
  }
}

void Telemetry::on_byte(uint8_t c) {
  switch (rx_.feed(c)) {
    case MavFramer::FRAME_OK:
      ++ok_;
      handle(&rx_.msg());
      break;
    case MavFramer::FRAME_BAD_CRC: ++bad_crc_; break;
    case MavFramer::FRAME_UNKNOWN: ++unknown_; break;
    case MavFramer::GARBAGE: ++garbage_; break;
    default: break;
  }
}

static void imu_from(FcValues& v, int16_t ax, int16_t ay, int16_t az, int16_t gx, int16_t gy, int16_t gz,
                     int16_t mx, int16_t my, int16_t mz) {
  v.accel[0] = ax * (kG / 1000.0f);
  v.accel[1] = ay * (kG / 1000.0f);
  v.accel[2] = az * (kG / 1000.0f);
  v.gyro[0] = gx / 1000.0f;
  v.gyro[1] = gy / 1000.0f;
  v.gyro[2] = gz / 1000.0f;
  v.mag[0] = mx / 10.0f;
  v.mag[1] = my / 10.0f;
  v.mag[2] = mz / 10.0f;
  v.imu_ok = true;
}

// current (cA, -1: unknown) and remaining (%, -1: unknown) as the battery's A and %
static void battery_rest(float* b, int16_t ca, int8_t pct) {
  b[1] = ca == -1 ? kNaN : ca / 100.0f;
  b[2] = pct == -1 ? kNaN : (float)pct;
}

bool Telemetry::from_source(const mavlink_message_t* m) {
  if (m->msgid == MAVLINK_MSG_ID_HEARTBEAT) {
    const bool autopilot = mavlink_msg_heartbeat_get_autopilot(m) != kAutopilotInvalid &&
                           mavlink_msg_heartbeat_get_type(m) != kTypeGcs;
    if (!lock_sys_ && autopilot && (!cfg_sys_ || m->sysid == cfg_sys_)) {  // lock onto it
      lock_sys_ = m->sysid;
      lock_comp_ = m->compid;
    }
    if (lock_sys_ && m->sysid == lock_sys_ && m->compid == lock_comp_) return autopilot;
    if (autopilot) ++filtered_;  // another vehicle's (or component's) autopilot heartbeat
    return false;                // a GCS / camera / gimbal heartbeat: neither used nor filtered
  }
  if (lock_sys_ && m->sysid == lock_sys_ && m->compid == lock_comp_) return true;
  ++filtered_;
  return false;
}

void Telemetry::handle(const mavlink_message_t* m) {
  if (!from_source(m)) return;
  switch (m->msgid) {
    case MAVLINK_MSG_ID_HEARTBEAT:
      hb_pending_ = true;
      ++heartbeats_;
      break;
    case MAVLINK_MSG_ID_ATTITUDE:
      v_.attitude[0] = mavlink_msg_attitude_get_roll(m);
      v_.attitude[1] = mavlink_msg_attitude_get_pitch(m);
      v_.attitude[2] = mavlink_msg_attitude_get_yaw(m);
      v_.attitude_ok = true;
      update(FC_ATTITUDE);
      break;
    case MAVLINK_MSG_ID_SYS_STATUS: {
      // BATTERY_STATUS (id 0) wins while it is fresh
      if (bat_status_seen_ && (uint32_t)(now_ms_ - bat_status_ms_) <= kValueMaxAgeMs) break;
      if (bat_status_pending_) break;
      const uint16_t mv = mavlink_msg_sys_status_get_voltage_battery(m);
      const int16_t ca = mavlink_msg_sys_status_get_current_battery(m);
      const int8_t pct = mavlink_msg_sys_status_get_battery_remaining(m);
      if (mv == UINT16_MAX && ca == -1 && pct == -1) break;  // nothing known
      v_.battery[0] = mv == UINT16_MAX ? kNaN : mv / 1000.0f;
      battery_rest(v_.battery, ca, pct);
      v_.battery_ok = true;
      update(FC_BATTERY);
      break;
    }
    case MAVLINK_MSG_ID_BATTERY_STATUS: {
      if (mavlink_msg_battery_status_get_id(m) != 0) break;
      uint16_t cells[10];
      uint16_t ext[4];
      mavlink_msg_battery_status_get_voltages(m, cells);
      mavlink_msg_battery_status_get_voltages_ext(m, ext);
      uint32_t mv = 0;
      bool any = false;
      for (uint8_t i = 0; i < 10; ++i)
        if (cells[i] != UINT16_MAX) {  // UINT16_MAX: no such cell / unknown
          mv += cells[i];
          any = true;
        }
      for (uint8_t i = 0; i < 4; ++i)
        if (ext[i] != 0 && ext[i] != UINT16_MAX) mv += ext[i];  // 0: not supported
      const int16_t ca = mavlink_msg_battery_status_get_current_battery(m);
      const int8_t pct = mavlink_msg_battery_status_get_battery_remaining(m);
      if (!any && ca == -1 && pct == -1) break;  // nothing known
      v_.battery[0] = any ? mv / 1000.0f : kNaN;
      battery_rest(v_.battery, ca, pct);
      v_.battery_ok = true;
      bat_status_pending_ = true;
      update(FC_BATTERY);
      break;
    }
    case MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
      v_.altitude[0] = mavlink_msg_global_position_int_get_relative_alt(m) / 1000.0f;
      v_.altitude[1] = mavlink_msg_global_position_int_get_alt(m) / 1000.0f;
      v_.altitude[2] = -mavlink_msg_global_position_int_get_vz(m) / 100.0f;
      v_.altitude_ok = true;
      update(FC_ALTITUDE);
      break;
    case MAVLINK_MSG_ID_SCALED_IMU:
      if (!imu_takes(0)) break;
      imu_from(v_, mavlink_msg_scaled_imu_get_xacc(m), mavlink_msg_scaled_imu_get_yacc(m),
               mavlink_msg_scaled_imu_get_zacc(m), mavlink_msg_scaled_imu_get_xgyro(m),
               mavlink_msg_scaled_imu_get_ygyro(m), mavlink_msg_scaled_imu_get_zgyro(m),
               mavlink_msg_scaled_imu_get_xmag(m), mavlink_msg_scaled_imu_get_ymag(m),
               mavlink_msg_scaled_imu_get_zmag(m));
      update(FC_IMU);
      break;
    case MAVLINK_MSG_ID_SCALED_IMU2:
      if (!imu_takes(2)) break;
      imu_from(v_, mavlink_msg_scaled_imu2_get_xacc(m), mavlink_msg_scaled_imu2_get_yacc(m),
               mavlink_msg_scaled_imu2_get_zacc(m), mavlink_msg_scaled_imu2_get_xgyro(m),
               mavlink_msg_scaled_imu2_get_ygyro(m), mavlink_msg_scaled_imu2_get_zgyro(m),
               mavlink_msg_scaled_imu2_get_xmag(m), mavlink_msg_scaled_imu2_get_ymag(m),
               mavlink_msg_scaled_imu2_get_zmag(m));
      update(FC_IMU);
      break;
    case MAVLINK_MSG_ID_RAW_IMU:
      if (!imu_takes(1)) break;
      imu_from(v_, mavlink_msg_raw_imu_get_xacc(m), mavlink_msg_raw_imu_get_yacc(m),
               mavlink_msg_raw_imu_get_zacc(m), mavlink_msg_raw_imu_get_xgyro(m),
               mavlink_msg_raw_imu_get_ygyro(m), mavlink_msg_raw_imu_get_zgyro(m),
               mavlink_msg_raw_imu_get_xmag(m), mavlink_msg_raw_imu_get_ymag(m),
               mavlink_msg_raw_imu_get_zmag(m));
      update(FC_IMU);
      break;
    default:
      break;
  }
}

void Telemetry::poll(uint32_t now_ms) {
  now_ms_ = now_ms;
  if (!started_) {
    started_ = true;
    start_ms_ = now_ms;
  }
  if (hb_pending_) {
    hb_pending_ = false;
    hb_seen_ = true;
    last_hb_ms_ = now_ms;
  }
  if (bat_status_pending_) {
    bat_status_pending_ = false;
    bat_status_seen_ = true;
    bat_status_ms_ = now_ms;
  }
  if (imu_pending_) {
    imu_pending_ = false;
    imu_ms_ = now_ms;
  }
  for (uint8_t g = 0; g < FC_GROUPS; ++g)
    if (pending_ & (1u << g)) t_ms_[g] = now_ms;
  pending_ = 0;
}

bool Telemetry::imu_takes(uint8_t rank) {
  const bool current_fresh =
      imu_rank_ < kImuRanks && (imu_pending_ || (uint32_t)(now_ms_ - imu_ms_) <= kValueMaxAgeMs);
  if (current_fresh && rank > imu_rank_) return false;
  imu_rank_ = rank;
  imu_pending_ = true;
  return true;
}

bool Telemetry::fresh(FcGroup g, uint32_t now_ms) const {
  if (!received(g)) return false;
  if (pending_ & (1u << g)) return true;  // arrived since the last poll
  return (uint32_t)(now_ms - t_ms_[g]) <= kValueMaxAgeMs;
}

LinkState Telemetry::link(uint32_t now_ms) const {
  if (hb_seen_) return (uint32_t)(now_ms - last_hb_ms_) <= kLinkTimeoutMs ? LINK_OK : LINK_LOST;
  if (!started_ || (uint32_t)(now_ms - start_ms_) <= kLinkTimeoutMs) return LINK_UNKNOWN;
  return LINK_LOST;
}

}  // namespace npulse
