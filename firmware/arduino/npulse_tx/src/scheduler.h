// npulse transmitter: timer-exact LED scheduler. Pure C++ (no Arduino.h, no registers): the AVR glue
// (src/board.cpp) runs Timer1 free at F_CPU/8 (2 ticks per µs).
//
// Generation is decoupled from output (issue 14, t_p = 100 µs): the producer (refill(), the edge
// generator TxEdgeGen) runs ahead into a ring of kRingLen precomputed port writes (the 16-bit tick
// of the write and the PORTA byte after it); the consumer (the Timer1 compare interrupt) only
// writes the byte, takes the next ring entry and arms its compare. For an LED event at tick E the
// OCR1A compare fires kEarlyTicks before E; its interrupt (assembly, board.cpp)
//   1. runs compare_fast() (16-bit, no calls): takes the next ring entry, arms its compare, sets the
//      next port value and spin target, and when the ring has room raises the refill interrupt
//      (Timer1 compare B, fired at once); what it cannot do (a wake-up, an empty ring, a late write
//      or entry) it leaves to compare_slow(), which that interrupt runs first, interrupts off;
//   2. waits until TCNT1's low byte reaches spin_lo() = E's low byte, then writes port_next() to
//      PORTA. Step 1 runs inside that wait when the interrupt came early enough (the normal case),
//      after the write otherwise (another interrupt held it off): an interrupt that was running when
//      the compare fired (UART RX, TWI, Timer0) delays the edge only by what exceeds kEarlyTicks;
//   3. the refill interrupt re-enables interrupts and calls refill(), which runs the edge
//      generator until the ring is full. UART/I2C interrupts and further compares preempt it, and
//      it preempts the main loop, so a long main-loop iteration (MAVLink frame, host frame, IMU read)
//      never starves it; only the CPU's total budget can (then the ring runs dry: an underrun, below).
//
// Time: a 32-bit extended tick count whose low 16 bits are TCNT1. Each transmission's local µs
// timeline is mapped to ticks as base + 2 * t_us; only tick differences are used, so the counter
// may wrap. Gaps longer than the 16-bit timer are bridged by filler entries (the producer inserts
// one every kStepTicks: they rewrite the unchanged port value), and an empty ring by wake-ups.
//
// Underrun (the ring's head entry is due too soon to arm, or the ring ran dry in the middle of a
// transmission, because the producer fell behind) and a late interrupt (a write more than kLateWriteTicks after its tick) both abort the transmission:
// LEDs dark at once, the rest of it dropped, counted in late_aborts() (STATUS late_aborts); the
// firmware never sends a shifted pulse train.
#pragma once
#include <stdint.h>
#include "timeline.h"

#if defined(NPULSE_ISR_PROBE) && defined(__AVR__)  // debug build: PB5 (pin 11) high around one entry
#include <avr/io.h>
#define NPULSE_PROBE_GEN_ON() (PORTB |= (1 << PB5))
#define NPULSE_PROBE_GEN_OFF() (PORTB &= (uint8_t)~(1 << PB5))
#else
#define NPULSE_PROBE_GEN_ON()
#define NPULSE_PROBE_GEN_OFF()
#endif

#if defined(__AVR__)
#define NPULSE_BARRIER() __asm__ __volatile__("" ::: "memory")
#else
#define NPULSE_BARRIER() __atomic_signal_fence(__ATOMIC_SEQ_CST)
#endif

#if defined(__AVR__)
extern "C" void __vector_17(void);  // TIMER1_COMPA_vect (board.cpp): its assembly reads the ring
#endif

namespace npulse {

constexpr uint32_t kTicksPerUs = 2;
constexpr uint32_t kMaxStepTicks = 0xC000;   // farther targets are approached in kStepTicks steps
constexpr uint32_t kStepTicks = 0x8000;
constexpr uint32_t kIdleStepTicks = 0x8000;  // idle wake-up period (16.4 ms)
// wake-up period while the ring is empty but a refill is starting a transmission (100 µs)
constexpr uint32_t kBusyWakeTicks = 200;
// The compare fires this early and the interrupt waits for the exact tick (13 µs: longer than the
// Arduino core's UART and Timer0 interrupts and Wire's TWI interrupt, and than the compare's fast
// part, which board.cpp runs inside this wait: NPULSE_PRE_TICKS). Was 16 µs (issue 14: the wait is
// most of the compare's cost, ~230 cycles per port write).
constexpr uint32_t kEarlyTicks = 26;
// The next compare must be at least this far after the TCNT1 reading of the code that arms it: the
// assembly fast part writes OCR1A ~40 cycles (5 ticks) after its reading, the slow part (compare B,
// interrupts off) up to ~250 cycles (31 ticks) after its own; an entry due sooner than kEarlyTicks +
// kMinLeadTicks after that reading is an underrun, and an abort's dark write comes this long after
// it. 24 µs (24 ticks armed a late abort's dark write in the past: the LEDs froze for 32.8 ms,
// tests/firmware/test_firmware_late_irq.py).
constexpr uint32_t kMinLeadTicks = 48;
// The ISR reads TCNT1 this many ticks after its port write, at most (about 3): an event that is
// kMinEdgeGapUs after the previous one must still not look "missed" from that reading.
constexpr uint32_t kReadLagTicks = 8;
// An event written this long after its tick (20 µs) is late: its transmission is aborted. The ISR
// itself reads TCNT1 about 3 ticks after the write; UART/Timer0/TWI interrupts never make it later
// than kEarlyTicks.
constexpr int16_t kLateWriteTicks = 40;
// A transmission started from idle begins this long after the compare whose refill started it
// (after any compare already armed, plus 1 ms).
constexpr uint32_t kStartLeadTicks = kMaxStepTicks + 2000;
constexpr uint32_t kMaxPeriodUs = 0x1FFFFFFFUL;  // cap of Transmission::min_period_us (536 s)
// Ring of precomputed port writes (power of two, <= 128; it holds kRingLen - 1). Measured in simavr
// (NPULSE_ISR_PROBE build, PORTC = the fill): at t_p = 100 µs with both UARTs at line rate it never
// fell below 33 entries while a transmission was generated (1.65 ms of 50 µs events); the refill
// interrupt preempts the main loop, so no main-loop work (MAVLink frames, host frames, an IMU read)
// can starve it, only the interrupts' total load. 64 entries: 320 bytes of RAM with their high halves.
constexpr uint8_t kRingLen = 64;
// The compare interrupt raises the refill once this many ring slots are free (its entry cost,
// ~120 cycles, is then paid once per kRefillBatch or more events; the ring still holds 47 entries,
// 2.3 ms of 50 µs events, when it is raised).
constexpr uint8_t kRefillBatch = 16;
// Ring entry port byte flag: a filler (bridges a long gap, rewrites the unchanged port; its lateness
// is harmless and not an abort).
constexpr uint8_t kFillerFlag = 0x80;
static_assert(kMinEdgeGapUs * kTicksPerUs >= kEarlyTicks + kMinLeadTicks + kReadLagTicks,
              "distinct edges (>= kMinEdgeGapUs apart) must leave the compare ISR time to re-arm");
static_assert((kRingLen & (kRingLen - 1)) == 0 && kRingLen <= 128, "kRingLen: a power of two <= 128");
static_assert(kRefillBatch < kRingLen, "kRefillBatch < kRingLen");

class Scheduler {
#if defined(__AVR__)
  friend void ::__vector_17(void);
#endif

 public:
  void init();
  // Arm the first compare: `tcnt` is the timer's current count. Returns the OCR1A value.
  uint16_t start(uint32_t tcnt);
  // The compare ISR (board.cpp), split in two. Precondition of both: port_next() was just written to
  // the port, due at tick write_tick(); `tcnt` is TCNT1 read right after that write (the actual
  // time).
  // Fast part (issue 14: every port write pays it; 16-bit, no calls, a few registers): the write
  // was a ring entry on time and the next ring entry can be armed: takes it, sets *ocr (the next
  // OCR1A value), port_next() and spin_lo(), returns true. Otherwise changes nothing and returns
  // false: the slow part must run.
  bool compare_fast(uint16_t tcnt, uint16_t* ocr);
  // Slow part (board.cpp runs it from the refill interrupt, a few µs after the write; `tnow` is
  // TCNT1 when it runs, the arming is relative to it): wake-ups, long gaps, the start after an
  // empty ring, and:
  // A late interrupt (issue 15.9): when an event's write came more than kLateWriteTicks after its
  // tick (interrupts held off longer than kEarlyTicks + kLateWriteTicks), the transmission is
  // corrupted: it is aborted (the rest of its events dropped, LEDs dark from the next compare, the
  // next transmission no earlier than G_T after the abort) and counted in late_aborts(). An underrun
  // (issue 14: the ring's next entry is due sooner than kEarlyTicks + kMinLeadTicks from now, or
  // past: the producer fell behind) is aborted and counted the same way (and in late_events()).
  // Every compare is armed from the actual time, so it is never in the past (a missed compare would
  // freeze the LEDs for a whole timer period, 32.8 ms). Returns the next OCR1A value.
  uint16_t compare_slow(uint16_t tcnt, uint16_t tnow);
  // Both, as one interrupt (native tests). *now (optional) receives the tick the write was due at.
  uint16_t on_compare_at(uint16_t tcnt, uint32_t* now = nullptr) {
    if (now) *now = write_tick();
    uint16_t ocr;
    if (compare_fast(tcnt, &ocr)) return ocr;
    return compare_slow(tcnt, tcnt);
  }
  // The same for an interrupt on time: tcnt = the low 16 bits of write_tick().
  uint16_t on_compare(uint32_t* now = nullptr) { return on_compare_at(w16_, now); }
  // Slow part: generate entries into the ring until it is full (not reentrant: the caller guards
  // it). `now` is the tick of the compare that triggered it (or of the one armed after it).
  void refill(uint32_t now);
  uint8_t port_next() const { return port_next_; }
  uint8_t spin_lo() const { return (uint8_t)w16_; }
  // tick of the armed write (a ring entry: its high half is kept in the ring)
  uint32_t write_tick() const {
    return armed_ring_ ? ((uint32_t)q_hi_[(uint8_t)(q_head_ - 1) & (kRingLen - 1)] << 16) | w16_ : write_;
  }
  uint32_t armed() const { return write_tick() - (armed_ring_ ? kEarlyTicks : 0); }  // tick of the armed compare

  // ---- main-loop side (single producer) ----
  // A free buffer to fill, or nullptr while the previous submission is still pending.
  Transmission* submit_buffer();
  // Hand the filled buffer over; refill() starts it after the current transmission (SPEC Sect. 4
  // rule 3).
  void submit();
  bool pending() const { return pending_ != 0; }

  // ---- status (read with interrupts off on AVR) ----
  bool running() const { return running_; }  // generator busy (events may still be queued too)
  bool idle() const { return !running_ && q_head_ == q_tail_ && !armed_ring_; }
  // Whether the refill should run now: no transmission generating (one may be due to start: pending
  // or not, refill() returns at once without one), an abort to finish, or at least kRefillBatch free
  // ring slots.
  bool wants_refill() const { return abort_ || !running_ || ring_fill() <= kRingCap - kRefillBatch; }
  uint8_t ring_fill() const { return (uint8_t)(q_tail_ - q_head_); }  // entries queued, not yet armed
  uint32_t tx_started() const { return tx_started_; }
  // port writes from the ring so far (events, and fillers of long gaps)
  uint16_t events() const { return (uint16_t)(pushed_ - ring_fill() - (armed_ring_ ? 1 : 0)); }  // mod 2^16
  uint32_t late_events() const { return late_; }          // underruns (each also aborted)
  uint16_t late_aborts() const { return late_aborts_; }  // transmissions aborted: late write or underrun
  uint32_t tx_start_tick() const { return base_; }  // of the latest started transmission

 private:
  // the ring holds kRingCap entries: the slot before the head is the armed (or last written) entry,
  // which the slow part still reads
  static constexpr uint8_t kRingCap = kRingLen - 1;
  bool try_start(uint32_t now);
  void finish_abort();
  void finish_tx();
  void push(uint32_t tick, uint8_t port);
  // ISR-side state
  volatile uint16_t w16_;      // low 16 bits of the armed write's tick
  volatile uint8_t armed_ring_;  // the armed write is ring entry head - 1 (else a wake-up / dark write)
  volatile uint8_t port_next_;
  uint8_t port_;               // on the LEDs (slow part)
  uint32_t write_;             // the armed write's tick when not a ring entry
  uint32_t late_;
  uint16_t late_aborts_;
  volatile uint8_t abort_;  // set by compare_slow, done (ring flushed) by refill
  uint32_t abort_tick_;
  // the ring: refill() writes [tail], the compare reads [head]
  uint16_t q_tick_[kRingLen];  // low 16 bits of the write's tick
  uint16_t q_hi_[kRingLen];    // its high 16 bits (slow part only)
  uint8_t q_port_[kRingLen];   // port byte after it (| kFillerFlag: a filler)
  volatile uint8_t q_head_, q_tail_;
  // refill-side state
  uint16_t pushed_;     // entries pushed, less those an abort flushed (mod 2^16)
  uint32_t tail_tick_;  // tick of the last entry pushed (fillers bridge from it)
  uint8_t tail_port_;   // port after it
  Transmission buf_[2];
  TxEdgeGen gen_;
  volatile uint8_t active_;   // buffer the generator runs (buf_[active_ ^ 1] is the producer's)
  volatile uint8_t pending_;  // producer's buffer is filled and waiting
  volatile bool running_;
  volatile bool in_refill_;  // refill() is running (it may be starting a transmission)
  volatile uint8_t tx_pushed_;  // the running transmission has pushed an entry (try_start clears it)
  bool have_prev_;
  uint32_t base_, prev_start_, earliest_next_, tx_started_;
};

// the producer keeps every entry within kMaxStepTicks of the one before, or (after an empty ring)
// within kStartLeadTicks of the refill's `now`, so from the actual time it lies kEarlyTicks +
// kMinLeadTicks .. kStartLeadTicks ahead, or it is due too soon or past (up to 7 ms)
constexpr uint16_t kMinAheadTicks = (uint16_t)(kEarlyTicks + kMinLeadTicks);
static_assert(kStartLeadTicks < 0xFFFF - 0x3000, "kStartLeadTicks leaves a window to see a past entry");

inline bool Scheduler::compare_fast(uint16_t tcnt, uint16_t* ocr) {
  if (!armed_ring_) return false;                                    // a wake-up or a dark write
  // late (or a late filler); negative: board.cpp runs this before the write, in the early wait
  if ((int16_t)(tcnt - w16_) > kLateWriteTicks) return false;
  const uint8_t head = q_head_;
  if (head == q_tail_) return false;  // nothing queued
  const uint8_t i = head & (kRingLen - 1);
  const uint16_t e = q_tick_[i];
  if ((uint16_t)(e - tcnt - kMinAheadTicks) > (uint16_t)(kStartLeadTicks - kMinAheadTicks)) return false;
  w16_ = e;
  port_next_ = (uint8_t)(q_port_[i] & (uint8_t)~kFillerFlag);
  q_head_ = (uint8_t)(head + 1);
  *ocr = (uint16_t)(e - kEarlyTicks);
  return true;
}

inline __attribute__((always_inline)) void Scheduler::push(uint32_t tick, uint8_t port) {
  const uint8_t tail = q_tail_;
  const uint8_t i = tail & (kRingLen - 1);
  q_tick_[i] = (uint16_t)tick;
  q_port_[i] = port;
  q_hi_[i] = (uint16_t)(tick >> 16);
  tail_tick_ = tick;
  ++pushed_;
  NPULSE_BARRIER();  // the entry before the index
  q_tail_ = (uint8_t)(tail + 1);
  tx_pushed_ = 1;
}

// Inline (issue 14): board.cpp's refill interrupt compiles it with the global scheduler, so every
// member is a fixed address; its per-entry path is the edge generator's advance() and push().
inline __attribute__((always_inline)) void Scheduler::refill(uint32_t now) {
  in_refill_ = true;
  for (;;) {
    if (abort_) finish_abort();
    if (ring_fill() >= kRingCap) break;  // full
    if (!running_ && !try_start(now)) break;
    NPULSE_PROBE_GEN_ON();
    const uint32_t tick = base_ + kTicksPerUs * gen_.next_time();
    if (tick - tail_tick_ > kMaxStepTicks) {  // a long gap: a filler kStepTicks on
      push(tail_tick_ + kStepTicks, (uint8_t)(tail_port_ | kFillerFlag));
      NPULSE_PROBE_GEN_OFF();
      continue;
    }
    const uint8_t port = gen_.next_port();
    tail_port_ = port;
    gen_.advance();
    if (gen_.done()) finish_tx();
    push(tick, port);
    NPULSE_PROBE_GEN_OFF();
  }
  in_refill_ = false;
}

}  // namespace npulse
