// Native driver for tests/firmware/test_check_native.py: reads lines "scheme n s_1 .. s_n" (symbol
// indices) and prints, per line, "k e_1 e_2 ..." : the firmware's check pulses and the edge times of
// one LED's R copies from LedEdgeGen (µs, local to the transmission).
#include <stdio.h>

#include "timeline.h"

int main() {
  int scheme = 0, n = 0;
  while (scanf("%d %d", &scheme, &n) == 2) {
    uint8_t syms[npulse::kMaxSymbols];
    for (int i = 0; i < n; ++i) {
      int v = 0;
      if (scanf("%d", &v) != 1) return 2;
      if (i < npulse::kMaxSymbols) syms[i] = (uint8_t)v;
    }
    npulse::LinkParams p = npulse::default_link_params();
    p.scheme = (uint8_t)scheme;
    npulse::LedEdgeGen g;
    g.begin(&p, syms, (uint8_t)n);
    printf("%u", (unsigned)npulse::check_pulses(syms, (uint8_t)n));
    while (!g.done()) {
      printf(" %lu", (unsigned long)g.next_time());
      g.advance();
    }
    printf("\n");
  }
  return 0;
}
