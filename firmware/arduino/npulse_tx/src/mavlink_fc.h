// The MAVLink C library as the firmware configures it (include this, not mavlink/ directly, so that
// every translation unit sees the same mavlink_message_t): a 64-byte payload buffer, enough for the
// messages used (the largest, BATTERY_STATUS, has 54), one channel, no signature checks. Frames are
// parsed by src/mavlink_rx.h (not the library's parser): any frame up to 255 payload bytes is walked
// by its length; only the known prefix of a used message is stored.
#pragma once
#define MAVLINK_MAX_PAYLOAD_LEN 64
#define MAVLINK_COMM_NUM_BUFFERS 1
#define MAVLINK_NO_SIGNATURE_CHECK
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 9
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Waddress-of-packed-member"
#endif
#include "mavlink/npulse_fc/mavlink.h"
static_assert(MAVLINK_MSG_ID_BATTERY_STATUS_LEN <= MAVLINK_MAX_PAYLOAD_LEN &&
                  MAVLINK_MSG_ID_SYS_STATUS_LEN <= MAVLINK_MAX_PAYLOAD_LEN,
              "the payload buffer holds every used message");
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 9
#pragma GCC diagnostic pop
#endif
