#include "auth.h"

#include <string.h>


namespace npulse {

// counter values 0 .. kAuthCounterLimit - 1 are usable
constexpr uint32_t kAuthCounterLimit =
    cb::kAuthCounterBits >= 32 ? 0xFFFFFFFFUL : (uint32_t)((1UL << (cb::kAuthCounterBits & 31)) & 0xFFFFFFFFUL);

// the key's check bytes in EEPROM: the first 4 bytes of SHA-256(key)
static void key_check(const uint8_t key[kAuthKeyBytes], uint8_t out[4]) {
  Sha256 s;
  uint8_t d[kSha256Bytes];
  s.init();
  s.update(key, kAuthKeyBytes);
  s.finish(d);
  for (uint8_t i = 0; i < 4; ++i) out[i] = d[i];
}

uint32_t Auth::read32(uint16_t addr) const {
  uint32_t v = 0;
  for (uint8_t i = 0; i < 4; ++i) v |= (uint32_t)st_->read((uint16_t)(base_ + addr + i), st_->ctx) << (8 * i);
  return v;
}

void Auth::write32(uint16_t addr, uint32_t v) {
  for (uint8_t i = 0; i < 4; ++i) st_->write((uint16_t)(base_ + addr + i), (uint8_t)(v >> (8 * i)), st_->ctx);
}

void Auth::init(const AuthStore* store, uint16_t base) {
  if (!kAuthEnabled) return;  // nothing of it in a build without link.auth
  st_ = store;
  base_ = base;
  keyed_ = false;
  writes_ = 0;
  next_ = reserved_ = 0;
  slot_ = 1;
  for (uint8_t v = 0; v < (uint8_t)(1u << kAuthBits); ++v) {
    sym_of_[v] = 0;
    for (uint8_t s = 0; s < cb::kSymbolCount; ++s)
      if (symbol_pulses(s) == v + 1u) {
        sym_of_[v] = s;
        break;
      }
  }
  uint8_t key[kAuthKeyBytes];
  memset(key, 0, sizeof key);
  if (st_) {
    for (uint8_t i = 0; i < kAuthKeyBytes; ++i) key[i] = st_->read((uint16_t)(base_ + i), st_->ctx);
    uint8_t want[4];
    key_check(key, want);
    keyed_ = true;
    for (uint8_t i = 0; i < 4; ++i) keyed_ = keyed_ && st_->read((uint16_t)(base_ + 32 + i), st_->ctx) == want[i];
    if (!keyed_) memset(key, 0, sizeof key);
    for (uint8_t s = 0; s < 2; ++s) {  // the larger valid reservation
      const uint16_t at = (uint16_t)(36 + 8 * s);
      const uint32_t r = read32(at), nr = read32((uint16_t)(at + 4));
      if (r == (uint32_t)~nr && r >= reserved_) {
        reserved_ = r;
        slot_ = s;
      }
    }
  }
  hmac_sha256_prepare(hk_, key, kAuthKeyBytes);
  memset(key, 0, sizeof key);
  next_ = reserved_;
}

void Auth::set_key(const uint8_t key[kAuthKeyBytes]) {
  if (!kAuthEnabled) return;
  // another key than the one in force: its counter starts again at 0 (the old key's recordings fail
  // the new tag); the same key again keeps the counter (else its own recordings would replay)
  bool same = keyed_ && st_;
  for (uint8_t i = 0; same && i < kAuthKeyBytes; ++i) same = st_->read((uint16_t)(base_ + i), st_->ctx) == key[i];
  if (!same) {
    next_ = 0;
    reserved_ = 0;
    if (st_)
      for (uint8_t s = 0; s < 2; ++s) {  // both slots: reservation 0 (the next sign reserves a block)
        write32((uint16_t)(36 + 8 * s), 0);
        write32((uint16_t)(40 + 8 * s), 0xFFFFFFFFUL);
      }
  }
  if (st_) {
    for (uint8_t i = 0; i < kAuthKeyBytes; ++i) st_->write((uint16_t)(base_ + i), key[i], st_->ctx);
    uint8_t chk[4];
    key_check(key, chk);
    for (uint8_t i = 0; i < 4; ++i) st_->write((uint16_t)(base_ + 32 + i), chk[i], st_->ctx);
  }
  hmac_sha256_prepare(hk_, key, kAuthKeyBytes);
  keyed_ = true;
}

void Auth::reserve() {
  uint32_t r = next_ + kAuthCounterBlock;
  if (r > kAuthCounterLimit || r < next_) r = kAuthCounterLimit;
  slot_ ^= 1;
  if (st_) {
    const uint16_t at = (uint16_t)(36 + 8 * slot_);
    write32(at, r);
    write32((uint16_t)(at + 4), ~r);
    ++writes_;
  }
  reserved_ = r;
}

static uint8_t append_bits(uint8_t* out, uint8_t n, const uint8_t* bits_msb, uint8_t nbits, uint8_t b,
                           const uint8_t* sym_of) {
  // nbits of the big-endian byte string bits_msb, b bits per symbol
  for (uint8_t k = 0; k < nbits; k = (uint8_t)(k + b)) {
    uint8_t v = 0;
    for (uint8_t j = 0; j < b; ++j) {
      const uint8_t bit = (uint8_t)(k + j);
      v = (uint8_t)((v << 1) | ((bits_msb[bit >> 3] >> (7 - (bit & 7))) & 1u));
    }
    out[n++] = sym_of[v];
  }
  return n;
}

bool Auth::sign(Transmission& tx) {
  if (!kAuthEnabled) return true;
  bool ok = true;
  for (uint8_t l = 0; l < kLeds; ++l) {
    if (!tx.n[l]) continue;
    if (tx.n[l] > kAuthMaxData) tx.n[l] = kAuthMaxData;
    uint8_t same = kLeds;  // an earlier LED with the same data (already signed: compare its data part)
    for (uint8_t j = 0; j < l && same == kLeds; ++j)
      if (tx.n[j] == tx.n[l] + kAuthSymbols && memcmp(tx.sym[j], tx.sym[l], tx.n[l]) == 0) same = j;
    if (same != kLeds) {
      memcpy(tx.sym[l], tx.sym[same], tx.n[same]);
      tx.n[l] = tx.n[same];
      continue;
    }
    if (next_ >= kAuthCounterLimit) {  // exhausted: never reuse a counter
      tx.n[l] = 0;
      ok = false;
      continue;
    }
    if (next_ >= reserved_) reserve();  // persist before the counter is used
    const uint32_t c = next_++;
    uint8_t counts[kMaxSymbols];
    uint8_t n = 0;
    for (uint8_t i = 0; i < tx.n[l]; ++i) {
      const uint8_t p = symbol_pulses(tx.sym[l][i]);
      if (p) counts[n++] = p;  // unknown indices send nothing (timeline.h): not covered either
    }
    uint8_t m[8 + 4 + 1 + kMaxSymbols];
    for (uint8_t i = 0; i < 8; ++i) m[i] = (uint8_t)(cb::kFingerprint >> (56 - 8 * i));
    for (uint8_t i = 0; i < 4; ++i) m[8 + i] = (uint8_t)(c >> (24 - 8 * i));
    m[12] = n;
    memcpy(m + 13, counts, n);
    uint8_t d[kSha256Bytes];
    hmac_sha256(hk_, m, (uint16_t)(13 + n), d);
    // counter: its low kAuthCounterBits as a big-endian bit string
    uint8_t cbits[4];
    const uint8_t cn = kAuthEnabled ? cb::kAuthCounterBits : 8;
    const uint32_t cv = cn >= 32 ? c : (c << (32 - cn));
    for (uint8_t i = 0; i < 4; ++i) cbits[i] = (uint8_t)(cv >> (24 - 8 * i));
    uint8_t k = tx.n[l];
    k = append_bits(tx.sym[l], k, cbits, cn, kAuthBits, sym_of_);
    k = append_bits(tx.sym[l], k, d, kAuthEnabled ? cb::kAuthTagBits : 0, kAuthBits, sym_of_);
    tx.n[l] = k;
  }
  return ok;
}

}  // namespace npulse
