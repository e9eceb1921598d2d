// Typed codec: maps message struct fields to catalogue signals by name (signal_index is
// consteval, so a misspelt name does not compile) and delegates to the table-driven packer.
#include <cmath>
#include <limits>
#include <numbers>

#include "can/codec/messages.hpp"
#include "can/codec/signal_codec.hpp"

namespace tether::can {
namespace {

template <class M> struct Map;

#define SIG(name) signal_index(F, name)

template <> struct Map<ResistorSetpoint> {
  static constexpr FrameId F = FrameId::ResistorSetpoint;
  static void to(const ResistorSetpoint& m, SignalValues& v) {
    v[SIG("open_circuit")] = m.open_circuit ? 1 : 0;
    v[SIG("res_u_ohm")] = m.res_u_ohm;
    v[SIG("sample_counter")] = m.sample_counter;
  }
  static void from(const SignalValues& v, ResistorSetpoint& m) {
    m.open_circuit = v[SIG("open_circuit")] != 0;
    m.res_u_ohm = v[SIG("res_u_ohm")];
    m.sample_counter = static_cast<uint16_t>(v[SIG("sample_counter")]);
  }
};
template <> struct Map<SensorAngle> {
  static constexpr FrameId F = FrameId::SensorAngle;
  static void to(const SensorAngle& m, SignalValues& v) {
    v[SIG("sample_counter")] = m.sample_counter;
    // An angle is wrapped, never clamped; NaN stays NaN (refused by the packer).
    v[SIG("theta_rad")] = std::isfinite(m.theta_rad) ? std::remainder(m.theta_rad, 2 * std::numbers::pi) : m.theta_rad;
  }
  static void from(const SignalValues& v, SensorAngle& m) {
    m.sample_counter = static_cast<uint16_t>(v[SIG("sample_counter")]);
    m.theta_rad = v[SIG("theta_rad")];
  }
};
template <> struct Map<SensorRate> {
  static constexpr FrameId F = FrameId::SensorRate;
  static void to(const SensorRate& m, SignalValues& v) {
    v[SIG("sample_counter")] = m.sample_counter;
    v[SIG("rate_rad_s")] = m.rate_rad_s;
  }
  static void from(const SignalValues& v, SensorRate& m) {
    m.sample_counter = static_cast<uint16_t>(v[SIG("sample_counter")]);
    m.rate_rad_s = v[SIG("rate_rad_s")];
  }
};
template <> struct Map<SensorTime> {
  static constexpr FrameId F = FrameId::SensorTime;
  static void to(const SensorTime& m, SignalValues& v) {
    v[SIG("sample_counter")] = m.sample_counter;
    v[SIG("sim_time_s")] = m.sim_time_s;
  }
  static void from(const SignalValues& v, SensorTime& m) {
    m.sample_counter = static_cast<uint16_t>(v[SIG("sample_counter")]);
    m.sim_time_s = v[SIG("sim_time_s")];
  }
};
template <> struct Map<SimStep> {
  static constexpr FrameId F = FrameId::SimStep;
  static void to(const SimStep& m, SignalValues& v) {
    v[SIG("step_index")] = m.step_index;
    v[SIG("dt_s")] = m.dt_s;
  }
  static void from(const SignalValues& v, SimStep& m) {
    m.step_index = static_cast<uint32_t>(v[SIG("step_index")]);
    m.dt_s = v[SIG("dt_s")];
  }
};
template <> struct Map<OperatorCommand> {
  static constexpr FrameId F = FrameId::OperatorCommand;
  static void to(const OperatorCommand& m, SignalValues& v) {
    v[SIG("mode_request")] = static_cast<uint8_t>(m.mode_request);
    v[SIG("target_rad")] = m.target_rad;
    v[SIG("wn_rad_s")] = m.wn_rad_s;
    v[SIG("zeta")] = m.zeta;
  }
  static void from(const SignalValues& v, OperatorCommand& m) {
    m.mode_request = static_cast<ControllerMode>(static_cast<uint8_t>(v[SIG("mode_request")]));
    m.target_rad = v[SIG("target_rad")];
    m.wn_rad_s = v[SIG("wn_rad_s")];
    m.zeta = v[SIG("zeta")];
  }
};
template <> struct Map<OperatorLaw> {
  static constexpr FrameId F = FrameId::OperatorLaw;
  static void to(const OperatorLaw& m, SignalValues& v) {
    v[SIG("law_request")] = static_cast<uint8_t>(m.law);
    v[SIG("target_rad")] = m.target_rad;
  }
  static void from(const SignalValues& v, OperatorLaw& m) {
    m.law = static_cast<LawCode>(static_cast<uint8_t>(v[SIG("law_request")]));
    m.target_rad = v[SIG("target_rad")];
  }
};
template <> struct Map<FaultInject> {
  static constexpr FrameId F = FrameId::FaultInject;
  static void to(const FaultInject& m, SignalValues& v) {
    v[SIG("fault_enable")] = m.enable ? 1 : 0;
    v[SIG("fault_kind")] = m.fault_kind;
    v[SIG("fault_param")] = m.value;
  }
  static void from(const SignalValues& v, FaultInject& m) {
    m.enable = v[SIG("fault_enable")] != 0;
    m.fault_kind = static_cast<uint8_t>(v[SIG("fault_kind")]);
    m.value = v[SIG("fault_param")];
  }
};
template <> struct Map<ControllerStatus> {
  static constexpr FrameId F = FrameId::ControllerStatus;
  static void to(const ControllerStatus& m, SignalValues& v) {
    v[SIG("mode")] = static_cast<uint8_t>(m.mode);
    v[SIG("target_rad")] = m.target_rad;
    v[SIG("saturation")] = static_cast<uint8_t>(m.saturation);
    v[SIG("cycle_counter")] = m.cycle_counter;
    v[SIG("fault_flags")] = m.fault_flags;
    v[SIG("law")] = m.law;
  }
  static void from(const SignalValues& v, ControllerStatus& m) {
    m.mode = static_cast<ControllerMode>(static_cast<uint8_t>(v[SIG("mode")]));
    m.target_rad = v[SIG("target_rad")];
    m.saturation = static_cast<SaturationCode>(static_cast<uint8_t>(v[SIG("saturation")]));
    m.cycle_counter = static_cast<uint8_t>(v[SIG("cycle_counter")]);
    m.fault_flags = static_cast<uint16_t>(v[SIG("fault_flags")]);
    m.law = static_cast<uint8_t>(v[SIG("law")]);
  }
};
template <> struct Map<ControllerResistance> {
  static constexpr FrameId F = FrameId::ControllerResistance;
  static void to(const ControllerResistance& m, SignalValues& v) {
    v[SIG("cycle_counter")] = m.cycle_counter;
    v[SIG("res_u_cmd_ohm")] = m.res_u_cmd_ohm;
    v[SIG("res_u_unclamped_ohm")] = m.res_u_unclamped_ohm;
  }
  static void from(const SignalValues& v, ControllerResistance& m) {
    m.cycle_counter = static_cast<uint8_t>(v[SIG("cycle_counter")]);
    m.res_u_cmd_ohm = v[SIG("res_u_cmd_ohm")];
    m.res_u_unclamped_ohm = v[SIG("res_u_unclamped_ohm")];
  }
};
template <> struct Map<ControllerLoop> {
  static constexpr FrameId F = FrameId::ControllerLoop;
  static void to(const ControllerLoop& m, SignalValues& v) {
    v[SIG("cycle_counter")] = m.cycle_counter;
    v[SIG("cycle_slips")] = m.cycle_slips;
    v[SIG("worst_exec_us")] = m.worst_exec_us;
  }
  static void from(const SignalValues& v, ControllerLoop& m) {
    m.cycle_counter = static_cast<uint8_t>(v[SIG("cycle_counter")]);
    m.cycle_slips = static_cast<uint32_t>(v[SIG("cycle_slips")]);
    m.worst_exec_us = static_cast<uint32_t>(v[SIG("worst_exec_us")]);
  }
};
template <> struct Map<ControllerEstimate> {
  static constexpr FrameId F = FrameId::ControllerEstimate;
  static void to(const ControllerEstimate& m, SignalValues& v) {
    v[SIG("estimator_state")] = static_cast<uint8_t>(m.state);
    // An angle is wrapped, never clamped; NaN stays NaN (refused by the packer).
    v[SIG("theta_hat_rad")] =
        std::isfinite(m.theta_hat_rad) ? std::remainder(m.theta_hat_rad, 2 * std::numbers::pi) : m.theta_hat_rad;
    v[SIG("sigma_theta_rad")] = m.sigma_theta_rad;
    v[SIG("bias_hat_rad")] = m.bias_hat_rad;
    v[SIG("res_i_hat_ohm")] = m.res_i_hat_ohm;
  }
  static void from(const SignalValues& v, ControllerEstimate& m) {
    m.state = static_cast<EstimatorMode>(static_cast<uint8_t>(v[SIG("estimator_state")]));
    m.theta_hat_rad = v[SIG("theta_hat_rad")];
    m.sigma_theta_rad = v[SIG("sigma_theta_rad")];
    m.bias_hat_rad = v[SIG("bias_hat_rad")];
    m.res_i_hat_ohm = v[SIG("res_i_hat_ohm")];
  }
};
template <> struct Map<PlantElectrical> {
  static constexpr FrameId F = FrameId::PlantElectrical;
  static void to(const PlantElectrical& m, SignalValues& v) {
    v[SIG("sample_counter")] = m.sample_counter;
    v[SIG("current_A")] = m.current_A;
    v[SIG("emf_V")] = m.emf_V;
    v[SIG("setpoint_lost")] = m.setpoint_lost ? 1 : 0;
    v[SIG("open_circuit")] = m.open_circuit ? 1 : 0;
    v[SIG("fault_active")] = m.fault_active ? 1 : 0;
    v[SIG("res_clamped")] = m.res_clamped ? 1 : 0;
  }
  static void from(const SignalValues& v, PlantElectrical& m) {
    m.sample_counter = static_cast<uint8_t>(v[SIG("sample_counter")]);
    m.current_A = v[SIG("current_A")];
    m.emf_V = v[SIG("emf_V")];
    m.setpoint_lost = v[SIG("setpoint_lost")] != 0;
    m.open_circuit = v[SIG("open_circuit")] != 0;
    m.fault_active = v[SIG("fault_active")] != 0;
    m.res_clamped = v[SIG("res_clamped")] != 0;
  }
};
template <> struct Map<PlantActuator> {
  static constexpr FrameId F = FrameId::PlantActuator;
  static void to(const PlantActuator& m, SignalValues& v) {
    v[SIG("sample_counter")] = m.sample_counter;
    v[SIG("res_applied_ohm")] = m.res_applied_ohm;
    v[SIG("power_W")] = m.power_W;
  }
  static void from(const SignalValues& v, PlantActuator& m) {
    m.sample_counter = static_cast<uint8_t>(v[SIG("sample_counter")]);
    m.res_applied_ohm = v[SIG("res_applied_ohm")];
    m.power_W = v[SIG("power_W")];
  }
};
template <> struct Map<PlantThermal> {
  static constexpr FrameId F = FrameId::PlantThermal;
  static void to(const PlantThermal& m, SignalValues& v) {
    v[SIG("sample_counter")] = m.sample_counter;
    v[SIG("tether_K")] = m.tether_K;
    v[SIG("res_i_ohm")] = m.res_i_ohm;
    v[SIG("bank_K")] = m.bank_K;
    v[SIG("bank_power_W")] = m.bank_power_W;
    v[SIG("bank_derated")] = m.bank_derated ? 1 : 0;
  }
  static void from(const SignalValues& v, PlantThermal& m) {
    m.sample_counter = static_cast<uint8_t>(v[SIG("sample_counter")]);
    m.tether_K = v[SIG("tether_K")];
    m.res_i_ohm = v[SIG("res_i_ohm")];
    m.bank_K = v[SIG("bank_K")];
    m.bank_power_W = v[SIG("bank_power_W")];
    m.bank_derated = v[SIG("bank_derated")] != 0;
  }
};
template <> struct Map<ConfigDigest> {
  static constexpr FrameId F = FrameId::ConfigDigest;
  static void to(const ConfigDigest& m, SignalValues& v) {
    v[SIG("item_index")] = m.item_index;
    v[SIG("item_count")] = m.item_count;
    v[SIG("item_hash")] = m.item_hash;
  }
  static void from(const SignalValues& v, ConfigDigest& m) {
    m.item_index = static_cast<uint8_t>(v[SIG("item_index")]);
    m.item_count = static_cast<uint8_t>(v[SIG("item_count")]);
    m.item_hash = static_cast<uint32_t>(v[SIG("item_hash")]);
  }
};
template <> struct Map<Heartbeat> {
  static constexpr FrameId F = FrameId::HeartbeatController;  // all heartbeats share one layout
  static void to(const Heartbeat& m, SignalValues& v) {
    v[SIG("state")] = static_cast<uint8_t>(m.state);
    v[SIG("uptime_s")] = m.uptime_s;
  }
  static void from(const SignalValues& v, Heartbeat& m) {
    m.state = static_cast<NodeState>(static_cast<uint8_t>(v[SIG("state")]));
    m.uptime_s = static_cast<uint32_t>(v[SIG("uptime_s")]);
  }
};
#undef SIG

static_assert(frame_spec(FrameId::HeartbeatPlant).signals.data() == frame_spec(FrameId::HeartbeatController).signals.data() &&
              frame_spec(FrameId::HeartbeatOperator).signals.data() == frame_spec(FrameId::HeartbeatController).signals.data(),
              "heartbeats share one signal layout");

template <class M>
EncodeStatus encode_as(FrameId id, const M& msg, E2ESenderState& tx, ::can_frame& out) {
  SignalValues v{};
  Map<M>::to(msg, v);
  return pack_frame(frame_spec(id), v, tx, out);
}
template <class M>
DecodeStatus decode_as(FrameId id, const ::can_frame& in, E2EReceiverState& rx, M& msg) {
  SignalValues v{};
  const DecodeStatus st = unpack_frame(frame_spec(id), in, rx, v);
  if (accepted(st)) Map<M>::from(v, msg);
  return st;
}

template <class M> std::size_t unmapped_of() {
  constexpr FrameId F = Map<M>::F;
  SignalValues v;
  v.fill(std::numeric_limits<double>::quiet_NaN());
  Map<M>::to(M{}, v);
  std::size_t n = 0;
  for (std::size_t i = 0; i < frame_spec(F).signals.size(); ++i)
    if (std::isnan(v[i])) ++n;
  for (std::size_t i = frame_spec(F).signals.size(); i < v.size(); ++i)
    if (!std::isnan(v[i])) ++n;  // wrote past the frame's signals: also a mapping error
  return n;
}

}  // namespace

#define TETHER_CAN_DEFINE_CODEC(M)                                              \
  EncodeStatus encode(const M& msg, E2ESenderState& tx, ::can_frame& out) {     \
    return encode_as(FrameOf<M>::id, msg, tx, out);                             \
  }                                                                             \
  DecodeStatus decode(const ::can_frame& in, E2EReceiverState& rx, M& msg) {    \
    return decode_as(FrameOf<M>::id, in, rx, msg);                              \
  }
TETHER_CAN_DEFINE_CODEC(ResistorSetpoint)
TETHER_CAN_DEFINE_CODEC(SensorAngle)
TETHER_CAN_DEFINE_CODEC(SensorRate)
TETHER_CAN_DEFINE_CODEC(SensorTime)
TETHER_CAN_DEFINE_CODEC(SimStep)
TETHER_CAN_DEFINE_CODEC(OperatorCommand)
TETHER_CAN_DEFINE_CODEC(FaultInject)
TETHER_CAN_DEFINE_CODEC(ControllerStatus)
TETHER_CAN_DEFINE_CODEC(ControllerResistance)
TETHER_CAN_DEFINE_CODEC(ControllerLoop)
TETHER_CAN_DEFINE_CODEC(PlantElectrical)
TETHER_CAN_DEFINE_CODEC(PlantActuator)
TETHER_CAN_DEFINE_CODEC(PlantThermal)
TETHER_CAN_DEFINE_CODEC(ConfigDigest)
TETHER_CAN_DEFINE_CODEC(OperatorLaw)
TETHER_CAN_DEFINE_CODEC(ControllerEstimate)
#undef TETHER_CAN_DEFINE_CODEC

FrameId heartbeat_frame(Node n) {
  switch (n) {
    case Node::Controller: return FrameId::HeartbeatController;
    case Node::Plant: return FrameId::HeartbeatPlant;
    case Node::Operator: return FrameId::HeartbeatOperator;
  }
  return FrameId::HeartbeatController;
}

EncodeStatus encode(const Heartbeat& msg, E2ESenderState& tx, ::can_frame& out) {
  return encode_as(heartbeat_frame(msg.node), msg, tx, out);
}

DecodeStatus decode(const ::can_frame& in, E2EReceiverState& rx, Heartbeat& msg) {
  if (in.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) return DecodeStatus::NotClassic;
  const FrameSpec* f = find_frame(in.can_id & CAN_SFF_MASK);
  if (f == nullptr) return DecodeStatus::UnknownId;
  for (Node n : kAllNodes) {
    if (f->key != heartbeat_frame(n)) continue;
    const DecodeStatus st = decode_as(f->key, in, rx, msg);
    if (accepted(st)) msg.node = n;
    return st;
  }
  return DecodeStatus::WrongId;
}

std::size_t unmapped_signal_count(FrameId id) {
  switch (id) {
    case FrameId::ResistorSetpoint: return unmapped_of<ResistorSetpoint>();
    case FrameId::SensorAngle: return unmapped_of<SensorAngle>();
    case FrameId::SensorRate: return unmapped_of<SensorRate>();
    case FrameId::SensorTime: return unmapped_of<SensorTime>();
    case FrameId::SimStep: return unmapped_of<SimStep>();
    case FrameId::OperatorCommand: return unmapped_of<OperatorCommand>();
    case FrameId::OperatorLaw: return unmapped_of<OperatorLaw>();
    case FrameId::FaultInject: return unmapped_of<FaultInject>();
    case FrameId::ControllerStatus: return unmapped_of<ControllerStatus>();
    case FrameId::ControllerResistance: return unmapped_of<ControllerResistance>();
    case FrameId::ControllerLoop: return unmapped_of<ControllerLoop>();
    case FrameId::ControllerEstimate: return unmapped_of<ControllerEstimate>();
    case FrameId::PlantElectrical: return unmapped_of<PlantElectrical>();
    case FrameId::PlantActuator: return unmapped_of<PlantActuator>();
    case FrameId::PlantThermal: return unmapped_of<PlantThermal>();
    case FrameId::ConfigDigest: return unmapped_of<ConfigDigest>();
    case FrameId::HeartbeatController:
    case FrameId::HeartbeatPlant:
    case FrameId::HeartbeatOperator: return unmapped_of<Heartbeat>();
    case FrameId::Count: break;
  }
  return kMaxSignals;  // not a frame: report everything unmapped
}

std::string_view to_string(DecodeStatus s) {
  switch (s) {
    case DecodeStatus::Ok: return "OK";
    case DecodeStatus::OkSomeLost: return "OK_SOME_LOST";
    case DecodeStatus::OkInitial: return "OK_INITIAL";
    case DecodeStatus::Repeated: return "REPEATED";
    case DecodeStatus::WrongSequence: return "WRONG_SEQUENCE";
    case DecodeStatus::WrongCrc: return "WRONG_CRC";
    case DecodeStatus::WrongLength: return "WRONG_LENGTH";
    case DecodeStatus::UnknownId: return "UNKNOWN_ID";
    case DecodeStatus::WrongId: return "WRONG_ID";
    case DecodeStatus::NotClassic: return "NOT_CLASSIC";
    case DecodeStatus::OutOfRange: return "OUT_OF_RANGE";
    case DecodeStatus::Count: break;
  }
  return "?";
}

std::string_view to_string(EncodeStatus s) {
  switch (s) {
    case EncodeStatus::Ok: return "OK";
    case EncodeStatus::Clamped: return "CLAMPED";
    case EncodeStatus::NotANumber: return "NOT_A_NUMBER";
  }
  return "?";
}

}  // namespace tether::can
