// src/byte_ring.h: the UART receive rings (issue 14: nothing lost, the main loop's share bounded).
#include <vector>
#include "byte_ring.h"
#include "testing.h"

using namespace npulse;

TEST(byte_ring_full_drops_and_counts) {
  ByteRing<16> r;
  r.reset();
  for (int i = 0; i < 15; ++i) CHECK(r.push((uint8_t)i));
  CHECK_EQ(r.available(), 15);
  CHECK_EQ(r.max_fill(), 15);
  CHECK(!r.push(99));  // full: dropped, counted
  CHECK(!r.push(98));
  CHECK_EQ(r.dropped(), 2);
  r.note_lost();  // a hardware overrun counts the same way
  CHECK_EQ(r.dropped(), 3);
  for (int i = 0; i < 15; ++i) CHECK_EQ(r.pop(), i);  // what was kept, in order
  CHECK_EQ(r.available(), 0);
  CHECK_EQ(r.max_fill(), 15);  // the high-water mark stays
}

TEST(byte_ring_drain_is_bounded_and_keeps_the_rest) {
  ByteRing<64> r;
  r.reset();
  std::vector<uint8_t> got;
  uint8_t next = 0;
  // producer faster than one pass's share: the backlog waits in the ring, nothing is dropped
  for (int pass = 0; pass < 200; ++pass) {
    for (int k = 0; k < (pass < 20 ? 10 : 2); ++k) CHECK(r.push(next++));
    const uint16_t n = ring_drain(r, 8, [&](uint8_t b) { got.push_back(b); });
    CHECK(n <= 8);
  }
  while (r.available()) got.push_back(r.pop());
  CHECK_EQ(r.dropped(), 0);
  CHECK_EQ(got.size(), (size_t)560);
  for (size_t i = 0; i < got.size(); ++i) CHECK_EQ(got[i], (uint8_t)i);  // across many wraps
  CHECK_EQ(r.max_fill(), 48);  // 10 in, 8 out per pass for 20 passes: 2 x 19 + 10 before the last drain
}
