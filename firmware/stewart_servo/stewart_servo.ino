// Stewart servo board: six servos driven from the host over a safe binary protocol.
//
// The protocol, the clamping and the watchdog live in src/servo_core.* (portable C++ that the
// host builds and tests with g++, see ../README.md); this file wires them to the serial port
// and the servo outputs. Needs nothing but the Arduino AVR core (Wire comes with it).
// Choose the output with SERVO_BACKEND_PCA9685 below, then flash (README.md says how).

#include <Arduino.h>

#include "src/servo_core.h"

// ---- configuration ---------------------------------------------------------------------------
// 1: a PCA9685 16-channel PWM board over I2C (src/pca9685.h).
// 0: six pins of the Arduino itself, pulses from Timer1 (src/pulse_train.h).
#ifndef SERVO_BACKEND_PCA9685
#define SERVO_BACKEND_PCA9685 1
#endif
#define SERIAL_BAUD 115200
// PCA9685: the I2C address and its oscillator, which is 25 MHz on paper and 23-27 MHz on real
// boards. Calibrate it (README "Calibrating the PCA9685"), or pulses come out up to 10% off.
#ifndef PCA9685_ADDRESS
#define PCA9685_ADDRESS 0x40
#endif
#ifndef PCA9685_OSC_HZ
#define PCA9685_OSC_HZ 25000000UL
#endif
#define PCA9685_FIRST_CHANNEL 0  // servos 0..5 on channels FIRST..FIRST+5
#define SERVO_FREQ_HZ 50
static const uint8_t kServoPins[sp::kChannels] = {3, 5, 6, 9, 10, 11};

// ---- servo outputs ---------------------------------------------------------------------------
#if SERVO_BACKEND_PCA9685
#include "src/pca9685.h"

static pca9685::Chip chip(PCA9685_ADDRESS, PCA9685_OSC_HZ, SERVO_FREQ_HZ, PCA9685_FIRST_CHANNEL);
static uint32_t retry_ms;
const uint16_t kRetryMs = 500;  // how often a missing or stalled PCA9685 is set up again

static uint8_t outputs_begin() {
  pca9685::bus_begin();
  return chip.begin();  // every channel off: no pulses before the host says so
}

// Retry a faulty chip now and then; returns true when it has just been set up again.
static bool outputs_recover(uint32_t now) {
  if (!chip.faults() || (int32_t)(now - retry_ms) < 0) return false;
  retry_ms = now + kRetryMs;
  return chip.begin() == 0;
}

static uint8_t outputs_write(const uint16_t* pulse_us) {
  if (chip.faults()) return chip.faults();  // outputs_recover() brings it back first
  chip.write(pulse_us);
  if (chip.faults()) retry_ms = millis() + kRetryMs;
  return chip.faults();
}
#else
#include "src/pulse_train.h"

static uint8_t outputs_begin() { return 0; }  // nothing toggles: the servos stay limp
static bool outputs_recover(uint32_t) { return false; }

static uint8_t outputs_write(const uint16_t* pulse_us) {
  pulse_train::set(pulse_us);
  pulse_train::start(kServoPins);
  return 0;
}
#endif

// ---- the loop --------------------------------------------------------------------------------
static void serial_write(void*, const uint8_t* data, size_t len) { Serial.write(data, len); }

static sp::ServoCore core(serial_write, nullptr);
static uint16_t written[sp::kChannels];  // what the outputs have now (0: nothing yet)

void setup() {
  // Optiboot (the Uno's and the Nano's bootloader) has already cleared MCUSR and disabled the
  // hardware watchdog before jumping here; this sketch never enables it (README).
  Serial.begin(SERIAL_BAUD);
  core.set_faults(outputs_begin());
  core.tick(millis());
  core.announce();  // tells a host that is already waiting that we (re)started
}

void loop() {
  uint32_t now = millis();
  while (Serial.available() > 0) core.on_byte((uint8_t)Serial.read(), now);
  core.tick(now);
  if (outputs_recover(now)) {
    for (uint8_t i = 0; i < sp::kChannels; ++i) written[i] = 0;  // rewrite everything
    core.set_faults(0);
  }
  if (!core.driving()) return;  // no motion until the host said HELLO and sent pulses
  const uint16_t* out = core.outputs();
  bool changed = false;
  for (uint8_t i = 0; i < sp::kChannels; ++i) changed |= out[i] != written[i];
  if (!changed) return;
  core.set_faults(outputs_write(out));
  for (uint8_t i = 0; i < sp::kChannels; ++i) written[i] = out[i];
}
