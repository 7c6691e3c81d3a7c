// Portable frame format of the Stewart servo board: COBS framing, CRC-16/CCITT-FALSE,
// little-endian fields. No Arduino headers here, so the host builds and tests this file with g++.
// The byte-by-byte description is in firmware/README.md.
#ifndef STEWART_SERVO_PROTOCOL_H
#define STEWART_SERVO_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

namespace sp {

// 2: HELLO REPLY carries the flags byte (servo driver faults are reported from the start).
const uint8_t kProtocolVersion = 2;
const uint8_t kChannels = 6;

// Decoded frame: [type][seq][payload...][crc lo][crc hi]; the largest is HELLO_REPLY (47 bytes).
const size_t kMaxDecoded = 64;
// COBS adds one byte per 254 (one for us); the delimiters are not stored.
const size_t kMaxEncoded = kMaxDecoded + 2;

enum MsgType : uint8_t {
  MSG_HELLO = 0x01,         // host -> board: [host protocol version]
  MSG_SET_PULSES = 0x02,    // host -> board: 6 x u16 pulse width (µs)
  MSG_SET_LIMITS = 0x03,    // host -> board: 6 x (u16 min, u16 neutral, u16 max) (µs)
  MSG_GET_STATUS = 0x04,    // host -> board: empty
  MSG_SET_WATCHDOG = 0x05,  // host -> board: u16 timeout (ms)
  MSG_HELLO_REPLY = 0x81,   // board -> host: see README
  MSG_ACK = 0x82,           // board -> host: [acked type][error bits][clamped channel mask]
  MSG_STATUS = 0x84,        // board -> host: counters, flags, outputs (see README)
};

// Error bits of an ACK.
enum AckError : uint8_t {
  ERR_BAD_LENGTH = 0x01,    // payload length wrong for the type: nothing done
  ERR_UNKNOWN_TYPE = 0x02,  // type not known: nothing done
  ERR_NOT_ARMED = 0x04,     // SET PULSES before a HELLO of the right protocol version: ignored
  ERR_BAD_VALUE = 0x08,     // limits or watchdog out of range: nothing changed
  ERR_CLAMPED = 0x10,       // at least one pulse was clamped to its limits (applied clamped)
  ERR_DRIVER = 0x20,        // taken, but the servo driver is missing or its bus is stuck
};

// Bits of STATUS flags.
enum StatusFlag : uint8_t {
  FLAG_ARMED = 0x01,     // a HELLO with our protocol version has arrived
  FLAG_DRIVING = 0x02,   // outputs are on (a SET PULSES has been applied)
  FLAG_WATCHDOG = 0x04,  // the watchdog has tripped and the outputs ease to / hold neutral
  FLAG_DRIVER_MISSING = 0x08,  // the PCA9685 did not answer on I2C (not found, not powered)
  FLAG_BUS_TIMEOUT = 0x10,     // an I2C transfer stalled (a stuck bus) and was abandoned
};
// The flags the sketch reports about its servo driver (ServoCore::set_faults).
const uint8_t kFaultFlags = FLAG_DRIVER_MISSING | FLAG_BUS_TIMEOUT;

const size_t kHelloPayload = 1;
const size_t kHelloReplyPayload = 4 + 2 + 6 * kChannels + 1;
const size_t kPulsesPayload = 2 * kChannels;
const size_t kLimitsPayload = 6 * kChannels;
const size_t kWatchdogPayload = 2;
const size_t kAckPayload = 3;
const size_t kStatusPayload = 6 * 4 + 1 + 2 + 2 * kChannels;

// CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor ("123456789" -> 0x29B1).
uint16_t crc16(const uint8_t* data, size_t len, uint16_t crc = 0xFFFF);

// COBS encode; `out` must hold len + len / 254 + 1 bytes. Returns the encoded length.
size_t cobs_encode(const uint8_t* in, size_t len, uint8_t* out);
// COBS decode (no delimiter in `in`); `out` must hold len bytes. Returns 0 if malformed.
size_t cobs_decode(const uint8_t* in, size_t len, uint8_t* out);

inline uint16_t get_u16(const uint8_t* p) { return (uint16_t)(p[0] | ((uint16_t)p[1] << 8)); }
inline void put_u16(uint8_t* p, uint16_t v) {
  p[0] = (uint8_t)(v & 0xFF);
  p[1] = (uint8_t)(v >> 8);
}
inline void put_u32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = (uint8_t)(v >> (8 * i));
}

// Build a wire frame: 0x00, COBS([type][seq][payload][crc16 le]), 0x00. The leading delimiter
// ends any garbage on the line so that it never glues onto this frame. `out` must hold
// payload_len + 8 bytes. Returns the wire length (0 if the payload is too long).
size_t encode_frame(uint8_t type, uint8_t seq, const uint8_t* payload, size_t payload_len,
                    uint8_t* out);

// Incremental receiver: feed every byte; a complete, CRC-valid frame is reported once.
class FrameReader {
 public:
  enum Result : uint8_t { NONE, FRAME, BAD_CRC, BAD_FRAME };
  FrameReader() : len_(0), overflow_(false), frame_len_(0) {}
  Result feed(uint8_t byte);
  // Valid after feed() returned FRAME: [type][seq][payload...] without the CRC.
  const uint8_t* frame() const { return decoded_; }
  size_t frame_len() const { return frame_len_; }
  void reset() {
    len_ = 0;
    overflow_ = false;
  }

 private:
  uint8_t buf_[kMaxEncoded];
  uint8_t decoded_[kMaxEncoded];
  size_t len_;
  bool overflow_;
  size_t frame_len_;
};

}  // namespace sp

#endif
