// npulse transmitter: the protocol timeline (protocol/SPEC.md Sect. 2 and 4) as lazy edge generators.
// Pure C++ (no Arduino.h): compiles for AVR and natively (tests/firmware/native).
//
// All times are integer microseconds LOCAL to one transmission (0 = the transmission's start), so they
// never wrap; the scheduler maps them onto timer ticks.
#pragma once
#include <stdint.h>
#include "generated/npulse_codebook.h"

namespace npulse {

constexpr uint8_t kLeds = cb::kLeds;
constexpr uint8_t kMaxSymbols = 32;   // per LED per message (text messages are truncated to this)
constexpr uint8_t kLedMask = (uint8_t)((1u << kLeds) - 1u);

enum Scheme : uint8_t { SCHEME_DYNAMIC = 0, SCHEME_FIXED = 1 };

// Link parameters (SPEC Sect. 1 "link"), runtime-settable (host link), defaults from the codebook.
struct LinkParams {
  uint32_t t_on;    // pulse ON half
  uint32_t t_off;   // pulse OFF half (t_p = t_on + t_off)
  uint32_t b;       // B: dark after every symbol (dynamic)
  uint32_t g;       // G: dark between copies
  uint32_t g_t;     // G_T: minimum dark between transmissions
  uint8_t r;        // R: copies per message
  uint8_t scheme;   // Scheme
  uint8_t n_frame;  // N: pulse periods per fixed frame (number of codebook symbols)
};

LinkParams default_link_params();
// True when the parameters are usable by the scheduler: R >= 1, G > B, G_T > G, every interval at
// least kTimeQuantumUs (1 µs: SET_TIMING carries whole µs; Timer1 ticks every 0.5 µs), and the edge
// grid gcd(t_on, t_off, B, G) (link_grid_us) at least kMinEdgeGapUs (50 µs): every edge time of a
// transmission, on any LED, is a multiple of the grid (G_T > G separates transmissions), so two
// distinct port events are at least one grid apart. That much the firmware needs per event (issue
// 14, measured in simavr at 16 MHz with the NPULSE_ISR_PROBE build, t_p = 100 µs, both UARTs at line
// rate): the compare interrupt ~230 cycles (its early wait kEarlyTicks = 208, its fast part, up to
// ~155, runs inside that wait), the edge generator and ring push ~255-450 in the refill interrupt,
// the UART interrupts ~80: ~570-770 of the 800 cycles of 50 µs; the ring of precomputed writes
// (src/scheduler.h) never fell below 33 of its 63 entries. Every edge within 0.375 µs of the Python
// timeline at t_p 100, 200, 250, 500 and 1000 µs (tests/firmware/test_firmware_fast_link.py); the
// main loop gets the rest: too little for both UARTs at full line rate during back-to-back t_p =
// 100 µs transmissions, so their bytes wait in the receive rings (src/byte_ring.h: none lost).
// A 40 µs grid (t_p = 80 µs, 640 cycles) leaves the main loop next to nothing: refused.
// TxEdgeGen counts 16 bits of the grid: (t_off + B), (t_off + G) and the fixed frame + G must stay
// below 0xFFFF grids. paper-90: grid 1000 µs.
bool link_params_valid(const LinkParams& p);
constexpr uint32_t kTimeQuantumUs = 1;
constexpr uint32_t kMinEdgeGapUs = 50;  // was 100 before the ring of precomputed writes (issue 14)
// gcd(t_on, t_off, B, G): the grid of every edge time of a transmission (TxEdgeGen counts in it).
uint32_t link_grid_us(const LinkParams& p);

// Pulse count of a codebook symbol index (0 for an unknown index).
uint8_t symbol_pulses(uint8_t sym);

// Checked framing (SPEC Sect. 1, cb::kCheckModulus = q != 0): pulses k (1..q) of the check symbol that
// ends every copy of the message syms[0..n) (unknown indices are skipped, as the edge generator does):
// k + sum_i (i + 1) x_i == 0 mod q over the data pulse counts x_1..x_m. 0: no check symbol (q == 0,
// no data symbol, or more than q - 2 of them: tx_set_led truncates a checked message to q - 2 symbols,
// as it truncates every message to kMaxSymbols). Per-kind modulus (cb::kCheckModulusDigit = q_d != 0):
// a message with a digit (pulse count kDigitPulsesMin..kDigitPulsesMax) uses q_d, k in 1..q_d, and gets
// no check symbol beyond q_d - 2 data symbols (the header, if any, counts as one).
// With the transmitter ID (cb::kDroneIds != 0) ``header`` is the header's pulse count d (the drone ID),
// covered as data symbol 1 (weight 2) before the message's symbols; 0: no header.
uint8_t check_pulses(const uint8_t* syms, uint8_t n, uint8_t header = 0);

// Transmitter ID (SPEC Sect. 1 "Transmitter ID", cb::kDroneIds = D != 0): every copy starts with a header
// symbol of drone_id() pulses, 1..D. Default NPULSE_DRONE_ID (build flag, e.g. FW_DEFINES=-DNPULSE_DRONE_ID=2),
// else 1. set_drone_id returns false (and keeps the ID) for an ID outside 1..D or in a build without IDs.
bool set_drone_id(uint8_t id);
uint8_t drone_id();  // 0 in a build without transmitter IDs

// One transmission (SPEC Sect. 4): one message per LED, sent R times. n[led] == 0: the LED stays dark.
struct Transmission {
  LinkParams link;  // timing of this transmission (host changes apply from the next transmission on)
  uint8_t n[kLeds];
  uint8_t sym[kLeds][kMaxSymbols];
  // Online scheme: start no earlier than this long after the previous transmission's start
  // (0 = no constraint; SPEC Sect. 4 rule 3 "requested start", relative to the previous start).
  uint32_t min_period_us;
};

// Empty transmission with the given timing.
void tx_clear(Transmission& tx, const LinkParams& link);
// Mode 1 / same message on every LED.
void tx_set_all(Transmission& tx, const uint8_t* syms, uint8_t n);
void tx_set_led(Transmission& tx, uint8_t led, const uint8_t* syms, uint8_t n);

// Edges of one LED for one transmission, in order (rising first, alternating).
class LedEdgeGen {
 public:
  void begin(const LinkParams* p, const uint8_t* syms, uint8_t n);
  bool done() const { return done_; }
  uint32_t next_time() const { return t_next_; }  // valid when !done()
  uint8_t next_level() const { return level_next_; }  // 1 = rising
  void advance();
  // End e of the last copy (SPEC Sect. 4 rule 1); valid once done(). 0 for an empty message.
  uint32_t end_time() const { return end_; }

 private:
  void load_symbol();
  void finish_symbol();
  const LinkParams* p_;
  const uint8_t* syms_;
  uint8_t n_, copy_, idx_, pulses_left_, level_next_;
  uint8_t check_;            // pulses of the check symbol (0: none), sent after the last data symbol
  bool in_check_;            // the current symbol is the check symbol
  uint8_t header_;           // pulses of the transmitter-ID header (0: none), sent before the first data symbol
  bool in_header_;           // the current symbol is the header
  bool done_;
  uint32_t tp_, frame_;      // t_p, fixed frame length
  uint32_t sym_start_;       // start of the current symbol (slot)
  uint32_t pulse_start_;     // rising edge of the current pulse
  uint32_t t_next_, end_;
};

// All LEDs of one transmission merged into one stream of port writes: coincident edges of different
// LEDs give one event (SPEC Sect. 4 rule 4: LEDs run independently from the common start).
// Fast path (issue 14: advance() runs in the refill interrupt, once per port event, up to 20,000
// events/s at t_p = 100 µs, ~19,000/s sustained over a transmission): every edge time of a
// transmission is a multiple of the grid gcd(t_on, t_off, B, G) (B, G whole t_p), so each LED keeps a 16-bit countdown in grid units to its
// next edge; begin() resolves every LED's copy into pulse counts once (header, data symbols with
// pulses, check symbol); advance() takes the smallest countdown, subtracts it from all and toggles
// the LEDs that reach 0 (the same edges as LedEdgeGen, tests/firmware/native/test_timeline.cpp).
class TxEdgeGen {
 public:
  void begin(const LinkParams* p, const Transmission* tx);
  bool done() const { return done_; }
  // Next event: time (µs from the transmission start) and the full LED bit pattern after it.
  uint32_t next_time() const { return t_next_; }
  uint8_t next_port() const { return port_next_; }
  void advance();
  // max over LEDs of e_last (valid once done()).
  uint32_t end_time() const { return end_; }

 private:
  static constexpr uint16_t kIdle = 0xFFFF;  // countdown of an LED without edges left
  template <uint8_t L>
  void step();
  void symbol_end(uint8_t l);
  void next_event();
  uint16_t rem_[kLeds];                  // grid units from t_next_ to the LED's next edge
  uint32_t s_[kLeds];                    // grid index of the current symbol slot's start (fixed scheme)
  uint8_t idx_[kLeds], left_[kLeds], copy_[kLeds];
  uint8_t pul_[kLeds][kMaxSymbols + 2];  // pulse counts of one copy: header, data, check
  uint8_t np_[kLeds];
  uint16_t grid_, on_g_, off_g_, b_g_, g_g_, frame_g_;
  uint8_t r_;
  bool fixed_;
  uint8_t high_;  // LEDs that are on now (their next edge is a falling one)
  uint8_t port_, port_next_, toggle_;  // toggle_: the LEDs that switch at the next event
  bool done_;
  uint32_t now_g_, t_next_, end_;  // now_g_: grid index of t_next_ (kept for the fixed scheme only)
};

// ---- TxEdgeGen's per-event path, inline (issue 14): compiled into the refill interrupt with the
// scheduler's global object, so every member is a fixed address (no pointer arithmetic).

// LED L's edge at now_g_ was just taken: its countdown to the next edge (kIdle: no edges left).
// A template on the LED so that every member access has a constant offset (avr-gcc 5: half the
// cycles of the indexed loop; the refill runs it once per LED edge).
template <uint8_t L>
inline __attribute__((always_inline)) void TxEdgeGen::step() {
  constexpr uint8_t bit = (uint8_t)(1u << L);
  if (!(high_ & bit)) {  // a rising edge: falling after t_on
    high_ |= bit;
    rem_[L] = on_g_;
    return;
  }
  high_ &= (uint8_t)~bit;
  if (--left_[L]) {  // next pulse of the symbol
    rem_[L] = off_g_;
    return;
  }
  symbol_end(L);
}

// The earliest countdown: the next event's time and the LEDs that toggle there. Unrolled over the
// LEDs (constant offsets, the countdowns in registers; issue 14: once per port write).
inline __attribute__((always_inline)) void TxEdgeGen::next_event() {
  static_assert(kLeds >= 1 && kLeds <= 4, "TxEdgeGen handles 1 to 4 LEDs");
  uint16_t r0 = rem_[0];
  uint16_t r1 = kLeds > 1 ? rem_[kLeds > 1 ? 1 : 0] : kIdle;
  uint16_t r2 = kLeds > 2 ? rem_[kLeds > 2 ? 2 : 0] : kIdle;
  uint16_t r3 = kLeds > 3 ? rem_[kLeds > 3 ? 3 : 0] : kIdle;
  uint16_t m = r0;
  if (r1 < m) m = r1;
  if (r2 < m) m = r2;
  if (r3 < m) m = r3;
  if (m == kIdle) {
    done_ = true;
    return;
  }
  uint8_t toggle = 0;
  // an idle LED (kIdle) keeps its countdown: it is never the minimum while another LED has edges
  if (r0 != kIdle) {
    r0 = (uint16_t)(r0 - m);
    rem_[0] = r0;
    if (!r0) toggle |= 1;
  }
  if (kLeds > 1 && r1 != kIdle) {
    r1 = (uint16_t)(r1 - m);
    rem_[kLeds > 1 ? 1 : 0] = r1;
    if (!r1) toggle |= 2;
  }
  if (kLeds > 2 && r2 != kIdle) {
    r2 = (uint16_t)(r2 - m);
    rem_[kLeds > 2 ? 2 : 0] = r2;
    if (!r2) toggle |= 4;
  }
  if (kLeds > 3 && r3 != kIdle) {
    r3 = (uint16_t)(r3 - m);
    rem_[kLeds > 3 ? 3 : 0] = r3;
    if (!r3) toggle |= 8;
  }
  toggle_ = toggle;
  if (fixed_) now_g_ += m;  // the grid index: the fixed scheme's frames only
  t_next_ += m == 1 ? (uint32_t)grid_ : (uint32_t)m * grid_;
  port_next_ = (uint8_t)(port_ ^ toggle);
}

inline __attribute__((always_inline)) void TxEdgeGen::advance() {
  if (done_) return;
  port_ = port_next_;
  const uint8_t t = toggle_;  // the LEDs that toggle at now_g_ (countdown 0)
  static_assert(kLeds <= 4, "TxEdgeGen::advance steps at most 4 LEDs");
  if (t & 1) step<0>();
  if (kLeds > 1 && (t & 2)) step<(kLeds > 1 ? 1 : 0)>();
  if (kLeds > 2 && (t & 4)) step<(kLeds > 2 ? 2 : 0)>();
  if (kLeds > 3 && (t & 8)) step<(kLeds > 3 ? 3 : 0)>();
  next_event();
}

}  // namespace npulse
