// npulse transmitter: the host link on UART0 (USB), protocol/SPEC.md Sect. 6 and
// protocol/hostlink.py. Pure C++ (no Arduino.h): bytes in (from the main loop, never from an
// interrupt), reply bytes out through a ring buffer that src/board.cpp drains into UART0.
//
// Frame on the wire: COBS(payload) 0x00, payload = type u8, seq u8, body, CRC-16/CCITT-FALSE u16le
// over type..body, at most 64 bytes. The decoder runs byte by byte in a bounded buffer (64 bytes) and
// resynchronises at every 0x00.
//
// Policy (the same as host/bridge/standin.py):
//   - no reply, frames_rejected + 1: bad COBS block, payload under 4 or over 64 bytes, bad CRC;
//   - ACK UNKNOWN_COMMAND, frames_rejected + 1: valid CRC, type not a command (ACK/STATUS included);
//   - ACK BAD_LENGTH, frames_rejected + 1: valid CRC, body length wrong for the type;
//   - otherwise frames_ok + 1 and ACK OK / BAD_VALUE / BUSY; QUERY_STATUS gets STATUS, then ACK.
//   - a SEND_* command identical to the last accepted one (type, seq, body) is a retry whose ACK
//     was lost: ACK OK again, not queued twice.
//   - BAD_VALUE: SET_MODE mode not 1..3 or scheme not 0 (dynamic) / 1 (fixed) (2, ascii, is not
//     implemented in the firmware); SEND_PREDEFINED mode not 1/2, mode 1 with count != 1, mode 2
//     with count not 1..P, an index that is not a message symbol; SEND_VALUE1/3 with an unknown
//     sensor or axis code, a NaN/inf SEND_VALUE1 value, an inf SEND_VALUE3 component or three NaN
//     ones (a NaN component is "unavailable": its LED stays dark, SPEC Sect. 3; out-of-range
//     values saturate); SET_MAVLINK_SOURCE with sysid 0 and compid != 0; SET_TIMING that is not
//     a valid link (t_on >= t_p, B < 1, G <= B, G_T <= G, R < 1, online period 0) or whose t_p or
//     t_on is not a multiple of 10 µs (kTimeQuantumUs), whose gcd(t_on, t_p - t_on) is under 150 µs
//     (kMinEdgeGapUs), or beyond link_params_valid's bounds;
//     SEND_SYMBOLS with no symbol or more than kMaxSymbols (32), an LED mask of 0 or with bits
//     beyond P, or an index >= the codebook size; SET_AUTH_KEY (32-byte key, src/auth.h) when the
//     codebook has no link.auth.
//   - BUSY: kHostQueueLen (4) host transmissions are waiting to be handed to the LED scheduler.
// Accepted sends (and SET_MODE mode 3, the LED IDs) are queued with the link parameters in force
// when they arrive; the app hands them to the scheduler ahead of its own script / online readings.
#pragma once
#include <stdint.h>
#include "timeline.h"

namespace npulse {

class App;

namespace hl {
enum Type : uint8_t {
  SET_MODE = 0x01, SEND_PREDEFINED = 0x02, SEND_VALUE1 = 0x03, SEND_VALUE3 = 0x04, SET_TIMING = 0x05,
  QUERY_STATUS = 0x06, SEND_SYMBOLS = 0x07, SET_MAVLINK_SOURCE = 0x08, SET_AUTH_KEY = 0x0A, ACK = 0x80,
  STATUS = 0x81,
};
enum Result : uint8_t { OK = 0, BAD_LENGTH = 1, BAD_VALUE = 2, BUSY = 3, UNKNOWN_COMMAND = 4 };
constexpr uint8_t kMaxPayload = 64;  // type + seq + body + CRC
constexpr uint8_t kStatusBody = 46;
}  // namespace hl

constexpr uint8_t kHostQueueLen = 4;
constexpr uint16_t kHostTxRing = 256;  // power of two; room for 4 STATUS + ACK replies (61 B each)

// CRC-16/CCITT-FALSE over n bytes (crc16("123456789") = 0x29B1).
uint16_t hl_crc16(const uint8_t* p, uint8_t n);
// COBS-encode n (<= 253) bytes into out (n + 1 bytes, no delimiter); returns the length.
uint8_t hl_cobs_encode(const uint8_t* in, uint8_t n, uint8_t* out);

// Incremental COBS frame decoder: feed() every received byte.
class CobsDecoder {
 public:
  enum Event : uint8_t { EV_NONE = 0, EV_FRAME = 1, EV_ERROR = 2 };
  enum Error : uint8_t { ERR_NONE = 0, ERR_COBS = 1, ERR_OVERSIZE = 2 };
  void reset();
  // EV_FRAME: a delimiter ended a well-formed COBS frame, data()/size() hold its payload (valid until
  // the next feed). EV_ERROR: a delimiter ended a malformed one (error()). Empty frames (0x00 0x00)
  // are delimiter noise: EV_NONE.
  Event feed(uint8_t b);
  const uint8_t* data() const { return buf_; }
  uint8_t size() const { return len_; }
  Error error() const { return (Error)err_; }

 private:
  void put(uint8_t b);
  uint8_t buf_[hl::kMaxPayload];
  uint8_t len_;
  uint8_t left_;   // data bytes left in the current COBS block (0: the next byte is a code)
  uint8_t code_;   // code of the current block (0 before the first)
  uint8_t err_;
  bool started_;   // inside a frame (at least one byte since the last 0x00)
};

// STATUS body fields (SPEC Sect. 6), in wire order. Counters are u16, wrapping.
struct HostStatus {
  uint8_t mode, scheme;
  uint64_t fingerprint;
  uint16_t frames_ok, frames_rejected, mavlink_ok, mavlink_bad;
  uint8_t queue, imu_ok;
  uint32_t uptime_ms;
  uint16_t transmissions;
  // MAVLink input (appended, issue 15): frames of messages outside the dialect, known frames with
  // a wrong CRC, bytes outside frames, UART receive buffer found full, good frames from another
  // system/component than the locked autopilot, readings not sent because their value was older
  // than kValueMaxAgeMs; the locked autopilot (0, 0: none yet) and the link state (LinkState).
  uint16_t mav_unknown, mav_bad_crc, mav_garbage, mav_overrun, mav_filtered, fc_stale;
  uint8_t fc_sysid, fc_compid, fc_link;
  // issue 15 (appended): the IMU's I2C address (0x68 / 0x69; 0 = none answers), transmissions
  // aborted for a late LED interrupt (src/scheduler.h), magnetometer samples dropped for ST2.HOFL
  uint8_t imu_addr;
  uint16_t late_aborts, mag_overflows;
};
// The STATUS body (hl::kStatusBody bytes, little-endian).
void hl_status_body(const HostStatus& s, uint8_t out[hl::kStatusBody]);

// A host transmission waiting for the scheduler.
struct HostTx {
  uint8_t type;  // hl::Type (SET_MODE: mode 3, the LED IDs)
  uint8_t a;     // SEND_PREDEFINED: mode; SEND_VALUE1/3: sensor; SEND_SYMBOLS: LED mask
  uint8_t b;     // SEND_VALUE1: axis
  uint8_t n;     // number of symbols
  uint8_t data[kMaxSymbols];  // symbols, or the f32 values (little-endian as received)
  LinkParams link;            // timing in force when the command arrived
};
// Fill tx from a host transmission.
void host_tx_build(const HostTx& h, Transmission& tx);

class HostLink {
 public:
  void init();
  // One byte from UART0; a completed frame is executed at once into `app` (main loop context).
  void on_byte(uint8_t b, App& app);

  // ---- replies: src/board.cpp moves them into its UART0 transmit ring as room allows ----
  uint16_t tx_available() const { return (uint16_t)(tx_head_ - tx_tail_); }
  uint8_t tx_pop() { return tx_[tx_tail_++ & (kHostTxRing - 1)]; }

  // ---- queued transmissions (the app takes them) ----
  uint8_t queued() const { return q_n_; }
  const HostTx& front() const { return q_[q_first_]; }
  void pop();

  uint16_t frames_ok() const { return frames_ok_; }
  uint16_t frames_rejected() const { return frames_rejected_; }
  uint16_t replies_dropped() const { return replies_dropped_; }  // no room in the TX ring
  uint16_t duplicates() const { return duplicates_; }
  // bytes lost to a full UART0 receive ring (src/byte_ring.h): counted as rejected frames, one per
  // byte (the frame they belonged to fails its CRC or never completes; a host resends it)
  void note_rx_lost(uint16_t n) { frames_rejected_ = (uint16_t)(frames_rejected_ + n); }

 private:
  void handle(const uint8_t* p, uint8_t n, App& app);
  uint8_t execute(uint8_t type, uint8_t seq, const uint8_t* body, uint8_t n, App& app);
  HostTx* enqueue_slot();
  void reply(uint8_t type, uint8_t seq, const uint8_t* body, uint8_t n);
  void ack(uint8_t type, uint8_t seq, uint8_t result);

  CobsDecoder dec_;
  uint8_t tx_[kHostTxRing];
  uint16_t tx_head_, tx_tail_;
  HostTx q_[kHostQueueLen];
  uint8_t q_first_, q_n_;
  // the last accepted SEND_* (retry detection): type, seq, body length, CRC of the frame
  uint8_t last_type_, last_seq_, last_len_;
  uint16_t last_crc_;
  uint16_t frames_ok_, frames_rejected_, replies_dropped_, duplicates_;
};

}  // namespace npulse
