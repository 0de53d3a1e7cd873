// Native driver for tests/firmware/test_auth_native.py (the firmware's SHA-256, HMAC and src/auth.cpp
// against Python's hashlib/hmac and protocol/auth.py). One command per line on stdin, one answer line:
//   H <key hex> <msg hex>   -> HMAC-SHA-256 hex ("-" is an empty string)
//   D <msg hex>             -> SHA-256 hex
//   S <key hex> <counter0> <scheme> then per LED: <n> <sym indices...>
//        -> per LED "n s_1 .. s_n" of the signed transmission, ';'-separated, then '|' and per LED
//           the LedEdgeGen edge times (µs), ';'-separated; the counter starts at counter0 (EEPROM slot)
//   P <messages> <reboots>  -> a fresh EEPROM, that many single-LED messages signed between reboots:
//        per boot "first_counter last_counter writes reserved", ';'-separated
//   K                       -> counters of 5 messages after each of SET_AUTH_KEY A, A, B; "| keyed counter" after a reboot
#include <stdio.h>
#include <string.h>

#include "auth.h"

using namespace npulse;

static uint8_t g_eeprom[4096];
static uint32_t g_writes;
static uint8_t rd(uint16_t a, void*) { return g_eeprom[a]; }
static void wr(uint16_t a, uint8_t v, void*) {
  if (g_eeprom[a] != v) ++g_writes;
  g_eeprom[a] = v;
}
static const AuthStore kStore = {rd, wr, nullptr};
static const uint16_t kBase = 4096 - kAuthEepromBytes;

static int hexval(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}
static uint16_t unhex(const char* s, uint8_t* out, uint16_t cap) {
  if (!strcmp(s, "-")) return 0;
  uint16_t n = 0;
  while (s[0] && s[1] && n < cap) {
    out[n++] = (uint8_t)(hexval(s[0]) * 16 + hexval(s[1]));
    s += 2;
  }
  return n;
}
static void phex(const uint8_t* p, uint16_t n) {
  for (uint16_t i = 0; i < n; ++i) printf("%02x", p[i]);
}

static char g_a[20000], g_b[20000];
static uint8_t g_key[256], g_msg[10000];

int main() {
  char cmd[4];
  while (scanf("%3s", cmd) == 1) {
    if (cmd[0] == 'H' || cmd[0] == 'D') {
      uint8_t out[kSha256Bytes];
      if (cmd[0] == 'H') {
        if (scanf("%19999s %19999s", g_a, g_b) != 2) return 2;
        const uint16_t kn = unhex(g_a, g_key, sizeof g_key), mn = unhex(g_b, g_msg, sizeof g_msg);
        HmacSha256Key k;
        hmac_sha256_prepare(k, g_key, kn);
        hmac_sha256(k, g_msg, mn, out);
      } else {
        if (scanf("%19999s", g_b) != 1) return 2;
        const uint16_t mn = unhex(g_b, g_msg, sizeof g_msg);
        Sha256 s;
        s.init();
        s.update(g_msg, mn);
        s.finish(out);
      }
      phex(out, kSha256Bytes);
      printf("\n");
    } else if (cmd[0] == 'S') {
      unsigned long c0 = 0;
      int scheme = 0;
      if (scanf("%19999s %lu %d", g_a, &c0, &scheme) != 3) return 2;
      memset(g_eeprom, 0xFF, sizeof g_eeprom);
      uint8_t key[kAuthKeyBytes];
      unhex(g_a, key, sizeof key);
      Auth k;  // the key set over the host link, then a reboot with the counter reservation at c0
      k.init(&kStore, kBase);
      k.set_key(key);
      const uint32_t r = (uint32_t)c0;
      for (uint8_t i = 0; i < 4; ++i) {
        g_eeprom[kBase + 36 + i] = (uint8_t)(r >> (8 * i));
        g_eeprom[kBase + 40 + i] = (uint8_t)(~r >> (8 * i));
      }
      Auth a;
      a.init(&kStore, kBase);
      if (!a.keyed() || a.counter() != r) return 4;
      LinkParams p = default_link_params();
      p.scheme = (uint8_t)scheme;
      Transmission tx;
      tx_clear(tx, p);
      for (uint8_t l = 0; l < kLeds; ++l) {
        int n = 0;
        if (scanf("%d", &n) != 1) return 2;
        uint8_t syms[kMaxSymbols];
        for (int i = 0; i < n; ++i) {
          int v = 0;
          if (scanf("%d", &v) != 1) return 2;
          if (i < kMaxSymbols) syms[i] = (uint8_t)v;
        }
        if (n) tx_set_led(tx, l, syms, (uint8_t)(n > kMaxSymbols ? kMaxSymbols : n));
      }
      a.sign(tx);
      for (uint8_t l = 0; l < kLeds; ++l) {
        printf("%s%u", l ? ";" : "", (unsigned)tx.n[l]);
        for (uint8_t i = 0; i < tx.n[l]; ++i) printf(" %u", (unsigned)tx.sym[l][i]);
      }
      printf("|");
      for (uint8_t l = 0; l < kLeds; ++l) {
        LedEdgeGen g;
        g.begin(&p, tx.sym[l], tx.n[l]);
        printf("%s", l ? ";" : "");
        bool first = true;
        while (!g.done()) {
          printf(first ? "%lu" : " %lu", (unsigned long)g.next_time());
          first = false;
          g.advance();
        }
      }
      printf("\n");
    } else if (cmd[0] == 'P') {
      int msgs = 0, boots = 0;
      if (scanf("%d %d", &msgs, &boots) != 2) return 2;
      memset(g_eeprom, 0xFF, sizeof g_eeprom);
      g_writes = 0;
      for (int b = 0; b < boots; ++b) {
        Auth a;
        a.init(&kStore, kBase);
        const uint32_t first = a.counter();
        uint32_t last = first;
        LinkParams p = default_link_params();
        for (int i = 0; i < msgs; ++i) {
          Transmission tx;
          tx_clear(tx, p);
          uint8_t s = (uint8_t)(i % cb::kSymbolCount);
          tx_set_led(tx, 0, &s, 1);
          last = a.counter();
          a.sign(tx);
        }
        printf("%s%lu %lu %u %lu", b ? ";" : "", (unsigned long)first, (unsigned long)last, (unsigned)a.eeprom_writes(),
               (unsigned long)a.reserved());
      }
      printf("\n");
    } else if (cmd[0] == 'K') {  // K: keys A, A, B set in turn, 5 messages after each: the counters
      memset(g_eeprom, 0xFF, sizeof g_eeprom);
      Auth a;
      a.init(&kStore, kBase);
      uint8_t ka[kAuthKeyBytes], kb[kAuthKeyBytes];
      memset(ka, 0x11, sizeof ka);
      memset(kb, 0x22, sizeof kb);
      const uint8_t* order[3] = {ka, ka, kb};
      LinkParams p = default_link_params();
      for (int k = 0; k < 3; ++k) {
        a.set_key(order[k]);
        for (int i = 0; i < 5; ++i) {
          Transmission tx;
          tx_clear(tx, p);
          uint8_t s = (uint8_t)i;
          tx_set_led(tx, 0, &s, 1);
          printf("%s%lu", k || i ? " " : "", (unsigned long)a.counter());
          a.sign(tx);
        }
      }
      Auth b;  // reboot: key B and its counter come back from EEPROM
      b.init(&kStore, kBase);
      printf(" | %d %lu\n", b.keyed() ? 1 : 0, (unsigned long)b.counter());
    } else {
      return 3;
    }
    fflush(stdout);
  }
  return 0;
}
