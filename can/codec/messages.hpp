// Typed messages of the tether-hil CAN protocol and their encode/decode functions.
//
// One struct per catalogue frame (catalogue.hpp), physical units in the field names. The codec
// maps each field to the catalogue signal of the same name (compile-time lookup), scales it to
// an integer, packs it little-endian and protects the frame with E2E (e2e.hpp). Samples that do
// not fit one frame (sensor state, plant telemetry, controller status) are several frames that
// share a counter; assembler.hpp splits and joins them.
//
// Contracts:
//  - encode() never fails silently and never invokes UB: a value outside its signal's range
//    (including +-inf) is clamped to the range and the result is EncodeStatus::Clamped (the frame
//    is still produced and valid); a NaN anywhere refuses the whole frame
//    (EncodeStatus::NotANumber, `out` untouched, sender alive counter not advanced).
//    SensorAngle::theta_rad is wrapped to [-pi, pi] first (an angle is never clamped).
//  - decode() never throws and never reads past can_frame::len. It returns a DecodeStatus;
//    `msg` is written only when accepted(status). Checks, in order: classic data frame
//    (no EFF/RTR/ERR flag) -> NotClassic; identifier -> UnknownId / WrongId; exact DLC ->
//    WrongLength; E2E CRC -> WrongCrc; alive counter -> Repeated / WrongSequence (or OkSomeLost /
//    OkInitial, which are accepted); every raw value within its signal range -> OutOfRange.
//  - E2E state: the sender state (alive counter) lives with the sender, one per frame; the
//    receiver state lives with the receiver, one per frame. Timeouts are the caller's: when its
//    own deadline for a frame passes, it calls E2EReceiverState::timeout() (e2e.hpp).
#pragma once

#include <linux/can.h>

#include <cstdint>
#include <string_view>

#include "can/codec/catalogue.hpp"
#include "can/codec/e2e.hpp"

namespace tether::can {

// ---- enumerations carried on the wire ------------------------------------------------------
enum class ControllerMode : uint8_t { Boot = 0, Standby = 1, Hold = 2, Maneuver = 3, Safe = 4 };
enum class SaturationCode : uint8_t { None = 0, Low = 1, High = 2, OpenCircuit = 3 };
// The one set of printed names (CSV columns, logs, JSON, tether-cmd): lowercase, as the
// operator types them. nullptr for a value outside the enumeration (a wire value passed through).
constexpr const char* to_string(ControllerMode m) {
  switch (m) {
    case ControllerMode::Boot: return "boot";
    case ControllerMode::Standby: return "standby";
    case ControllerMode::Hold: return "hold";
    case ControllerMode::Maneuver: return "maneuver";
    case ControllerMode::Safe: return "safe";
  }
  return nullptr;
}
constexpr const char* to_string(SaturationCode s) {
  switch (s) {
    case SaturationCode::None: return "none";
    case SaturationCode::Low: return "low";
    case SaturationCode::High: return "high";
    case SaturationCode::OpenCircuit: return "open_circuit";
  }
  return nullptr;
}
// ControllerEstimate::state: what the controller's estimator is doing (firmware/controller.hpp,
// "The estimator"). FailedSafe: the sensor is isolated and the predicted uncertainty passed the
// coast bound, so the controller fell back to SAFE.
enum class EstimatorMode : uint8_t { Off = 0, Estimating = 1, Coasting = 2, FailedSafe = 3 };
constexpr const char* to_string(EstimatorMode m) {
  switch (m) {
    case EstimatorMode::Off: return "off";
    case EstimatorMode::Estimating: return "estimating";
    case EstimatorMode::Coasting: return "coasting";
    case EstimatorMode::FailedSafe: return "failed_safe";
  }
  return nullptr;
}
// OperatorLaw::law_request / ControllerStatus::law values.
enum class LawCode : uint8_t { Eq13 = 0, MinTime = 1 };
// FaultInject::fault_kind: the plant's fault-injection kinds (plant/plant_node.hpp says what each
// does). Kind All with enable = 0 clears every fault. Names as tether-fault takes them.
enum class FaultKind : uint8_t {
  All = 0,
  SensorStuckAt = 1,
  SensorStuckHold = 2,
  SensorBiasStep = 3,
  SensorNoiseBurst = 4,
  SensorNaN = 5,
  SensorOutOfRange = 6,
  SensorDropout = 7,
  ActuatorStuckAt = 8,
  ActuatorStuckOpen = 9,
  SensorDrift = 10,
};
inline constexpr uint8_t kFaultKindMax = 10;
struct FaultKindInfo {
  FaultKind kind;
  const char* name;  // tether-fault's argument
  const char* unit;  // of FaultInject::value; "" when the kind takes no value
  const char* what;
  constexpr bool takes_value() const { return unit[0] != '\0'; }  // kinds with a unit take a value
};
inline constexpr FaultKindInfo kFaultKinds[] = {
    {FaultKind::All, "all", "", "clear every fault (with --clear)"},
    {FaultKind::SensorStuckAt, "stuck", "rad", "sensor stuck at value"},
    {FaultKind::SensorStuckHold, "hold", "", "sensor stuck at its last healthy reading"},
    {FaultKind::SensorBiasStep, "bias", "rad", "sensor bias step of +value"},
    {FaultKind::SensorNoiseBurst, "noise", "rad", "sensor noise burst, sigma value on theta"},
    {FaultKind::SensorNaN, "nan", "", "sensor NaN (raw value outside the signal range)"},
    {FaultKind::SensorOutOfRange, "range", "rad", "sensor out of range: theta reads value (|value| > pi: invalid)"},
    {FaultKind::SensorDropout, "dropout", "", "sensor dropout: no sensor frames"},
    {FaultKind::ActuatorStuckAt, "res-stuck", "ohm", "resistor stuck at value"},
    {FaultKind::ActuatorStuckOpen, "res-open", "", "resistor stuck open circuit"},
    {FaultKind::SensorDrift, "drift", "rad/s", "sensor drift: theta reads + value * (time since onset)"},
};
static_assert(sizeof(kFaultKinds) / sizeof(kFaultKinds[0]) == kFaultKindMax + 1u);
// The lookups, every one derived from kFaultKinds (the one table: name, kind, unit, whether the
// kind takes a value); nullptr when nothing in the table matches.
constexpr const FaultKindInfo* fault_kind_info(FaultKind k) {
  for (const FaultKindInfo& i : kFaultKinds) {
    if (i.kind == k) return &i;
  }
  return nullptr;
}
// By tether-fault's name ("all" included; callers that refuse it check the kind).
constexpr const FaultKindInfo* fault_kind_named(std::string_view name) {
  for (const FaultKindInfo& i : kFaultKinds) {
    if (name == i.name) return &i;
  }
  return nullptr;
}
// By a FaultInject::fault_kind byte (a byte outside the enumeration: nullptr).
constexpr const FaultKindInfo* fault_kind_from_wire_byte(uint8_t wire) {
  for (const FaultKindInfo& i : kFaultKinds) {
    if (static_cast<uint8_t>(i.kind) == wire) return &i;
  }
  return nullptr;
}
constexpr bool fault_takes_value(FaultKind k) {
  const FaultKindInfo* i = fault_kind_info(k);
  return i != nullptr && i->takes_value();
}
constexpr const char* to_string(FaultKind k) {
  const FaultKindInfo* i = fault_kind_info(k);
  return i != nullptr ? i->name : nullptr;
}
// ControllerStatus::fault_flags bits (12-bit signal). The one definition: tether-fw's
// controller raises them (firmware/controller.hpp documents detection and latency), tether-cmd,
// the plant and the DBC read them. "SAFE" bits send the controller to SAFE; the others are
// advisory (reported and counted only).
enum ControllerFault : uint16_t {
  kCtlFaultStale = 1u << 0,      // SAFE: no healthy sensor sample for stale_cycles
  kCtlFaultInvalid = 1u << 1,    // SAFE: NaN / out-of-range reading
  kCtlFaultTime = 1u << 2,       // SAFE: sample time not increasing or jumping ahead
  kCtlFaultJump = 1u << 3,       // SAFE: angle inconsistent with the rates
  kCtlFaultE2e = 1u << 4,        // SAFE: sensor frame with a wrong CRC / length
  kCtlFaultHeartbeat = 1u << 5,  // SAFE: plant heartbeat lost or plant restarted
  kCtlFaultSequence = 1u << 6,   // advisory: repeated / out-of-sequence sensor frames
  kCtlFaultGuard = 1u << 7,      // advisory: output guard replaced a command
  kCtlFaultActuator = 1u << 8,   // SAFE: plant reports a resistance other than commanded
  kCtlFaultFrozen = 1u << 9,     // SAFE: sensor reading frozen while the rate says it moves
  kCtlFaultForeign = 1u << 10,   // advisory: frames on undefined high-priority ids (babbling node)
  kCtlFaultStall = 1u << 11,     // advisory: the controller process itself was stalled
};
inline constexpr int kControllerFaultBits = 12;
// CANopen NMT states used in Heartbeat::state.
enum class NodeState : uint8_t { BootUp = 0, Stopped = 4, Operational = 5, PreOperational = 127 };

// ---- one struct per frame ------------------------------------------------------------------
struct ResistorSetpoint {          // 0x100 controller -> plant
  bool open_circuit = false;
  double res_u_ohm = 0;            // [0, 100000], 0.001 Ohm steps
  uint16_t sample_counter = 0;     // SensorState::sample_counter it was computed from
};
struct SensorAngle {               // 0x110 plant -> controller
  uint16_t sample_counter = 0;
  double theta_rad = 0;            // wrapped to [-pi, pi], 1e-7 rad steps
};
struct SensorRate {                // 0x111
  uint16_t sample_counter = 0;
  double rate_rad_s = 0;           // [-0.13, 0.13], 1e-9 rad/s steps
};
struct SensorTime {                // 0x112
  uint16_t sample_counter = 0;
  double sim_time_s = 0;           // [0, 6.87e7], 1 ms steps
};
struct SimStep {                   // 0x120 operator/rig -> controller, plant
  uint32_t step_index = 0;
  double dt_s = 0;                 // [0, 1048.575], 1 ms steps
};
struct OperatorCommand {           // 0x200 operator -> controller
  ControllerMode mode_request = ControllerMode::Standby;
  double target_rad = 0;           // [-pi, pi], 1e-6 rad steps
  double wn_rad_s = 0;             // [0, 6.5535e-3], 1e-7 rad/s steps
  double zeta = 0;                 // [0, 10.23], 0.01 steps
};
struct OperatorLaw {               // 0x202 operator -> controller
  LawCode law = LawCode::Eq13;     // decode accepts 0..1 only (2..15: OUT_OF_RANGE)
  double target_rad = -3.14159265358979323846;  // [-pi, pi], 1e-6 rad; -pi: target unchanged
};
struct FaultInject {               // 0x210 operator -> plant
  bool enable = false;
  uint8_t fault_kind = 0;          // 0 = all kinds
  double value = 0;                // sent as float32 (about 7 significant digits)
};
struct ControllerStatus {          // 0x300 controller -> all
  ControllerMode mode = ControllerMode::Boot;  // decode accepts 0..7; unknown values pass through
  double target_rad = 0;           // [-pi, pi], 1e-7 rad
  SaturationCode saturation = SaturationCode::None;
  uint8_t cycle_counter = 0;       // pairs ControllerStatus/Resistance/Loop
  uint16_t fault_flags = 0;        // ControllerFault bits
  uint8_t law = 0;                 // 0 Eq. 13, 1 minimum-time plan (controller.law)
};
struct ControllerResistance {      // 0x301
  uint8_t cycle_counter = 0;
  double res_u_cmd_ohm = 0;        // [0, 100000], 0.01 Ohm
  double res_u_unclamped_ohm = 0;  // [-5e5, 5e5], 1 Ohm; inf/huge -> clamped (diagnostic only)
};
struct ControllerLoop {            // 0x302
  uint8_t cycle_counter = 0;
  uint32_t cycle_slips = 0;        // [0, 1048575]
  uint32_t worst_exec_us = 0;      // [0, 16777215]
};
struct ControllerEstimate {        // 0x303 controller -> all, with the status frames
  EstimatorMode state = EstimatorMode::Off;
  double theta_hat_rad = 0;        // wrapped to [-pi, pi], 1e-5 rad
  double sigma_theta_rad = 0;      // [0, 0.1022], 2e-4 rad (larger: clamped)
  double bias_hat_rad = 0;         // [-0.5, 0.5], 5e-4 rad
  double res_i_hat_ohm = 0;        // [0, 500], 0.5 Ohm
};
struct PlantElectrical {           // 0x400 plant -> all
  uint8_t sample_counter = 0;      // pairs PlantElectrical/PlantActuator
  double current_A = 0;            // [-52, 52], 1e-4 A
  double emf_V = 0;                // [-5000, 5000], 0.01 V
  bool setpoint_lost = false;
  bool open_circuit = false;
  bool fault_active = false;
  bool res_clamped = false;
};
struct PlantActuator {             // 0x401
  uint8_t sample_counter = 0;
  double res_applied_ohm = 0;      // [0, 100000], 0.01 Ohm
  double power_W = 0;              // [0, 50000], 0.05 W
};
struct PlantThermal {              // 0x404 plant -> all (thermal truth, common/thermal.hpp)
  uint8_t sample_counter = 0;      // the sample of PlantElectrical/PlantActuator
  double tether_K = 0;             // [0, 1023], 1 K
  double res_i_ohm = 0;            // [0, 204.75], 0.05 Ohm
  double bank_K = 0;               // [0, 1022], 2 K
  double bank_power_W = 0;         // [0, 4095], 1 W
  bool bank_derated = false;
};
struct ConfigDigest {              // 0x500 plant -> controller, one frame per shared value
  uint8_t item_index = 0;          // index in the sender's shared-value list
  uint8_t item_count = 0;          // length of that list
  uint32_t item_hash = 0;          // hash of the value's name and value (common/config_digest.hpp)
};
struct Heartbeat {                 // 0x700 + node_id, every node
  Node node = Node::Controller;    // selects the frame (0x710, 0x720, 0x730)
  NodeState state = NodeState::BootUp;  // decode accepts 0..127; unknown values pass through
  uint32_t uptime_s = 0;
};

// ---- samples that span several frames (split() here, joined by assembler.hpp) ----------------
struct SensorState {  // one sensor sample: SensorAngle + SensorRate + SensorTime
  uint16_t sample_counter = 0;
  double sim_time_s = 0;
  double theta_rad = 0;
  double rate_rad_s = 0;
};
struct PlantTelemetry {  // PlantElectrical + PlantActuator
  uint8_t sample_counter = 0;
  double current_A = 0, emf_V = 0, power_W = 0, res_applied_ohm = 0;
  bool setpoint_lost = false, open_circuit = false, fault_active = false, res_clamped = false;
};
struct ControllerReport {  // ControllerStatus + ControllerResistance + ControllerLoop
  uint8_t cycle_counter = 0;
  ControllerMode mode = ControllerMode::Boot;
  double target_rad = 0;
  SaturationCode saturation = SaturationCode::None;
  uint16_t fault_flags = 0;
  double res_u_cmd_ohm = 0, res_u_unclamped_ohm = 0;
  uint32_t cycle_slips = 0, worst_exec_us = 0;
  uint8_t law = 0;
};

struct SensorFrames { SensorAngle angle; SensorRate rate; SensorTime time; };
struct TelemetryFrames { PlantElectrical electrical; PlantActuator actuator; };
struct ReportFrames { ControllerStatus status; ControllerResistance resistance; ControllerLoop loop; };

SensorFrames split(const SensorState& s);
TelemetryFrames split(const PlantTelemetry& t);
ReportFrames split(const ControllerReport& r);

// ---- statuses --------------------------------------------------------------------------------
enum class EncodeStatus : uint8_t {
  Ok,
  Clamped,     // at least one value was outside its range and was clamped; frame valid
  NotANumber,  // a NaN was given: no frame produced
};

enum class DecodeStatus : uint8_t {
  Ok,             // accepted
  OkSomeLost,     // accepted; E2E saw lost frames in between
  OkInitial,      // accepted; first frame after start, timeout or resync (E2E INITIAL)
  Repeated,       // rejected: same alive counter as the last accepted frame
  WrongSequence,  // rejected: alive counter jumped more than max_delta_counter
  WrongCrc,       // rejected: CRC mismatch
  WrongLength,    // rejected: DLC differs from the catalogue
  UnknownId,      // rejected: identifier not in the catalogue
  WrongId,        // rejected: typed decoder given another frame's identifier
  NotClassic,     // rejected: extended id, remote or error frame
  OutOfRange,     // rejected: a raw value outside its signal range (or float NaN/inf)
  Count
};
inline constexpr std::size_t kDecodeStatusCount = static_cast<std::size_t>(DecodeStatus::Count);

constexpr bool accepted(DecodeStatus s) {
  return s == DecodeStatus::Ok || s == DecodeStatus::OkSomeLost || s == DecodeStatus::OkInitial;
}
std::string_view to_string(DecodeStatus s);
std::string_view to_string(EncodeStatus s);

// ---- typed codec -----------------------------------------------------------------------------
// For every message type M above:
//   EncodeStatus encode(const M& msg, E2ESenderState& tx, ::can_frame& out);
//   DecodeStatus decode(const ::can_frame& in, E2EReceiverState& rx, M& msg);
// Heartbeat: the frame is chosen by msg.node on encode and written into msg.node on decode;
// pass the E2E state of that node's heartbeat frame.
#define TETHER_CAN_DECLARE_CODEC(M)                                          \
  EncodeStatus encode(const M& msg, E2ESenderState& tx, ::can_frame& out); \
  DecodeStatus decode(const ::can_frame& in, E2EReceiverState& rx, M& msg);
TETHER_CAN_DECLARE_CODEC(ResistorSetpoint)
TETHER_CAN_DECLARE_CODEC(SensorAngle)
TETHER_CAN_DECLARE_CODEC(SensorRate)
TETHER_CAN_DECLARE_CODEC(SensorTime)
TETHER_CAN_DECLARE_CODEC(SimStep)
TETHER_CAN_DECLARE_CODEC(OperatorCommand)
TETHER_CAN_DECLARE_CODEC(OperatorLaw)
TETHER_CAN_DECLARE_CODEC(FaultInject)
TETHER_CAN_DECLARE_CODEC(ControllerStatus)
TETHER_CAN_DECLARE_CODEC(ControllerResistance)
TETHER_CAN_DECLARE_CODEC(ControllerLoop)
TETHER_CAN_DECLARE_CODEC(ControllerEstimate)
TETHER_CAN_DECLARE_CODEC(PlantElectrical)
TETHER_CAN_DECLARE_CODEC(PlantActuator)
TETHER_CAN_DECLARE_CODEC(PlantThermal)
TETHER_CAN_DECLARE_CODEC(ConfigDigest)
TETHER_CAN_DECLARE_CODEC(Heartbeat)
#undef TETHER_CAN_DECLARE_CODEC

// The catalogue frame a message type lives in (Heartbeat: depends on the node).
template <class M> struct FrameOf;
template <> struct FrameOf<ResistorSetpoint> { static constexpr FrameId id = FrameId::ResistorSetpoint; };
template <> struct FrameOf<SensorAngle> { static constexpr FrameId id = FrameId::SensorAngle; };
template <> struct FrameOf<SensorRate> { static constexpr FrameId id = FrameId::SensorRate; };
template <> struct FrameOf<SensorTime> { static constexpr FrameId id = FrameId::SensorTime; };
template <> struct FrameOf<SimStep> { static constexpr FrameId id = FrameId::SimStep; };
template <> struct FrameOf<OperatorCommand> { static constexpr FrameId id = FrameId::OperatorCommand; };
template <> struct FrameOf<FaultInject> { static constexpr FrameId id = FrameId::FaultInject; };
template <> struct FrameOf<ControllerStatus> { static constexpr FrameId id = FrameId::ControllerStatus; };
template <> struct FrameOf<ControllerResistance> { static constexpr FrameId id = FrameId::ControllerResistance; };
template <> struct FrameOf<ControllerLoop> { static constexpr FrameId id = FrameId::ControllerLoop; };
template <> struct FrameOf<PlantElectrical> { static constexpr FrameId id = FrameId::PlantElectrical; };
template <> struct FrameOf<PlantActuator> { static constexpr FrameId id = FrameId::PlantActuator; };
template <> struct FrameOf<PlantThermal> { static constexpr FrameId id = FrameId::PlantThermal; };
template <> struct FrameOf<ConfigDigest> { static constexpr FrameId id = FrameId::ConfigDigest; };
template <> struct FrameOf<OperatorLaw> { static constexpr FrameId id = FrameId::OperatorLaw; };
template <> struct FrameOf<ControllerEstimate> { static constexpr FrameId id = FrameId::ControllerEstimate; };

FrameId heartbeat_frame(Node n);

}  // namespace tether::can
