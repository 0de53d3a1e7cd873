// npulse transmitter (Arduino Mega 2560). Thin shell: the logic is in src/ (plain C++, see
// firmware/README.md). LEDs on pins 22..25 (PORTA 0..3), driven by the Timer1 compare interrupt.
#include "src/board.h"

void setup() {
  Serial.begin(115200);  // host link (USB)
  Serial1.begin(57600);  // MAVLink 2 from the flight controller
  npulse::board_setup();
}

void loop() {
  while (Serial.available() > 0) npulse::board_host_byte((uint8_t)Serial.read());
  // a full receive ring (SERIAL_RX_BUFFER_SIZE - 1 bytes) drops what comes next: count it
  if (Serial1.available() >= SERIAL_RX_BUFFER_SIZE - 1) npulse::board_mavlink_overrun();
  while (Serial1.available() > 0) npulse::board_mavlink_byte((uint8_t)Serial1.read());
  npulse::board_loop(millis());
#ifdef NPULSE_SLOW_LOOP_US
  delayMicroseconds(NPULSE_SLOW_LOOP_US);  // test builds only: a slow main loop (overrun test)
#endif
  // host-link replies (ACK, STATUS): only what fits in Serial's TX buffer, never waiting
  for (int room = Serial.availableForWrite(); room > 0; --room) {
    int c = npulse::board_host_tx();
    if (c < 0) break;
    Serial.write((uint8_t)c);
  }
}
