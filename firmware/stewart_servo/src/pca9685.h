// A PCA9685 16-channel PWM chip over Wire (the Arduino core's own I2C library), register by
// register as its datasheet (NXP PCA9685 rev. 4) says; no other library.
//
// Every transfer is bounded by Wire.setWireTimeout: a stuck bus (SDA or SCL held low, a chip
// half powered) is abandoned after kTimeoutUs and reported (FLAG_BUS_TIMEOUT) instead of hanging
// loop() forever. A chip that does not acknowledge its address is reported as missing
// (FLAG_DRIVER_MISSING). Either way the sketch retries the whole set-up now and then.
#ifndef STEWART_PCA9685_H
#define STEWART_PCA9685_H

#include <Arduino.h>
#include <Wire.h>

namespace pca9685 {

// Registers (datasheet 7.3).
const uint8_t MODE1 = 0x00;
const uint8_t MODE2 = 0x01;
const uint8_t LED0_ON_L = 0x06;  // then LED0_ON_H, LED0_OFF_L, LED0_OFF_H, LED1_ON_L, ...
const uint8_t PRESCALE = 0xFE;
// MODE1 bits.
const uint8_t MODE1_RESTART = 0x80;
const uint8_t MODE1_AI = 0x20;  // register auto-increment
const uint8_t MODE1_SLEEP = 0x10;
const uint8_t MODE1_ALLCALL = 0x01;
// MODE2 bits.
const uint8_t MODE2_OUTDRV = 0x04;  // totem-pole outputs (servo signal lines)
// LEDn_OFF_H bit 4: the channel fully off.
const uint8_t LED_FULL = 0x10;

const uint32_t kClockHz = 400000;
const uint32_t kTimeoutUs = 3000;  // a 25-byte write at 400 kHz takes about 0.6 ms

class Chip {
 public:
  Chip(uint8_t address, uint32_t osc_hz, uint16_t freq_hz, uint8_t first_channel)
      : address_(address), osc_hz_(osc_hz), freq_hz_(freq_hz), first_(first_channel),
        prescale_(0), faults_(sp::FLAG_DRIVER_MISSING) {}

  // Set the chip up with every channel off. Returns the faults (0: all well).
  uint8_t begin() {
    faults_ = 0;
    const uint8_t prescale = sp::pca9685_prescale(osc_hz_, freq_hz_);
    uint8_t mode1 = 0;
    // PRESCALE can only be written while the oscillator sleeps (datasheet 7.3.5).
    if (!write_reg(MODE1, MODE1_AI | MODE1_SLEEP | MODE1_ALLCALL)) return faults_;
    if (!write_reg(PRESCALE, prescale)) return faults_;
    if (!write_reg(MODE2, MODE2_OUTDRV)) return faults_;
    if (!read_reg(MODE1, &mode1)) return faults_;
    if (!write_reg(MODE1, MODE1_AI | MODE1_ALLCALL)) return faults_;  // wake up
    delayMicroseconds(500);  // the oscillator needs 500 µs (datasheet 7.3.1.1)
    if (mode1 & MODE1_RESTART) {
      if (!write_reg(MODE1, MODE1_RESTART | MODE1_AI | MODE1_ALLCALL)) return faults_;
    }
    // What the chip really uses, for exact tick counts (it also proves it took the write).
    if (!read_reg(PRESCALE, &prescale_)) return faults_;
    if (prescale_ != prescale) {
      faults_ = sp::FLAG_DRIVER_MISSING;  // something answers at 0x40, but not a PCA9685
      return faults_;
    }
    all_off();
    return faults_;
  }

  // Every channel fully off (no pulses: the servos go limp).
  void all_off() {
    uint8_t regs[4 * sp::kChannels];
    for (uint8_t i = 0; i < sp::kChannels; ++i) {
      regs[4 * i] = regs[4 * i + 1] = regs[4 * i + 2] = 0;
      regs[4 * i + 3] = LED_FULL;
    }
    write_leds(regs);
  }

  // Six pulse widths (µs, within the servo's limits) in one auto-incremented transfer:
  // each channel turns on at tick 0 and off after round(pulse × osc / (10⁶ × (prescale + 1))).
  void write(const uint16_t* pulse_us) {
    uint8_t regs[4 * sp::kChannels];
    for (uint8_t i = 0; i < sp::kChannels; ++i) {
      uint16_t off = sp::pca9685_ticks(pulse_us[i], osc_hz_, prescale_);
      regs[4 * i] = regs[4 * i + 1] = 0;
      regs[4 * i + 2] = (uint8_t)(off & 0xFF);
      regs[4 * i + 3] = (uint8_t)(off >> 8);
    }
    write_leds(regs);
  }

  uint8_t faults() const { return faults_; }

 private:
  void write_leds(const uint8_t* regs) {
    Wire.beginTransmission(address_);
    Wire.write((uint8_t)(LED0_ON_L + 4 * first_));
    Wire.write(regs, 4 * sp::kChannels);
    note(Wire.endTransmission());
  }

  bool write_reg(uint8_t reg, uint8_t value) {
    Wire.beginTransmission(address_);
    Wire.write(reg);
    Wire.write(value);
    return note(Wire.endTransmission());
  }

  bool read_reg(uint8_t reg, uint8_t* value) {
    Wire.beginTransmission(address_);
    Wire.write(reg);
    if (!note(Wire.endTransmission(false))) return false;
    if (Wire.requestFrom(address_, (uint8_t)1) != 1) {
      note(Wire.getWireTimeoutFlag() ? 5 : 2);
      return false;
    }
    *value = (uint8_t)Wire.read();
    return true;
  }

  // endTransmission's result: 0 done, 2/3 not acknowledged, 4 bus error, 5 timed out.
  bool note(uint8_t result) {
    if (result == 0) return true;
    if (result == 5 || Wire.getWireTimeoutFlag()) {
      faults_ |= sp::FLAG_BUS_TIMEOUT;
      Wire.clearWireTimeoutFlag();
    } else {
      faults_ |= sp::FLAG_DRIVER_MISSING;
    }
    return false;
  }

  uint8_t address_;
  uint32_t osc_hz_;
  uint16_t freq_hz_;
  uint8_t first_;
  uint8_t prescale_;
  uint8_t faults_;
};

inline void bus_begin() {
  Wire.begin();
  Wire.setClock(kClockHz);
  Wire.setWireTimeout(kTimeoutUs, true);  // abandon and reset the TWI on a stall
}

}  // namespace pca9685

#endif
