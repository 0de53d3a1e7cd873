#include "scheduler.h"


namespace npulse {

static inline bool tick_before(uint32_t a, uint32_t b) { return (int32_t)(a - b) < 0; }

void Scheduler::init() {
  w16_ = 0;
  armed_ring_ = 0;
  write_ = 0;
  port_ = port_next_ = 0;
  late_ = 0;
  late_aborts_ = 0;
  abort_ = 0;
  abort_tick_ = 0;
  q_head_ = q_tail_ = 0;
  pushed_ = 0;
  tail_tick_ = 0;
  tail_port_ = 0;
  active_ = 0;
  pending_ = 0;
  running_ = false;
  in_refill_ = false;
  tx_pushed_ = 0;
  have_prev_ = false;
  base_ = prev_start_ = earliest_next_ = 0;
  tx_started_ = 0;
}

uint16_t Scheduler::start(uint32_t tcnt) {
  write_ = tcnt + kMaxStepTicks;  // the first compare: an idle wake
  w16_ = (uint16_t)write_;
  armed_ring_ = 0;
  port_next_ = port_;
  return w16_;
}

uint16_t Scheduler::compare_slow(uint16_t tcnt, uint16_t tnow) {
  const uint32_t w = write_tick();  // the port write was due at this tick
  port_ = port_next_;
  const int16_t lag = (int16_t)(tcnt - (uint16_t)w);  // how late it actually came
  const uint32_t now = w + (uint16_t)(tnow - (uint16_t)w);  // the actual time now (>= w)
  if (armed_ring_) {  // ring entry head - 1 was just written to the port
    const uint8_t filler = q_port_[(uint8_t)(q_head_ - 1) & (kRingLen - 1)] & kFillerFlag;
    if (lag > kLateWriteTicks && !abort_ && !filler) {  // a late interrupt: the transmission is corrupted
      ++late_aborts_;
      abort_tick_ = now;
      abort_ = 1;
    }
  }
  const uint8_t head = q_head_;
  if (!abort_ && head != q_tail_) {
    const uint8_t i = head & (kRingLen - 1);
    const uint16_t e = q_tick_[i];
    if ((uint16_t)(e - tnow - kMinAheadTicks) <= (uint16_t)(kStartLeadTicks - kMinAheadTicks)) {
      w16_ = e;
      port_next_ = (uint8_t)(q_port_[i] & (uint8_t)~kFillerFlag);
      q_head_ = (uint8_t)(head + 1);
      armed_ring_ = 1;
      return (uint16_t)(e - kEarlyTicks);
    }
    // underrun: the producer fell behind (this entry cannot be written on time): abort
    ++late_;
    ++late_aborts_;
    abort_tick_ = now;
    abort_ = 1;
  } else if (!abort_ && running_ && tx_pushed_) {
    // underrun: the ring ran dry in the middle of a transmission (its next event unknown, the LEDs
    // would hold their state): abort
    ++late_;
    ++late_aborts_;
    abort_tick_ = now;
    abort_ = 1;
  }
  if (abort_) {  // dark at once; refill() drops the queued entries and ends the transmission
    port_ = 0;
    write_ = now + kMinLeadTicks;
  } else {
    // nothing queued: a long idle wake, unless a refill is starting a transmission (issue 14: its
    // first event may be due a few ms from now, G_T after the previous one; checked again soon)
    write_ = (in_refill_ || running_ || pending_) ? now + kBusyWakeTicks : w + kIdleStepTicks;
  }
  armed_ring_ = 0;
  w16_ = (uint16_t)write_;
  port_next_ = port_;
  return w16_;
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
    tail_port_ = port_next_;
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
  tx_pushed_ = 0;
  gen_.begin(&buf_[a].link, &buf_[a]);
  if (gen_.done()) {  // nothing to show: it still occupies its slot (start .. start + G_T)
    earliest_next_ = start + kTicksPerUs * buf_[a].link.g_t;
    return false;
  }
  running_ = true;
  return true;
}

// compare_slow saw a late write or an underrun: drop the rest of the transmission
void Scheduler::finish_abort() {
  pushed_ -= ring_fill();
  q_tail_ = q_head_;  // compare_slow consumes nothing while abort_ is set
  running_ = false;
  tail_tick_ = abort_tick_;
  tail_port_ = 0;
  const uint32_t next = abort_tick_ + kTicksPerUs * buf_[active_].link.g_t;
  if (!have_prev_ || tick_before(earliest_next_, next)) earliest_next_ = next;
  NPULSE_BARRIER();
  abort_ = 0;
}

// the generator is done: the next transmission no earlier than G_T after this one's end
void Scheduler::finish_tx() {
  earliest_next_ = base_ + kTicksPerUs * (gen_.end_time() + buf_[active_].link.g_t);
  running_ = false;
}

}  // namespace npulse
