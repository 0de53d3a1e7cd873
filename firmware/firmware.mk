# npulse firmware (issue 3): included by the top-level Makefile (`-include firmware/firmware.mk`).
#   make firmware               ELF + HEX (build/firmware/npulse_tx.{elf,hex}) and avr-size report
#   make flash PORT=/dev/ttyACM0   upload with avrdude (wiring protocol, 115200, Arduino Mega 2560)
#   make firmware-test-native   pure C++ logic, g++ -fsanitize=address,undefined, prints N passed, N failed
#   make float5-cli             build/firmware-native/float5_cli: the firmware's float5 encoder as a filter
#   make firmware-mavlink-replay   build/firmware-native/mavlink_replay FILE: MAVLink bytes through the firmware parser
#   make firmware-hostlink-replay  build/firmware-native/hostlink_replay: host-link bytes (stdin) -> replies (stdout)
#   make simavr-harness         build/sim/npulse_harness (C, libsimavr)
#   make firmware-toolchain     apt-get the AVR toolchain when avr-gcc is missing (tools/install_avr_toolchain.sh)
#   make mavlink-headers        regenerate src/mavlink/ (pymavlink mavgen, trimmed common dialect)
# FW_DEFINES (e.g. -DNPULSE_DEFAULT_RECORDS=...) and FW_BUILD (output folder) may be overridden.

FW_SKETCH    := firmware/arduino/npulse_tx
FW_SRC_DIR   := $(FW_SKETCH)/src
FW_BUILD     ?= build/firmware
FW_NATIVE    := build/firmware-native
FW_SIM_BUILD := build/sim
ARDUINO_AVR  ?= /usr/share/arduino/hardware/arduino/avr
ARDUINO_CORE := $(ARDUINO_AVR)/cores/arduino
ARDUINO_VAR  := $(ARDUINO_AVR)/variants/mega
ARDUINO_WIRE := $(ARDUINO_AVR)/libraries/Wire/src
FW_MCU       := atmega2560
FW_F_CPU     := 16000000L
PORT         ?= /dev/ttyACM0
FW_BAUD      ?= 115200
AVR_CC       ?= avr-gcc
AVR_CXX      ?= avr-g++
AVR_AR       ?= avr-gcc-ar
AVR_OBJCOPY  ?= avr-objcopy
AVR_SIZE     ?= avr-size
AVRDUDE      ?= avrdude
FW_HOST_CXX  ?= g++
FW_HOST_CC   ?= cc
FW_DEFINES   ?=

# The generated codebook (lead's generator, `make generate`). Until it exists a stand-in under
# build/stand-in/generated/ may be used (never committed).
FW_GEN_REAL  := $(FW_SRC_DIR)/generated
FW_GEN_STAND := build/stand-in/generated
FW_GEN_DIR   := $(if $(wildcard $(FW_GEN_REAL)/npulse_codebook.h),$(FW_GEN_REAL),$(FW_GEN_STAND))
FW_GEN_CPP   := $(FW_GEN_DIR)/npulse_codebook.cpp

# sketch sources: src/*.cpp (not generated/), plus the generated table
FW_SRCS      := $(sort $(wildcard $(FW_SRC_DIR)/*.cpp))
FW_HDRS      := $(wildcard $(FW_SRC_DIR)/*.h) $(FW_GEN_DIR)/npulse_codebook.h \
                $(wildcard $(FW_SRC_DIR)/mavlink/*.h $(FW_SRC_DIR)/mavlink/*/*.h)

FW_COMMON    := -mmcu=$(FW_MCU) -DF_CPU=$(FW_F_CPU) -DARDUINO=10807 -DARDUINO_AVR_MEGA2560 \
                -DARDUINO_ARCH_AVR -I$(ARDUINO_CORE) -I$(ARDUINO_VAR) -I$(ARDUINO_WIRE) \
                -I$(ARDUINO_WIRE)/utility -ffunction-sections -fdata-sections
FW_CFLAGS    := -c -g -Os -w -std=gnu11 $(FW_COMMON)
FW_CXXFLAGS  := -c -g -Os -w -std=gnu++11 -fpermissive -fno-exceptions -fno-threadsafe-statics \
                -Wno-error=narrowing -DDECIMAL_DIG=__DECIMAL_DIG__ $(FW_COMMON)
FW_SFLAGS    := -c -g -x assembler-with-cpp $(FW_COMMON)
# our own code: warnings on
FW_APPFLAGS  := -c -g -Os -Wall -Wextra -std=gnu++11 -fno-exceptions -fno-threadsafe-statics \
                $(FW_COMMON) -I$(dir $(FW_GEN_DIR)) $(FW_DEFINES)

FW_CORE_C    := $(wildcard $(ARDUINO_CORE)/*.c)
FW_CORE_CPP  := $(wildcard $(ARDUINO_CORE)/*.cpp)
FW_CORE_S    := $(wildcard $(ARDUINO_CORE)/*.S)
FW_CORE_OBJS := $(patsubst $(ARDUINO_CORE)/%,$(FW_BUILD)/core/%.o,$(FW_CORE_C) $(FW_CORE_CPP) $(FW_CORE_S)) \
                $(FW_BUILD)/core/Wire.cpp.o $(FW_BUILD)/core/twi.c.o
FW_APP_OBJS  := $(patsubst $(FW_SRC_DIR)/%.cpp,$(FW_BUILD)/app/%.o,$(FW_SRCS)) \
                $(FW_BUILD)/app/generated_npulse_codebook.o $(FW_BUILD)/app/npulse_tx.ino.o
FW_ELF       := $(FW_BUILD)/npulse_tx.elf
FW_HEX       := $(FW_BUILD)/npulse_tx.hex

.PHONY: firmware flash firmware-size firmware-test-native simavr-harness firmware-toolchain firmware-clean \
        mavlink-headers float5-cli firmware-mavlink-replay firmware-hostlink-replay

firmware: $(FW_HEX) firmware-size

firmware-toolchain:
	@command -v $(AVR_CC) >/dev/null 2>&1 && pkg-config --exists simavr || bash tools/install_avr_toolchain.sh

$(FW_BUILD)/core/%.c.o: $(ARDUINO_CORE)/%.c
	@mkdir -p $(@D)
	$(AVR_CC) $(FW_CFLAGS) $< -o $@
$(FW_BUILD)/core/%.cpp.o: $(ARDUINO_CORE)/%.cpp
	@mkdir -p $(@D)
	$(AVR_CXX) $(FW_CXXFLAGS) $< -o $@
$(FW_BUILD)/core/%.S.o: $(ARDUINO_CORE)/%.S
	@mkdir -p $(@D)
	$(AVR_CC) $(FW_SFLAGS) $< -o $@
$(FW_BUILD)/core/Wire.cpp.o: $(ARDUINO_WIRE)/Wire.cpp
	@mkdir -p $(@D)
	$(AVR_CXX) $(FW_CXXFLAGS) $< -o $@
$(FW_BUILD)/core/twi.c.o: $(ARDUINO_WIRE)/utility/twi.c
	@mkdir -p $(@D)
	$(AVR_CC) $(FW_CFLAGS) $< -o $@
$(FW_BUILD)/core.a: $(FW_CORE_OBJS)
	rm -f $@
	$(AVR_AR) rcs $@ $^

$(FW_BUILD)/app/%.o: $(FW_SRC_DIR)/%.cpp $(FW_HDRS) $(MAKEFILE_LIST)
	@mkdir -p $(@D)
	$(AVR_CXX) $(FW_APPFLAGS) $< -o $@
$(FW_BUILD)/app/generated_npulse_codebook.o: $(FW_GEN_CPP) $(FW_HDRS)
	@mkdir -p $(@D)
	$(AVR_CXX) $(FW_APPFLAGS) $< -o $@
# the .ino as the Arduino IDE sees it: Arduino.h first
$(FW_BUILD)/app/npulse_tx.ino.cpp: $(FW_SKETCH)/npulse_tx.ino
	@mkdir -p $(@D)
	{ echo '#include <Arduino.h>'; echo '#line 1 "$(abspath $<)"'; cat $<; } > $@
$(FW_BUILD)/app/npulse_tx.ino.o: $(FW_BUILD)/app/npulse_tx.ino.cpp $(FW_HDRS)
	$(AVR_CXX) $(FW_APPFLAGS) -I$(FW_SKETCH) $< -o $@

$(FW_ELF): $(FW_APP_OBJS) $(FW_BUILD)/core.a
	$(AVR_CC) -w -Os -g -Wl,--gc-sections -mmcu=$(FW_MCU) -o $@ $(FW_APP_OBJS) $(FW_BUILD)/core.a -lm
$(FW_HEX): $(FW_ELF)
	$(AVR_OBJCOPY) -O ihex -R .eeprom $< $@

firmware-size: $(FW_ELF)
	@$(AVR_SIZE) -C --mcu=$(FW_MCU) $< | grep -E 'Program|Data'

flash: $(FW_HEX)
	$(AVRDUDE) -p $(FW_MCU) -c wiring -P $(PORT) -b $(FW_BAUD) -D -U flash:w:$<:i

# ---- native unit tests of the pure C++ logic ----
FW_NATIVE_TESTS := $(sort $(wildcard tests/firmware/native/*.cpp))
FW_NATIVE_FLAGS := -std=c++11 -O1 -g -Wall -Wextra -fsanitize=address,undefined -fno-sanitize-recover=all \
                   -fno-omit-frame-pointer -I$(FW_SRC_DIR) -I$(dir $(FW_GEN_DIR)) -Itests/firmware/native

FW_SAN_FLAGS := -O1 -g -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer

# the ICM-20948 register model (C) is shared with the simavr harness
$(FW_NATIVE)/icm20948_model.o: firmware/sim/icm20948_model.c firmware/sim/icm20948_model.h
	@mkdir -p $(@D)
	$(FW_HOST_CC) -std=gnu11 -Wall -Wextra $(FW_SAN_FLAGS) -c $< -o $@

$(FW_NATIVE)/run_tests: $(FW_NATIVE_TESTS) $(wildcard tests/firmware/native/*.h) $(FW_SRCS) $(FW_GEN_CPP) $(FW_HDRS) \
                        $(FW_NATIVE)/icm20948_model.o
	@mkdir -p $(@D)
	$(FW_HOST_CXX) $(FW_NATIVE_FLAGS) -Ifirmware/sim -o $@ $(FW_NATIVE_TESTS) $(FW_SRCS) $(FW_GEN_CPP) \
	  $(FW_NATIVE)/icm20948_model.o

firmware-test-native: $(FW_NATIVE)/run_tests
	$(FW_NATIVE)/run_tests

# the firmware's float5 encoder as a filter (stdin float32 bits -> digits), compared with Python's
FW_FLOAT5_CLI := $(FW_NATIVE)/float5_cli
$(FW_FLOAT5_CLI): tests/firmware/tools/float5_cli.cpp $(FW_SRC_DIR)/float5.cpp $(FW_SRC_DIR)/float5.h
	@mkdir -p $(@D)
	$(FW_HOST_CXX) $(FW_NATIVE_FLAGS) -o $@ tests/firmware/tools/float5_cli.cpp $(FW_SRC_DIR)/float5.cpp

float5-cli: $(FW_FLOAT5_CLI)

# MAVLink replay: a raw byte stream through the firmware's MAVLink input, counts as JSON
# (tests/firmware/test_mavlink_replay.py compares them with pymavlink)
FW_REPLAY := $(FW_NATIVE)/mavlink_replay
$(FW_REPLAY): tests/firmware/replay/mavlink_replay.cpp $(FW_SRCS) $(FW_GEN_CPP) $(FW_HDRS)
	@mkdir -p $(@D)
	$(FW_HOST_CXX) $(FW_NATIVE_FLAGS) -o $@ $< $(FW_SRCS) $(FW_GEN_CPP)

firmware-mavlink-replay: $(FW_REPLAY)

# host-link replay: raw host bytes (stdin) through the firmware's host-link input, its replies to
# stdout (tests/firmware/test_hostlink_fuzz_native.py: hypothesis against npulse.protocol.hostlink)
FW_HL_REPLAY := $(FW_NATIVE)/hostlink_replay
$(FW_HL_REPLAY): tests/firmware/tools/hostlink_replay.cpp $(FW_SRCS) $(FW_GEN_CPP) $(FW_HDRS)
	@mkdir -p $(@D)
	$(FW_HOST_CXX) $(FW_NATIVE_FLAGS) -o $@ $< $(FW_SRCS) $(FW_GEN_CPP)

firmware-hostlink-replay: $(FW_HL_REPLAY)

# ---- simavr harness ----
FW_HARNESS := $(FW_SIM_BUILD)/npulse_harness
$(FW_HARNESS): firmware/sim/harness.c firmware/sim/icm20948_model.c firmware/sim/icm20948_model.h
	@mkdir -p $(@D)
	$(FW_HOST_CC) -O2 -g -Wall -Wextra -std=gnu11 $$(pkg-config --cflags simavr) -Ifirmware/sim -o $@ \
	  firmware/sim/harness.c firmware/sim/icm20948_model.c $$(pkg-config --libs simavr) -lelf -lm

simavr-harness: $(FW_HARNESS)

mavlink-headers: $(STAMP)
	$(PY) firmware/tools/gen_mavlink.py

firmware-clean:
	rm -rf $(FW_BUILD) $(FW_NATIVE) $(FW_SIM_BUILD)
