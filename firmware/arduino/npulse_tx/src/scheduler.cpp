#include "scheduler.h"

#if defined(NPULSE_ISR_PROBE) && defined(__AVR__)  // debug build: PB5 (pin 11) high around one entry
#include <avr/io.h>
#define PROBE_GEN_ON() (PORTB |= (1 << PB5))
#define PROBE_GEN_OFF() (PORTB &= (uint8_t)~(1 << PB5))
#else
#define PROBE_GEN_ON()
#define PROBE_GEN_OFF()
#endif

namespace npulse {

static inline bool tick_before(uint32_t a, uint32_t b) { return (int32_t)(a - b) < 0; }

void Scheduler::init() {
  write_ = 0;
  event_armed_ = false;
  port_ = port_next_ = 0;
  events_ = late_ = 0;
  late_aborts_ = 0;
  abort_ = 0;
  abort_tick_ = 0;
  q_head_ = q_tail_ = 0;
  tail_tick_ = 0;
  tail_port_ = 0;
  active_ = 0;
  pending_ = 0;
  running_ = false;
  in_refill_ = false;
  have_prev_ = false;
  base_ = prev_start_ = earliest_next_ = 0;
  tx_started_ = 0;
}

uint16_t Scheduler::start(uint32_t tcnt) {
  write_ = tcnt + kMaxStepTicks;  // the first compare: an idle wake
  port_next_ = port_;
  event_armed_ = false;
  return (uint16_t)write_;
}

Transmission* Scheduler::submit_buffer() {
  if (pending_) return nullptr;
  return &buf_[active_ ^ 1];
}

void Scheduler::submit() {
  NPULSE_BARRIER();  // the buffer's contents before the flag
  pending_ = 1;
}

bool Scheduler::try_start(uint32_t now) {
  if (!pending_) return false;
  const uint8_t a = active_ ^ 1;
  const Transmission& tx = buf_[a];
  // From idle (ring empty) the armed compare is a wake-up at most kMaxStepTicks away: start after
  // it, and bridge the gap from `now`. Otherwise queued entries precede the start, and G_T separates
  // it from the last of them (fillers bridge from the last one).
  const bool empty = q_head_ == q_tail_;
  uint32_t start = empty ? now + kStartLeadTicks : now;
  if (empty) {  // fillers (if the start is later still) from here: the first one 1 ms after the wake
    tail_tick_ = now + (kStartLeadTicks - kMaxStepTicks);
    tail_port_ = port_;
  }
  if (have_prev_) {
    // after a long idle time the previous transmission no longer constrains (its ticks would soon
    // look like the future once the 32-bit difference wraps)
    if ((now - prev_start_) > 0x40000000UL && !tick_before(now, earliest_next_)) {
      have_prev_ = false;
    } else {
      if (tick_before(start, earliest_next_)) start = earliest_next_;
      if (tx.min_period_us) {
        uint32_t period = tx.min_period_us > kMaxPeriodUs ? kMaxPeriodUs : tx.min_period_us;
        uint32_t req = prev_start_ + kTicksPerUs * period;
        if (tick_before(start, req)) start = req;
      }
    }
  }
  active_ = a;
  NPULSE_BARRIER();
  pending_ = 0;
  base_ = start;
  prev_start_ = start;
  have_prev_ = true;
  ++tx_started_;
  gen_.begin(&buf_[a].link, &buf_[a]);
  if (gen_.done()) {  // nothing to show: it still occupies its slot (start .. start + G_T)
    earliest_next_ = start + kTicksPerUs * buf_[a].link.g_t;
    return false;
  }
  running_ = true;
  return true;
}

void Scheduler::refill(uint32_t now) {
  in_refill_ = true;
  refill_events(now);
  in_refill_ = false;
}

void Scheduler::push(uint32_t tick, uint8_t port) {
  const uint8_t tail = q_tail_;
  const uint8_t i = tail & (kRingLen - 1);
  q_tick_[i] = (uint16_t)tick;
  q_port_[i] = port;
  tail_tick_ = tick;
  NPULSE_BARRIER();  // the entry before the index
  q_tail_ = (uint8_t)(tail + 1);
}

void Scheduler::refill_events(uint32_t now) {
  for (;;) {
    if (abort_) {  // on_compare_at saw a late write or an underrun: drop the rest of the transmission
      q_tail_ = q_head_;  // on_compare_at consumes nothing while abort_ is set
      running_ = false;
      tail_tick_ = abort_tick_;
      tail_port_ = 0;
      const uint32_t next = abort_tick_ + kTicksPerUs * buf_[active_].link.g_t;
      if (!have_prev_ || tick_before(earliest_next_, next)) earliest_next_ = next;
      NPULSE_BARRIER();
      abort_ = 0;
    }
    if ((uint8_t)(q_tail_ - q_head_) >= kRingLen) return;  // full
    if (!running_ && !try_start(now)) return;
    PROBE_GEN_ON();
    const uint32_t tick = base_ + kTicksPerUs * gen_.next_time();
    if (tick - tail_tick_ > kMaxStepTicks) {  // a long gap: a filler kStepTicks on
      push(tail_tick_ + kStepTicks, (uint8_t)(tail_port_ | kFillerFlag));
      PROBE_GEN_OFF();
      continue;
    }
    const uint8_t port = gen_.next_port();
    tail_port_ = port;
    gen_.advance();
    if (gen_.done()) {
      earliest_next_ = base_ + kTicksPerUs * (gen_.end_time() + buf_[active_].link.g_t);
      running_ = false;
    }
    push(tick, port);
    PROBE_GEN_OFF();
  }
}

}  // namespace npulse
