// npulse transmitter: the offline scheme's message script. A script is a byte string (compiled-in
// default in flash, or a user script in EEPROM) that the app turns into transmissions one by one.
// Pure C++ (no Arduino.h): bytes come through a reader callback.
//
// Layout (all multi-byte values little-endian):
//   0..2  'N' 'P' 0x01          magic and version
//   3     flags                 bit 0: repeat the script forever
//   4     len                   number of record bytes that follow
//   5..   records (len bytes)
//   5+len CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) over bytes 0 .. 4+len, 2 bytes LE
// Records (each transmission record queues one transmission, R copies, SPEC Sect. 4):
//   0x01 s                      scheme for the following records: 0 dynamic, 1 fixed
//   0x02 n sym*n                mode 1 / all LEDs: n symbol indices
//   0x03 (n sym*n)*P            per LED: P lists
//   0x04                        mode 3: LED IDs
//   0x05 sensor axis f32        mode 1 value (NaN / inf: skipped and counted in errors())
//   0x06 sensor f32 f32 f32     mode 2 value (x, y, z; a NaN / inf axis: its LED dark, all three:
//                               skipped and counted in errors())
//   0x07 u32                    min_period_us for the following records (online scheme; 0 = none)
//   0x08 r                      redundancy R for the following records (1..9)
//   0x09 mode u32 src           online scheme from here on (the script ends): sensor readings in
//                               mode 1 or 2, one every u32 ms (the app's default: 3000), from the
//                               sources src (app.h OnlineSource bits)
#pragma once
#include <stdint.h>
#include "timeline.h"

namespace npulse {

typedef uint8_t (*ByteReader)(uint16_t addr, const void* ctx);

enum ScriptRecord : uint8_t {
  REC_SCHEME = 1, REC_ALL = 2, REC_PER_LED = 3, REC_MODE3 = 4, REC_VALUE1 = 5, REC_VALUE2 = 6,
  REC_PERIOD = 7, REC_REDUNDANCY = 8, REC_ONLINE = 9,
};
enum ScriptStep : uint8_t { STEP_END = 0, STEP_TX = 1, STEP_ONLINE = 2 };
constexpr uint8_t kScriptHeader = 5;
constexpr uint8_t kScriptRepeat = 1;

uint16_t crc16_ccitt(uint16_t crc, uint8_t byte);

class Script {
 public:
  // Validates magic, version, length (<= max_len) and (check_crc) the CRC. False: do not use it.
  bool open(ByteReader rd, const void* ctx, uint16_t max_len, bool check_crc = true);
  // STEP_TX: tx holds the next transmission (link = base timing with the script's overrides).
  // STEP_ONLINE: an online record; online_mode() / online_period_ms() / link() tell how.
  // STEP_END: end of a non-repeating script, or a malformed record (the script stops).
  ScriptStep step(Transmission& tx, const LinkParams& base);
  bool next(Transmission& tx, const LinkParams& base) { return step(tx, base) == STEP_TX; }
  LinkParams link(const LinkParams& base) const;  // base with the script's current overrides
  uint8_t online_mode() const { return online_mode_; }
  uint32_t online_period_ms() const { return online_period_ms_; }
  uint8_t online_sources() const { return online_sources_; }
  bool repeat() const { return (flags_ & kScriptRepeat) != 0; }
  uint16_t errors() const { return errors_; }

 private:
  uint8_t rd(uint16_t off) const { return rd_(off, ctx_); }
  uint32_t rd32(uint16_t off) const;
  float rdf(uint16_t off) const;
  ByteReader rd_;
  const void* ctx_;
  uint8_t flags_, len_;
  uint16_t pos_;  // offset in the record area
  uint8_t scheme_, r_;
  uint32_t period_;
  uint8_t online_mode_, online_sources_;
  uint32_t online_period_ms_;
  uint16_t errors_;
  bool open_;
};

}  // namespace npulse
