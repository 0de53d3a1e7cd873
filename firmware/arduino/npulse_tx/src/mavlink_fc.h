// The MAVLink C library as the firmware configures it (include this, not mavlink/ directly, so that
// every translation unit sees the same mavlink_message_t): payloads up to 64 bytes (the largest
// message used, BATTERY_STATUS, has 54), one channel, no signature checks.
#pragma once
#define MAVLINK_MAX_PAYLOAD_LEN 64
#define MAVLINK_COMM_NUM_BUFFERS 1
#define MAVLINK_NO_SIGNATURE_CHECK
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 9
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Waddress-of-packed-member"
#endif
#include "mavlink/npulse_fc/mavlink.h"
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 9
#pragma GCC diagnostic pop
#endif
