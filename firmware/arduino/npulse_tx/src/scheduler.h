// npulse transmitter: timer-exact LED scheduler. Pure C++ (no Arduino.h, no registers): the AVR glue
// (src/board.cpp) runs Timer1 free at F_CPU/8 (2 ticks per µs).
//
// Generation is decoupled from output (issue 14, t_p = 100 µs): the producer (refill(), the edge
// generator TxEdgeGen) runs ahead into a ring of kRingLen precomputed port writes (the 16-bit tick
// of the write and the PORTA byte after it); the consumer (the Timer1 compare interrupt) only
// writes the byte, takes the next ring entry and arms its compare. For an LED event at tick E the
// OCR1A compare fires kEarlyTicks before E; its interrupt
//   1. (naked trampoline) waits until TCNT1's low byte reaches spin_lo() = E's low byte, then writes
//      port_next() to PORTA: no other code runs before that write, and an interrupt that was running
//      when the compare fired (UART RX, TWI, Timer0) delays the edge only by what exceeds kEarlyTicks;
//   2. calls on_compare_at() (short, constant-time, 16-bit): consumes that entry, arms the next
//      compare from the ring head, sets the next port value and spin target, and when the ring has
//      room (wants_refill) raises the refill interrupt (board.cpp: Timer1 compare B, fired at once);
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
// Underrun (the ring's head entry is due too soon to arm, because the producer fell behind) and a
// late interrupt (a write more than kLateWriteTicks after its tick) both abort the transmission:
// LEDs dark at once, the rest of it dropped, counted in late_aborts() (STATUS late_aborts); the
// firmware never sends a shifted pulse train.
#pragma once
#include <stdint.h>
#include "timeline.h"

#if defined(__AVR__)
#define NPULSE_BARRIER() __asm__ __volatile__("" ::: "memory")
#else
#define NPULSE_BARRIER() __atomic_signal_fence(__ATOMIC_SEQ_CST)
#endif

namespace npulse {

constexpr uint32_t kTicksPerUs = 2;
constexpr uint32_t kMaxStepTicks = 0xC000;   // farther targets are approached in kStepTicks steps
constexpr uint32_t kStepTicks = 0x8000;
constexpr uint32_t kIdleStepTicks = 0x8000;  // idle wake-up period (16.4 ms)
// wake-up period while the ring is empty but a refill is starting a transmission (100 µs)
constexpr uint32_t kBusyWakeTicks = 200;
// The compare fires this early and the interrupt waits for the exact tick (16 µs: longer than the
// Arduino core's UART and Timer0 interrupts and Wire's TWI interrupt).
constexpr uint32_t kEarlyTicks = 32;
// The next compare must be at least this far after the TCNT1 reading of the interrupt that arms it
// (the interrupt writes OCR1A ~40 cycles = 5 ticks after that reading, with interrupts off): an entry
// due sooner than kEarlyTicks + kMinLeadTicks after it is an underrun. 12 µs.
constexpr uint32_t kMinLeadTicks = 24;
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
// Ring of precomputed port writes (power of two, <= 128). Depth: see firmware/README.md "How the
// edges are made exact" (measured: the producer keeps the ring near full at t_p = 100 µs with both
// UARTs at line rate; 64 entries = 3.2 ms of 50 µs events of runway).
constexpr uint8_t kRingLen = 64;
// The compare interrupt raises the refill once this many ring slots are free (its entry cost,
// ~100 cycles, is then paid once per kRefillBatch or more events).
constexpr uint8_t kRefillBatch = 8;
// Ring entry port byte flag: a filler (bridges a long gap, rewrites the unchanged port; its lateness
// is harmless and not an abort).
constexpr uint8_t kFillerFlag = 0x80;
static_assert(kMinEdgeGapUs * kTicksPerUs >= kEarlyTicks + kMinLeadTicks + kReadLagTicks,
              "distinct edges (>= kMinEdgeGapUs apart) must leave the compare ISR time to re-arm");
static_assert((kRingLen & (kRingLen - 1)) == 0 && kRingLen <= 128, "kRingLen: a power of two <= 128");
static_assert(kRefillBatch < kRingLen, "kRefillBatch < kRingLen");

class Scheduler {
 public:
  void init();
  // Arm the first compare: `tcnt` is the timer's current count. Returns the OCR1A value.
  uint16_t start(uint32_t tcnt);
  // Fast part of the compare ISR. Precondition: port_next() was just written to the port, due at
  // tick write_tick(); `tcnt` is TCNT1 read right after that write (the actual time). Returns the
  // next OCR1A value (low 16 bits of the new armed()); port_next() is then the value to write at the
  // new write_tick() (whose low byte is spin_lo()). *now (optional) receives the tick the write was
  // due at, for refill().
  // A late interrupt (issue 15.9): when an event's write came more than kLateWriteTicks after its
  // tick (interrupts held off longer than kEarlyTicks + kLateWriteTicks), the transmission is
  // corrupted: it is aborted (the rest of its events dropped, LEDs dark from the next compare, the
  // next transmission no earlier than G_T after the abort) and counted in late_aborts(). An underrun
  // (issue 14: the ring's next entry is due sooner than kEarlyTicks + kMinLeadTicks from now, the
  // producer fell behind) is aborted and counted the same way (and in late_events()). Every compare
  // is armed from the actual time, so it is never in the past (a missed compare would freeze the
  // LEDs for a whole timer period, 32.8 ms).
  uint16_t on_compare_at(uint16_t tcnt, uint32_t* now = nullptr);
  // The same for an interrupt on time (native tests): tcnt = the low 16 bits of write_tick().
  uint16_t on_compare(uint32_t* now = nullptr) { return on_compare_at((uint16_t)write_, now); }
  // Slow part: generate entries into the ring until it is full (not reentrant: the caller guards
  // it). `now` is the tick of the compare that triggered it.
  void refill(uint32_t now);
  uint8_t port_next() const { return port_next_; }
  uint8_t spin_lo() const { return (uint8_t)write_; }
  uint32_t armed() const { return write_ - (event_armed_ ? kEarlyTicks : 0); }  // tick of the armed compare
  uint32_t write_tick() const { return write_; }  // tick of its port write (armed or armed + early)

  // ---- main-loop side (single producer) ----
  // A free buffer to fill, or nullptr while the previous submission is still pending.
  Transmission* submit_buffer();
  // Hand the filled buffer over; refill() starts it after the current transmission (SPEC Sect. 4
  // rule 3).
  void submit();
  bool pending() const { return pending_ != 0; }

  // ---- status (read with interrupts off on AVR) ----
  bool running() const { return running_; }  // generator busy (events may still be queued too)
  bool idle() const { return !running_ && q_head_ == q_tail_; }
  // Whether the compare ISR should raise the refill now: no transmission generating (one may be due
  // to start: pending or not, refill() returns at once without one), an abort to finish, or at
  // least kRefillBatch free ring slots.
  bool wants_refill() const {
    return abort_ || !running_ || (uint8_t)(q_tail_ - q_head_) <= kRingLen - kRefillBatch;
  }
  uint8_t ring_fill() const { return (uint8_t)(q_tail_ - q_head_); }  // entries queued (probe/tests)
  uint32_t tx_started() const { return tx_started_; }
  uint32_t events() const { return events_; }
  uint32_t late_events() const { return late_; }          // underruns (each also aborted)
  uint16_t late_aborts() const { return late_aborts_; }  // transmissions aborted: late write or underrun
  uint32_t tx_start_tick() const { return base_; }  // of the latest started transmission

 private:
  bool try_start(uint32_t now);
  void refill_events(uint32_t now);
  void push(uint32_t tick, uint8_t port);
  // ISR-side state (on_compare)
  uint32_t write_;
  bool event_armed_;  // the armed compare is the ring head entry (not a wake-up)
  uint8_t port_, port_next_;
  uint32_t events_, late_;
  uint16_t late_aborts_;
  volatile uint8_t abort_;  // set by on_compare_at, done (ring flushed) by refill
  uint32_t abort_tick_;
  // the ring: refill() writes [tail], on_compare() reads [head]
  uint16_t q_tick_[kRingLen];  // low 16 bits of the write's tick
  uint8_t q_port_[kRingLen];   // port byte after it (| kFillerFlag: a filler)
  volatile uint8_t q_head_, q_tail_;
  // refill-side state
  uint32_t tail_tick_;  // tick of the last entry pushed (fillers bridge from it)
  uint8_t tail_port_;   // port after it
  Transmission buf_[2];
  TxEdgeGen gen_;
  volatile uint8_t active_;   // buffer the generator runs (buf_[active_ ^ 1] is the producer's)
  volatile uint8_t pending_;  // producer's buffer is filled and waiting
  volatile bool running_;
  volatile bool in_refill_;  // refill() is running (it may be starting a transmission)
  bool have_prev_;
  uint32_t base_, prev_start_, earliest_next_, tx_started_;
};

// Inline: the compare ISR body (board.cpp) then saves only the registers it uses (issue 14: its cost
// is paid once per LED event; 16-bit arithmetic only, the 32-bit write_ by one 16-bit delta).
inline uint16_t Scheduler::on_compare_at(uint16_t tcnt, uint32_t* now_out) {
  if (now_out) *now_out = write_;  // the port write was due at this tick
  const uint16_t w = (uint16_t)write_;
  const int16_t lag = (int16_t)(tcnt - w);  // how late it actually came
  uint8_t head = q_head_;
  if (event_armed_) {  // the ring head was just written to the port
    port_ = port_next_;
    ++events_;
    const uint8_t filler = q_port_[head & (kRingLen - 1)] & kFillerFlag;
    q_head_ = ++head;
    if (lag > kLateWriteTicks && !abort_ && !filler) {  // a late interrupt: the transmission is corrupted
      ++late_aborts_;
      abort_tick_ = write_ + (uint32_t)lag;
      abort_ = 1;
    }
  }
  const uint16_t actual = lag > 0 ? tcnt : w;
  if (!abort_ && head != q_tail_) {
    const uint8_t i = head & (kRingLen - 1);
    const uint16_t e = q_tick_[i];
    // the producer keeps every entry within kMaxStepTicks of the one before, or (after an empty
    // ring) within kStartLeadTicks of the refill's `now`, so from `actual` it lies kEarlyTicks +
    // kMinLeadTicks .. kStartLeadTicks ahead, or it is due too soon or past (up to 7 ms)
    constexpr uint16_t kMinAhead = (uint16_t)(kEarlyTicks + kMinLeadTicks);
    if ((uint16_t)(e - actual - kMinAhead) <= (uint16_t)(kStartLeadTicks - kMinAhead)) {  // the common case
      write_ += (uint16_t)(e - w);
      port_next_ = (uint8_t)(q_port_[i] & ~kFillerFlag);
      event_armed_ = true;
      return (uint16_t)(e - kEarlyTicks);
    }
    // underrun: the producer fell behind (this entry cannot be written on time): abort
    ++late_;
    ++late_aborts_;
    abort_tick_ = write_ + (uint16_t)(actual - w);
    abort_ = 1;
  }
  uint16_t d;
  if (abort_) {  // dark at once; refill() drops the queued entries and ends the transmission
    port_ = 0;
    d = (uint16_t)(actual - w) + kMinLeadTicks;
  } else {
    // nothing queued: a long idle wake, unless a refill is starting a transmission (issue 14: its
    // first event may be due a few ms from now, G_T after the previous one; checked again soon)
    d = (in_refill_ || running_ || pending_) ? (uint16_t)kBusyWakeTicks : (uint16_t)kIdleStepTicks;
  }
  write_ += d;
  port_next_ = port_;
  event_armed_ = false;
  return (uint16_t)(w + d);
}

}  // namespace npulse
