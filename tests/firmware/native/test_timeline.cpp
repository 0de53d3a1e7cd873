#include <random>
#include "ref.h"
#include "testing.h"
#include "timeline.h"

using namespace npulse;

static std::vector<ref::Edge> gen_edges(const LinkParams& p, const std::vector<uint8_t>& syms,
                                        uint32_t* end = nullptr) {
  LedEdgeGen g;
  g.begin(&p, syms.data(), (uint8_t)syms.size());
  std::vector<ref::Edge> out;
  while (!g.done()) {
    out.push_back({(int64_t)g.next_time(), g.next_level()});
    g.advance();
  }
  if (end) *end = g.end_time();
  return out;
}

static bool same(const std::vector<ref::Edge>& a, const std::vector<ref::Edge>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i].t != b[i].t || a[i].level != b[i].level) return false;
  return true;
}

// symbol index with the given pulse count (paper-90: count = index + 1, but don't assume it)
static uint8_t sym_with(int pulses) {
  for (int s = 0; s < cb::kSymbolCount; ++s)
    if (symbol_pulses((uint8_t)s) == pulses) return (uint8_t)s;
  return 0xFF;
}

TEST(defaults_match_codebook) {
  LinkParams p = default_link_params();
  CHECK_EQ(p.t_on + p.t_off, cb::kPulsePeriodUs);
  CHECK_EQ(p.r, cb::kRedundancy);
  CHECK(link_params_valid(p));
  LinkParams bad = p;
  bad.g = bad.b;
  CHECK(!link_params_valid(bad));
  bad = p;
  bad.r = 0;
  CHECK(!link_params_valid(bad));
  bad = p;
  bad.t_on = 10;
  CHECK(!link_params_valid(bad));
  bad = p;
  bad.g = 30005;  // not a multiple of the 10 µs quantum
  CHECK(!link_params_valid(bad));
  bad = p;
  bad.t_on = 500;  // unequal halves, gcd 500 µs
  bad.t_off = 1500;
  CHECK(link_params_valid(bad));
}

TEST(fast_link_1us_resolution_and_edge_grid) {
  // issue 14: timing in whole µs, edge grid gcd(t_on, t_off, B, G) >= kMinEdgeGapUs (50 µs)
  // t_p = 300 µs, ON 150 µs, B = 5, G = 15, G_T = 50 t_p: grid 150 µs, valid
  LinkParams p = default_link_params();
  p.t_on = 150;
  p.t_off = 150;
  p.b = 1500;
  p.g = 4500;
  p.g_t = 15000;
  CHECK(link_params_valid(p));
  CHECK_EQ(link_grid_us(p), 150u);
  LinkParams q = p;  // t_p = 100 µs, ON 50 µs: edges 50 µs apart, the limit (codebooks/fast/*tp100us)
  q.t_on = 50;
  q.t_off = 50;
  q.b = 500;
  q.g = 1500;
  q.g_t = 5000;
  CHECK(link_params_valid(q));
  CHECK_EQ(link_grid_us(q), 50u);
  q.t_on = q.t_off = 40;  // t_p = 80 µs: a 40 µs grid, faster than the firmware keeps up
  q.b = 400;
  q.g = 1200;
  q.g_t = 4000;
  CHECK(!link_params_valid(q));
  q = p;  // t_p = 310 µs: gcd(160, 150) = 10 µs
  q.t_on = 160;
  q.b = 1550;
  q.g = 4650;
  q.g_t = 15500;
  CHECK(!link_params_valid(q));
  q = p;  // t_p = 200 µs, ON 100: grid 100 µs
  q.t_on = 100;
  q.t_off = 100;
  q.b = 1000;
  q.g = 3000;
  q.g_t = 10000;
  CHECK(link_params_valid(q));
  q = p;  // t_p = 250 µs, ON 125 (not a multiple of 10 µs; codebooks/fast/paper-90-tp250us.yaml)
  q.t_on = 125;
  q.t_off = 125;
  q.b = 1250;
  q.g = 3750;
  q.g_t = 12500;
  CHECK(link_params_valid(q));
  CHECK_EQ(link_grid_us(q), 125u);
  q = p;  // t_p = 160 µs, ON 80: grid 80 µs
  q.t_on = 80;
  q.t_off = 80;
  q.b = 800;
  q.g = 2400;
  q.g_t = 8000;
  CHECK(link_params_valid(q));
  q.t_on = 90;  // ON 90 / OFF 70: grid 10 µs
  q.t_off = 70;
  CHECK(!link_params_valid(q));
  q = p;  // t_p = 2000 with ON 1000 / OFF 990 is no pulse: the grid drops to 10 µs
  q.t_on = 1000;
  q.t_off = 990;
  q.b = 10000;
  q.g = 30000;
  q.g_t = 100000;
  CHECK(!link_params_valid(q));
  q = p;  // t_p = 1000, ON 500 (codebooks/fast/paper-90-tp1000us.yaml)
  q.t_on = 500;
  q.t_off = 500;
  q.b = 5000;
  q.g = 15000;
  q.g_t = 50000;
  CHECK(link_params_valid(q));
  q.g = 15005;  // the grid drops to 5 µs
  CHECK(!link_params_valid(q));
  q.g = 15000;
  q.g_t = 50005;  // G_T is not on the grid: it only separates transmissions (> G >= one grid)
  CHECK(link_params_valid(q));
  q = p;  // t_p = 39 ms, ON 100 µs: grid 100 µs; G = 254 t_p is 99,060 grids: beyond the 16-bit countdown
  q.t_on = 100;
  q.t_off = 38900;
  q.b = 5 * 39000UL;
  q.g = 254 * 39000UL;
  q.g_t = 255 * 39000UL;
  CHECK(!link_params_valid(q));
  q.g = 15 * 39000UL;  // 5,850 grids (+ the fixed frame: below 65,535)
  CHECK(link_params_valid(q));
}

TEST(one_symbol_three_pulses) {
  LinkParams p = default_link_params();
  p.r = 1;
  uint8_t s3 = sym_with(3);
  CHECK(s3 != 0xFF);
  uint32_t end = 0;
  auto e = gen_edges(p, {s3}, &end);
  CHECK_EQ(e.size(), 6u);
  const int64_t tp = p.t_on + p.t_off;
  for (int k = 0; k < 3; ++k) {
    CHECK_EQ(e[2 * k].t, k * tp);
    CHECK_EQ(e[2 * k].level, 1);
    CHECK_EQ(e[2 * k + 1].t, k * tp + p.t_on);
    CHECK_EQ(e[2 * k + 1].level, 0);
  }
  CHECK_EQ(end, 3 * tp);  // rule 1: end of the last pulse period (slot end - B)
}

TEST(copies_and_symbol_gaps_dynamic) {
  LinkParams p = default_link_params();  // R = 3
  uint8_t a = sym_with(2), b = sym_with(1);
  uint32_t end = 0;
  auto e = gen_edges(p, {a, b}, &end);
  const int64_t tp = p.t_on + p.t_off;
  // copy: a at 0 (2 pulses), b at 2tp + B (1 pulse); copy end e = 2tp + B + tp; next copy at e + G
  int64_t copy_len = 2 * tp + p.b + tp;
  CHECK_EQ(e.size(), 3u * 6u);
  CHECK_EQ(e[4].t, 2 * tp + p.b);
  CHECK_EQ(e[6].t, copy_len + p.g);
  CHECK_EQ(e[12].t, 2 * (copy_len + p.g));
  CHECK_EQ(end, 2 * (copy_len + p.g) + copy_len);
  // dark after the last falling edge of a copy is t_off + G
  CHECK_EQ(e[6].t - e[5].t, (int64_t)p.t_off + p.g);
  // dark between symbols is t_off + B
  CHECK_EQ(e[4].t - e[3].t, (int64_t)p.t_off + p.b);
}

TEST(fixed_scheme_frames) {
  LinkParams p = default_link_params();
  p.scheme = SCHEME_FIXED;
  p.r = 2;
  uint8_t a = sym_with(3), b = sym_with(1);
  uint32_t end = 0;
  auto e = gen_edges(p, {a, b}, &end);
  const int64_t tp = p.t_on + p.t_off, frame = (int64_t)p.n_frame * tp;
  CHECK_EQ(e.size(), 2u * 8u);
  CHECK_EQ(e[6].t, frame);             // b at the second frame start
  CHECK_EQ(e[8].t, 2 * frame + p.g);   // copy 2 at e + G, e = end of the last frame
  CHECK_EQ(end, 2 * frame + p.g + 2 * frame);
}

TEST(unknown_and_empty) {
  LinkParams p = default_link_params();
  uint32_t end = 123;
  auto e = gen_edges(p, {}, &end);
  CHECK(e.empty());
  CHECK_EQ(end, 0u);
  e = gen_edges(p, {0xFF, 200}, &end);  // indices outside the codebook take no time
  CHECK(e.empty());
  uint8_t a = sym_with(2);
  CHECK(same(gen_edges(p, {0xFF, a, 0xFE}), gen_edges(p, {a})));
}

TEST(led_gen_matches_reference_random) {
  std::mt19937 rng(1234);
  for (int it = 0; it < 400; ++it) {
    LinkParams p = default_link_params();
    p.scheme = (it % 4 == 3) ? SCHEME_FIXED : SCHEME_DYNAMIC;
    p.r = (uint8_t)(1 + rng() % 4);
    if (it % 2) {  // non-default timing
      p.t_on = 100 + rng() % 3000;
      p.t_off = 100 + rng() % 3000;
      p.b = 100 + rng() % 20000;
      p.g = p.b + 1 + rng() % 40000;
      p.g_t = p.g + 1 + rng() % 100000;
    }
    std::vector<uint8_t> syms(rng() % (kMaxSymbols + 1));
    for (auto& s : syms) s = (uint8_t)(rng() % cb::kSymbolCount);
    uint32_t end = 0;
    auto got = gen_edges(p, syms, &end);
    std::vector<ref::Edge> want;
    int64_t e = ref::led_edges(p, syms, 0, want);
    CHECK(same(got, want));
    CHECK_EQ(end, e);
  }
}

// merged port events -> per-LED edges
static std::vector<std::vector<ref::Edge>> split(const LinkParams& p, const Transmission& tx,
                                                 uint32_t* end, int* events) {
  TxEdgeGen g;
  g.begin(&p, &tx);
  std::vector<std::vector<ref::Edge>> out(kLeds);
  uint8_t port = 0;
  int64_t last_t = -1;
  *events = 0;
  while (!g.done()) {
    int64_t t = g.next_time();
    if (t <= last_t) return {};  // events strictly increasing (equal times merged)
    last_t = t;
    uint8_t v = g.next_port();
    if (v == port || (v & ~kLedMask)) return {};
    for (int l = 0; l < kLeds; ++l)
      if (((v ^ port) >> l) & 1) out[l].push_back({t, (v >> l) & 1});
    port = v;
    ++*events;
    g.advance();
  }
  *end = g.end_time();
  return out;
}

TEST(mode1_edges_merge_into_one_write) {
  LinkParams p = default_link_params();
  Transmission tx;
  tx_clear(tx, p);
  uint8_t syms[3] = {sym_with(4), sym_with(1), sym_with(7)};
  tx_set_all(tx, syms, 3);
  uint32_t end;
  int events;
  auto per = split(p, tx, &end, &events);
  CHECK(per.size() == kLeds);
  CHECK_EQ(events, (int)per[0].size());  // every event switches all four LEDs
  for (int l = 1; l < kLeds; ++l) CHECK(same(per[l], per[0]));
}

TEST(txgen_matches_reference_random_modes) {
  std::mt19937 rng(99);
  for (int it = 0; it < 300; ++it) {
    ref::TxSpec s;
    s.link = default_link_params();
    s.link.r = (uint8_t)(1 + rng() % 3);
    if (it % 5 == 4) s.link.scheme = SCHEME_FIXED;
    int mode = 1 + it % 3;
    for (int l = 0; l < kLeds; ++l) {
      if (mode == 1 && l > 0) {
        s.syms[l] = s.syms[0];
        continue;
      }
      if (mode == 3) {
        s.syms[l] = {cb::kLedIdSymbol[l]};
        continue;
      }
      s.syms[l].resize(rng() % 8);
      for (auto& x : s.syms[l]) x = (uint8_t)(rng() % cb::kSymbolCount);
    }
    Transmission tx;
    ref::fill(tx, s);
    uint32_t end = 0;
    int events = 0;
    auto got = split(s.link, tx, &end, &events);
    CHECK(got.size() == kLeds);
    std::vector<int64_t> starts;
    auto want = ref::timeline({s}, &starts);
    int64_t want_end = 0;
    for (int l = 0; l < kLeds; ++l) {
      CHECK(same(got[l], want[l]));
      std::vector<ref::Edge> tmp;
      int64_t e = ref::led_edges(s.link, s.syms[l], 0, tmp);
      if (e > want_end) want_end = e;
    }
    CHECK_EQ(end, want_end);
  }
}
