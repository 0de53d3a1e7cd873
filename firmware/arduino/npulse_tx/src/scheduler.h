// npulse transmitter: timer-exact LED scheduler. Pure C++ (no Arduino.h, no registers): the AVR glue
// (src/board.cpp) runs Timer1 free at F_CPU/8 (2 ticks per µs). For an LED event at tick E the OCR1A
// compare fires kEarlyTicks before E; its interrupt
//   1. (naked trampoline) waits until TCNT1's low byte reaches spin_lo() = E's low byte, then writes
//      port_next() to PORTA: no other code runs before that write, and an interrupt that was running
//      when the compare fired (UART RX, TWI, Timer0) delays the edge only by what exceeds kEarlyTicks;
//   2. calls on_compare() (short, constant-time): consumes that event, arms the next compare from the
//      head of a small event queue, and sets the next port value and spin target;
//   3. unless a refill is already running (it interrupted one), re-enables interrupts and calls
//      refill(), which runs the edge generators (TxEdgeGen) to top the queue up. UART/I2C
//      interrupts and further compares can preempt the refill, so nothing waits for it.
//
// Time: a 32-bit extended tick count whose low 16 bits are TCNT1. Each transmission's local µs
// timeline is mapped to ticks as base + 2 * t_us; only tick differences are used, so the counter
// may wrap. Gaps longer than the 16-bit timer are bridged by intermediate compares that rewrite the
// unchanged port value (without waiting).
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
// wake-up period while the queue is empty but a refill is starting a transmission (100 µs)
constexpr uint32_t kBusyWakeTicks = 200;
// The compare fires this early and the interrupt waits for the exact tick (16 µs: longer than the
// Arduino core's UART and Timer0 interrupts and Wire's TWI interrupt).
constexpr uint32_t kEarlyTicks = 32;
// on_compare must have armed OCR1A before the next compare: its short part takes ~200 cycles plus
// the prologue after the port write (measured: tests/firmware/test_firmware_sim.py::test_isr_budget),
// and another interrupt may hold it up. 50 µs = 800 cycles.
constexpr uint32_t kMinLeadTicks = 100;
// The ISR reads TCNT1 this many ticks after its port write, at most (about 6): an event that is
// kMinEdgeGapUs after the previous one must still not look "missed" from that reading.
constexpr uint32_t kReadLagTicks = 8;
// An event written this long after its tick (20 µs) is late: its transmission is aborted. The ISR
// itself reads TCNT1 about 6 ticks after the write; UART/Timer0/TWI interrupts never make it later
// than kEarlyTicks.
constexpr int16_t kLateWriteTicks = 40;
// A transmission started from idle begins this long after the compare whose refill started it
// (after any compare already armed, plus 1 ms).
constexpr uint32_t kStartLeadTicks = kMaxStepTicks + 2000;
constexpr uint32_t kMaxPeriodUs = 0x1FFFFFFFUL;  // cap of Transmission::min_period_us (536 s)
constexpr uint8_t kQueueLen = 8;                 // power of two
constexpr uint8_t kRefillBatch = 4;              // events per refill call (see wants_refill)
static_assert(kMinEdgeGapUs * kTicksPerUs >= kEarlyTicks + kMinLeadTicks + kReadLagTicks,
              "distinct edges (>= kMinEdgeGapUs apart) must leave the compare ISR time to re-arm");
static_assert((kQueueLen & (kQueueLen - 1)) == 0, "kQueueLen must be a power of two");

struct PortEvent {
  uint32_t tick;
  uint8_t port;
};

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
  // next transmission no earlier than G_T after the abort) and counted in late_aborts(). Every
  // compare is armed from the actual time, so it is never in the past (a missed compare would
  // freeze the LEDs for a whole timer period, 32.8 ms).
  uint16_t on_compare_at(uint16_t tcnt, uint32_t* now = nullptr);
  // The same for an interrupt on time (native tests): tcnt = the low 16 bits of write_tick().
  uint16_t on_compare(uint32_t* now = nullptr) { return on_compare_at((uint16_t)write_, now); }
  // Slow part: generate events into the queue (not reentrant: the caller guards it).
  // `now` is the tick of the compare that triggered it.
  void refill(uint32_t now);
  uint8_t port_next() const { return port_next_; }
  uint8_t spin_lo() const { return (uint8_t)write_; }
  uint32_t armed() const { return armed_; }       // tick of the armed compare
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
  // Whether the compare ISR should call refill() now: no transmission generating (one may be due to
  // start: pending or not, refill() returns at once without one), an abort to finish,
  // or at least kRefillBatch free queue slots (issue 14: one refill call per kRefillBatch events
  // pays its entry cost once; the queue still holds kQueueLen - kRefillBatch events of runway).
  bool wants_refill() const {
    return abort_ || !running_ || (uint8_t)(q_tail_ - q_head_) <= kQueueLen - kRefillBatch;
  }
  uint32_t tx_started() const { return tx_started_; }
  uint32_t events() const { return events_; }
  uint32_t late_events() const { return late_; }
  uint16_t late_aborts() const { return late_aborts_; }  // transmissions aborted for a late write
  uint32_t tx_start_tick() const { return base_; }  // of the latest started transmission

 private:
  bool try_start(uint32_t now);
  void refill_events(uint32_t now);
  // ISR-side state (on_compare)
  uint32_t armed_, write_;
  bool event_armed_;  // the armed compare is the queue head event (not a step / idle wake)
  uint8_t port_, port_next_;
  uint32_t events_, late_;
  uint16_t late_aborts_;
  volatile uint8_t abort_;  // set by on_compare_at, done (queue flushed) by refill
  uint32_t abort_tick_;
  // the queue: refill() writes q_[tail], on_compare() reads q_[head]
  PortEvent q_[kQueueLen];
  volatile uint8_t q_head_, q_tail_;
  // refill-side state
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
// is paid once per LED event).
inline uint16_t Scheduler::on_compare_at(uint16_t tcnt, uint32_t* now_out) {
  const uint32_t now = write_;  // the port write was due at this tick
  if (now_out) *now_out = now;
  const int16_t lag = (int16_t)(tcnt - (uint16_t)now);  // how late it actually came
  const uint32_t actual = lag > 0 ? now + (uint32_t)lag : now;
  uint8_t head = q_head_;
  if (event_armed_) {  // the queue head was just written to the port
    port_ = port_next_;
    ++events_;
    q_head_ = ++head;
    if (lag > kLateWriteTicks && !abort_) {  // a late interrupt: the transmission is corrupted
      ++late_aborts_;
      abort_tick_ = actual;
      abort_ = 1;
    }
  }
  uint32_t next;
  if (abort_) {  // dark at once; refill() drops the queued events and ends the transmission
    port_ = 0;
    next = write_ = actual + kMinLeadTicks;
    port_next_ = 0;
    event_armed_ = false;
  } else if (head != q_tail_) {
    PortEvent& e = q_[head & (kQueueLen - 1)];
    uint32_t delta = e.tick - actual;
    if ((int32_t)delta < (int32_t)(kEarlyTicks + kMinLeadTicks)) {  // missed (refill too slow)
      ++late_;
      e.tick = actual + kEarlyTicks + kMinLeadTicks;  // as soon as possible
      delta = kEarlyTicks + kMinLeadTicks;
    }
    delta = e.tick - now;
    if (delta > kMaxStepTicks) {
      next = write_ = now + kStepTicks;
      port_next_ = port_;
      event_armed_ = false;
    } else {
      write_ = e.tick;
      next = e.tick - kEarlyTicks;
      port_next_ = e.port;
      event_armed_ = true;
    }
  } else {
    // nothing queued: a long idle wake, unless a refill is starting a transmission (issue 14: its
    // first event may be due a few ms from now, G_T after the previous one; checked again soon)
    next = write_ = now + (in_refill_ || running_ || pending_ ? kBusyWakeTicks : kIdleStepTicks);
    port_next_ = port_;
    event_armed_ = false;
  }
  armed_ = next;
  return (uint16_t)next;
}

}  // namespace npulse
