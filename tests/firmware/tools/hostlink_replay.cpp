// Replays raw host-link bytes (stdin) through the firmware's host-link input (src/app.h, src/hostlink.h)
// and writes the firmware's replies (ACK / STATUS frames, raw bytes) to stdout. The app runs an empty
// script, and the scheduler takes each transmission at once, so the queue never fills. Built by
// `make firmware-hostlink-replay`; used by tests/firmware/test_hostlink_fuzz_native.py (hypothesis).
#include <cstdio>
#include <vector>
#include "app.h"
#include "hostlink.h"
#include "scheduler.h"

using namespace npulse;

static uint8_t g_script[7];
static uint8_t rd_script(uint16_t addr, const void*) { return addr < 7 ? g_script[addr] : 0xFF; }

int main() {
  const uint8_t head[5] = {'N', 'P', 1, 0, 0};  // an empty script (src/script.h)
  uint16_t crc = 0xFFFF;
  for (int i = 0; i < 5; ++i) {
    g_script[i] = head[i];
    crc = crc16_ccitt(crc, head[i]);
  }
  g_script[5] = (uint8_t)crc;
  g_script[6] = (uint8_t)(crc >> 8);
  static Scheduler sched;
  static App app;
  sched.init();
  sched.start(0);
  app.init(&sched, rd_script, nullptr, 7);
  std::vector<uint8_t> out;
  for (int c; (c = std::fgetc(stdin)) != EOF;) {
    app.on_host_byte((uint8_t)c);
    app.poll(0);
    while (app.host().tx_available()) out.push_back(app.host().tx_pop());
    // the scheduler takes a pending transmission right away (no timing here)
    if (sched.pending()) {
      for (int i = 0; i < 4 && sched.pending(); ++i) {
        uint32_t now;
        sched.on_compare(&now);
        sched.refill(now);
      }
    }
  }
  if (!out.empty()) std::fwrite(out.data(), 1, out.size(), stdout);
  return 0;
}
