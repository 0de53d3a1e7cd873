#include "mavlink_rx.h"

#include <string.h>

namespace npulse {

void MavFramer::reset() {
  memset(&m_, 0, sizeof m_);
  state_ = IDLE;
  crc_ = 0;
  v2_ = hdr_idx_ = left_ = idx_ = crc_lo_ = incompat_ = known_len_ = crc_extra_ = verdict_ = 0;
  known_ = false;
}

MavFramer::Result MavFramer::feed(uint8_t c) {
  switch (state_) {
    case IDLE:
      if (c == MAVLINK_STX || c == MAVLINK_STX_MAVLINK1) {
        v2_ = c == MAVLINK_STX;
        state_ = HEADER;
        hdr_idx_ = 0;
        crc_ = 0xFFFF;  // X.25, as crc_init
        incompat_ = 0;
        m_.msgid = 0;
        return NONE;
      }
      return GARBAGE;
    case HEADER: {
      crc_accumulate(c, &crc_);
      // MAVLink 2: len incompat compat seq sysid compid id0 id1 id2; MAVLink 1: len seq sysid compid id
      uint8_t k = hdr_idx_++;
      if (!v2_ && k >= 1) k = (uint8_t)(k + 2);  // map v1 positions onto the v2 ones
      switch (k) {
        case 0: m_.len = c; break;
        case 1:
          incompat_ = c;
          if (c & ~MAVLINK_IFLAG_SIGNED) {  // unknown incompatible feature: not a frame we can walk
            state_ = IDLE;
            return GARBAGE;
          }
          break;
        case 2: break;  // compat flags
        case 3: m_.seq = c; break;
        case 4: m_.sysid = c; break;
        case 5: m_.compid = c; break;
        case 6: m_.msgid = c; break;
        case 7: m_.msgid |= (uint32_t)c << 8; break;
        case 8: m_.msgid |= (uint32_t)c << 16; break;
      }
      if (k == 8 || (!v2_ && k == 6)) {
        const mavlink_msg_entry_t* e = mavlink_get_msg_entry(m_.msgid);
        known_ = e != nullptr;
        crc_extra_ = e ? e->crc_extra : 0;
        known_len_ = e ? (e->max_msg_len < MAVLINK_MAX_PAYLOAD_LEN ? e->max_msg_len : MAVLINK_MAX_PAYLOAD_LEN) : 0;
        m_.incompat_flags = incompat_;
        left_ = m_.len;
        idx_ = 0;
        state_ = left_ ? PAYLOAD : CRC1;
      }
      return NONE;
    }
    case PAYLOAD:
      crc_accumulate(c, &crc_);
      if (known_ && idx_ < MAVLINK_MAX_PAYLOAD_LEN) _MAV_PAYLOAD_NON_CONST(&m_)[idx_] = (char)c;
      ++idx_;
      if (--left_ == 0) state_ = CRC1;
      return NONE;
    case CRC1:
      crc_lo_ = c;
      state_ = CRC2;
      return NONE;
    case CRC2:
      verdict_ = FRAME_UNKNOWN;
      if (known_) {
        crc_accumulate(crc_extra_, &crc_);
        verdict_ = crc_lo_ == (uint8_t)(crc_ & 0xFF) && c == (uint8_t)(crc_ >> 8) ? FRAME_OK : FRAME_BAD_CRC;
      }
      if (v2_ && (incompat_ & MAVLINK_IFLAG_SIGNED)) {  // the verdict waits for the signature's end
        left_ = MAVLINK_SIGNATURE_BLOCK_LEN;
        state_ = SIGNATURE;
        return NONE;
      }
      return finish();
    case SIGNATURE:
      if (--left_) return NONE;
      return finish();
    default:
      state_ = IDLE;
      return NONE;
  }
}

MavFramer::Result MavFramer::finish() {
  state_ = IDLE;
  if (verdict_ == FRAME_OK) {  // zero-fill a truncated payload (MAVLink 2 drops trailing zeros)
    uint8_t* p = (uint8_t*)_MAV_PAYLOAD_NON_CONST(&m_);
    uint8_t have = m_.len < MAVLINK_MAX_PAYLOAD_LEN ? m_.len : MAVLINK_MAX_PAYLOAD_LEN;
    if (have < known_len_) memset(p + have, 0, (size_t)(known_len_ - have));
  }
  return (Result)verdict_;
}

}  // namespace npulse
