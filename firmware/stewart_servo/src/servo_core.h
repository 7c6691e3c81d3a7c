// The board's logic without any hardware: message handling, clamping, the watchdog and its
// easing to neutral. The sketch feeds it bytes and the time, and copies outputs() to the servos;
// the host builds the same file into a test harness and a virtual board.
#ifndef STEWART_SERVO_CORE_H
#define STEWART_SERVO_CORE_H

#include "servo_protocol.h"

namespace sp {

const uint8_t kFirmwareMajor = 2;
const uint8_t kFirmwareMinor = 0;
// Pulses are never outside this band whatever the limits say.
const uint16_t kAbsMinUs = 500;
const uint16_t kAbsMaxUs = 2500;
const uint16_t kDefaultMinUs = 1000;
const uint16_t kDefaultNeutralUs = 1500;
const uint16_t kDefaultMaxUs = 2000;
const uint16_t kDefaultWatchdogMs = 250;
const uint16_t kMinWatchdogMs = 20;
// Easing speed toward neutral after a watchdog trip: 500 µs in 0.25 s.
const uint16_t kEaseUsPerMs = 2;

struct Limits {
  uint16_t min_us, neutral_us, max_us;
};

struct Counters {
  uint32_t frames_good;     // CRC-valid frames
  uint32_t frames_bad_crc;  // well-framed but the CRC did not match
  uint32_t frames_bad;      // malformed COBS, too short or too long
  uint32_t clamped;         // pulse values clamped to their limits
  uint32_t watchdog_trips;  // times the watchdog eased the servos to neutral
};

// Where replies go: the sketch writes them to Serial, the host to a pty or a buffer.
typedef void (*WriteFn)(void* ctx, const uint8_t* data, size_t len);

class ServoCore {
 public:
  ServoCore(WriteFn write, void* ctx);

  // One received byte at time `now_ms` (a free-running millisecond clock, wrapping is fine).
  void on_byte(uint8_t byte, uint32_t now_ms);
  // Call often (every loop): runs the watchdog and the easing.
  void tick(uint32_t now_ms);
  // Send an unsolicited HELLO_REPLY (seq 0), e.g. at boot, so a waiting host learns we are up.
  void announce();

  // What the sketch knows about its servo driver (FLAG_DRIVER_MISSING, FLAG_BUS_TIMEOUT; 0 when
  // all is well): reported in HELLO REPLY and STATUS, and as ERR_DRIVER in SET PULSES' ACK.
  void set_faults(uint8_t flags) { faults_ = flags & kFaultFlags; }
  uint8_t faults() const { return faults_; }

  bool armed() const { return armed_; }
  bool driving() const { return driving_; }
  bool watchdog_tripped() const { return tripped_; }
  // The pulse each servo should get now (µs); meaningful only while driving().
  const uint16_t* outputs() const { return outputs_; }
  const Limits& limits(uint8_t ch) const { return limits_[ch]; }
  const Counters& counters() const { return counters_; }
  uint16_t watchdog_ms() const { return watchdog_ms_; }
  // Frames whose CRC matched and whose type/length was valid, for the fuzz harness's checks.
  uint32_t accepted() const { return accepted_; }

 private:
  void handle(const uint8_t* frame, size_t len, uint32_t now_ms);
  void reply(uint8_t type, uint8_t seq, const uint8_t* payload, size_t len);
  void ack(uint8_t seq, uint8_t type, uint8_t errors, uint8_t clamped_mask);
  void send_hello(uint8_t seq);
  void send_status(uint8_t seq, uint32_t now_ms);
  uint8_t flags() const;

  WriteFn write_;
  void* ctx_;
  FrameReader reader_;
  Limits limits_[kChannels];
  uint16_t outputs_[kChannels];
  Counters counters_;
  uint16_t watchdog_ms_;
  uint32_t last_cmd_ms_;
  uint32_t last_tick_ms_;
  uint32_t start_ms_;
  bool started_;
  bool armed_;
  bool driving_;
  bool tripped_;
  uint8_t faults_;
  uint32_t accepted_;
};

// Clamp `value` into [lim.min_us, lim.max_us]; sets *clamped when it had to.
uint16_t clamp_pulse(uint16_t value, const Limits& lim, bool* clamped);

// PCA9685 (datasheet 7.3.5): prescale = round(osc / (4096 * freq)) - 1, and the tick count
// (of 4096 per period) for a pulse width in µs at that prescale.
uint8_t pca9685_prescale(uint32_t osc_hz, uint16_t freq_hz);
uint16_t pca9685_ticks(uint16_t pulse_us, uint32_t osc_hz, uint8_t prescale);

}  // namespace sp

#endif
