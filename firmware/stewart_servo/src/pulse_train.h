// Six servo pulses on six pins from Timer1, without the Servo library (pins backend).
//
// One 20 ms frame: channel 0 high for its pulse, then channel 1, ... channel 5, then low until
// the frame ends. Timer1 runs free at 2 MHz (0.5 µs a tick); every edge is an absolute time on
// it, so nothing drifts. The compare interrupt is set kLeadTicks before each edge and the ISR
// waits on TCNT1 for the exact tick: another interrupt that delays ours (the UART's, millis())
// by up to the lead does not move the edge. A pulse width is what the core decided (clamped to
// the servo's limits there, once), not clamped again here; new widths are taken at the start of
// a frame, all six together. Nothing toggles (the pins stay inputs) until start() is called.
#ifndef STEWART_PULSE_TRAIN_H
#define STEWART_PULSE_TRAIN_H

#include <Arduino.h>

namespace pulse_train {

const uint16_t kTicksPerUs = 2;                  // Timer1 at F_CPU / 8 = 2 MHz
const uint16_t kFrameTicks = 20000 * kTicksPerUs;  // 50 Hz
const uint16_t kLeadTicks = 24 * kTicksPerUs;    // the ISR starts this early, then waits
const uint8_t kGap = sp::kChannels;              // slot index of the rest of the frame

static volatile uint8_t* port_[sp::kChannels];
static uint8_t mask_[sp::kChannels];
static uint16_t ticks_[sp::kChannels];             // this frame's widths (ISR only)
static volatile uint16_t next_ticks_[sp::kChannels];  // the next frame's (written by loop)
static volatile bool fresh_;
static uint8_t slot_;
static uint16_t edge_;         // TCNT1 time of the next edge
static uint16_t frame_start_;  // TCNT1 time channel 0 rose
static bool running_;

// Set the widths the next frame uses (µs, already within the servo's limits).
inline void set(const uint16_t* pulse_us) {
  uint16_t t[sp::kChannels];
  for (uint8_t i = 0; i < sp::kChannels; ++i) t[i] = pulse_us[i] * kTicksPerUs;
  uint8_t sreg = SREG;
  cli();
  for (uint8_t i = 0; i < sp::kChannels; ++i) next_ticks_[i] = t[i];
  fresh_ = true;
  SREG = sreg;
}

// Start the pulses on `pins` (call set() first). Idempotent.
inline void start(const uint8_t* pins) {
  if (running_) return;
  for (uint8_t i = 0; i < sp::kChannels; ++i) {
    port_[i] = portOutputRegister(digitalPinToPort(pins[i]));
    mask_[i] = digitalPinToBitMask(pins[i]);
    digitalWrite(pins[i], LOW);
    pinMode(pins[i], OUTPUT);
  }
  uint8_t sreg = SREG;
  cli();
  TCCR1A = 0;              // normal mode, OC1A/OC1B disconnected
  TCCR1B = _BV(CS11);      // clk / 8
  slot_ = kGap;            // the first edge starts a frame
  edge_ = TCNT1 + 200;     // 100 µs from now
  frame_start_ = edge_ - kFrameTicks;
  OCR1A = edge_ - kLeadTicks;
  TIFR1 = _BV(OCF1A);
  TIMSK1 = _BV(OCIE1A);
  running_ = true;
  SREG = sreg;
}

}  // namespace pulse_train

ISR(TIMER1_COMPA_vect) {
  using namespace pulse_train;
  // Everything this edge does is worked out first; after the wait only two port writes remain,
  // in the same order for every slot, so every pulse is shortened by the same few cycles.
  static uint8_t nowhere;  // the "pin" of the gap slot
  const uint8_t slot = slot_;
  const uint8_t next = slot == kGap ? 0 : (uint8_t)(slot + 1);
  volatile uint8_t* fall_port = slot < kGap ? port_[slot] : &nowhere;
  const uint8_t fall_keep = slot < kGap ? (uint8_t)~mask_[slot] : 0xFF;
  volatile uint8_t* rise_port = next < kGap ? port_[next] : &nowhere;
  const uint8_t rise_mask = next < kGap ? mask_[next] : 0;
  const uint16_t edge = edge_;
  while ((int16_t)(TCNT1 - edge) < 0) {
  }
  *fall_port &= fall_keep;  // the edge is now: end this slot's pulse,
  *rise_port |= rise_mask;  // start the next one
  if (next == 0) {
    frame_start_ = edge;
    if (fresh_) {
      for (uint8_t i = 0; i < sp::kChannels; ++i) ticks_[i] = next_ticks_[i];
      fresh_ = false;
    }
  }
  slot_ = next;
  edge_ = next < kGap ? (uint16_t)(edge + ticks_[next]) : (uint16_t)(frame_start_ + kFrameTicks);
  OCR1A = edge_ - kLeadTicks;
}

#endif
