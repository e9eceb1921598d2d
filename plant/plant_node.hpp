// PlantNode: the plant emulator's CAN behaviour (docs/rig.md) as a pure state machine.
//
// Inputs are received frames and the caller's monotonic wall time (ns); outputs are frames in
// outbox() (the caller sends them, in order, and clears the box) and telemetry rows in rows().
// Nothing here reads a clock, sleeps or touches a socket, so the real-time and lockstep rules
// are unit-tested with plain function calls (and end to end over the mem: bus).
//
// Frames in (kConsumedFrames, decoded by the codec's can::Receiver: E2E checked; a rejected
// frame is counted by DecodeStatus per frame and never acted upon):
//   ResistorSetpoint 0x100 -> Plant::command at the plant's current simulation time;
//   SimStep 0x120 (lockstep only; counted and ignored in real time);
//   FaultInject 0x210 -> fault hooks (kinds below);
//   ControllerStatus/Resistance/Loop 0x300-0x302 -> joined by their cycle counter
//     (can::ReportAssembler); each complete report is remembered for progress and summary;
//   HeartbeatController 0x710 -> remembered (uptime, restarts counted); a BootUp one is
//     answered with the configuration digest;
//   anything else -> counted as not_for_us.
// Frames out (encoded by the codec's can::Sender, one alive counter per frame): per sensor
// sample SensorAngle, SensorRate, SensorTime (16-bit sample counter) and PlantElectrical,
// PlantActuator, PlantThermal (8-bit counter); HeartbeatPlant every heartbeat_period_ns of WALL time (BootUp
// once at the first tick, then Operational), each followed by the configuration digest: one
// ConfigDigest 0x500 per entry of kSharedValues (common/config_digest.hpp), hashed from the
// plant's parameters and NodeConfig::lockstep, so the controller can refuse a mismatch; the
// digest also answers a controller's BootUp heartbeat at once (once per boot-up).
// receive_filters() are the bus filters of kConsumedFrames (the program installs them).
// Authentication (can/codec/secoc.hpp), when NodeConfig::keys holds keys: ResistorSetpoint,
// SimStep and FaultInject are verified before the codec sees them (each held until its
// authenticator; rejections counted in auth_counters(), the frame then has no effect);
// auth_receive_filters() are the authenticators' filters. Every frame the plant sends that the
// controller acts on (kSignedFrames: SensorAngle, SensorRate, SensorTime, PlantElectrical,
// PlantActuator, ConfigDigest, HeartbeatPlant) is followed in the outbox by its authenticator
// (a fault hook's raw value is signed as sent). The freshness clock is wall_ns +
// NodeConfig::freshness_offset_ns, wall_ns the newest time given to tick() or on_frame().
// Without keys every frame is used and sent as before.
//
// A published sample is its telemetry (PlantElectrical, PlantActuator, PlantThermal) FOLLOWED by
// its three sensor frames: on an ordered bus a controller that holds the complete sensor sample
// also holds that sample's actuator report, however the frames were grouped on the way (a
// gateway or a descheduled process delivers them in other bursts), so which cycle sees the
// report never depends on timing, and lockstep results do not either. The telemetry is the
// sample instant's (its row): the resistor that acted over the step ending there; a setpoint
// that arrived after the instant but before the publication (real-time catch-up, below) acts
// from the instant on and is in the next sample's report.
// Real time (lockstep = false): at tick(wall_ns) the simulation target is
//   time_scale * (wall_ns - wall at the first tick) / 1e9,
// the plant integrates in whole plant.step_s steps up to it (stopping exactly at sensor
// instants k * sensor.period_s) and publishes sample k at each instant it passes. When one tick
// passes several instants (the process was stopped, or the host is slow) the physics still runs
// through all of them, each gets a telemetry row (published = false), but only the newest is put
// on the bus (samples_skipped counts the others): a frozen plant process therefore behaves like
// a plant whose sensor output froze, and its state stays physically continuous.
// Arrival times (real time): on_frame(f, wall_ns, rx_wall_ns) is given the frame's arrival time
// (the kernel receive timestamp, on the caller's wall clock, <= wall_ns). Before the frame acts,
// the simulation is advanced as tick() would have done at that instant: to
//   t_rx = time_scale * (rx_wall_ns - wall at the first tick) / 1e9
// in whole plant.step_s steps (stopping at sensor instants), so a frame acts from the start of
// the plant step in which it arrived, as one received on time does. A frame that arrived before
// the plant's current time acts at the current time (the plant never steps back). Sample
// instants passed this way are not published (their rows say published = false, samples_skipped
// counts every one a newer instant superseded); the next tick() publishes the newest. So a
// plant process stopped while setpoints queued in its socket, on resume, integrates the missed
// interval piecewise, each queued setpoint from its arrival time, not the whole interval on the
// one setpoint it held. The kernel's socket queue holds only a few hundred datagrams; on the
// unix bus the sender keeps what the stopped plant refused and delivers it on resume, each frame
// with its original send time as its receive timestamp (can/bus/unix_bus.hpp, "Retention"), so
// every setpoint acts from its time (frames dropped beyond the sender's retention are gone, and
// the interval after the last delivered frame is integrated on that frame's setpoint). While
// tether-plant reads such a backlog from the past it runs no tick (plant/backlog_gate.hpp): the past
// interval's samples are integrated but not published. on_frame(f, wall_ns) (no arrival time)
// acts at the plant's current time, as before; lockstep ignores arrival times.
// Lockstep: sample k is the state at t_k = sum of the dt_s of the executed steps (k * dt for a
// constant step). SimStep(k) with k == current index (modulo 2^32) applies nothing new (setpoints
// are applied on receipt), integrates dt_s (must be > 0, else counted in steps_bad_dt) and
// publishes sample k+1; SimStep(current - 1) re-publishes the current sample
// (steps_republished); any other index is counted (steps_ignored) and changes nothing: the
// plant never steps back, nor several steps at once. While no accepted step arrives (ignored
// ones included) the current sample is re-published every republish_period_ns of wall time;
// that re-publication is how a controller whose step index drifted (a sample delivered long
// after it was sent moved it back) finds the plant again: it takes its step index from the
// newest sample it holds after a few unanswered SimSteps (firmware/lockstep.hpp,
// re-synchronisation) and sends SimStep(current), which the plant accepts.
// Both modes: once simulation time reaches duration_s (> 0), finished() is true and no more
// steps are taken (real time) or accepted (lockstep: counted in steps_after_end).
//
// Fault-injection kinds (FaultInject::fault_kind; enable = 0 clears that kind, kind 0 clears
// all; value in the unit given). One sensor fault and one actuator fault at a time: enabling a
// new kind of the same group replaces the old one. Faults last until cleared.
//   1 sensor stuck at value (rad)        2 sensor stuck at its last healthy reading
//   3 sensor bias step (+value rad)      4 sensor noise burst (sigma value rad on theta)
//   5 sensor NaN: SensorAngle carries a raw value outside the signal range (the codec cannot
//     encode NaN), so a correct receiver rejects it as OUT_OF_RANGE (CRC and counter valid)
//   6 sensor out of range: SensorAngle carries the raw value of `value` rad (|value| > pi gives
//     OUT_OF_RANGE at the receiver; within [-pi, pi] it is just a wrong angle)
//   7 sensor dropout: no sensor frames (telemetry continues)
//   8 actuator stuck at value (Ohm, finite, >= 0)   9 actuator stuck open
// A FaultInject with an unknown kind or an invalid value (fault_value_valid, the one check) is
// counted in faults_rejected.
// Scheduled faults (NodeConfig::faults, plant/fault_schedule.hpp; tether-plant --fault): the
// same kinds, values and hooks, with a duration, applied when the plant's time reaches their
// onset (at a sample instant, before its reading; counted in faults_scheduled). The initial
// rate (NodeConfig::from_rate_rad_s) is set before the first sample. Both default to off.
#pragma once

#include <linux/can.h>

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "can/codec/assembler.hpp"
#include "can/codec/endpoint.hpp"
#include "can/codec/messages.hpp"
#include "can/codec/secoc.hpp"
#include "common/settle.hpp"
#include "common/params.hpp"
#include "plant/fault_schedule.hpp"
#include "plant/plant.hpp"

namespace tether::plant {

using can::FaultKind;  // defined once, with the wire
using can::kFaultKindMax;

// ---- wire fault kinds <-> the plant's fault models ------------------------------------------
// The wire kind of a FaultInject::fault_kind byte; nullopt for a byte outside the enumeration.
constexpr std::optional<FaultKind> fault_kind_from_wire(uint8_t wire) {
  const can::FaultKindInfo* i = can::fault_kind_from_wire_byte(wire);
  if (i == nullptr) return std::nullopt;
  return i->kind;
}
// The sensor fault a wire kind selects (None: the kind is not a sensor fault).
constexpr SensorFault sensor_fault_of(FaultKind k) {
  switch (k) {
    case FaultKind::SensorStuckAt: return SensorFault::StuckAt;
    case FaultKind::SensorStuckHold: return SensorFault::StuckHold;
    case FaultKind::SensorBiasStep: return SensorFault::BiasStep;
    case FaultKind::SensorNoiseBurst: return SensorFault::NoiseBurst;
    case FaultKind::SensorNaN: return SensorFault::NotANumber;
    case FaultKind::SensorOutOfRange: return SensorFault::OutOfRange;
    case FaultKind::SensorDropout: return SensorFault::Dropout;
    case FaultKind::SensorDrift: return SensorFault::Drift;
    case FaultKind::All:
    case FaultKind::ActuatorStuckAt:
    case FaultKind::ActuatorStuckOpen: break;
  }
  return SensorFault::None;
}
// The actuator fault a wire kind selects (None: the kind is not an actuator fault).
constexpr ActuatorFault actuator_fault_of(FaultKind k) {
  switch (k) {
    case FaultKind::ActuatorStuckAt: return ActuatorFault::StuckAt;
    case FaultKind::ActuatorStuckOpen: return ActuatorFault::StuckOpen;
    default: break;
  }
  return ActuatorFault::None;
}
// The inverse mappings (the wire kind that injects a plant fault; All for None).
constexpr FaultKind fault_kind_of(SensorFault f) {
  switch (f) {
    case SensorFault::None: break;
    case SensorFault::StuckAt: return FaultKind::SensorStuckAt;
    case SensorFault::StuckHold: return FaultKind::SensorStuckHold;
    case SensorFault::BiasStep: return FaultKind::SensorBiasStep;
    case SensorFault::NoiseBurst: return FaultKind::SensorNoiseBurst;
    case SensorFault::NotANumber: return FaultKind::SensorNaN;
    case SensorFault::OutOfRange: return FaultKind::SensorOutOfRange;
    case SensorFault::Dropout: return FaultKind::SensorDropout;
    case SensorFault::Drift: return FaultKind::SensorDrift;
  }
  return FaultKind::All;
}
constexpr FaultKind fault_kind_of(ActuatorFault f) {
  switch (f) {
    case ActuatorFault::None: break;
    case ActuatorFault::StuckAt: return FaultKind::ActuatorStuckAt;
    case ActuatorFault::StuckOpen: return FaultKind::ActuatorStuckOpen;
  }
  return FaultKind::All;
}
namespace detail {
// Every wire kind maps to at most one plant fault and back to itself; every plant fault has a kind.
constexpr bool fault_mappings_consistent() {
  for (const can::FaultKindInfo& i : can::kFaultKinds) {
    const SensorFault s = sensor_fault_of(i.kind);
    const ActuatorFault a = actuator_fault_of(i.kind);
    if (s != SensorFault::None && a != ActuatorFault::None) return false;
    if (s != SensorFault::None && fault_kind_of(s) != i.kind) return false;
    if (a != ActuatorFault::None && fault_kind_of(a) != i.kind) return false;
    if (s == SensorFault::None && a == ActuatorFault::None && i.kind != FaultKind::All) return false;
    if (fault_kind_from_wire(static_cast<uint8_t>(i.kind)) != i.kind) return false;
  }
  for (SensorFault s : {SensorFault::StuckAt, SensorFault::StuckHold, SensorFault::BiasStep, SensorFault::NoiseBurst,
                        SensorFault::NotANumber, SensorFault::OutOfRange, SensorFault::Dropout,
                        SensorFault::Drift}) {
    if (sensor_fault_of(fault_kind_of(s)) != s) return false;
  }
  for (ActuatorFault a : {ActuatorFault::StuckAt, ActuatorFault::StuckOpen}) {
    if (actuator_fault_of(fault_kind_of(a)) != a) return false;
  }
  return !fault_kind_from_wire(static_cast<uint8_t>(kFaultKindMax + 1)).has_value();
}
}  // namespace detail
static_assert(detail::fault_mappings_consistent(), "wire FaultKind and plant fault enums disagree");
static_assert(sensor_fault_of(FaultKind::SensorNaN) == SensorFault::NotANumber);
static_assert(actuator_fault_of(FaultKind::ActuatorStuckOpen) == ActuatorFault::StuckOpen);

// ---- receive side -----------------------------------------------------------------------------
// The catalogue frames the plant acts on; every other catalogue frame is counted as not_for_us.
inline constexpr std::array<can::FrameId, 7> kConsumedFrames{
    can::FrameId::ResistorSetpoint,     can::FrameId::SimStep,        can::FrameId::FaultInject,
    can::FrameId::ControllerStatus,     can::FrameId::ControllerResistance,
    can::FrameId::ControllerLoop,       can::FrameId::HeartbeatController};
namespace detail {
constexpr bool consumed_frames_addressed_to_plant() {
  for (can::FrameId id : kConsumedFrames) {
    const can::FrameSpec& s = can::frame_spec(id);
    if ((s.receivers & can::node_bit(can::Node::Plant)) == 0 || s.sender == can::Node::Plant) return false;
  }
  return true;
}
}  // namespace detail
static_assert(detail::consumed_frames_addressed_to_plant(), "the plant consumes a frame not addressed to it");
constexpr bool consumes(can::FrameId id) {
  for (can::FrameId c : kConsumedFrames) {
    if (c == id) return true;
  }
  return false;
}
// Bus receive filters for kConsumedFrames: one per frame, its 11-bit identifier exactly
// (mask CAN_SFF_MASK). A frame they let through that the plant does not act on is still counted.
std::vector<::can_filter> receive_filters();
// Filters of the authenticators of the frames the plant verifies (a node with keys adds them).
std::vector<::can_filter> auth_receive_filters();
inline constexpr std::array<can::FrameId, 3> kVerifiedFrames{can::FrameId::ResistorSetpoint, can::FrameId::SimStep,
                                                              can::FrameId::FaultInject};
// The frames the plant signs when it has keys (every protected frame it sends).
inline constexpr std::array<can::FrameId, 8> kSignedFrames{
    can::FrameId::SensorAngle,   can::FrameId::SensorRate,   can::FrameId::SensorTime,    can::FrameId::PlantElectrical,
    can::FrameId::PlantActuator, can::FrameId::ConfigDigest, can::FrameId::HeartbeatPlant,
    can::FrameId::PlantThermal};
namespace detail {
constexpr bool plant_signs_every_protected_frame_it_sends() {
  std::size_t n = 0;
  for (can::FrameId p : can::secoc::kProtectedFrames) {
    if (can::frame_spec(p).sender != can::Node::Plant) continue;
    ++n;
    bool listed = false;
    for (can::FrameId s : kSignedFrames) listed = listed || s == p;
    if (!listed) return false;
  }
  return n == kSignedFrames.size();
}
}  // namespace detail
static_assert(detail::plant_signs_every_protected_frame_it_sends(), "kSignedFrames: the plant's protected frames");

struct NodeConfig {
  bool lockstep = false;
  double time_scale = 1.0;                   // simulation seconds per wall second (real time)
  double from_rad = 0.0;                     // initial theta2
  double from_rate_rad_s = 0.0;              // initial rate (0: at rest; Plant::set_initial_rate)
  // Faults applied at plant times (plant/fault_schedule.hpp; empty: none), at each sample
  // instant before its reading, through the hooks FaultInject uses (with their durations).
  std::vector<ScheduledFault> faults;
  double duration_s = 0.0;                   // simulation seconds; 0 = unlimited
  int64_t heartbeat_period_ns = 1'000'000'000;
  int64_t republish_period_ns = 200'000'000;  // lockstep, while waiting for steps
  can::secoc::KeySet keys{};                  // no key: frames used without authentication
  int64_t freshness_offset_ns = 0;            // freshness clock = wall_ns + this
};

// One row of the plant's telemetry CSV: the truth at a sample instant.
struct TelemetryRow {
  double t_s;
  uint64_t sample;
  double theta_rad, rate_rad_s;          // true state
  double sensed_theta_rad, sensed_rate_rad_s;  // NaN when no reading (dropout)
  double res_applied_ohm;
  bool open_circuit;
  double res_commanded_ohm;
  bool setpoint_lost;
  double current_A, emf_V, power_W;
  SensorFault sensor_fault;
  ActuatorFault actuator_fault;
  bool published;                        // put on the bus (false: skipped in a catch-up)
  // Thermal truth (common/thermal.hpp; initial temperatures and the fixed Res_i while off):
  // tether temperature, Res_i(T), bank temperature, bank power I^2 Res_u, bank derating.
  double tether_K = 0, res_i_ohm = 0, bank_K = 0, bank_power_W = 0;
  bool bank_derated = false;
};

// Extremes of the thermal telemetry over the samples reached so far.
struct ThermalExtremes {
  bool have = false;
  double min_tether_K = 0, max_tether_K = 0, min_res_i_ohm = 0, max_res_i_ohm = 0;
  double max_bank_K = 0, max_bank_power_W = 0;
  uint64_t derated_samples = 0;
  void add(const TelemetryRow& r);
};

// What the plant last heard from the controller (for progress lines and the summary). The
// status fields are those of the last complete ControllerReport (all three frames of one cycle).
struct ControllerView {
  bool have_status = false;  // a complete report has been received
  can::ControllerMode mode = can::ControllerMode::Boot;
  double target_rad = 0.0;
  double res_u_cmd_ohm = 0.0;
  uint32_t cycle_slips = 0;
  uint32_t worst_exec_us = 0;
  uint16_t fault_flags = 0;
  bool have_heartbeat = false;
  uint32_t uptime_s = 0;
  can::NodeState heartbeat_state = can::NodeState::BootUp;
  uint64_t heartbeat_resyncs = 0;  // repeated/out-of-sequence heartbeats re-synchronised
  uint64_t restarts_seen = 0;  // heartbeat uptime went backwards, or state BootUp after another
                               // state (also when its alive counter restarted: re-synchronised)
};

struct NodeCounters {
  // Received frames rejected by the codec, by frame (index: FrameId) and reason (DecodeStatus).
  std::array<std::array<uint64_t, can::kDecodeStatusCount>, can::kFrameCount> rejected{};
  uint64_t rejected_total = 0;
  uint64_t unknown_id = 0;    // not in the catalogue
  uint64_t not_for_us = 0;    // catalogue frames the plant does not consume
  uint64_t setpoints = 0;     // accepted by the codec and handed to the actuator
  uint64_t setpoints_rejected = 0;  // refused by the actuator model
  uint64_t steps = 0;
  uint64_t steps_republished = 0;
  uint64_t steps_ignored = 0;
  uint64_t steps_bad_dt = 0;
  uint64_t steps_in_realtime = 0;  // SimStep received while not in lockstep
  uint64_t steps_after_end = 0;
  uint64_t dt_mismatch = 0;        // SimStep dt_s differs from controller.period_s (> 1 ms)
  uint64_t faults_applied = 0;
  uint64_t faults_cleared = 0;
  uint64_t faults_rejected = 0;
  uint64_t faults_scheduled = 0;   // schedule entries applied (NodeConfig::faults)
  uint64_t samples = 0;            // sample instants reached (rows)
  uint64_t samples_published = 0;
  uint64_t samples_skipped = 0;    // real-time catch-up: instants not put on the bus
  uint64_t frames_caught_up = 0;   // real time: frames before which the simulation first caught
                                   // up to their arrival time (queued while the plant was behind)
  uint64_t republished = 0;        // lockstep re-publications (timer or SimStep(k-1))
  uint64_t encode_clamped = 0;     // a value outside its signal range was clamped on encode
  uint64_t encode_refused = 0;     // encode refused (NaN)
  uint64_t heartbeats = 0;
  uint64_t config_digests = 0;     // full digests sent (one ConfigDigest per shared value each)
};

class PlantNode {
 public:
  PlantNode(const Params& p, const NodeConfig& cfg);

  // One received frame. wall_ns: caller's monotonic clock.
  void on_frame(const ::can_frame& f, int64_t wall_ns);
  // One received frame that arrived at rx_wall_ns (same clock, <= wall_ns): in real time the
  // simulation first catches up to the arrival time (see the header), then the frame acts.
  void on_frame(const ::can_frame& f, int64_t wall_ns, int64_t rx_wall_ns);
  // Time-driven duties: real-time integration and publication, heartbeat, lockstep
  // re-publication. Call at least every plant step (real time) or republish period.
  void tick(int64_t wall_ns);
  // Wall time (same clock) of the next thing tick() has to do; INT64_MAX if none.
  int64_t next_deadline_ns() const;

  std::vector<::can_frame>& outbox() { return outbox_; }
  std::vector<TelemetryRow>& rows() { return rows_; }

  bool finished() const;
  double sim_time_s() const { return plant_.state().t_s; }
  uint64_t sample_index() const { return sample_; }
  const Plant& plant() const { return plant_; }
  const NodeCounters& counters() const { return c_; }
  const ControllerView& controller() const { return ctl_; }
  const ThermalExtremes& thermal_extremes() const { return thermal_; }
  const NodeConfig& config() const { return cfg_; }
  bool authenticating() const { return verifier_.enabled(); }
  const can::secoc::VerifierCounters& auth_counters() const { return verifier_.counters(); }
  uint64_t auth_signed() const { return signer_.signed_frames(); }
  bool started() const { return started_; }

  // Applies a decoded fault-injection message (also used by the fuzz target). False when
  // rejected (counted).
  bool apply_fault(const can::FaultInject& m);
  const FaultSchedule& fault_schedule() const { return schedule_; }

 private:
  void start(int64_t wall_ns);
  void reach_sample(bool publish);  // the plant is at a sample instant: row (+ frames)
  void publish_current();
  void publish_sensor(const SensorReading& r, bool have);
  void publish_telemetry();
  void send_heartbeat(int64_t wall_ns, can::NodeState state);  // then the configuration digest
  void send_config_digest();
  template <class M> void emit(const M& msg);           // encode + push
  template <class M> bool encode(const M& msg, ::can_frame& f);  // false: refused (counted)
  void push(const ::can_frame& f);                      // into the outbox, then its authenticator
  void on_report(const can::ControllerReport& r);
  void on_heartbeat(const can::Heartbeat& m);
  void advance_realtime(double target_s, bool publish);  // publish: the newest instant reached
  double realtime_target_s(int64_t wall_ns) const;
  void publish_held();  // the newest unpublished instant: its row (published) and its frames
  void on_step(const can::SimStep& m, int64_t wall_ns);
  void inject(can::FaultKind kind, double value, double duration_s);  // an enabled, valid fault

  Params params_;
  NodeConfig cfg_;
  Plant plant_;
  FaultSchedule schedule_;
  uint64_t sample_ = 0;
  double next_sample_s_ = 0.0;
  bool started_ = false;
  int64_t wall0_ns_ = 0;
  int64_t next_heartbeat_ns_ = 0;
  int64_t next_republish_ns_ = 0;
  std::optional<SensorReading> last_reading_;
  TelemetryRow last_row_{};
  std::optional<TelemetryRow> held_;  // real time: the newest instant reached, not yet published
  ControllerView ctl_{};
  NodeCounters c_{};
  std::vector<::can_frame> outbox_;
  std::vector<TelemetryRow> rows_;
  ThermalExtremes thermal_{};

  can::Sender tx_;
  can::Receiver rx_;
  can::ReportAssembler report_;
  can::secoc::Verifier verifier_;
  can::secoc::Signer signer_;
  int64_t now_ns_ = 0;  // newest wall_ns given (the freshness clock of the frames signed)
};

// Summary quantities over a run (computed from the rows as they are produced).
struct RunStats {
  double min_res_applied_ohm = 0, max_res_applied_ohm = 0;  // after the first setpoint, closed circuit
  bool have_res = false;
  SettleTracker settle;  // last sample time with |theta - target| > 0.1 deg (before a target: every sample)
  double target_rad = 0;
  bool have_target = false;
  void add(const TelemetryRow& r, bool have_setpoint, const ControllerView& ctl);
};

}  // namespace tether::plant
