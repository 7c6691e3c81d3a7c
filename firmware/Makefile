# Host build of the firmware's portable core (no Arduino needed):
#   make                      -> build/core_test, build/harness, build/fuzz, build/virtual_board
#   make BUILD_DIR=/tmp/x     -> somewhere else (the tests build into pytest's tmp dir)
#   make test                 -> run core_test and 100,000 fuzz rounds
#   make SANITIZE=            -> without the sanitizers (for the throughput bench)
#   make avr BOARD=uno BACKEND=pins  -> the real firmware (avr-gcc + Arduino AVR core), below
#   make avr-all              -> all four: uno/mega x pins/pca9685
#   make sim                  -> build/stewart_sim, the emulated Uno (simavr), below
CXX ?= g++
BUILD_DIR ?= build
SANITIZE ?= -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
CXXFLAGS ?= -std=c++11 -O1 -g -Wall -Wextra -Werror
CORE_DIR := stewart_servo/src
CORE := $(CORE_DIR)/servo_protocol.cpp $(CORE_DIR)/servo_core.cpp
HEADERS := $(CORE_DIR)/servo_protocol.h $(CORE_DIR)/servo_core.h
PROGRAMS := core_test harness fuzz virtual_board

all: $(addprefix $(BUILD_DIR)/,$(PROGRAMS))

$(BUILD_DIR)/%: host/%.cpp $(CORE) $(HEADERS)
	@mkdir -p $(BUILD_DIR)
	$(CXX) $(CXXFLAGS) $(SANITIZE) -I$(CORE_DIR) -o $@ $< $(CORE)

test: all
	$(BUILD_DIR)/core_test
	$(BUILD_DIR)/fuzz 100000 1

clean:
	rm -rf $(BUILD_DIR)

.PHONY: all test clean

# Real AVR builds with the Arduino AVR core (Debian: apt-get install gcc-avr avr-libc
# binutils-avr arduino-core-avr), the way the Arduino IDE builds (platform.txt's flags:
# -Os -flto -ffunction-sections -fdata-sections, linked with --gc-sections):
#   make avr BOARD=uno BACKEND=pins     -> build/avr/uno-pins/stewart_servo.{elf,hex}
#   make avr-all                        -> uno and mega, pins and pca9685
# BOARD: uno (ATmega328P) or mega (ATmega2560). BACKEND: pins or pca9685.
# Debian's gcc-avr 5.4 lacks DECIMAL_DIG in <float.h>, which the core's WString.cpp needs.
ARDUINO_AVR ?= /usr/share/arduino/hardware/arduino/avr
AVR_BUILD ?= $(BUILD_DIR)/avr
BOARD ?= uno
BACKEND ?= pca9685
MCU_uno := atmega328p
MCU_mega := atmega2560
VARIANT_uno := standard
VARIANT_mega := mega
DEFINE_uno := -DARDUINO_AVR_UNO
DEFINE_mega := -DARDUINO_AVR_MEGA2560
PCA_pins := 0
PCA_pca9685 := 1
ifeq ($(MCU_$(BOARD)),)
$(error BOARD must be uno or mega, not $(BOARD))
endif
ifeq ($(PCA_$(BACKEND)),)
$(error BACKEND must be pins or pca9685, not $(BACKEND))
endif
AVR_CC := avr-gcc
AVR_CXX := avr-g++
AVR_COMMON := -c -g -Os -ffunction-sections -fdata-sections -MMD -flto -mmcu=$(MCU_$(BOARD)) \
  -DF_CPU=16000000L -DARDUINO=10807 $(DEFINE_$(BOARD)) -DARDUINO_ARCH_AVR \
  -DDECIMAL_DIG=__DECIMAL_DIG__ -I$(ARDUINO_AVR)/cores/arduino \
  -I$(ARDUINO_AVR)/variants/$(VARIANT_$(BOARD)) -I$(ARDUINO_AVR)/libraries/Wire/src
AVR_CFLAGS := $(AVR_COMMON) -std=gnu11 -fno-fat-lto-objects
AVR_CXXFLAGS := $(AVR_COMMON) -std=gnu++11 -fpermissive -fno-exceptions -fno-threadsafe-statics \
  -Wno-error=narrowing
AVR_LDFLAGS := -Os -g -flto -fuse-linker-plugin -Wl,--gc-sections -mmcu=$(MCU_$(BOARD))
# Our own code is held to more than the IDE's defaults.
SKETCH_WARN := -Wall -Wextra -Werror

CORE_SRC_DIR := $(ARDUINO_AVR)/cores/arduino
CORE_OBJ_DIR := $(AVR_BUILD)/core-$(BOARD)
CORE_C := $(wildcard $(CORE_SRC_DIR)/*.c)
CORE_CPP := $(wildcard $(CORE_SRC_DIR)/*.cpp)
CORE_S := $(wildcard $(CORE_SRC_DIR)/*.S)
CORE_OBJS := $(patsubst $(CORE_SRC_DIR)/%,$(CORE_OBJ_DIR)/%.o,$(CORE_C) $(CORE_CPP) $(CORE_S))
WIRE_DIR := $(ARDUINO_AVR)/libraries/Wire/src
WIRE_OBJS := $(CORE_OBJ_DIR)/Wire.cpp.o $(CORE_OBJ_DIR)/twi.c.o
OUT := $(AVR_BUILD)/$(BOARD)-$(BACKEND)
SKETCH_OBJS := $(OUT)/stewart_servo.ino.o $(OUT)/servo_protocol.cpp.o $(OUT)/servo_core.cpp.o
LIB_OBJS := $(if $(filter pca9685,$(BACKEND)),$(WIRE_OBJS))

avr: $(OUT)/stewart_servo.hex
	@avr-size -A $(OUT)/stewart_servo.elf > $(OUT)/size.txt
	@echo "built $(OUT)/stewart_servo.hex"

avr-all:
	$(MAKE) avr BOARD=uno BACKEND=pins
	$(MAKE) avr BOARD=uno BACKEND=pca9685
	$(MAKE) avr BOARD=mega BACKEND=pins
	$(MAKE) avr BOARD=mega BACKEND=pca9685

$(CORE_OBJ_DIR)/%.c.o: $(CORE_SRC_DIR)/%.c
	@mkdir -p $(@D)
	$(AVR_CC) $(AVR_CFLAGS) -w $< -o $@
$(CORE_OBJ_DIR)/%.cpp.o: $(CORE_SRC_DIR)/%.cpp
	@mkdir -p $(@D)
	$(AVR_CXX) $(AVR_CXXFLAGS) -w $< -o $@
$(CORE_OBJ_DIR)/%.S.o: $(CORE_SRC_DIR)/%.S
	@mkdir -p $(@D)
	$(AVR_CC) -c -g -x assembler-with-cpp -flto -MMD -mmcu=$(MCU_$(BOARD)) -DF_CPU=16000000L \
	  -DARDUINO=10807 $(DEFINE_$(BOARD)) -DARDUINO_ARCH_AVR -I$(CORE_SRC_DIR) \
	  -I$(ARDUINO_AVR)/variants/$(VARIANT_$(BOARD)) $< -o $@
$(CORE_OBJ_DIR)/Wire.cpp.o: $(WIRE_DIR)/Wire.cpp
	@mkdir -p $(@D)
	$(AVR_CXX) $(AVR_CXXFLAGS) -w $< -o $@
$(CORE_OBJ_DIR)/twi.c.o: $(WIRE_DIR)/utility/twi.c
	@mkdir -p $(@D)
	$(AVR_CC) $(AVR_CFLAGS) -w $< -o $@
$(CORE_OBJ_DIR)/core.a: $(CORE_OBJS)
	rm -f $@
	avr-gcc-ar rcs $@ $^

SKETCH_DEFS := -DSERVO_BACKEND_PCA9685=$(PCA_$(BACKEND))
$(OUT)/stewart_servo.ino.o: stewart_servo/stewart_servo.ino $(wildcard stewart_servo/src/*.h)
	@mkdir -p $(@D)
	$(AVR_CXX) $(AVR_CXXFLAGS) $(SKETCH_WARN) $(SKETCH_DEFS) -x c++ $< -o $@
$(OUT)/%.cpp.o: $(CORE_DIR)/%.cpp $(HEADERS)
	@mkdir -p $(@D)
	$(AVR_CXX) $(AVR_CXXFLAGS) $(SKETCH_WARN) $(SKETCH_DEFS) $< -o $@
$(OUT)/stewart_servo.elf: $(SKETCH_OBJS) $(LIB_OBJS) $(CORE_OBJ_DIR)/core.a
	$(AVR_CC) -w $(AVR_LDFLAGS) -o $@ $(SKETCH_OBJS) $(LIB_OBJS) $(CORE_OBJ_DIR)/core.a -L$(OUT) -lm
$(OUT)/stewart_servo.hex: $(OUT)/stewart_servo.elf
	avr-objcopy -O ihex -R .eeprom $< $@

.PHONY: avr avr-all

# The emulated Uno (simavr; Debian: apt-get install simavr libsimavr-dev libsimavrparts1):
#   make sim   -> build/stewart_sim, runs build/avr/uno-*/stewart_servo.elf (sim/stewart_sim.c)
SIMAVR_INC ?= /usr/include/simavr
sim: $(BUILD_DIR)/stewart_sim
$(BUILD_DIR)/stewart_sim: sim/stewart_sim.c
	@mkdir -p $(@D)
	$(CC) -O2 -std=gnu99 -Wall -Wextra -Werror -I$(SIMAVR_INC) -o $@ $< \
	  -lsimavrparts -lsimavr -lpthread -lutil

.PHONY: sim
