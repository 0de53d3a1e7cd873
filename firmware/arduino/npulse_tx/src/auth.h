// npulse transmitter: the authenticated framing (protocol/SPEC.md Sect. 1, Authentication;
// protocol/auth.py). Pure C++ (no Arduino.h). Compiled away when the codebook has no link.auth
// (cb::kAuthTagBits == 0: sign() does nothing).
//
// Every message copy carries, after its data symbols, the message counter (kAuthCounterBits) and the
// tag (the first kAuthTagBits of HMAC-SHA-256(key, fingerprint u64be || counter u32be || n u8 ||
// the n data pulse counts)), kAuthBitsPerSymbol bits per symbol, most significant first, each sent as
// the codebook symbol of v + 1 pulses; the check symbol (checked framing) comes after them and
// covers them. LEDs of one transmission with the same data share one counter value; every other
// message takes the next one, in LED order.
//
// EEPROM (kAuthEepromBytes at the base the board gives, the end of the EEPROM):
//   +0  key, 32 bytes            +32 the first 4 bytes of SHA-256(key) (mismatch: no key)
//   +36 slot A: reservation R u32le, ~R u32le     +44 slot B: the same
// Counter rule: R = the larger valid slot; every counter below R may have been used. At init the
// counter starts at R and R + kAuthCounterBlock is written to the older slot before any counter >= R
// is sent; whenever the counter reaches the reservation, the next one is written first. A torn write
// leaves the other slot, whose reservation still covers every counter sent. Wear: one 8-byte slot
// write per kAuthCounterBlock messages and per boot, alternating slots (protocol/SPEC.md Sect. 1, Authentication, "Firmware key and
// counter (EEPROM)": Wear).
// Without a key (erased EEPROM) messages are signed with the all-zero key: a receiver with the real
// key reports them unauthenticated.
#pragma once
#include <stdint.h>
#include "sha256.h"
#include "timeline.h"

namespace npulse {

constexpr uint8_t kAuthKeyBytes = 32;
constexpr uint16_t kAuthEepromBytes = 64;  // reserved at the end of the EEPROM (52 used)
constexpr uint32_t kAuthCounterBlock = 1024;
constexpr bool kAuthEnabled = cb::kAuthTagBits != 0;
constexpr uint8_t kAuthBits = kAuthEnabled ? cb::kAuthBitsPerSymbol : 1;
constexpr uint8_t kAuthSymbols = kAuthEnabled ? (uint8_t)((cb::kAuthCounterBits + cb::kAuthTagBits) / kAuthBits) : 0;
// data symbols an authenticated message keeps (the rest of 32, or of q - 2 with the check)
constexpr uint8_t kAuthMaxData =
    (uint8_t)((cb::kCheckModulus >= 3 && cb::kCheckModulus - 2 < kMaxSymbols ? cb::kCheckModulus - 2 : kMaxSymbols) -
              kAuthSymbols);

struct AuthStore {
  uint8_t (*read)(uint16_t addr, void* ctx);
  void (*write)(uint16_t addr, uint8_t v, void* ctx);  // AVR: eeprom_update_byte (unchanged bytes untouched)
  void* ctx;
};

class Auth {
 public:
  // Loads the key and the counter reservation from `store` at `base` (nullptr: no EEPROM, RAM only).
  void init(const AuthStore* store, uint16_t base);
  // SET_AUTH_KEY: stores the key (EEPROM) and uses it from the next transmission on. Another key
  // than the stored one restarts the counter at 0 (both reservation slots written 0); the same key
  // keeps it.
  void set_key(const uint8_t key[kAuthKeyBytes]);
  bool keyed() const { return keyed_; }
  uint32_t counter() const { return next_; }       // the next counter value to be sent
  uint32_t reserved() const { return reserved_; }  // counters below this may have been used
  uint16_t eeprom_writes() const { return writes_; }  // slot writes since init
  // Appends the counter and tag symbols to every LED's message (data truncated to kAuthMaxData).
  // False when the counter is exhausted: the LEDs without a counter left are dark.
  bool sign(Transmission& tx);

 private:
  void reserve();  // writes next_ + kAuthCounterBlock to the older slot
  void write32(uint16_t addr, uint32_t v);
  uint32_t read32(uint16_t addr) const;
  const AuthStore* st_;
  uint16_t base_;
  HmacSha256Key hk_;
  bool keyed_;
  uint8_t slot_;  // the slot written last (0 = A, 1 = B)
  uint32_t next_, reserved_;
  uint16_t writes_;
  uint8_t sym_of_[1u << kAuthBits];  // codebook symbol index of v + 1 pulses
};

// A build without link.auth holds this instead (no RAM for the key state, no SHA-256 code linked).
class AuthOff {
 public:
  void init(const AuthStore*, uint16_t) {}
  void set_key(const uint8_t*) {}
  bool keyed() const { return false; }
  uint32_t counter() const { return 0; }
  uint32_t reserved() const { return 0; }
  uint16_t eeprom_writes() const { return 0; }
  bool sign(Transmission&) { return true; }
};
template <bool On> struct AuthSelect { typedef Auth type; };
template <> struct AuthSelect<false> { typedef AuthOff type; };
typedef AuthSelect<kAuthEnabled>::type AuthFor;  // what the app holds

}  // namespace npulse
