#include <random>
#include "app.h"
#include "modes.h"
#include "ref.h"
#include "scheduler.h"
#include "testing.h"

using namespace npulse;

namespace {

// Drives the scheduler as Timer1 + the compare ISR would: at each armed tick the port takes
// port_next(), then on_compare() arms the next. Records port changes with their tick.
struct Sim {
  Scheduler s;
  uint8_t port = 0;
  struct Ev {
    uint32_t tick;
    uint8_t port;
  };
  std::vector<Ev> ev;
  uint32_t writes = 0;
  bool bad_arm = false;

  void start(uint32_t tcnt) {
    uint16_t ocr = s.start(tcnt);
    if (ocr != (uint16_t)s.armed()) bad_arm = true;
  }
  int refill_every = 1;  // > 1: the refill lags (it runs on every n-th compare only)
  uint32_t refill_until = 0xFFFFFFFFu;  // the refill stops after this many compares (a starved producer)
  // one compare interrupt: port write, short part, refill
  void step() {
    const uint32_t cmp = s.armed(), now = s.write_tick();
    // the compare fires at most kEarlyTicks before the write, whose low byte is the spin target
    if ((uint32_t)(now - cmp) > kEarlyTicks || s.spin_lo() != (uint8_t)now) bad_arm = true;
    uint8_t v = s.port_next();
    ++writes;
    if (v != port) ev.push_back({now, v});
    port = v;
    uint32_t now2 = 0;
    uint16_t ocr = s.on_compare(&now2);
    uint32_t d = s.armed() - now;  // the next compare: far enough after this write, within 16 bits
    if (ocr != (uint16_t)s.armed() || d < kMinLeadTicks || d > 0xFFFF || now2 != now) bad_arm = true;
    if (writes % refill_every == 0 && writes <= refill_until) s.refill(now);
  }
  // run until the tick passes `until` (wrap-safe)
  void run_until(uint32_t until, App* app = nullptr) {
    while ((int32_t)(s.write_tick() - until) < 0) {
      if (app) app->poll(0);
      step();
    }
  }
  std::vector<std::vector<ref::Edge>> per_led(uint32_t base) const {
    std::vector<std::vector<ref::Edge>> out(kLeds);
    uint8_t p = 0;
    for (const Ev& e : ev) {
      for (int l = 0; l < kLeds; ++l)
        if (((e.port ^ p) >> l) & 1) {
          uint32_t dt = e.tick - base;
          out[l].push_back({(int64_t)(dt / kTicksPerUs), (e.port >> l) & 1});
          if (dt % kTicksPerUs) out[l].back().t = -1;  // off the µs grid: mismatch
        }
      p = e.port;
    }
    return out;
  }
};

bool same(const std::vector<ref::Edge>& a, const std::vector<ref::Edge>& b) {
  if (a.size() != b.size()) {
    std::printf("  size %zu != %zu\n", a.size(), b.size());
    return false;
  }
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i].t != b[i].t || a[i].level != b[i].level) {
      std::printf("  edge %zu: %lld/%d != %lld/%d\n", i, (long long)a[i].t, a[i].level,
                  (long long)b[i].t, b[i].level);
      return false;
    }
  return true;
}

ref::TxSpec random_tx(std::mt19937& rng, int mode) {
  ref::TxSpec s;
  s.link = default_link_params();
  s.link.r = (uint8_t)(1 + rng() % 3);
  for (int l = 0; l < kLeds; ++l) {
    if (mode == 3) {
      s.syms[l] = {cb::kLedIdSymbol[l]};
    } else if (mode == 1 && l > 0) {
      s.syms[l] = s.syms[0];
    } else {
      s.syms[l].resize(1 + rng() % 7);
      for (auto& x : s.syms[l]) x = (uint8_t)(rng() % cb::kSymbolCount);
    }
  }
  return s;
}

// Feed `txs` one by one as the main loop would, run to the end, compare with the reference.
bool run_and_compare(const std::vector<ref::TxSpec>& txs, uint32_t tcnt, Sim& sim) {
  sim.s.init();
  sim.start(tcnt);
  size_t next = 0;
  std::vector<int64_t> starts;
  auto want = ref::timeline(txs, &starts);
  int64_t last = 0;
  for (int l = 0; l < kLeds; ++l)
    if (!want[l].empty() && want[l].back().t > last) last = want[l].back().t;
  // the first transmission starts kStartLeadTicks after the first wake that sees it
  uint32_t base0 = 0;
  bool have_base = false;
  for (int guard = 0; guard < 10000000; ++guard) {
    if (next < txs.size()) {
      Transmission* b = sim.s.submit_buffer();
      if (b) {
        ref::fill(*b, txs[next++]);
        sim.s.submit();
      }
    }
    sim.step();
    if (!have_base && sim.s.tx_started() > 0) {
      base0 = sim.s.tx_start_tick();
      have_base = true;
    }
    if (have_base && next == txs.size() && !sim.s.pending() && sim.s.idle() &&
        (int32_t)(sim.s.write_tick() - (base0 + (uint32_t)(2 * last))) > 0)
      break;
  }
  if (sim.bad_arm) {
    std::printf("  bad compare arming\n");
    return false;
  }
  auto got = sim.per_led(base0);
  for (int l = 0; l < kLeds; ++l)
    if (!same(got[l], want[l])) {
      std::printf("  LED %d of %zu transmissions; starts:", l, txs.size());
      for (size_t i = 0; i < starts.size(); ++i)
        std::printf(" %lld (period %u, g_t %u)", (long long)starts[i], txs[i].min_period_us,
                    txs[i].link.g_t);
      std::printf("\n");
      return false;
    }
  return true;
}

}  // namespace

TEST(scheduler_single_transmission_exact_ticks) {
  std::mt19937 rng(5);
  Sim sim;
  CHECK(run_and_compare({random_tx(rng, 1)}, 1000, sim));
  CHECK_EQ(sim.s.late_events(), 0);
  CHECK_EQ(sim.s.tx_started(), 1);
}

TEST(scheduler_back_to_back_transmissions_gap) {
  std::mt19937 rng(6);
  std::vector<ref::TxSpec> txs;
  for (int i = 0; i < 6; ++i) txs.push_back(random_tx(rng, 1 + i % 3));
  Sim sim;
  CHECK(run_and_compare(txs, 0, sim));
  CHECK_EQ(sim.s.late_events(), 0);
  CHECK_EQ(sim.s.tx_started(), 6);
}

TEST(scheduler_random_modes_and_timing) {
  std::mt19937 rng(77);
  for (int it = 0; it < 40; ++it) {
    std::vector<ref::TxSpec> txs;
    int n = 1 + rng() % 4;
    for (int i = 0; i < n; ++i) {
      ref::TxSpec s = random_tx(rng, 1 + rng() % 3);
      if (rng() % 3 == 0) s.link.scheme = SCHEME_FIXED;
      if (rng() % 2) {
        // valid timing: multiples of kMinEdgeGapUs (so their gcd is >= kMinEdgeGapUs)
        const uint32_t q = kMinEdgeGapUs;
        s.link.t_on = q * (1 + rng() % 20);
        s.link.t_off = q * (1 + rng() % 20);
        s.link.b = q * (1 + rng() % 200);
        s.link.g = s.link.b + q * (1 + rng() % 500);
        s.link.g_t = s.link.g + q * (1 + rng() % 2000);
        CHECK(link_params_valid(s.link));
      }
      if (rng() % 3 == 0) s.min_period_us = rng() % 3000000;
      txs.push_back(s);
    }
    Sim sim;
    CHECK(run_and_compare(txs, rng() & 0xFFFF, sim));
    CHECK_EQ(sim.s.late_events(), 0);
  }
}

TEST(scheduler_online_period) {
  // one reading every 3 s: starts at 0, 3 s, 6 s although each transmission is much shorter
  std::mt19937 rng(8);
  std::vector<ref::TxSpec> txs;
  for (int i = 0; i < 3; ++i) {
    ref::TxSpec s = random_tx(rng, 1);
    s.min_period_us = 3000000;
    txs.push_back(s);
  }
  std::vector<int64_t> starts;
  ref::timeline(txs, &starts);
  CHECK_EQ(starts[1], 3000000);
  CHECK_EQ(starts[2], 6000000);
  Sim sim;
  CHECK(run_and_compare(txs, 0, sim));
}

TEST(scheduler_tick_counter_wraps) {
  std::mt19937 rng(9);
  std::vector<ref::TxSpec> txs;
  for (int i = 0; i < 3; ++i) txs.push_back(random_tx(rng, 2));
  Sim sim;
  CHECK(run_and_compare(txs, 0xFFFFFFFFu - 700000u, sim));  // wraps during the second transmission
}

TEST(scheduler_idle_keeps_port_and_polls) {
  Sim sim;
  sim.s.init();
  sim.start(0);
  for (int i = 0; i < 100; ++i) sim.step();
  CHECK(sim.ev.empty());
  CHECK(!sim.s.running());
  CHECK(!sim.bad_arm);
  // a submission while idle starts kStartLeadTicks after the next wake
  uint32_t wake = sim.s.write_tick();
  Transmission* b = sim.s.submit_buffer();
  CHECK(b != nullptr);
  build_mode3(*b, default_link_params());
  sim.s.submit();
  CHECK(sim.s.submit_buffer() == nullptr);
  sim.step();
  CHECK_EQ(sim.s.tx_started(), 1u);  // started (its few events may all be in the ring already)
  CHECK(!sim.s.idle());
  CHECK_EQ(sim.s.tx_start_tick(), wake + kStartLeadTicks);
  CHECK(sim.s.submit_buffer() != nullptr);  // the slot is free again
}

TEST(scheduler_long_gaps_are_bridged) {
  // G_T of 2 s: every compare stays within the 16-bit timer and rewrites the unchanged port
  ref::TxSpec s;
  s.link = default_link_params();
  s.link.g_t = 2000000;
  s.syms[0] = {cb::kLedIdSymbol[0]};
  Sim sim;
  CHECK(run_and_compare({s, s}, 0, sim));
  CHECK(sim.writes > 2000000 * kTicksPerUs / kStepTicks);
}

TEST(scheduler_refill_lag_within_the_ring_is_exact) {
  // issue 14: a refill that runs on every 12th compare only still keeps up (the ring holds 63
  // entries): every edge exact, nothing late
  std::mt19937 rng(10);
  std::vector<ref::TxSpec> txs = {random_tx(rng, 2), random_tx(rng, 1)};
  for (auto& s : txs) {
    s.link.t_on = s.link.t_off = 50;  // t_p = 100 µs: the grid kMinEdgeGapUs
    s.link.b = 500;
    s.link.g = 1500;
    s.link.g_t = 5000;
    CHECK(link_params_valid(s.link));
  }
  Sim sim;
  sim.refill_every = 12;
  CHECK(run_and_compare(txs, 0x1234, sim));
  CHECK_EQ(sim.s.late_events(), 0u);
  CHECK_EQ(sim.s.late_aborts(), 0);
}

TEST(scheduler_starved_refill_aborts_never_shifts) {
  // issue 14: a producer that stops (starved) mid-transmission: the ring runs dry, the scheduler
  // aborts (dark, counted), it never holds an LED on or sends the rest shifted; when the producer
  // runs again, the next transmission is exact, G_T or more after the abort
  std::mt19937 rng(11);
  ref::TxSpec a = random_tx(rng, 1), b = random_tx(rng, 2);
  for (ref::TxSpec* s : {&a, &b}) {
    s->link.t_on = s->link.t_off = 50;
    s->link.b = 500;
    s->link.g = 1500;
    s->link.g_t = 5000;
    s->link.r = 3;
  }
  Sim sim;
  sim.s.init();
  sim.start(0);
  Transmission* buf = sim.s.submit_buffer();
  ref::fill(*buf, a);
  sim.s.submit();
  for (int guard = 0; guard < 100000 && sim.s.events() < 20; ++guard) sim.step();
  sim.refill_until = sim.writes;  // from here the producer is starved
  buf = sim.s.submit_buffer();
  ref::fill(*buf, b);
  sim.s.submit();
  for (int guard = 0; guard < 1000 && sim.s.late_aborts() == 0; ++guard) sim.step();
  CHECK_EQ(sim.s.late_aborts(), 1);
  CHECK_EQ(sim.s.late_events(), 1u);
  sim.step();  // the dark write
  CHECK_EQ(sim.port, 0);
  const size_t n_before = sim.ev.size();
  std::vector<int64_t> starts;
  auto want_a = ref::timeline({a}, &starts);
  size_t n_a = 0;
  for (int l = 0; l < kLeds; ++l) n_a += want_a[l].size();
  CHECK(n_before < n_a);  // a was cut short
  sim.refill_until = 0xFFFFFFFFu;
  const uint32_t abort_tick = sim.ev.back().tick;
  for (int guard = 0; guard < 10000000 && (sim.s.tx_started() < 2 || !sim.s.idle()); ++guard) sim.step();
  CHECK(!sim.bad_arm);
  CHECK_EQ(sim.s.tx_started(), 2u);
  CHECK_EQ(sim.s.late_aborts(), 1);  // b ran on time
  CHECK((int32_t)(sim.ev[n_before].tick - abort_tick) >= (int32_t)(kTicksPerUs * a.link.g_t));
  Sim tail;
  tail.ev.assign(sim.ev.begin() + (long)n_before, sim.ev.end());
  auto got = tail.per_led(sim.s.tx_start_tick());
  auto want_b = ref::timeline({b}, nullptr);
  for (int l = 0; l < kLeds; ++l) CHECK(same(got[l], want_b[l]));
}

TEST(scheduler_too_fast_edges_abort) {
  ref::TxSpec s;
  s.link = default_link_params();
  s.link.t_on = 10;  // 20 ticks < kEarlyTicks + kMinLeadTicks: invalid timing, the scheduler must still cope
  s.link.t_off = 10;
  s.syms[0] = {cb::kDigitSymbol[3]};
  Sim sim;
  sim.s.init();
  sim.start(0);
  Transmission* b = sim.s.submit_buffer();
  ref::fill(*b, s);
  sim.s.submit();
  for (int i = 0; i < 1000; ++i) sim.step();
  CHECK(!sim.bad_arm);
  CHECK(sim.s.late_events() > 0);
  CHECK(sim.s.late_aborts() > 0);
  CHECK(sim.ev.size() < 2u * symbol_pulses(cb::kDigitSymbol[3]) * s.link.r);  // aborted, not shifted
  CHECK_EQ(sim.port, 0);
}

// Issue 15.9: an interrupt entry held off (here 300 µs) writes an edge late. The scheduler sees it
// from TCNT1 (not the nominal tick), aborts the transmission (dark at once, the rest dropped), counts
// it, arms every compare after the actual time, and starts the next transmission >= G_T later.
TEST(scheduler_late_interrupt_aborts_the_transmission) {
  std::mt19937 rng(9);
  Sim sim;
  sim.s.init();
  sim.start(0);
  ref::TxSpec a = random_tx(rng, 2), b = random_tx(rng, 2);
  a.link.r = 3;
  Transmission* buf = sim.s.submit_buffer();
  ref::fill(*buf, a);
  sim.s.submit();
  // run into the transmission: 10 events written
  for (int guard = 0; guard < 100000 && sim.s.events() < 10; ++guard) sim.step();
  CHECK_EQ(sim.s.events(), 10u);
  buf = sim.s.submit_buffer();
  ref::fill(*buf, b);
  sim.s.submit();
  // the next compare is an event: its interrupt comes 600 ticks (300 µs) late
  for (int guard = 0; guard < 1000 && sim.port == sim.s.port_next(); ++guard) sim.step();
  const uint32_t due = sim.s.write_tick(), actual = due + 600;
  sim.port = sim.s.port_next();
  const size_t n_before = sim.ev.size();
  sim.ev.push_back({actual, sim.port});
  sim.s.on_compare_at((uint16_t)actual);
  CHECK_EQ(sim.s.late_aborts(), 1);
  CHECK((int32_t)(sim.s.armed() - actual) >= (int32_t)kMinLeadTicks);  // not in the past (was)
  CHECK_EQ(sim.s.port_next(), 0);  // dark at once
  sim.s.refill(due);
  // the rest of transmission a is gone: after the dark write, the next edge is b's, >= G_T later
  for (int guard = 0; guard < 10000000 && (sim.s.tx_started() < 2 || !sim.s.idle()); ++guard) sim.step();
  CHECK(!sim.bad_arm);
  CHECK(sim.ev.size() > n_before + 2);
  CHECK_EQ(sim.ev[n_before + 1].port, 0);
  const uint32_t dark_until = sim.ev[n_before + 2].tick;
  CHECK((int32_t)(dark_until - actual) >= (int32_t)(kTicksPerUs * a.link.g_t));
  CHECK_EQ(sim.s.tx_started(), 2u);
  CHECK_EQ(sim.s.late_aborts(), 1);  // b ran on time
  // b's edges are exactly its timeline from its start
  std::vector<ref::TxSpec> only_b = {b};
  auto want = ref::timeline(only_b, nullptr);
  Sim tail;
  tail.ev.assign(sim.ev.begin() + (long)n_before + 2, sim.ev.end());
  auto got = tail.per_led(sim.s.tx_start_tick());
  for (int l = 0; l < kLeds; ++l) CHECK(same(got[l], want[l]));
}
