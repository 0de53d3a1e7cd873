// npulse transmitter: AVR glue (Arduino Mega 2560), called by the sketch (npulse_tx.ino).
#pragma once
#include <stdint.h>

namespace npulse {
void board_setup();
void board_loop(uint32_t now_ms);  // now_ms: millis()
void board_host_byte(uint8_t b);     // a byte received on Serial (UART0, host link)
// The next host-link reply byte for Serial (-1: none). Call only while Serial has room
// (Serial.availableForWrite()), so that the main loop never waits for the UART.
int board_host_tx();
void board_mavlink_byte(uint8_t b);  // a byte received on Serial1 (UART1, MAVLink)
// Serial1's receive buffer was found full: bytes may have been dropped (counted, STATUS mav_overrun).
void board_mavlink_overrun();
}  // namespace npulse
