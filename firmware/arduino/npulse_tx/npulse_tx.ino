// npulse transmitter (Arduino Mega 2560). Thin shell: the logic is in src/ (plain C++, see
// firmware/README.md). LEDs on pins 22..25 (PORTA 0..3), driven by the Timer1 compare interrupt.
// UART0 (host link, USB, 115200) and UART1 (MAVLink from the flight controller, 57600) are driven by
// src/board.cpp itself (receive rings of 1024 and 512 bytes, issue 14), not by Serial/Serial1.
#include "src/board.h"

void setup() { npulse::board_setup(); }

void loop() {
  npulse::board_loop(millis());
#ifdef NPULSE_SLOW_LOOP_US
  delayMicroseconds(NPULSE_SLOW_LOOP_US);  // test builds only: a slow main loop (overrun test)
#endif
}
