#include "telemetry.h"

#include <string.h>

// frames are parsed into our own buffer (mavlink_frame_char_buffer, no per-channel static buffers)
#include "mavlink_fc.h"

namespace npulse {

namespace {
mavlink_message_t g_rx;
mavlink_status_t g_status;
constexpr float kG = 9.80665f;
}  // namespace

void Telemetry::init() {
  memset(&v_, 0, sizeof v_);
  memset(&g_rx, 0, sizeof g_rx);
  memset(&g_status, 0, sizeof g_status);
  hb_pending_ = hb_seen_ = have_bat_status_ = started_ = false;
  last_hb_ms_ = start_ms_ = 0;
  frames_ = bad_crc_ = garbage_ = ignored_ = heartbeats_ = 0;
}

void Telemetry::on_byte(uint8_t c) {
  const bool idle = g_status.parse_state <= MAVLINK_PARSE_STATE_IDLE;
  uint8_t r = mavlink_frame_char_buffer(&g_rx, &g_status, c, nullptr, nullptr);
  if (r == MAVLINK_FRAMING_OK) {
    ++frames_;
    handle();
  } else if (r == MAVLINK_FRAMING_BAD_CRC || r == MAVLINK_FRAMING_BAD_SIGNATURE) {
    ++bad_crc_;
  } else if (idle && g_status.parse_state <= MAVLINK_PARSE_STATE_IDLE) {
    ++garbage_;  // not a start byte
  } else if (!idle && g_status.parse_state <= MAVLINK_PARSE_STATE_IDLE) {
    ++garbage_;  // a frame broken off (bad length or flags)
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

void Telemetry::handle() {
  const mavlink_message_t* m = &g_rx;
  switch (m->msgid) {
    case MAVLINK_MSG_ID_HEARTBEAT:
      if (mavlink_msg_heartbeat_get_autopilot(m) != 8) {  // MAV_AUTOPILOT_INVALID: a GCS, not the FC
        hb_pending_ = true;
        ++heartbeats_;
      }
      break;
    case MAVLINK_MSG_ID_ATTITUDE:
      v_.attitude[0] = mavlink_msg_attitude_get_roll(m);
      v_.attitude[1] = mavlink_msg_attitude_get_pitch(m);
      v_.attitude[2] = mavlink_msg_attitude_get_yaw(m);
      v_.attitude_ok = true;
      break;
    case MAVLINK_MSG_ID_SYS_STATUS: {
      if (have_bat_status_) break;
      uint16_t mv = mavlink_msg_sys_status_get_voltage_battery(m);
      int16_t ca = mavlink_msg_sys_status_get_current_battery(m);
      int8_t pct = mavlink_msg_sys_status_get_battery_remaining(m);
      if (mv == UINT16_MAX) break;
      v_.battery[0] = mv / 1000.0f;
      v_.battery[1] = ca < 0 ? 0.0f : ca / 100.0f;
      v_.battery[2] = pct < 0 ? 0.0f : (float)pct;
      v_.battery_ok = true;
      break;
    }
    case MAVLINK_MSG_ID_BATTERY_STATUS: {
      if (mavlink_msg_battery_status_get_id(m) != 0) break;
      uint16_t cells[10];
      mavlink_msg_battery_status_get_voltages(m, cells);
      uint32_t mv = 0;
      bool any = false;
      for (uint8_t i = 0; i < 10; ++i)
        if (cells[i] != UINT16_MAX) {
          mv += cells[i];
          any = true;
        }
      if (!any) break;
      int16_t ca = mavlink_msg_battery_status_get_current_battery(m);
      int8_t pct = mavlink_msg_battery_status_get_battery_remaining(m);
      v_.battery[0] = mv / 1000.0f;
      v_.battery[1] = ca < 0 ? 0.0f : ca / 100.0f;
      v_.battery[2] = pct < 0 ? 0.0f : (float)pct;
      v_.battery_ok = true;
      have_bat_status_ = true;
      break;
    }
    case MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
      v_.altitude[0] = mavlink_msg_global_position_int_get_relative_alt(m) / 1000.0f;
      v_.altitude[1] = mavlink_msg_global_position_int_get_alt(m) / 1000.0f;
      v_.altitude[2] = -mavlink_msg_global_position_int_get_vz(m) / 100.0f;
      v_.altitude_ok = true;
      break;
    case MAVLINK_MSG_ID_SCALED_IMU:
      imu_from(v_, mavlink_msg_scaled_imu_get_xacc(m), mavlink_msg_scaled_imu_get_yacc(m),
               mavlink_msg_scaled_imu_get_zacc(m), mavlink_msg_scaled_imu_get_xgyro(m),
               mavlink_msg_scaled_imu_get_ygyro(m), mavlink_msg_scaled_imu_get_zgyro(m),
               mavlink_msg_scaled_imu_get_xmag(m), mavlink_msg_scaled_imu_get_ymag(m),
               mavlink_msg_scaled_imu_get_zmag(m));
      break;
    case MAVLINK_MSG_ID_SCALED_IMU2:
      imu_from(v_, mavlink_msg_scaled_imu2_get_xacc(m), mavlink_msg_scaled_imu2_get_yacc(m),
               mavlink_msg_scaled_imu2_get_zacc(m), mavlink_msg_scaled_imu2_get_xgyro(m),
               mavlink_msg_scaled_imu2_get_ygyro(m), mavlink_msg_scaled_imu2_get_zgyro(m),
               mavlink_msg_scaled_imu2_get_xmag(m), mavlink_msg_scaled_imu2_get_ymag(m),
               mavlink_msg_scaled_imu2_get_zmag(m));
      break;
    case MAVLINK_MSG_ID_RAW_IMU:
      imu_from(v_, mavlink_msg_raw_imu_get_xacc(m), mavlink_msg_raw_imu_get_yacc(m),
               mavlink_msg_raw_imu_get_zacc(m), mavlink_msg_raw_imu_get_xgyro(m),
               mavlink_msg_raw_imu_get_ygyro(m), mavlink_msg_raw_imu_get_zgyro(m),
               mavlink_msg_raw_imu_get_xmag(m), mavlink_msg_raw_imu_get_ymag(m),
               mavlink_msg_raw_imu_get_zmag(m));
      break;
    default:
      ++ignored_;
      break;
  }
}

void Telemetry::poll(uint32_t now_ms) {
  if (!started_) {
    started_ = true;
    start_ms_ = now_ms;
  }
  if (hb_pending_) {
    hb_pending_ = false;
    hb_seen_ = true;
    last_hb_ms_ = now_ms;
  }
}

LinkState Telemetry::link(uint32_t now_ms) const {
  if (hb_seen_) return (uint32_t)(now_ms - last_hb_ms_) <= kLinkTimeoutMs ? LINK_OK : LINK_LOST;
  if (!started_ || (uint32_t)(now_ms - start_ms_) <= kLinkTimeoutMs) return LINK_UNKNOWN;
  return LINK_LOST;
}

}  // namespace npulse
