// The tether-hil CAN frame catalogue: THE one table that defines every frame on the bus.
//
// Encoder, decoder, DBC generator (can/tether.dbc) and the tests all derive from kCatalogue
// below; nothing else in the project knows a bit position or a scale factor.
//
// Wire conventions (classic CAN 2.0A, 11-bit identifiers, at most 8 data bytes):
//  - Bit numbering: bit b of the payload is bit (b % 8) of byte (b / 8). A signal's start_bit is
//    the position of its least significant bit; all signals are little-endian ("Intel", DBC
//    `@1`). Multi-byte signals continue in the next byte.
//  - Scaling: physical = raw * factor + offset; raw is an unsigned or two's-complement integer of
//    bit_length bits, or (kind Float32) the IEEE-754 binary32 bit pattern of the value.
//  - Range: every signal has a closed physical range [min, max]. The raw range is the steps inside
//    it (a limit that is not a multiple of the step, like pi, loses less than one step), so a
//    decoded value always lies in [min, max]. Encode clamps to the range and reports it; decode
//    refuses a raw value outside the raw range (OUT_OF_RANGE).
//  - E2E (AUTOSAR E2E Profile 1 style, see e2e.hpp) on every frame with e2e = true: byte 0 is the
//    CRC-8 SAE J1850 over the 16-bit data_id (low byte, then high byte: DATAID_BOTH) followed by
//    payload bytes 1..dlc-1; bits 8..11 carry the 4-bit alive counter. Payload signals never use
//    bits 0..11 of an E2E frame (checked at compile time).
//  - Identifiers follow criticality (lower id wins arbitration): resistor setpoint and sensor
//    state lowest, then lockstep step and operator/fault commands, then controller status, then
//    plant telemetry, then the plant's configuration digest; heartbeats CANopen-style at 0x700 + node id.
//  - A physical quantity that does not fit one frame is split into several frames that share a
//    sample/cycle counter signal, so the receiver can pair them (see assembler.hpp).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <span>
#include <string_view>

namespace tether::can {

// Node identifiers (CANopen-style node ids; heartbeat id = 0x700 + node id).
enum class Node : uint8_t { Controller = 0x10, Plant = 0x20, Operator = 0x30 };
inline constexpr std::array<Node, 3> kAllNodes{Node::Controller, Node::Plant, Node::Operator};
constexpr std::string_view node_name(Node n) {
  switch (n) {
    case Node::Controller: return "Controller";
    case Node::Plant: return "Plant";
    case Node::Operator: return "Operator";
  }
  return "?";
}
constexpr uint8_t node_bit(Node n) {
  return n == Node::Controller ? 1u : n == Node::Plant ? 2u : 4u;
}

enum class SignalKind : uint8_t { Unsigned, Signed, Float32 };

struct SignalSpec {
  std::string_view name;
  uint8_t start_bit;   // LSB position, little-endian
  uint8_t bit_length;  // 1..64 (Float32: exactly 32)
  SignalKind kind;
  double factor;       // physical per raw step (Float32: 1)
  double offset;
  double min;          // physical range, closed
  double max;
  std::string_view unit;
  std::string_view comment;
};

// Index of every frame in kCatalogue (kCatalogue[i].key == FrameId(i), checked below).
enum class FrameId : uint8_t {
  ResistorSetpoint,
  SensorAngle,
  SensorRate,
  SensorTime,
  SimStep,
  OperatorCommand,
  OperatorLaw,
  FaultInject,
  ControllerStatus,
  ControllerResistance,
  ControllerLoop,
  ControllerEstimate,
  PlantElectrical,
  PlantActuator,
  PlantThermal,
  ConfigDigest,
  HeartbeatController,
  HeartbeatPlant,
  HeartbeatOperator,
  Count
};
inline constexpr std::size_t kFrameCount = static_cast<std::size_t>(FrameId::Count);

struct FrameSpec {
  FrameId key;
  std::string_view name;
  uint16_t can_id;        // 11-bit
  uint8_t dlc;            // exact data length; any other length is WRONG_LENGTH
  Node sender;
  uint8_t receivers;      // bit set of node_bit()
  uint32_t cycle_ms;      // nominal period; 0 = event-driven. Rig time may be accelerated.
  bool e2e;               // CRC byte 0 + alive counter bits 8..11
  uint16_t data_id;       // E2E data ID (DATAID_BOTH: low byte, high byte into the CRC)
  std::span<const SignalSpec> signals;  // payload signals (E2E fields not listed)
  std::string_view comment;
};

inline constexpr uint8_t kCrcStartBit = 0, kCrcBits = 8, kAliveStartBit = 8, kAliveBits = 4;
inline constexpr uint8_t kMaxDlc = 8;

namespace detail {
inline constexpr double kPi = std::numbers::pi;
using enum SignalKind;
constexpr uint8_t rx(Node a) { return node_bit(a); }
constexpr uint8_t rx(Node a, Node b) { return static_cast<uint8_t>(node_bit(a) | node_bit(b)); }

inline constexpr SignalSpec kResistorSetpoint[] = {
    {"open_circuit", 12, 1, Unsigned, 1, 0, 0, 1, "", "1: open the tether circuit (no current), res_u ignored"},
    {"res_u_ohm", 16, 27, Unsigned, 0.001, 0, 0, 100000, "Ohm", "commanded control resistance Res_u"},
    {"sample_counter", 48, 16, Unsigned, 1, 0, 0, 65535, "", "sensor sample this setpoint was computed from"},
};
inline constexpr SignalSpec kSensorAngle[] = {
    {"sample_counter", 16, 16, Unsigned, 1, 0, 0, 65535, "", "pairs SensorAngle, SensorRate, SensorTime of one sample"},
    {"theta_rad", 32, 26, Signed, 1e-7, 0, -kPi, kPi, "rad", "libration angle theta2, wrapped to [-pi, pi]"},
};
inline constexpr SignalSpec kSensorRate[] = {
    {"sample_counter", 16, 16, Unsigned, 1, 0, 0, 65535, "", "pairs SensorAngle, SensorRate, SensorTime of one sample"},
    {"rate_rad_s", 32, 28, Signed, 1e-9, 0, -0.13, 0.13, "rad/s", "libration rate theta2-dot"},
};
inline constexpr SignalSpec kSensorTime[] = {
    {"sample_counter", 12, 16, Unsigned, 1, 0, 0, 65535, "", "pairs SensorAngle, SensorRate, SensorTime of one sample"},
    {"sim_time_s", 28, 36, Unsigned, 0.001, 0, 0, 68719476.735, "s", "simulation time of the sample"},
};
inline constexpr SignalSpec kSimStep[] = {
    {"step_index", 12, 32, Unsigned, 1, 0, 0, 4294967295.0, "", "lockstep step to execute"},
    {"dt_s", 44, 20, Unsigned, 0.001, 0, 0, 1048.575, "s", "simulation time step"},
};
inline constexpr SignalSpec kOperatorCommand[] = {
    {"mode_request", 12, 3, Unsigned, 1, 0, 0, 7, "", "requested ControllerMode"},
    {"target_rad", 15, 23, Signed, 1e-6, 0, -kPi, kPi, "rad", "target equilibrium angle theta2f"},
    {"wn_rad_s", 38, 16, Unsigned, 1e-7, 0, 0, 0.0065535, "rad/s", "closed-loop natural frequency (Eq. 15)"},
    {"zeta", 54, 10, Unsigned, 0.01, 0, 0, 10.23, "", "closed-loop damping ratio (Eq. 15)"},
};
// The law of the next maneuvers (OperatorCommand has no free bits); target_rad = -pi (never a
// valid target) leaves the target unchanged, any other value sets it with the law, atomically.
inline constexpr SignalSpec kOperatorLaw[] = {
    {"law_request", 12, 4, Unsigned, 1, 0, 0, 1, "", "law in MANEUVER: 0 Eq. 13, 1 minimum-time plan (2..15 refused)"},
    {"target_rad", 16, 23, Signed, 1e-6, 0, -kPi, kPi, "rad", "target theta2f with the law; -pi: target unchanged"},
};
inline constexpr SignalSpec kFaultInject[] = {
    {"fault_enable", 12, 1, Unsigned, 1, 0, 0, 1, "", "1: activate fault_kind, 0: clear it"},
    {"fault_kind", 16, 8, Unsigned, 1, 0, 0, 255, "", "fault kind (0: all faults)"},
    {"fault_param", 24, 32, Float32, 1, 0, -3.0e38, 3.0e38, "", "fault parameter, unit per kind"},
};
inline constexpr SignalSpec kControllerStatus[] = {
    {"mode", 12, 3, Unsigned, 1, 0, 0, 7, "", "ControllerMode"},
    {"law", 15, 1, Unsigned, 1, 0, 0, 1, "", "law in MANEUVER: 0 Eq. 13, 1 minimum-time plan"},
    {"target_rad", 16, 26, Signed, 1e-7, 0, -kPi, kPi, "rad", "active target angle theta2f"},
    {"saturation", 42, 2, Unsigned, 1, 0, 0, 3, "", "0 none, 1 low, 2 high, 3 open circuit"},
    {"cycle_counter", 44, 8, Unsigned, 1, 0, 0, 255, "", "pairs the three controller status frames"},
    {"fault_flags", 52, 12, Unsigned, 1, 0, 0, 4095, "", "bit set, see ControllerFault"},
};
inline constexpr SignalSpec kControllerResistance[] = {
    {"cycle_counter", 12, 8, Unsigned, 1, 0, 0, 255, "", "pairs the three controller status frames"},
    {"res_u_cmd_ohm", 20, 24, Unsigned, 0.01, 0, 0, 100000, "Ohm", "commanded Res_u after clamping"},
    {"res_u_unclamped_ohm", 44, 20, Signed, 1, 0, -500000, 500000, "Ohm", "Eq. 13 before clamping (clamped to the signal range)"},
};
inline constexpr SignalSpec kControllerLoop[] = {
    {"cycle_counter", 12, 8, Unsigned, 1, 0, 0, 255, "", "pairs the three controller status frames"},
    {"cycle_slips", 20, 20, Unsigned, 1, 0, 0, 1048575, "", "control cycles that missed their deadline"},
    {"worst_exec_us", 40, 24, Unsigned, 1, 0, 0, 16777215, "us", "worst execution time of one cycle"},
};
// The controller's state estimate (firmware/estimator.hpp); all 0 while the estimator is off.
// Operator display resolution: the summaries and the CSV carry full precision.
inline constexpr SignalSpec kControllerEstimate[] = {
    {"estimator_state", 12, 2, Unsigned, 1, 0, 0, 3, "", "0 off, 1 estimating, 2 coasting on the prediction, 3 coasting ran out: SAFE"},
    {"theta_hat_rad", 14, 20, Signed, 1e-5, 0, -kPi, kPi, "rad", "theta2 estimate (sensor bias removed), wrapped to [-pi, pi]"},
    {"sigma_theta_rad", 34, 9, Unsigned, 2e-4, 0, 0, 0.1022, "rad", "1-sigma of the theta2 estimate (larger: clamped to the range)"},
    {"bias_hat_rad", 43, 11, Signed, 5e-4, 0, -0.5, 0.5, "rad", "estimated angle sensor bias"},
    {"res_i_hat_ohm", 54, 10, Unsigned, 0.5, 0, 0, 500, "Ohm", "estimated tether resistance Res_i"},
};
inline constexpr SignalSpec kPlantElectrical[] = {
    {"sample_counter", 12, 8, Unsigned, 1, 0, 0, 255, "", "pairs PlantElectrical and PlantActuator"},
    {"current_A", 20, 20, Signed, 1e-4, 0, -52, 52, "A", "tether current I"},
    {"emf_V", 40, 20, Signed, 0.01, 0, -5000, 5000, "V", "motional emf"},
    {"setpoint_lost", 60, 1, Unsigned, 1, 0, 0, 1, "", "no valid setpoint within actuator.setpoint_timeout_s"},
    {"open_circuit", 61, 1, Unsigned, 1, 0, 0, 1, "", "circuit open"},
    {"fault_active", 62, 1, Unsigned, 1, 0, 0, 1, "", "an injected fault is active"},
    {"res_clamped", 63, 1, Unsigned, 1, 0, 0, 1, "", "setpoint outside the actuator range, clamped"},
};
inline constexpr SignalSpec kPlantActuator[] = {
    {"sample_counter", 12, 8, Unsigned, 1, 0, 0, 255, "", "pairs PlantElectrical and PlantActuator"},
    {"res_applied_ohm", 20, 24, Unsigned, 0.01, 0, 0, 100000, "Ohm", "control resistance actually applied"},
    {"power_W", 44, 20, Unsigned, 0.05, 0, 0, 50000, "W", "dissipated power I^2 (Res_i + Res_u)"},
};
// Truth-plant effects 4 and 6 (common/thermal.hpp); the fixed Res_i and the initial
// temperatures while they are off.
inline constexpr SignalSpec kPlantThermal[] = {
    {"sample_counter", 12, 8, Unsigned, 1, 0, 0, 255, "", "pairs PlantElectrical, PlantActuator and PlantThermal"},
    {"tether_K", 20, 10, Unsigned, 1, 0, 0, 1023, "K", "lumped tether temperature"},
    {"res_i_ohm", 30, 12, Unsigned, 0.05, 0, 0, 204.75, "Ohm", "tether resistance Res_i(T)"},
    {"bank_K", 42, 9, Unsigned, 2, 0, 0, 1022, "K", "lumped resistor-bank temperature"},
    {"bank_power_W", 51, 12, Unsigned, 1, 0, 0, 4095, "W", "power in the control resistor I^2 Res_u"},
    {"bank_derated", 63, 1, Unsigned, 1, 0, 0, 1, "", "the hot bank raised the applied resistance (power derating)"},
};
inline constexpr SignalSpec kConfigDigest[] = {
    {"item_index", 12, 8, Unsigned, 1, 0, 0, 255, "", "index of the shared value in the sender's list (common/config_digest.hpp)"},
    {"item_count", 20, 8, Unsigned, 1, 0, 0, 255, "", "number of shared values in the sender's list"},
    {"item_hash", 28, 32, Unsigned, 1, 0, 0, 4294967295.0, "", "32-bit hash of the value's name and value"},
};
inline constexpr SignalSpec kHeartbeat[] = {
    {"state", 16, 8, Unsigned, 1, 0, 0, 127, "", "CANopen NMT state: 0 boot-up, 4 stopped, 5 operational, 127 pre-operational"},
    {"uptime_s", 24, 32, Unsigned, 1, 0, 0, 4294967295.0, "s", "seconds since the node started (a restart shows as a drop)"},
};

using N = Node;
inline constexpr uint8_t kAllRx = static_cast<uint8_t>(7);
}  // namespace detail

// clang-format off
inline constexpr std::array<FrameSpec, kFrameCount> kCatalogue{{
  {FrameId::ResistorSetpoint,     "ResistorSetpoint",     0x100, 8, Node::Controller, detail::rx(Node::Plant),                  1000, true, 0xE100, detail::kResistorSetpoint,     "control resistor command, controller -> plant"},
  {FrameId::SensorAngle,          "SensorAngle",          0x110, 8, Node::Plant,      detail::rx(Node::Controller),             1000, true, 0xE110, detail::kSensorAngle,          "sensor sample part 1: theta2"},
  {FrameId::SensorRate,           "SensorRate",           0x111, 8, Node::Plant,      detail::rx(Node::Controller),             1000, true, 0xE111, detail::kSensorRate,           "sensor sample part 2: theta2-dot"},
  {FrameId::SensorTime,           "SensorTime",           0x112, 8, Node::Plant,      detail::rx(Node::Controller),             1000, true, 0xE112, detail::kSensorTime,           "sensor sample part 3: simulation time"},
  {FrameId::SimStep,              "SimStep",              0x120, 8, Node::Operator,   detail::rx(Node::Controller, Node::Plant), 0,   true, 0xE120, detail::kSimStep,              "lockstep: execute one simulation step"},
  {FrameId::OperatorCommand,      "OperatorCommand",      0x200, 8, Node::Operator,   detail::rx(Node::Controller),             0,    true, 0xE200, detail::kOperatorCommand,      "operator command: mode, target, gains"},
  {FrameId::OperatorLaw,          "OperatorLaw",          0x202, 8, Node::Operator,   detail::rx(Node::Controller),             0,    true, 0xE202, detail::kOperatorLaw,          "operator command: law of the next maneuvers (with an optional new target)"},
  {FrameId::FaultInject,          "FaultInject",          0x210, 8, Node::Operator,   detail::rx(Node::Plant),                  0,    true, 0xE210, detail::kFaultInject,          "fault-injection command to the plant"},
  {FrameId::ControllerStatus,     "ControllerStatus",     0x300, 8, Node::Controller, detail::kAllRx,                           1000, true, 0xE300, detail::kControllerStatus,     "controller status part 1: mode, target, saturation, faults"},
  {FrameId::ControllerResistance, "ControllerResistance", 0x301, 8, Node::Controller, detail::kAllRx,                           1000, true, 0xE301, detail::kControllerResistance, "controller status part 2: commanded and unclamped Res_u"},
  {FrameId::ControllerLoop,       "ControllerLoop",       0x302, 8, Node::Controller, detail::kAllRx,                           1000, true, 0xE302, detail::kControllerLoop,       "controller status part 3: loop statistics"},
  {FrameId::ControllerEstimate,   "ControllerEstimate",   0x303, 8, Node::Controller, detail::kAllRx,                           1000, true, 0xE303, detail::kControllerEstimate,   "controller status part 4: state estimate, its 1-sigma, sensor bias, Res_i, estimator state"},
  {FrameId::PlantElectrical,      "PlantElectrical",      0x400, 8, Node::Plant,      detail::kAllRx,                           1000, true, 0xE400, detail::kPlantElectrical,      "plant telemetry part 1: current, emf, flags"},
  {FrameId::PlantActuator,        "PlantActuator",        0x401, 8, Node::Plant,      detail::kAllRx,                           1000, true, 0xE401, detail::kPlantActuator,        "plant telemetry part 2: applied resistance, power"},
  {FrameId::PlantThermal,         "PlantThermal",         0x404, 8, Node::Plant,      detail::kAllRx,                           1000, true, 0xE404, detail::kPlantThermal,         "plant telemetry part 3: thermal truth (tether and bank temperature, Res_i, bank power)"},
  {FrameId::ConfigDigest,         "ConfigDigest",         0x500, 8, Node::Plant,      detail::rx(Node::Controller),             1000, true, 0xE500, detail::kConfigDigest,         "configuration digest: one frame per shared value, at start and with every heartbeat"},
  {FrameId::HeartbeatController,  "HeartbeatController",  0x710, 8, Node::Controller, detail::kAllRx,                           1000, true, 0xE710, detail::kHeartbeat,            "heartbeat of node 0x10"},
  {FrameId::HeartbeatPlant,       "HeartbeatPlant",       0x720, 8, Node::Plant,      detail::kAllRx,                           1000, true, 0xE720, detail::kHeartbeat,            "heartbeat of node 0x20"},
  {FrameId::HeartbeatOperator,    "HeartbeatOperator",    0x730, 8, Node::Operator,   detail::kAllRx,                           1000, true, 0xE730, detail::kHeartbeat,            "heartbeat of node 0x30"},
}};
// clang-format on

inline constexpr uint16_t kHeartbeatBaseId = 0x700;

constexpr const FrameSpec& frame_spec(FrameId id) { return kCatalogue[static_cast<std::size_t>(id)]; }

// Index in kCatalogue of an 11-bit identifier, or -1.
constexpr int frame_index(uint32_t can_id) {
  for (std::size_t i = 0; i < kFrameCount; ++i)
    if (kCatalogue[i].can_id == can_id) return static_cast<int>(i);
  return -1;
}
// The catalogue entry for an 11-bit identifier, or nullptr.
constexpr const FrameSpec* find_frame(uint32_t can_id) {
  const int i = frame_index(can_id);
  return i < 0 ? nullptr : &kCatalogue[static_cast<std::size_t>(i)];
}

// Index of signal `name` in frame `id`. Used in constant expressions by the typed codec, so a
// misspelt name is a compile error (the throw is never evaluated at run time).
consteval std::size_t signal_index(FrameId id, std::string_view name) {
  const auto& sigs = frame_spec(id).signals;
  for (std::size_t i = 0; i < sigs.size(); ++i)
    if (sigs[i].name == name) return i;
  throw "signal name not in the catalogue";
}

inline constexpr std::size_t kMaxSignals = 8;

// Compile-time validation of the table: ordering, ids, lengths, overlaps, ranges.
namespace detail {
constexpr bool signal_ok(const FrameSpec& f, const SignalSpec& s) {
  if (s.bit_length < 1 || s.bit_length > 64) return false;
  if (s.kind == SignalKind::Float32 && (s.bit_length != 32 || s.factor != 1 || s.offset != 0)) return false;
  if (s.start_bit + s.bit_length > f.dlc * 8) return false;
  if (f.e2e && s.start_bit < kAliveStartBit + kAliveBits) return false;
  if (!(s.factor > 0) || !(s.min <= s.max)) return false;
  return true;
}
constexpr bool no_overlap(const FrameSpec& f) {
  uint64_t used = f.e2e ? 0xFFFull : 0;
  for (const auto& s : f.signals) {
    uint64_t m = (s.bit_length == 64 ? ~0ull : ((1ull << s.bit_length) - 1)) << s.start_bit;
    if (used & m) return false;
    used |= m;
  }
  return true;
}
constexpr bool catalogue_ok() {
  for (std::size_t i = 0; i < kFrameCount; ++i) {
    const auto& f = kCatalogue[i];
    if (static_cast<std::size_t>(f.key) != i) return false;
    if (f.can_id > 0x7FF || f.dlc > kMaxDlc || f.dlc == 0) return false;
    if (f.signals.size() > kMaxSignals) return false;
    if (i > 0 && kCatalogue[i - 1].can_id >= f.can_id) return false;  // sorted by id
    for (std::size_t j = 0; j < i; ++j)
      if (kCatalogue[j].data_id == f.data_id) return false;
    for (const auto& s : f.signals)
      if (!signal_ok(f, s)) return false;
    if (!no_overlap(f)) return false;
  }
  for (Node n : kAllNodes) {  // heartbeat of node n at 0x700 + n, sent by n
    const int hb = frame_index(kHeartbeatBaseId + static_cast<uint16_t>(n));
    if (hb < 0 || kCatalogue[static_cast<std::size_t>(hb)].sender != n) return false;
  }
  return true;
}
}  // namespace detail
static_assert(detail::catalogue_ok(), "frame catalogue inconsistent");

}  // namespace tether::can
