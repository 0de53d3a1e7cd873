#include "scheduler.h"

namespace npulse {

static inline bool tick_before(uint32_t a, uint32_t b) { return (int32_t)(a - b) < 0; }

void Scheduler::init() {
  armed_ = write_ = 0;
  event_armed_ = false;
  port_ = port_next_ = 0;
  events_ = late_ = 0;
  late_aborts_ = 0;
  abort_ = 0;
  abort_tick_ = 0;
  q_head_ = q_tail_ = 0;
  active_ = 0;
  pending_ = 0;
  running_ = false;
  in_refill_ = false;
  have_prev_ = false;
  base_ = prev_start_ = earliest_next_ = 0;
  tx_started_ = 0;
}

uint16_t Scheduler::start(uint32_t tcnt) {
  armed_ = write_ = tcnt + kMaxStepTicks;  // the first compare: an idle wake
  port_next_ = port_;
  event_armed_ = false;
  return (uint16_t)armed_;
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
  // From idle (queue empty) the armed compare is a wake-up at most kMaxStepTicks away: start after
  // it. Otherwise queued events precede the start, and G_T separates it from the last of them.
  uint32_t start = q_head_ == q_tail_ ? now + kStartLeadTicks : now;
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

void Scheduler::refill_events(uint32_t now) {
  for (;;) {
    if (abort_) {  // on_compare_at saw a late write: drop the rest of the transmission
      q_tail_ = q_head_;  // on_compare_at consumes nothing while abort_ is set
      running_ = false;
      const uint32_t next = abort_tick_ + kTicksPerUs * buf_[active_].link.g_t;
      if (!have_prev_ || tick_before(earliest_next_, next)) earliest_next_ = next;
      NPULSE_BARRIER();
      abort_ = 0;
    }
    const uint8_t tail = q_tail_;
    if ((uint8_t)(tail - q_head_) >= kQueueLen) return;  // full
    if (!running_ && !try_start(now)) return;
    PortEvent& e = q_[tail & (kQueueLen - 1)];
    e.tick = base_ + kTicksPerUs * gen_.next_time();
    e.port = gen_.next_port();
    gen_.advance();
    if (gen_.done()) {
      earliest_next_ = base_ + kTicksPerUs * (gen_.end_time() + buf_[active_].link.g_t);
      running_ = false;
    }
    NPULSE_BARRIER();  // the event before the index
    q_tail_ = (uint8_t)(tail + 1);
  }
}

}  // namespace npulse
