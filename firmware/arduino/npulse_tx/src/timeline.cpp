#include "timeline.h"

namespace npulse {

LinkParams default_link_params() {
  LinkParams p;
  p.t_on = cb::kPulseOnUs;
  p.t_off = cb::kPulseOffUs;
  p.b = cb::kSymbolOffUs;
  p.g = cb::kMessageGapUs;
  p.g_t = cb::kTransmissionGapUs;
  p.r = cb::kRedundancy;
  p.scheme = SCHEME_DYNAMIC;
  p.n_frame = (uint8_t)(cb::kFixedFrameUs / cb::kPulsePeriodUs);  // frame = largest pulse count
  return p;
}

static uint32_t gcd32(uint32_t a, uint32_t b) {
  while (b) {
    const uint32_t t = a % b;
    a = b;
    b = t;
  }
  return a;
}

uint32_t link_grid_us(const LinkParams& p) { return gcd32(gcd32(p.t_on, p.t_off), gcd32(p.b, p.g)); }

bool link_params_valid(const LinkParams& p) {
  const uint32_t q = kTimeQuantumUs;
  if (p.t_on < q || p.t_off < q || p.b < q) return false;
  if (p.t_on % q || p.t_off % q || p.b % q || p.g % q || p.g_t % q) return false;
  // distinct edge times are multiples of the grid apart (timeline.h); TxEdgeGen counts 16 bits of it
  const uint32_t grid = link_grid_us(p);
  if (grid < kMinEdgeGapUs || grid > 0xFFFF) return false;
  if ((p.t_off + p.g) / grid >= 0xFFFF || (p.t_off + p.b) / grid >= 0xFFFF ||
      (uint32_t)p.n_frame * ((p.t_on + p.t_off) / grid) + p.g / grid >= 0xFFFF)
    return false;
  if (p.g <= p.b || p.g_t <= p.g) return false;
  if (p.r < 1) return false;
  if (p.scheme != SCHEME_DYNAMIC && p.scheme != SCHEME_FIXED) return false;
  if (p.scheme == SCHEME_FIXED && p.n_frame < 1) return false;
  // keep every local time far from 32-bit overflow: a transmission stays well under an hour
  if (p.t_on > 1000000UL || p.t_off > 1000000UL || p.b > 10000000UL || p.g > 10000000UL ||
      p.g_t > 100000000UL)
    return false;
  return true;
}

uint8_t symbol_pulses(uint8_t sym) {
  if (sym >= cb::kSymbolCount) return 0;
  return NPULSE_READ_U8(&cb::kPulses[sym]);
}

// checked framing: at most q - 2 data symbols (SPEC Sect. 1); unchecked: no further limit
constexpr uint8_t kMaxCheckedSymbols = cb::kCheckModulus >= 3 ? (uint8_t)(cb::kCheckModulus - 2) : kMaxSymbols;

// per-kind modulus: a copy with a digit uses q_d (at most q_d - 2 data symbols), else q
constexpr uint8_t kMaxDigitCheckedSymbols = cb::kCheckModulusDigit >= 3 ? (uint8_t)(cb::kCheckModulusDigit - 2) : 0;

#ifndef NPULSE_DRONE_ID
#define NPULSE_DRONE_ID 1
#endif
static uint8_t g_drone_id = (cb::kDroneIds && NPULSE_DRONE_ID >= 1 && NPULSE_DRONE_ID <= cb::kDroneIds)
                                ? (uint8_t)NPULSE_DRONE_ID : (uint8_t)(cb::kDroneIds ? 1 : 0);

bool set_drone_id(uint8_t id) {
  if (cb::kDroneIds == 0 || id < 1 || id > cb::kDroneIds) return false;
  g_drone_id = id;
  return true;
}

uint8_t drone_id() { return g_drone_id; }

uint8_t check_pulses(const uint8_t* syms, uint8_t n, uint8_t header) {
  if (cb::kCheckModulus == 0) return 0;
  const uint8_t q = cb::kCheckModulus ? cb::kCheckModulus : 1;  // never 0 here; keeps % defined for the compiler
  const uint8_t qd = cb::kCheckModulusDigit ? cb::kCheckModulusDigit : 1;
  uint16_t sum = 0;   // < q always
  uint16_t sumd = 0;  // the same sum mod q_d (per-kind modulus only)
  bool digit = false;
  uint8_t m = 0;      // data symbols with pulses (the header included)
  bool any = false;   // a message symbol with pulses (a header alone is no message)
  if (header) {
    m = 1;
    sum = (uint16_t)((uint16_t)(header % q) * 2u % q);
    if (cb::kCheckModulusDigit) {
      sumd = (uint16_t)((uint16_t)(header % qd) * 2u % qd);
      if (header >= cb::kDigitPulsesMin && header <= cb::kDigitPulsesMax) digit = true;
    }
  }
  for (uint8_t i = 0; i < n; ++i) {
    const uint8_t x = symbol_pulses(syms[i]);
    if (x == 0) continue;
    ++m;
    any = true;
    sum = (uint16_t)((sum + (uint16_t)((uint16_t)(x % q) * (uint16_t)((m + 1u) % q))) % q);
    if (cb::kCheckModulusDigit) {
      sumd = (uint16_t)((sumd + (uint16_t)((uint16_t)(x % qd) * (uint16_t)((m + 1u) % qd))) % qd);
      if (x >= cb::kDigitPulsesMin && x <= cb::kDigitPulsesMax) digit = true;
    }
  }
  if (cb::kCheckModulusDigit && digit) {
    if (!any || m > kMaxDigitCheckedSymbols) return 0;
    const uint8_t k = (uint8_t)((qd - sumd) % qd);
    return k ? k : qd;
  }
  if (!any || m > kMaxCheckedSymbols) return 0;
  const uint8_t k = (uint8_t)((q - sum) % q);
  return k ? k : q;
}

void tx_clear(Transmission& tx, const LinkParams& link) {
  tx.link = link;
  for (uint8_t l = 0; l < kLeds; ++l) tx.n[l] = 0;
  tx.min_period_us = 0;
}

void tx_set_led(Transmission& tx, uint8_t led, const uint8_t* syms, uint8_t n) {
  if (led >= kLeds) return;
  if (n > kMaxSymbols) n = kMaxSymbols;
  if (cb::kCheckModulus && n > kMaxCheckedSymbols) n = kMaxCheckedSymbols;
  // the transmitter-ID header takes one of the q - 2 symbols the check covers
  if (cb::kDroneIds && cb::kCheckModulus && n > kMaxCheckedSymbols - 1) n = (uint8_t)(kMaxCheckedSymbols - 1);
  for (uint8_t i = 0; i < n; ++i) tx.sym[led][i] = syms[i];
  tx.n[led] = n;
}

void tx_set_all(Transmission& tx, const uint8_t* syms, uint8_t n) {
  for (uint8_t l = 0; l < kLeds; ++l) tx_set_led(tx, l, syms, n);
}

// ---------------------------------------------------------------------------------------------
// LedEdgeGen: incremental (no multiplications per edge; it runs in the timer interrupt's refill).
// State: copy_ (0..R-1), idx_ (symbol in the copy), pulses_left_ (of this symbol, current included),
// level_next_ (1: the next edge is the current pulse's rising edge at pulse_start_, 0: its falling).

void LedEdgeGen::begin(const LinkParams* p, const uint8_t* syms, uint8_t n) {
  p_ = p;
  syms_ = syms;
  n_ = n;
  copy_ = 0;
  idx_ = 0;
  end_ = 0;
  done_ = false;
  if (cb::kCheckModulus) in_check_ = false;
  header_ = cb::kDroneIds ? g_drone_id : 0;  // constant 0 in a build without transmitter IDs
  check_ = cb::kCheckModulus ? check_pulses(syms, n, header_) : 0;  // constant 0 in an unchecked build
  if (cb::kDroneIds && check_ == 0) header_ = 0;  // no message symbol: the LED stays dark
  in_header_ = header_ != 0;
  tp_ = p->t_on + p->t_off;
  frame_ = (uint32_t)p->n_frame * tp_;
  sym_start_ = 0;
  load_symbol();
}

// Enter the first symbol with pulses at or after idx_, starting at sym_start_. A message without
// any (only unknown indices, or empty) gives no edges and end 0.
void LedEdgeGen::load_symbol() {
  uint8_t pulses = 0;
  if (cb::kDroneIds && in_header_) {
    pulses = header_;
  } else if (cb::kCheckModulus && in_check_) {
    pulses = check_;
  } else {
    while (idx_ < n_ && (pulses = symbol_pulses(syms_[idx_])) == 0) ++idx_;
    if (idx_ >= n_) {
      done_ = true;
      return;
    }
  }
  pulses_left_ = pulses;
  pulse_start_ = sym_start_;
  t_next_ = sym_start_;
  level_next_ = 1;
}

// After the last falling edge of a symbol; pulse_start_ is already the end of its last pulse period.
void LedEdgeGen::finish_symbol() {
  // end of this symbol's pulse periods (dynamic) or of its frame (fixed)
  const uint32_t slot_end = p_->scheme == SCHEME_FIXED ? sym_start_ + frame_ : pulse_start_;
  if (cb::kDroneIds && in_header_) {  // after the header: the copy's first symbol with pulses (idx_)
    in_header_ = false;
    sym_start_ = p_->scheme == SCHEME_FIXED ? slot_end : slot_end + p_->b;
    load_symbol();
    return;
  }
  uint8_t j = (uint8_t)(idx_ + 1);
  while (j < n_ && symbol_pulses(syms_[j]) == 0) ++j;
  if (j < n_ || (cb::kCheckModulus && check_ && !in_check_)) {  // next symbol of this copy, or its check symbol
    if (j < n_) idx_ = j; else in_check_ = true;
    sym_start_ = p_->scheme == SCHEME_FIXED ? slot_end : slot_end + p_->b;
    load_symbol();
    return;
  }
  if (cb::kCheckModulus) in_check_ = false;
  // copy end e = slot_end (SPEC Sect. 4 rule 1); next copy at e + G (rule 2)
  end_ = slot_end;
  if (++copy_ >= p_->r) {
    done_ = true;
    return;
  }
  idx_ = 0;
  in_header_ = header_ != 0;
  sym_start_ = slot_end + p_->g;
  load_symbol();
}

void LedEdgeGen::advance() {
  if (done_) return;
  if (level_next_) {
    level_next_ = 0;
    t_next_ = pulse_start_ + p_->t_on;
    return;
  }
  pulse_start_ += tp_;
  if (--pulses_left_) {
    level_next_ = 1;
    t_next_ = pulse_start_;
    return;
  }
  finish_symbol();
}

// ---------------------------------------------------------------------------------------------

void TxEdgeGen::begin(const LinkParams* p, const Transmission* tx) {
  uint32_t grid = link_grid_us(*p);  // link_params_valid: >= kMinEdgeGapUs, intervals < kIdle grids
  if (grid == 0 || grid > 0xFFFF) grid = 1;  // invalid timing: wrong edges at worst, never a division by 0
  grid_ = (uint16_t)grid;
  on_g_ = (uint16_t)(p->t_on / grid);
  off_g_ = (uint16_t)(p->t_off / grid);
  b_g_ = (uint16_t)(p->b / grid);
  g_g_ = (uint16_t)(p->g / grid);
  frame_g_ = (uint16_t)((uint32_t)p->n_frame * (on_g_ + off_g_));
  r_ = p->r;
  fixed_ = p->scheme == SCHEME_FIXED;
  port_ = port_next_ = 0;
  high_ = 0;
  toggle_ = 0;
  done_ = false;
  end_ = 0;
  now_g_ = 0;
  t_next_ = 0;
  for (uint8_t l = 0; l < kLeds; ++l) {
    // the same symbols as LedEdgeGen: header (transmitter ID), data symbols with pulses, check
    const uint8_t* syms = tx->sym[l];
    const uint8_t n = tx->n[l];
    uint8_t header = cb::kDroneIds ? drone_id() : 0;
    const uint8_t check = cb::kCheckModulus ? check_pulses(syms, n, header) : 0;
    if (cb::kDroneIds && check == 0) header = 0;
    uint8_t k = 0;
    if (header) pul_[l][k++] = header;
    for (uint8_t i = 0; i < n; ++i) {
      const uint8_t x = symbol_pulses(syms[i]);
      if (x) pul_[l][k++] = x;
    }
    rem_[l] = kIdle;
    np_[l] = 0;
    if (k == 0) continue;  // no symbol with pulses: dark, end 0
    if (check) pul_[l][k++] = check;
    np_[l] = k;
    idx_[l] = 0;
    left_[l] = pul_[l][0];
    copy_[l] = 0;
    s_[l] = 0;
    rem_[l] = 0;  // rising edge at 0
  }
  next_event();
}

// After the last falling edge of LED l's symbol (at now_g_): the next symbol, copy or the end.
void TxEdgeGen::symbol_end(uint8_t l) {
  // end of the symbol's pulse periods (dynamic) or of its frame (fixed), in grid units from now
  const uint16_t to_end = fixed_ ? (uint16_t)(s_[l] + frame_g_ - now_g_) : off_g_;
  uint16_t gap;
  if (++idx_[l] < np_[l]) {  // next symbol of this copy
    gap = fixed_ ? 0 : b_g_;
  } else {  // copy end e (SPEC Sect. 4 rule 1); the next copy at e + G (rule 2)
    if (++copy_[l] >= r_) {
      const uint32_t e = t_next_ + (uint32_t)to_end * grid_;
      if (e > end_) end_ = e;
      rem_[l] = kIdle;
      return;
    }
    idx_[l] = 0;
    gap = g_g_;
  }
  left_[l] = pul_[l][idx_[l]];
  rem_[l] = (uint16_t)(to_end + gap);
  if (fixed_) s_[l] = now_g_ + rem_[l];
}

}  // namespace npulse
