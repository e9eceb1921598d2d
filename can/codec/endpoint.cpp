#include "can/codec/endpoint.hpp"

namespace tether::can {
namespace {
template <class M>
DecodeStatus decode_into(const ::can_frame& f, E2EReceiverState& rx, AnyMessage& out) {
  M m{};
  const DecodeStatus st = decode(f, rx, m);
  if (accepted(st)) out = m;
  return st;
}
}  // namespace

uint64_t RxCounters::total() const {
  uint64_t n = 0;
  for (uint64_t c : by_status) n += c;
  return n;
}
uint64_t RxCounters::accepted_total() const {
  return count(DecodeStatus::Ok) + count(DecodeStatus::OkSomeLost) + count(DecodeStatus::OkInitial);
}
uint64_t RxCounters::timeouts_total() const {
  uint64_t n = 0;
  for (uint64_t c : timeouts_by_frame) n += c;
  return n;
}

DecodeStatus Receiver::receive(const ::can_frame& f, AnyMessage& out, FrameId* which) {
  DecodeStatus st;
  const FrameSpec* spec = (f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) ? nullptr : find_frame(f.can_id & CAN_SFF_MASK);
  if (f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) {
    st = DecodeStatus::NotClassic;
  } else if (spec == nullptr) {
    st = DecodeStatus::UnknownId;
  } else {
    E2EReceiverState& rx = rx_[static_cast<std::size_t>(spec->key)];
    switch (spec->key) {
      case FrameId::ResistorSetpoint: st = decode_into<ResistorSetpoint>(f, rx, out); break;
      case FrameId::SensorAngle: st = decode_into<SensorAngle>(f, rx, out); break;
      case FrameId::SensorRate: st = decode_into<SensorRate>(f, rx, out); break;
      case FrameId::SensorTime: st = decode_into<SensorTime>(f, rx, out); break;
      case FrameId::SimStep: st = decode_into<SimStep>(f, rx, out); break;
      case FrameId::OperatorCommand: st = decode_into<OperatorCommand>(f, rx, out); break;
      case FrameId::FaultInject: st = decode_into<FaultInject>(f, rx, out); break;
      case FrameId::ControllerStatus: st = decode_into<ControllerStatus>(f, rx, out); break;
      case FrameId::ControllerResistance: st = decode_into<ControllerResistance>(f, rx, out); break;
      case FrameId::ControllerLoop: st = decode_into<ControllerLoop>(f, rx, out); break;
      case FrameId::PlantElectrical: st = decode_into<PlantElectrical>(f, rx, out); break;
      case FrameId::PlantActuator: st = decode_into<PlantActuator>(f, rx, out); break;
      case FrameId::PlantThermal: st = decode_into<PlantThermal>(f, rx, out); break;
      case FrameId::ConfigDigest: st = decode_into<ConfigDigest>(f, rx, out); break;
      case FrameId::OperatorLaw: st = decode_into<OperatorLaw>(f, rx, out); break;
      case FrameId::ControllerEstimate: st = decode_into<ControllerEstimate>(f, rx, out); break;
      case FrameId::HeartbeatController:
      case FrameId::HeartbeatPlant:
      case FrameId::HeartbeatOperator: st = decode_into<Heartbeat>(f, rx, out); break;
      case FrameId::Count:
      default: st = DecodeStatus::UnknownId; break;
    }
    if (which != nullptr) *which = spec->key;
    auto& per_frame = accepted(st) ? counters_.accepted_by_frame : counters_.rejected_by_frame;
    ++per_frame[static_cast<std::size_t>(spec->key)];
  }
  ++counters_.by_status[static_cast<std::size_t>(st)];
  return st;
}

namespace {
template <class... Parts, std::size_t N>
EncodeStatus encode_all(Sender& tx, std::array<::can_frame, N>& out, const Parts&... parts) {
  static_assert(sizeof...(Parts) == N);
  const std::array<E2ESenderState, N> saved{tx.e2e_state(FrameOf<Parts>::id)...};
  std::array<::can_frame, N> tmp{};
  std::size_t i = 0;
  bool clamped = false, nan = false;
  for (EncodeStatus st : {tx.encode(parts, tmp[i++])...}) {
    clamped |= st == EncodeStatus::Clamped;
    nan |= st == EncodeStatus::NotANumber;
  }
  if (nan) {  // no frame sent: the alive counters go back
    i = 0;
    ((tx.e2e_state(FrameOf<Parts>::id) = saved[i++]), ...);
    return EncodeStatus::NotANumber;
  }
  out = tmp;
  return clamped ? EncodeStatus::Clamped : EncodeStatus::Ok;
}
}  // namespace

EncodeStatus Sender::encode(const SensorState& s, std::array<::can_frame, 3>& out) {
  const SensorFrames p = split(s);
  return encode_all(*this, out, p.angle, p.rate, p.time);
}
EncodeStatus Sender::encode(const PlantTelemetry& t, std::array<::can_frame, 2>& out) {
  const TelemetryFrames p = split(t);
  return encode_all(*this, out, p.electrical, p.actuator);
}
EncodeStatus Sender::encode(const ControllerReport& r, std::array<::can_frame, 3>& out) {
  const ReportFrames p = split(r);
  return encode_all(*this, out, p.status, p.resistance, p.loop);
}

E2EStatus Receiver::timeout(FrameId id) {
  ++counters_.timeouts_by_frame[static_cast<std::size_t>(id)];
  return rx_[static_cast<std::size_t>(id)].timeout();
}

}  // namespace tether::can
