# arduino-cli sketch project file (https://arduino.github.io/arduino-cli/latest/sketch-project-file/).
# Build and upload with the Arduino toolchain instead of `make firmware` / `make flash`:
#   arduino-cli compile --profile mega firmware/arduino/npulse_tx
#   arduino-cli upload  --profile mega -p /dev/ttyACM0 firmware/arduino/npulse_tx
# Board: Arduino Mega 2560 (ATmega2560, 16 MHz); Wire and EEPROM come with the platform, no other
# library is used. firmware/README.md has the wiring.
profiles:
  mega:
    notes: Arduino Mega 2560 (ATmega2560 at 16 MHz); the npulse LED transmitter
    fqbn: arduino:avr:mega:cpu=atmega2560
    platforms:
      - platform: arduino:avr (1.8.6)
default_profile: mega
default_fqbn: arduino:avr:mega:cpu=atmega2560
