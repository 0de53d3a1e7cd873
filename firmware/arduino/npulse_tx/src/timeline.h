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
// True when the parameters are usable by the scheduler: R >= 1, G > B, G_T > G, every interval a
// positive multiple of kTimeQuantumUs (10 µs, the resolution of SET_TIMING), and the greatest common
// divisor of t_on, t_off, B, G, G_T at least kMinEdgeGapUs (150 µs): every edge time of a
// transmission, on any LED, is an integer combination of these intervals, so any two distinct edge
// times are a multiple of that gcd apart, at least kMinEdgeGapUs. That much the compare interrupt
// needs (scheduler.h kEarlyTicks + kMinLeadTicks) and, above all, the refill: generating one port
// event takes ~1,000-1,200 cycles and the compare ISR ~500 (spin included), 1,600 cycles = 100 µs
// at 16 MHz (measured in simavr with the NPULSE_ISR_PROBE build; at t_p = 100 µs, edges 50 µs
// apart, the queue runs dry after 8 events and the transmission is aborted as late), and the UART
// interrupts and host-link parsing at full line rate need the rest: t_p = 200 µs (100 µs apart)
// keeps up idle but not with both UARTs busy, t_p = 300 µs does (tests/firmware/test_firmware_fast_link.py).
// paper-90: gcd 1000 µs; the fastest accepted symmetric pulse is t_p = 300 µs, ON 150 µs.
bool link_params_valid(const LinkParams& p);
constexpr uint32_t kTimeQuantumUs = 10;
constexpr uint32_t kMinEdgeGapUs = 150;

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
  void compute_next();
  LedEdgeGen led_[kLeds];
  uint8_t port_, port_next_;
  bool done_;
  uint32_t t_next_, end_;
};

}  // namespace npulse
