// npulse transmitter: AVR glue (Arduino Mega 2560), called by the sketch (npulse_tx.ino).
#pragma once
#include <stdint.h>

namespace npulse {
// UART0 (host link, 115200 8N1) and UART1 (MAVLink, 57600 8N1) are the board's own (issue 14, not
// the Arduino core's Serial/Serial1): lean receive interrupts into rings of src/byte_ring.h
// (kHostRxRing, kMavRxRing bytes), UART0 replies from a transmit ring by the UDRE interrupt.
void board_setup();
// One main-loop pass: at most kRxBytesPerPass bytes from each receive ring (the rest waits there),
// bytes lost to a full ring counted (STATUS mav_overrun on UART1, frames_rejected on UART0), the app's
// poll, then host-link replies into the transmit ring as room allows (never waiting).
void board_loop(uint32_t now_ms);  // now_ms: millis()
// High-water marks of the receive rings (bytes; debug and tests)
uint16_t board_host_rx_max_fill();
uint16_t board_mav_rx_max_fill();
uint16_t board_host_rx_lost();  // UART0 bytes lost to a full ring (also in frames_rejected)
}  // namespace npulse
