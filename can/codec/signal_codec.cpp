#include "can/codec/signal_codec.hpp"

#include <bit>
#include <cmath>

namespace tether::can {

uint64_t get_bits(std::span<const uint8_t, 8> data, unsigned start_bit, unsigned bit_length) {
  uint64_t word = 0;
  for (unsigned i = 0; i < 8; ++i) word |= uint64_t{data[i]} << (8 * i);
  word >>= start_bit;
  return bit_length >= 64 ? word : (word & ((uint64_t{1} << bit_length) - 1));
}

void set_bits(std::span<uint8_t, 8> data, unsigned start_bit, unsigned bit_length, uint64_t value) {
  uint64_t word = 0;
  for (unsigned i = 0; i < 8; ++i) word |= uint64_t{data[i]} << (8 * i);
  const uint64_t mask = (bit_length >= 64 ? ~uint64_t{0} : ((uint64_t{1} << bit_length) - 1)) << start_bit;
  word = (word & ~mask) | ((value << start_bit) & mask);
  for (unsigned i = 0; i < 8; ++i) data[i] = static_cast<uint8_t>(word >> (8 * i));
}

uint64_t to_raw(const SignalSpec& s, const SignalLimits& l, double x, bool& clamped) {
  if (x < l.lo_x) {
    x = l.lo_x;
    clamped = true;
  } else if (x > l.hi_x) {
    x = l.hi_x;
    clamped = true;
  }
  if (s.kind == SignalKind::Float32) return std::bit_cast<uint32_t>(static_cast<float>(x));
  int64_t r = std::llround((x - s.offset) / s.factor);
  r = r < l.raw_lo ? l.raw_lo : (r > l.raw_hi ? l.raw_hi : r);
  return static_cast<uint64_t>(r) & l.mask;
}

uint64_t to_raw(const SignalSpec& s, double x, bool& clamped) {
  return to_raw(s, signal_limits(s), x, clamped);
}

bool from_raw(const SignalSpec& s, const SignalLimits& l, uint64_t raw_bits, double& x) {
  if (s.kind == SignalKind::Float32) {
    const float f = std::bit_cast<float>(static_cast<uint32_t>(raw_bits));
    const double v = static_cast<double>(f);
    // the limits as binary32 (what encode clamps to)
    if (!std::isfinite(v) || v < l.lo_x || v > l.hi_x) return false;
    x = v;
    return true;
  }
  int64_t r;
  if (s.kind == SignalKind::Signed && s.bit_length < 64 && (raw_bits >> (s.bit_length - 1)) & 1u) {
    r = static_cast<int64_t>(raw_bits | (~uint64_t{0} << s.bit_length));  // sign-extend
  } else {
    r = static_cast<int64_t>(raw_bits);
  }
  if (r < l.raw_lo || r > l.raw_hi) return false;
  x = static_cast<double>(r) * s.factor + s.offset;
  return true;
}

bool from_raw(const SignalSpec& s, uint64_t raw_bits, double& x) {
  return from_raw(s, signal_limits(s), raw_bits, x);
}

namespace {
// The frame's 8 data bytes as one little-endian word (bit i of the word = bit i of the frame, as
// get_bits / set_bits number them): pack and unpack load and store it once per frame.
uint64_t load_word(std::span<const uint8_t, 8> data) {
  uint64_t word = 0;
  for (unsigned i = 0; i < 8; ++i) word |= uint64_t{data[i]} << (8 * i);
  return word;
}
uint64_t field_mask(unsigned bit_length) {
  return bit_length >= 64 ? ~uint64_t{0} : ((uint64_t{1} << bit_length) - 1);
}
// The catalogue's precomputed limits when f is a catalogue entry, else computed.
SignalLimits limits_of(const FrameSpec& f, std::size_t i) {
  const auto k = static_cast<std::size_t>(f.key);
  if (k < kFrameCount && &kCatalogue[k] == &f) return signal_limits(f.key, i);
  return signal_limits(f.signals[i]);
}
}  // namespace

EncodeStatus pack_frame(const FrameSpec& f, std::span<const double> values, E2ESenderState& tx,
                        ::can_frame& out) {
  for (std::size_t i = 0; i < f.signals.size(); ++i)
    if (std::isnan(values[i])) return EncodeStatus::NotANumber;
  bool clamped = false;
  uint64_t word = 0;  // set_bits over the signals in order, on the word
  for (std::size_t i = 0; i < f.signals.size(); ++i) {
    const SignalSpec& s = f.signals[i];
    const uint64_t mask = field_mask(s.bit_length) << s.start_bit;
    word = (word & ~mask) | ((to_raw(s, limits_of(f, i), values[i], clamped) << s.start_bit) & mask);
  }
  std::array<uint8_t, 8> data{};
  for (unsigned i = 0; i < 8; ++i) data[i] = static_cast<uint8_t>(word >> (8 * i));
  if (f.e2e) e2e_protect(E2EConfig{f.data_id, kDefaultMaxDeltaCounter}, tx, std::span(data).first(f.dlc));
  out = ::can_frame{};
  out.can_id = f.can_id;
  out.len = f.dlc;
  for (std::size_t i = 0; i < f.dlc; ++i) out.data[i] = data[i];
  return clamped ? EncodeStatus::Clamped : EncodeStatus::Ok;
}

DecodeStatus from_e2e(E2EStatus s) {
  switch (s) {
    case E2EStatus::Ok: return DecodeStatus::Ok;
    case E2EStatus::OkSomeLost: return DecodeStatus::OkSomeLost;
    case E2EStatus::Initial: return DecodeStatus::OkInitial;
    case E2EStatus::Repeated: return DecodeStatus::Repeated;
    case E2EStatus::WrongSequence: return DecodeStatus::WrongSequence;
    case E2EStatus::WrongCrc: return DecodeStatus::WrongCrc;
    case E2EStatus::Timeout: break;  // never a receive result
  }
  return DecodeStatus::WrongSequence;
}

DecodeStatus unpack_frame(const FrameSpec& f, const ::can_frame& in, E2EReceiverState& rx,
                          std::span<double> values) {
  if (in.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) return DecodeStatus::NotClassic;
  if ((in.can_id & CAN_SFF_MASK) != f.can_id)
    return find_frame(in.can_id & CAN_SFF_MASK) != nullptr ? DecodeStatus::WrongId : DecodeStatus::UnknownId;
  if (in.len != f.dlc) return DecodeStatus::WrongLength;
  std::array<uint8_t, 8> data{};
  for (std::size_t i = 0; i < f.dlc; ++i) data[i] = in.data[i];
  DecodeStatus st = DecodeStatus::Ok;
  if (f.e2e) {
    // Range check before the counter is taken would let a sender bug block the sequence; the
    // frame is authentic once the CRC matches, so E2E state follows the CRC/counter verdict.
    st = from_e2e(e2e_check(E2EConfig{f.data_id, rx.max_delta_counter}, rx,
                            std::span<const uint8_t>(data).first(f.dlc)));
    if (!accepted(st)) return st;
  }
  SignalValues tmp{};
  const uint64_t word = load_word(data);
  for (std::size_t i = 0; i < f.signals.size(); ++i) {
    const SignalSpec& s = f.signals[i];
    if (!from_raw(s, limits_of(f, i), (word >> s.start_bit) & field_mask(s.bit_length), tmp[i]))
      return DecodeStatus::OutOfRange;
  }
  for (std::size_t i = 0; i < f.signals.size(); ++i) values[i] = tmp[i];
  return st;
}

}  // namespace tether::can
