#include "hostlink.h"

#include <string.h>
#include "app.h"
#include "modes.h"
#include "script.h"

namespace npulse {

uint16_t hl_crc16(const uint8_t* p, uint8_t n) {
  uint16_t crc = 0xFFFF;
  for (uint8_t i = 0; i < n; ++i) crc = crc16_ccitt(crc, p[i]);
  return crc;
}

uint8_t hl_cobs_encode(const uint8_t* in, uint8_t n, uint8_t* out) {
  uint8_t code_at = 0, o = 1, code = 1;  // n <= 253: no 0xFF blocks
  for (uint8_t i = 0; i < n; ++i) {
    if (in[i] == 0) {
      out[code_at] = code;
      code_at = o++;
      code = 1;
    } else {
      out[o++] = in[i];
      ++code;
    }
  }
  out[code_at] = code;
  return o;
}

// ---- CobsDecoder ----

void CobsDecoder::reset() {
  len_ = left_ = code_ = err_ = 0;
  started_ = false;
}

void CobsDecoder::put(uint8_t b) {
  if (len_ >= hl::kMaxPayload) {
    err_ = ERR_OVERSIZE;  // the rest of the frame is skipped up to its delimiter
    return;
  }
  buf_[len_++] = b;
}

CobsDecoder::Event CobsDecoder::feed(uint8_t b) {
  if (b == 0) {
    Event ev = EV_NONE;
    if (started_) {
      if (!err_ && left_) err_ = ERR_COBS;  // the last block runs past the delimiter
      ev = err_ ? EV_ERROR : EV_FRAME;
    }
    started_ = false;
    left_ = code_ = 0;
    return ev;
  }
  if (!started_) {  // the first byte of a frame is a COBS code
    started_ = true;
    len_ = 0;
    err_ = ERR_NONE;
  }
  if (err_) return EV_NONE;
  if (left_ == 0) {  // a code byte: the previous block (unless 0xFF) ended with a zero
    if (code_ != 0 && code_ != 0xFF) put(0);
    code_ = b;
    left_ = (uint8_t)(b - 1);
  } else {
    put(b);
    --left_;
  }
  return EV_NONE;
}

// ---- replies ----

static uint8_t* put16(uint8_t* p, uint16_t v) {
  p[0] = (uint8_t)v;
  p[1] = (uint8_t)(v >> 8);
  return p + 2;
}
static uint8_t* put32(uint8_t* p, uint32_t v) {
  p = put16(p, (uint16_t)v);
  return put16(p, (uint16_t)(v >> 16));
}

void hl_status_body(const HostStatus& s, uint8_t out[hl::kStatusBody]) {
  uint8_t* p = out;
  *p++ = s.mode;
  *p++ = s.scheme;
  p = put32(p, (uint32_t)s.fingerprint);
  p = put32(p, (uint32_t)(s.fingerprint >> 32));
  p = put16(p, s.frames_ok);
  p = put16(p, s.frames_rejected);
  p = put16(p, s.mavlink_ok);
  p = put16(p, s.mavlink_bad);
  *p++ = s.queue;
  *p++ = s.imu_ok;
  p = put32(p, s.uptime_ms);
  p = put16(p, s.transmissions);
  p = put16(p, s.mav_unknown);
  p = put16(p, s.mav_bad_crc);
  p = put16(p, s.mav_garbage);
  p = put16(p, s.mav_overrun);
  p = put16(p, s.mav_filtered);
  p = put16(p, s.fc_stale);
  *p++ = s.fc_sysid;
  *p++ = s.fc_compid;
  *p++ = s.fc_link;
  *p++ = s.imu_addr;
  p = put16(p, s.late_aborts);
  put16(p, s.mag_overflows);
}

void HostLink::reply(uint8_t type, uint8_t seq, const uint8_t* body, uint8_t n) {
  uint8_t payload[2 + hl::kStatusBody + 2];
  if (n > hl::kStatusBody) return;
  payload[0] = type;
  payload[1] = seq;
  memcpy(payload + 2, body, n);
  put16(payload + 2 + n, hl_crc16(payload, (uint8_t)(2 + n)));
  uint8_t wire[sizeof payload + 2];
  uint8_t len = hl_cobs_encode(payload, (uint8_t)(n + 4), wire);
  wire[len++] = 0;
  if ((uint16_t)(kHostTxRing - tx_available()) < len) {  // whole frames only
    ++replies_dropped_;
    return;
  }
  for (uint8_t i = 0; i < len; ++i) tx_[tx_head_++ & (kHostTxRing - 1)] = wire[i];
}

void HostLink::ack(uint8_t type, uint8_t seq, uint8_t result) {
  const uint8_t body[3] = {type, seq, result};
  reply(hl::ACK, seq, body, 3);
}

// ---- HostLink ----

void HostLink::init() {
  dec_.reset();
  tx_head_ = tx_tail_ = 0;
  q_first_ = q_n_ = 0;
  last_type_ = last_seq_ = last_len_ = 0;
  last_crc_ = 0;
  frames_ok_ = frames_rejected_ = replies_dropped_ = duplicates_ = 0;
}

void HostLink::on_byte(uint8_t b, App& app) {
  CobsDecoder::Event ev = dec_.feed(b);
  if (ev == CobsDecoder::EV_FRAME) {
    handle(dec_.data(), dec_.size(), app);
  } else if (ev == CobsDecoder::EV_ERROR) {
    ++frames_rejected_;
  }
}

void HostLink::pop() {
  if (!q_n_) return;
  q_first_ = (uint8_t)((q_first_ + 1) % kHostQueueLen);
  --q_n_;
}

HostTx* HostLink::enqueue_slot() {
  if (q_n_ >= kHostQueueLen) return nullptr;
  HostTx* h = &q_[(q_first_ + q_n_) % kHostQueueLen];
  ++q_n_;
  return h;
}

namespace {

// Body length of each command type (0xFF: count-prefixed symbol list, 2 + count).
uint8_t body_len(uint8_t type) {
  switch (type) {
    case hl::SET_MODE: return 2;
    case hl::SEND_VALUE1: return 6;
    case hl::SEND_VALUE3: return 13;
    case hl::SET_TIMING: return 10;
    case hl::QUERY_STATUS: return 0;
    case hl::SET_MAVLINK_SOURCE: return 2;
    case hl::SET_AUTH_KEY: return kAuthKeyBytes;
    case hl::SEND_PREDEFINED:
    case hl::SEND_SYMBOLS: return 0xFF;
    default: return 0xFE;  // not a command
  }
}

uint16_t rd16(const uint8_t* p) { return (uint16_t)(p[0] | (p[1] << 8)); }

bool finite_f32(const uint8_t* p) { return (p[3] & 0x7F) != 0x7F || (p[2] & 0x80) == 0; }
bool nan_f32(const uint8_t* p) { return !finite_f32(p) && ((p[2] & 0x7F) | p[1] | p[0]) != 0; }

bool is_sensor(uint8_t c) {
  switch (c) {
    case cb::SENSOR_GYROSCOPE: case cb::SENSOR_ACCELEROMETER: case cb::SENSOR_MAGNETOMETER:
    case cb::SENSOR_ATTITUDE: case cb::SENSOR_BATTERY: case cb::SENSOR_ALTITUDE:
      return true;
    default:
      return false;
  }
}
bool is_axis(uint8_t c) { return c == cb::AXIS_X || c == cb::AXIS_Y || c == cb::AXIS_Z; }

// A `message` symbol: not a digit, LED ID or letter (the kinds of the codebook's alphabet).
bool is_message(uint8_t s) {
  if (s >= cb::kSymbolCount) return false;
  for (uint8_t d = 0; d < 10; ++d)
    if (cb::kDigitSymbol[d] == s) return false;
  for (uint8_t k = 0; k < kLeds; ++k)
    if (cb::kLedIdSymbol[k] == s) return false;
  return s < cb::SYM_LETTER_A || s > cb::SYM_LETTER_Z;
}

bool is_send(uint8_t type) {
  return type == hl::SEND_PREDEFINED || type == hl::SEND_VALUE1 || type == hl::SEND_VALUE3 ||
         type == hl::SEND_SYMBOLS;
}

}  // namespace

void HostLink::handle(const uint8_t* p, uint8_t n, App& app) {
  if (n < 4) {  // shorter than type + seq + CRC (over 64 bytes: the decoder's error)
    ++frames_rejected_;
    return;
  }
  const uint8_t m = (uint8_t)(n - 2);
  const uint16_t crc = hl_crc16(p, m);
  if (rd16(p + m) != crc) {
    ++frames_rejected_;
    return;
  }
  const uint8_t type = p[0], seq = p[1];
  const uint8_t* body = p + 2;
  const uint8_t bn = (uint8_t)(m - 2);
  const uint8_t want = body_len(type);
  if (want == 0xFE) {
    ++frames_rejected_;
    ack(type, seq, hl::UNKNOWN_COMMAND);
    return;
  }
  if (want == 0xFF ? (bn < 2 || bn != 2 + body[1]) : bn != want) {
    ++frames_rejected_;
    ack(type, seq, hl::BAD_LENGTH);
    return;
  }
  ++frames_ok_;
  if (is_send(type) && type == last_type_ && seq == last_seq_ && bn == last_len_ && crc == last_crc_) {
    ++duplicates_;  // a retry of the last accepted send: its ACK was lost
    ack(type, seq, hl::OK);
    return;
  }
  const uint8_t result = execute(type, seq, body, bn, app);
  if (is_send(type) && result == hl::OK) {
    last_type_ = type;
    last_seq_ = seq;
    last_len_ = bn;
    last_crc_ = crc;
  }
  ack(type, seq, result);
}

uint8_t HostLink::execute(uint8_t type, uint8_t seq, const uint8_t* body, uint8_t n, App& app) {
  (void)n;
  switch (type) {
    case hl::QUERY_STATUS: {
      HostStatus s;
      app.host_status(s);
      s.frames_ok = frames_ok_;
      s.frames_rejected = frames_rejected_;
      s.queue = q_n_;
      uint8_t out[hl::kStatusBody];
      hl_status_body(s, out);
      reply(hl::STATUS, seq, out, hl::kStatusBody);
      return hl::OK;
    }
    case hl::SET_MODE: {
      const uint8_t mode = body[0], scheme = body[1];
      if (mode < 1 || mode > 3 || (scheme != SCHEME_DYNAMIC && scheme != SCHEME_FIXED)) return hl::BAD_VALUE;
      if (mode != 3) {
        app.host_set_mode(mode, scheme);
        return hl::OK;
      }
      HostTx* h = enqueue_slot();  // mode 3 has no other command: the LED IDs are sent once
      if (!h) return hl::BUSY;
      h->type = hl::SET_MODE;
      h->a = 3;
      h->b = h->n = 0;
      h->link = app.link;
      h->link.scheme = scheme;
      return hl::OK;
    }
    case hl::SET_AUTH_KEY:  // the key of the authenticated framing (EEPROM), from the next transmission on
      if (!kAuthEnabled) return hl::BAD_VALUE;
      app.host_set_auth_key(body);
      return hl::OK;
    case hl::SET_MAVLINK_SOURCE: {
      const uint8_t sysid = body[0], compid = body[1];
      if (sysid == 0 && compid != 0) return hl::BAD_VALUE;
      app.host_set_mavlink_source(sysid, compid);
      return hl::OK;
    }
    case hl::SET_TIMING: {
      const uint16_t tp = rd16(body), on = rd16(body + 2);
      const uint8_t b = body[4], g = body[5], gt = body[6], r = body[7];
      const uint16_t online_ms = rd16(body + 8);
      if (tp % kTimeQuantumUs || on % kTimeQuantumUs || on == 0 || on >= tp || b < 1 || g <= b || gt <= g ||
          r < 1 || online_ms < 1)
        return hl::BAD_VALUE;
      LinkParams lp = app.link;
      lp.t_on = on;
      lp.t_off = (uint32_t)(tp - on);
      lp.b = (uint32_t)b * tp;
      lp.g = (uint32_t)g * tp;
      lp.g_t = (uint32_t)gt * tp;
      lp.r = r;
      if (!link_params_valid(lp)) return hl::BAD_VALUE;
      app.host_set_timing(lp, online_ms);
      return hl::OK;
    }
    case hl::SEND_PREDEFINED: {
      const uint8_t mode = body[0], count = body[1];
      if (mode == 1 ? count != 1 : (mode != 2 || count < 1 || count > kLeds)) return hl::BAD_VALUE;
      for (uint8_t i = 0; i < count; ++i)
        if (!is_message(body[2 + i])) return hl::BAD_VALUE;
      HostTx* h = enqueue_slot();
      if (!h) return hl::BUSY;
      h->type = type;
      h->a = mode;
      h->b = 0;
      h->n = count;
      memcpy(h->data, body + 2, count);
      h->link = app.link;
      return hl::OK;
    }
    case hl::SEND_VALUE1:
    case hl::SEND_VALUE3: {
      const bool one = type == hl::SEND_VALUE1;
      const uint8_t* v = body + (one ? 2 : 1);
      const uint8_t nv = one ? 1 : 3;
      if (!is_sensor(body[0]) || (one && !is_axis(body[1]))) return hl::BAD_VALUE;
      uint8_t nan = 0;  // SEND_VALUE3: a NaN component is unavailable (its LED stays dark)
      for (uint8_t i = 0; i < nv; ++i) {
        if (!one && nan_f32(v + 4 * i)) {
          ++nan;
          continue;
        }
        if (!finite_f32(v + 4 * i)) return hl::BAD_VALUE;
      }
      if (nan == nv) return hl::BAD_VALUE;  // nothing to send
      HostTx* h = enqueue_slot();
      if (!h) return hl::BUSY;
      h->type = type;
      h->a = body[0];
      h->b = one ? body[1] : 0;
      h->n = 0;
      memcpy(h->data, v, 4 * nv);
      h->link = app.link;
      return hl::OK;
    }
    case hl::SEND_SYMBOLS: {
      const uint8_t mask = body[0], count = body[1];
      if (mask == 0 || (mask & (uint8_t)~kLedMask) || count < 1 || count > kMaxSymbols) return hl::BAD_VALUE;
      for (uint8_t i = 0; i < count; ++i)
        if (body[2 + i] >= cb::kSymbolCount) return hl::BAD_VALUE;
      HostTx* h = enqueue_slot();
      if (!h) return hl::BUSY;
      h->type = type;
      h->a = mask;
      h->b = 0;
      h->n = count;
      memcpy(h->data, body + 2, count);
      h->link = app.link;
      return hl::OK;
    }
    default:
      return hl::UNKNOWN_COMMAND;  // not reached (body_len)
  }
}

static float f32_at(const uint8_t* p) {
  uint32_t u = (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
  float f;
  memcpy(&f, &u, sizeof f);
  return f;
}

void host_tx_build(const HostTx& h, Transmission& tx) {
  switch (h.type) {
    case hl::SEND_PREDEFINED:
      build_predefined(tx, h.link, h.a, h.data, h.n);
      break;
    case hl::SEND_VALUE1:
      build_mode1_value(tx, h.link, h.a, h.b, f32_at(h.data));  // finite: checked on arrival
      break;
    case hl::SEND_VALUE3: {
      const float xyz[3] = {f32_at(h.data), f32_at(h.data + 4), f32_at(h.data + 8)};
      build_mode2_value(tx, h.link, h.a, xyz);  // NaN components: dark LEDs
      break;
    }
    case hl::SEND_SYMBOLS:
      tx_clear(tx, h.link);
      for (uint8_t l = 0; l < kLeds; ++l)
        if (h.a & (1u << l)) tx_set_led(tx, l, h.data, h.n);
      break;
    default:  // SET_MODE 3
      build_mode3(tx, h.link);
      break;
  }
  tx.min_period_us = 0;
}

}  // namespace npulse
