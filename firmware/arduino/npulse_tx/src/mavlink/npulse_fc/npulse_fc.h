/** @file
 *  @brief MAVLink comm protocol generated from npulse_fc.xml
 *  @see http://mavlink.org
 */
#pragma once
#ifndef MAVLINK_NPULSE_FC_H
#define MAVLINK_NPULSE_FC_H

#ifndef MAVLINK_H
    #error Wrong include order: MAVLINK_NPULSE_FC.H MUST NOT BE DIRECTLY USED. Include mavlink.h from the same directory instead or set ALL AND EVERY defines from MAVLINK.H manually accordingly, including the #define MAVLINK_H call.
#endif

#define MAVLINK_NPULSE_FC_XML_HASH 1107968786250624383

#ifdef __cplusplus
extern "C" {
#endif

// MESSAGE LENGTHS AND CRCS

#ifndef MAVLINK_MESSAGE_LENGTHS
#define MAVLINK_MESSAGE_LENGTHS {}
#endif

#ifndef MAVLINK_MESSAGE_CRCS
#define MAVLINK_MESSAGE_CRCS {{0, 50, 9, 9, 0, 0, 0}, {1, 124, 31, 43, 0, 0, 0}, {26, 170, 22, 24, 0, 0, 0}, {27, 144, 26, 29, 0, 0, 0}, {30, 39, 28, 28, 0, 0, 0}, {33, 104, 28, 28, 0, 0, 0}, {116, 76, 22, 24, 0, 0, 0}, {147, 154, 36, 54, 0, 0, 0}}
#endif

#include "../protocol.h"

#define MAVLINK_ENABLED_NPULSE_FC

// ENUM DEFINITIONS



// MAVLINK VERSION

#ifndef MAVLINK_VERSION
#define MAVLINK_VERSION 3
#endif

#if (MAVLINK_VERSION == 0)
#undef MAVLINK_VERSION
#define MAVLINK_VERSION 3
#endif

// MESSAGE DEFINITIONS
#include "./mavlink_msg_heartbeat.h"
#include "./mavlink_msg_sys_status.h"
#include "./mavlink_msg_scaled_imu.h"
#include "./mavlink_msg_raw_imu.h"
#include "./mavlink_msg_attitude.h"
#include "./mavlink_msg_global_position_int.h"
#include "./mavlink_msg_scaled_imu2.h"
#include "./mavlink_msg_battery_status.h"

// base include



#if MAVLINK_NPULSE_FC_XML_HASH == MAVLINK_PRIMARY_XML_HASH
# define MAVLINK_MESSAGE_INFO {MAVLINK_MESSAGE_INFO_HEARTBEAT, MAVLINK_MESSAGE_INFO_SYS_STATUS, MAVLINK_MESSAGE_INFO_SCALED_IMU, MAVLINK_MESSAGE_INFO_RAW_IMU, MAVLINK_MESSAGE_INFO_ATTITUDE, MAVLINK_MESSAGE_INFO_GLOBAL_POSITION_INT, MAVLINK_MESSAGE_INFO_SCALED_IMU2, MAVLINK_MESSAGE_INFO_BATTERY_STATUS}
# define MAVLINK_MESSAGE_NAMES {{ "ATTITUDE", 30 }, { "BATTERY_STATUS", 147 }, { "GLOBAL_POSITION_INT", 33 }, { "HEARTBEAT", 0 }, { "RAW_IMU", 27 }, { "SCALED_IMU", 26 }, { "SCALED_IMU2", 116 }, { "SYS_STATUS", 1 }}
# if MAVLINK_COMMAND_24BIT
#  include "../mavlink_get_info.h"
# endif
#endif

#ifdef __cplusplus
}
#endif // __cplusplus
#endif // MAVLINK_NPULSE_FC_H
