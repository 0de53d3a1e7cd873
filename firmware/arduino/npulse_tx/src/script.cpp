#include "script.h"
#include <string.h>
#include "modes.h"
#include "scheduler.h"

namespace npulse {

uint16_t crc16_ccitt(uint16_t crc, uint8_t byte) {
  // poly 0x1021, MSB first, one byte at a time without a table (the same CRC as the bit loop it
  // replaced, ~4x faster on the AVR: the host link checks and signs every frame with it, issue 14)
  uint8_t x = (uint8_t)((crc >> 8) ^ byte);
  x ^= (uint8_t)(x >> 4);
  return (uint16_t)((crc << 8) ^ ((uint16_t)x << 12) ^ ((uint16_t)x << 5) ^ x);
}

bool Script::open(ByteReader rd, const void* ctx, uint16_t max_len, bool check_crc) {
  rd_ = rd;
  ctx_ = ctx;
  open_ = false;
  errors_ = 0;
  pos_ = 0;
  scheme_ = SCHEME_DYNAMIC;
  r_ = 0;
  period_ = 0;
  online_mode_ = 0;
  online_sources_ = 0;
  online_period_ms_ = 0;
  if (max_len < kScriptHeader + 2) return false;
  if (rd_(0, ctx_) != 'N' || rd_(1, ctx_) != 'P' || rd_(2, ctx_) != 1) return false;
  flags_ = rd_(3, ctx_);
  len_ = rd_(4, ctx_);
  if ((uint16_t)kScriptHeader + len_ + 2 > max_len) return false;
  uint16_t crc = 0xFFFF;
  for (uint16_t i = 0; i < (uint16_t)kScriptHeader + len_; ++i) crc = crc16_ccitt(crc, rd_(i, ctx_));
  uint16_t stored = (uint16_t)(rd_(kScriptHeader + len_, ctx_) | (rd_(kScriptHeader + len_ + 1, ctx_) << 8));
  if (check_crc && crc != stored) return false;
  open_ = true;
  return true;
}

uint32_t Script::rd32(uint16_t off) const {
  return (uint32_t)rd(off) | ((uint32_t)rd(off + 1) << 8) | ((uint32_t)rd(off + 2) << 16) |
         ((uint32_t)rd(off + 3) << 24);
}

float Script::rdf(uint16_t off) const {
  uint32_t u = rd32(off);
  float f;
  memcpy(&f, &u, sizeof f);
  return f;
}

LinkParams Script::link(const LinkParams& base) const {
  LinkParams link = base;
  if (scheme_ == SCHEME_FIXED) link.scheme = SCHEME_FIXED;
  if (r_) link.r = r_;
  return link;
}

ScriptStep Script::step(Transmission& tx, const LinkParams& base) {
  if (!open_) return STEP_END;
  bool wrapped = false;
  for (;;) {
    if (pos_ >= len_) {
      if (!repeat() || wrapped) {  // end; or a repeating script without any transmission
        open_ = false;
        return STEP_END;
      }
      pos_ = 0;
      wrapped = true;
      scheme_ = SCHEME_DYNAMIC;
      r_ = 0;
      period_ = 0;
    }
    const LinkParams link = this->link(base);
    const uint16_t o = (uint16_t)(kScriptHeader + pos_);
    const uint8_t type = rd(o);
    uint16_t size = 0;  // record bytes including the type
    bool produced = false;
    switch (type) {
      case REC_SCHEME:
        size = 2;
        scheme_ = rd(o + 1) == 1 ? SCHEME_FIXED : SCHEME_DYNAMIC;
        break;
      case REC_REDUNDANCY: {
        size = 2;
        uint8_t r = rd(o + 1);
        r_ = (r >= 1 && r <= 9) ? r : 0;
        break;
      }
      case REC_PERIOD:
        size = 5;
        period_ = rd32(o + 1);
        break;
      case REC_ONLINE: {
        size = 7;
        if (pos_ + size > len_) break;
        uint8_t mode = rd(o + 1);
        uint32_t ms = rd32(o + 2);
        uint8_t src = rd(o + 6);
        if ((mode != 1 && mode != 2) || ms == 0 || ms > kMaxPeriodUs / 1000 || src == 0) {
          size = 0;  // malformed
          break;
        }
        online_mode_ = mode;
        online_period_ms_ = ms;
        online_sources_ = src;
        open_ = false;  // the online scheme takes over for good
        return STEP_ONLINE;
      }
      case REC_ALL: {
        uint8_t n = rd(o + 1);
        size = (uint16_t)(2 + n);
        if (pos_ + size > len_) break;
        uint8_t syms[kMaxSymbols];
        uint8_t m = n > kMaxSymbols ? kMaxSymbols : n;
        for (uint8_t i = 0; i < m; ++i) syms[i] = rd(o + 2 + i);
        tx_clear(tx, link);
        tx_set_all(tx, syms, m);
        produced = true;
        break;
      }
      case REC_PER_LED: {
        tx_clear(tx, link);
        uint16_t q = (uint16_t)(o + 1);
        const uint16_t end = (uint16_t)(kScriptHeader + len_);
        bool ok = true;
        for (uint8_t l = 0; l < kLeds; ++l) {
          if (q >= end) { ok = false; break; }
          uint8_t n = rd(q);
          if ((uint16_t)(q + 1 + n) > end) { ok = false; break; }
          uint8_t syms[kMaxSymbols];
          uint8_t m = n > kMaxSymbols ? kMaxSymbols : n;
          for (uint8_t i = 0; i < m; ++i) syms[i] = rd(q + 1 + i);
          tx_set_led(tx, l, syms, m);
          q = (uint16_t)(q + 1 + n);
        }
        size = ok ? (uint16_t)(q - o) : (uint16_t)0xFFFF;
        produced = ok;
        break;
      }
      case REC_MODE3:
        size = 1;
        build_mode3(tx, link);
        produced = true;
        break;
      case REC_VALUE1:
        size = 7;
        if (pos_ + size > len_) break;
        produced = build_mode1_value(tx, link, rd(o + 1), rd(o + 2), rdf(o + 3)) != FLOAT5_INVALID;
        if (!produced) ++errors_;
        break;
      case REC_VALUE2: {
        size = 14;
        if (pos_ + size > len_) break;
        float xyz[3] = {rdf(o + 2), rdf(o + 6), rdf(o + 10)};
        produced = build_mode2_value(tx, link, rd(o + 1), xyz) != FLOAT5_INVALID;  // NaN axes: dark
        if (!produced) ++errors_;
        break;
      }
      default:
        size = 0;
        break;
    }
    if (size == 0 || pos_ + size > len_) {  // malformed: stop the script
      ++errors_;
      open_ = false;
      return STEP_END;
    }
    pos_ = (uint16_t)(pos_ + size);
    if (produced) {
      tx.min_period_us = period_;
      return STEP_TX;
    }
  }
}

}  // namespace npulse
