// npulse transmitter: a UART receive ring (issue 14: nothing lost with both UARTs at line rate).
// One producer (the USART receive interrupt, src/board.cpp: push) and one consumer (the main loop:
// pop). Capacity N - 1 bytes (N a power of two, <= 32768). A byte that finds the ring full is
// dropped and counted (dropped(): STATUS mav_overrun on UART1, frames_rejected on UART0); max_fill()
// is the high-water mark (the worst fill seen by push). Plain C++: on the AVR the consumer's 16-bit
// index accesses are made atomic (the interrupt cannot see half a write); natively they are plain.
#pragma once
#include <stdint.h>
#if defined(__AVR__)
#include <util/atomic.h>
#define NPULSE_RING_ATOMIC ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
#else
#define NPULSE_RING_ATOMIC
#endif

namespace npulse {

template <uint16_t N>
class ByteRing {
  static_assert(N >= 2 && N <= 32768 && (N & (N - 1)) == 0, "ByteRing: N a power of two");

 public:
  void reset() {
    NPULSE_RING_ATOMIC {
      head_ = tail_ = 0;
      dropped_ = 0;
      max_fill_ = 0;
    }
  }
  // producer (interrupt context, or natively the test): false when full (the byte is dropped, counted)
  bool push(uint8_t b) {
    const uint16_t fill = (uint16_t)(head_ - tail_) & (N - 1);
    if (fill == N - 1) {
      ++dropped_;
      return false;
    }
    buf_[head_] = b;
    head_ = (uint16_t)((head_ + 1) & (N - 1));
    if (fill + 1 > max_fill_) max_fill_ = (uint16_t)(fill + 1);
    return true;
  }
  void note_lost() { ++dropped_; }  // producer: a byte the hardware lost (DORn), counted the same way
  // consumer (main loop)
  uint16_t available() const {
    uint16_t h;
    NPULSE_RING_ATOMIC { h = head_; }
    return (uint16_t)(h - tail_) & (N - 1);
  }
  uint8_t pop() {  // only when available() > 0
    const uint16_t t = tail_;
    const uint8_t b = buf_[t];
    NPULSE_RING_ATOMIC { tail_ = (uint16_t)((t + 1) & (N - 1)); }
    return b;
  }
  uint16_t dropped() const {
    uint16_t d;
    NPULSE_RING_ATOMIC { d = dropped_; }
    return d;
  }
  uint16_t max_fill() const {
    uint16_t m;
    NPULSE_RING_ATOMIC { m = max_fill_; }
    return m;
  }
  static constexpr uint16_t capacity() { return N - 1; }

 private:
  volatile uint16_t head_ = 0, tail_ = 0;
  volatile uint16_t dropped_ = 0, max_fill_ = 0;  // wrapping counter; high-water mark
  uint8_t buf_[N];
};

// The main loop's bounded share of a ring (issue 14): at most `max` bytes per pass go to f(b); the
// rest waits in the ring for the next pass (never dropped), so one busy port cannot hold the loop
// while the other's ring fills. Returns the number of bytes taken.
template <class Ring, class F>
uint16_t ring_drain(Ring& r, uint16_t max, F f) {
  uint16_t n = r.available();
  if (n > max) n = max;
  for (uint16_t i = 0; i < n; ++i) f(r.pop());
  return n;
}

// Receive rings and per-pass shares (src/board.cpp), sized by the worst fill measured during t_p =
// 100 µs transmissions with both UARTs at line rate (firmware/README.md; the NPULSE_RING_REPORT
// build, seeds 1410, 1411): the main loop gets so little CPU then that host bytes pile up for the
// whole ~200 ms of back-to-back transmissions (UART0: up to 863 of 1023 bytes, the ring is 89 ms at
// 115200 baud; UART1: up to 142 of 511, 89 ms at 57600 baud). Static RAM stays within the 4 KB of
// tests/firmware/test_firmware_sim.py (a 2048-byte UART0 ring would not).
#ifndef NPULSE_HOST_RX_RING
#define NPULSE_HOST_RX_RING 1024
#endif
constexpr uint16_t kHostRxRing = NPULSE_HOST_RX_RING;
constexpr uint16_t kMavRxRing = 512;
constexpr uint16_t kHostTxRingUart = 64;   // UART0 transmit ring (replies move in as room allows)
#ifndef NPULSE_RX_BYTES_PER_PASS  // test builds may override it
#define NPULSE_RX_BYTES_PER_PASS 32
#endif
constexpr uint16_t kRxBytesPerPass = NPULSE_RX_BYTES_PER_PASS;  // per port and main-loop pass

}  // namespace npulse
