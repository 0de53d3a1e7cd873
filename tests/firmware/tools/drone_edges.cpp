// Native driver for tests/firmware/test_drone_native.py: reads lines "scheme drone n s_1 .. s_n" (symbol
// indices) and prints, per line, "ok k e_1 e_2 ...": whether set_drone_id accepted the ID, the check
// pulses over header + message, and the edge times of one LED's R copies from LedEdgeGen (µs, local).
#include <stdio.h>

#include "timeline.h"

int main() {
  int scheme = 0, drone = 0, n = 0;
  while (scanf("%d %d %d", &scheme, &drone, &n) == 3) {
    uint8_t syms[npulse::kMaxSymbols];
    for (int i = 0; i < n; ++i) {
      int v = 0;
      if (scanf("%d", &v) != 1) return 2;
      if (i < npulse::kMaxSymbols) syms[i] = (uint8_t)v;
    }
    const bool ok = npulse::set_drone_id((uint8_t)drone);
    npulse::LinkParams p = npulse::default_link_params();
    p.scheme = (uint8_t)scheme;
    npulse::LedEdgeGen g;
    g.begin(&p, syms, (uint8_t)n);
    printf("%d %u", ok ? 1 : 0, (unsigned)npulse::check_pulses(syms, (uint8_t)n, npulse::drone_id()));
    while (!g.done()) {
      printf(" %lu", (unsigned long)g.next_time());
      g.advance();
    }
    printf("\n");
  }
  return 0;
}
