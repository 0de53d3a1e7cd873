// Straightforward (eager) SPEC Sect. 2/4 timeline, written independently of the firmware's lazy
// generators, used as the expected value in the native tests.
#pragma once
#include <cstdint>
#include <vector>
#include "timeline.h"

namespace ref {

struct Edge {
  int64_t t;
  int level;
};

struct TxSpec {
  npulse::LinkParams link;
  std::vector<uint8_t> syms[npulse::kLeds];
  uint32_t min_period_us = 0;
};

// Edges of one LED for one transmission starting at `start`; returns e_last (start if no pulses).
inline int64_t led_edges(const npulse::LinkParams& p, const std::vector<uint8_t>& syms, int64_t start,
                         std::vector<Edge>& out) {
  const int64_t tp = (int64_t)p.t_on + p.t_off;
  std::vector<int> counts;
  for (uint8_t s : syms) {
    int c = npulse::symbol_pulses(s);
    if (c > 0) counts.push_back(c);
  }
  if (counts.empty()) return start;
  int64_t s = start, e = start;
  for (int copy = 0; copy < p.r; ++copy) {
    for (size_t i = 0; i < counts.size(); ++i) {
      for (int k = 0; k < counts[i]; ++k) {
        out.push_back({s + k * tp, 1});
        out.push_back({s + k * tp + p.t_on, 0});
      }
      int64_t slot = p.scheme == npulse::SCHEME_FIXED ? (int64_t)p.n_frame * tp
                                                      : counts[i] * tp + (int64_t)p.b;
      e = p.scheme == npulse::SCHEME_FIXED ? s + slot : s + counts[i] * tp;  // end of pulse periods
      s += slot;
    }
    s = e + p.g;
  }
  return e;
}

// Whole timeline of consecutive transmissions (first starts at 0): per-LED edge lists.
inline std::vector<std::vector<Edge>> timeline(const std::vector<TxSpec>& txs,
                                               std::vector<int64_t>* starts = nullptr) {
  std::vector<std::vector<Edge>> edges(npulse::kLeds);
  int64_t start = 0, prev_start = 0;
  bool first = true;
  int64_t next_earliest = 0;
  for (const TxSpec& tx : txs) {
    if (!first) {
      start = next_earliest;
      if (tx.min_period_us && prev_start + tx.min_period_us > start) start = prev_start + tx.min_period_us;
    }
    first = false;
    if (starts) starts->push_back(start);
    int64_t end = start;
    for (int l = 0; l < npulse::kLeds; ++l) {
      int64_t e = led_edges(tx.link, tx.syms[l], start, edges[l]);
      if (e > end) end = e;
    }
    next_earliest = end + tx.link.g_t;
    prev_start = start;
  }
  return edges;
}

inline void fill(npulse::Transmission& tx, const TxSpec& s) {
  npulse::tx_clear(tx, s.link);
  for (int l = 0; l < npulse::kLeds; ++l)
    npulse::tx_set_led(tx, (uint8_t)l, s.syms[l].data(), (uint8_t)s.syms[l].size());
  tx.min_period_us = s.min_period_us;
}

}  // namespace ref
