// npulse transmitter: MAVLink 1/2 frame parser for the flight-controller link (UART1). Pure C++.
//
// Rule (firmware/README.md "MAVLink input"):
//   - A frame starts at 0xFD (MAVLink 2) or 0xFE (MAVLink 1); any other byte between frames is
//     garbage (counted). A MAVLink 2 header with incompat flags other than 0x01 (signed) is broken
//     off (one garbage count) and scanning resumes with the next byte.
//   - Every frame is walked to its end by its length byte (0..255 payload bytes, plus the 13-byte
//     signature when signed): its payload is never rescanned for start bytes.
//   - Messages of the trimmed dialect (src/mavlink/, the CRC_EXTRA table): the payload is kept up
//     to MAVLINK_MAX_PAYLOAD_LEN bytes (a longer frame from a newer dialect, with more extension
//     fields, keeps its known prefix) and the CRC is computed over the whole frame as it streams by:
//     FRAME_OK (the payload zero-filled to the message's length, MAVLink 2 truncation) or
//     FRAME_BAD_CRC.
//   - Other message ids: skipped by their length without buffering (FRAME_UNKNOWN): their CRC
//     cannot be checked without their CRC_EXTRA, so they are neither "ok" nor "bad CRC".
//   - Signatures are skipped, not checked.
#pragma once
#include <stdint.h>
#include "mavlink_fc.h"

namespace npulse {

class MavFramer {
 public:
  enum Result : uint8_t {
    NONE = 0,       // inside a frame, or a start byte
    FRAME_OK,       // a frame of a known message with a good CRC: msg() holds it
    FRAME_BAD_CRC,  // a frame of a known message whose CRC does not match
    FRAME_UNKNOWN,  // a complete frame of a message id outside the dialect (CRC unchecked)
    GARBAGE,        // a byte outside frames, or a broken-off header
  };
  void reset();
  Result feed(uint8_t c);
  // The last FRAME_OK message (msgid, sysid, compid, len, payload): valid until the next feed.
  const mavlink_message_t& msg() const { return m_; }

 private:
  enum State : uint8_t { IDLE, HEADER, PAYLOAD, CRC1, CRC2, SIGNATURE };
  Result finish();  // end of a frame: its verdict
  mavlink_message_t m_;
  uint16_t crc_;
  uint8_t state_, v2_, hdr_idx_, left_, idx_, crc_lo_, incompat_, known_len_, crc_extra_, verdict_;
  bool known_;
};

}  // namespace npulse
