#include "servo_core.h"

namespace sp {

uint16_t clamp_pulse(uint16_t value, const Limits& lim, bool* clamped) {
  if (value < lim.min_us) {
    *clamped = true;
    return lim.min_us;
  }
  if (value > lim.max_us) {
    *clamped = true;
    return lim.max_us;
  }
  return value;
}

uint8_t pca9685_prescale(uint32_t osc_hz, uint16_t freq_hz) {
  uint32_t div = 4096UL * freq_hz;
  uint32_t p = (osc_hz + div / 2) / div;  // rounded
  if (p < 4) p = 4;                        // the chip's minimum prescale is 3
  if (p > 256) p = 256;
  return (uint8_t)(p - 1);
}

uint16_t pca9685_ticks(uint16_t pulse_us, uint32_t osc_hz, uint8_t prescale) {
  // One tick lasts (prescale + 1) / osc seconds; 64-bit to keep the product exact.
  uint64_t num = (uint64_t)pulse_us * osc_hz;
  uint64_t den = 1000000ULL * (prescale + 1U);
  uint64_t t = (num + den / 2) / den;
  return t > 4095 ? 4095 : (uint16_t)t;
}

ServoCore::ServoCore(WriteFn write, void* ctx)
    : write_(write), ctx_(ctx), watchdog_ms_(kDefaultWatchdogMs), last_cmd_ms_(0),
      last_tick_ms_(0), start_ms_(0), started_(false), armed_(false), driving_(false),
      tripped_(false), faults_(0), accepted_(0) {
  for (uint8_t i = 0; i < kChannels; ++i) {
    limits_[i].min_us = kDefaultMinUs;
    limits_[i].neutral_us = kDefaultNeutralUs;
    limits_[i].max_us = kDefaultMaxUs;
    outputs_[i] = kDefaultNeutralUs;
  }
  counters_.frames_good = counters_.frames_bad_crc = counters_.frames_bad = 0;
  counters_.clamped = counters_.watchdog_trips = 0;
}

void ServoCore::on_byte(uint8_t byte, uint32_t now_ms) {
  if (!started_) {
    start_ms_ = last_tick_ms_ = now_ms;
    started_ = true;
  }
  switch (reader_.feed(byte)) {
    case FrameReader::FRAME:
      ++counters_.frames_good;
      handle(reader_.frame(), reader_.frame_len(), now_ms);
      break;
    case FrameReader::BAD_CRC:
      ++counters_.frames_bad_crc;
      break;
    case FrameReader::BAD_FRAME:
      ++counters_.frames_bad;
      break;
    case FrameReader::NONE:
      break;
  }
}

void ServoCore::tick(uint32_t now_ms) {
  if (!started_) {
    start_ms_ = last_tick_ms_ = now_ms;
    started_ = true;
  }
  uint32_t dt = now_ms - last_tick_ms_;
  last_tick_ms_ = now_ms;
  if (!driving_) return;
  if (!tripped_ && (uint32_t)(now_ms - last_cmd_ms_) > watchdog_ms_) {
    tripped_ = true;
    ++counters_.watchdog_trips;
    dt = 0;  // start easing from the next tick
  }
  if (!tripped_) return;
  uint32_t step32 = dt * kEaseUsPerMs;
  uint16_t step = step32 > 0xFFFF ? 0xFFFF : (uint16_t)step32;
  for (uint8_t i = 0; i < kChannels; ++i) {
    uint16_t target = limits_[i].neutral_us;
    if (outputs_[i] < target) {
      outputs_[i] = (uint16_t)(target - outputs_[i] > step ? outputs_[i] + step : target);
    } else if (outputs_[i] > target) {
      outputs_[i] = (uint16_t)(outputs_[i] - target > step ? outputs_[i] - step : target);
    }
  }
}

void ServoCore::handle(const uint8_t* f, size_t len, uint32_t now_ms) {
  uint8_t type = f[0], seq = f[1];
  const uint8_t* p = f + 2;
  size_t n = len - 2;
  switch (type) {
    case MSG_HELLO:
      if (n != kHelloPayload) break;
      ++accepted_;
      armed_ = p[0] == kProtocolVersion;
      send_hello(seq);
      return;
    case MSG_SET_PULSES: {
      if (n != kPulsesPayload) break;
      ++accepted_;
      if (!armed_) {
        ack(seq, type, ERR_NOT_ARMED, 0);
        return;
      }
      uint8_t mask = 0;
      for (uint8_t i = 0; i < kChannels; ++i) {
        bool c = false;
        outputs_[i] = clamp_pulse(get_u16(p + 2 * i), limits_[i], &c);
        if (c) {
          mask |= (uint8_t)(1u << i);
          ++counters_.clamped;
        }
      }
      driving_ = true;
      tripped_ = false;
      last_cmd_ms_ = now_ms;
      ack(seq, type, (uint8_t)((mask ? ERR_CLAMPED : 0) | (faults_ ? ERR_DRIVER : 0)), mask);
      return;
    }
    case MSG_SET_LIMITS: {
      if (n != kLimitsPayload) break;
      ++accepted_;
      Limits next[kChannels];
      for (uint8_t i = 0; i < kChannels; ++i) {
        next[i].min_us = get_u16(p + 6 * i);
        next[i].neutral_us = get_u16(p + 6 * i + 2);
        next[i].max_us = get_u16(p + 6 * i + 4);
        if (next[i].min_us < kAbsMinUs || next[i].max_us > kAbsMaxUs ||
            next[i].min_us > next[i].neutral_us || next[i].neutral_us > next[i].max_us) {
          ack(seq, type, ERR_BAD_VALUE, 0);
          return;
        }
      }
      uint8_t mask = 0;
      for (uint8_t i = 0; i < kChannels; ++i) {
        limits_[i] = next[i];
        bool c = false;
        outputs_[i] = clamp_pulse(outputs_[i], limits_[i], &c);
        if (c) mask |= (uint8_t)(1u << i);
      }
      ack(seq, type, mask ? ERR_CLAMPED : 0, mask);
      return;
    }
    case MSG_GET_STATUS:
      if (n != 0) break;
      ++accepted_;
      send_status(seq, now_ms);
      return;
    case MSG_SET_WATCHDOG: {
      if (n != kWatchdogPayload) break;
      ++accepted_;
      uint16_t ms = get_u16(p);
      if (ms < kMinWatchdogMs) {
        ack(seq, type, ERR_BAD_VALUE, 0);
        return;
      }
      watchdog_ms_ = ms;
      ack(seq, type, 0, 0);
      return;
    }
    default:
      ack(seq, type, ERR_UNKNOWN_TYPE, 0);
      return;
  }
  ack(seq, type, ERR_BAD_LENGTH, 0);
}

void ServoCore::reply(uint8_t type, uint8_t seq, const uint8_t* payload, size_t len) {
  uint8_t wire[kMaxDecoded + 8];
  size_t n = encode_frame(type, seq, payload, len, wire);
  if (n) write_(ctx_, wire, n);
}

void ServoCore::ack(uint8_t seq, uint8_t type, uint8_t errors, uint8_t clamped_mask) {
  uint8_t p[kAckPayload] = {type, errors, clamped_mask};
  reply(MSG_ACK, seq, p, sizeof p);
}

uint8_t ServoCore::flags() const {
  return (uint8_t)((armed_ ? FLAG_ARMED : 0) | (driving_ ? FLAG_DRIVING : 0) |
                   (tripped_ ? FLAG_WATCHDOG : 0) | faults_);
}

void ServoCore::announce() { send_hello(0); }

void ServoCore::send_hello(uint8_t seq) {
  uint8_t p[kHelloReplyPayload];
  p[0] = kProtocolVersion;
  p[1] = kFirmwareMajor;
  p[2] = kFirmwareMinor;
  p[3] = kChannels;
  put_u16(p + 4, watchdog_ms_);
  for (uint8_t i = 0; i < kChannels; ++i) {
    put_u16(p + 6 + 6 * i, limits_[i].min_us);
    put_u16(p + 8 + 6 * i, limits_[i].neutral_us);
    put_u16(p + 10 + 6 * i, limits_[i].max_us);
  }
  p[6 + 6 * kChannels] = flags();
  reply(MSG_HELLO_REPLY, seq, p, sizeof p);
}

void ServoCore::send_status(uint8_t seq, uint32_t now_ms) {
  uint8_t p[kStatusPayload];
  put_u32(p + 0, counters_.frames_good);
  put_u32(p + 4, counters_.frames_bad_crc);
  put_u32(p + 8, counters_.frames_bad);
  put_u32(p + 12, counters_.clamped);
  put_u32(p + 16, counters_.watchdog_trips);
  put_u32(p + 20, now_ms - start_ms_);
  p[24] = flags();
  put_u16(p + 25, watchdog_ms_);
  for (uint8_t i = 0; i < kChannels; ++i) put_u16(p + 27 + 2 * i, outputs_[i]);
  reply(MSG_STATUS, seq, p, sizeof p);
}

}  // namespace sp
