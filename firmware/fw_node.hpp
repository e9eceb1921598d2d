// FwNode: the controller's CAN side, a reactive node of the same shape as plant::PlantNode:
// on_frame(frame, now_ns) takes every received frame, the send_*() methods append encoded frames
// to a fixed outbox that the caller sends (can::BusPump) and then clears. No bus, no I/O, no
// clock: every call that needs wall time takes now_ns (CLOCK_MONOTONIC) from the caller. No
// allocation after construction. E2E state lives in the codec's can::Receiver (per frame,
// per-reason counters) and can::Sender (per-frame alive counters); multi-frame samples are
// joined by can::SensorJoiner and can::TelemetryAssembler (can/codec/assembler.hpp).
// rx_filters() is the receive filter list (from the frame catalogue) main() installs on its bus.
//
// Receive contract (per frame, by the codec's DecodeStatus):
//   Ok, OkInitial        accepted.
//   OkSomeLost           accepted, counted (lost frames in between).
//   Repeated, WrongSequence
//                        counted, NOT used; on sensor frames SensedInput::e2e_sequence
//                        (-> advisory kFaultSequence: duplicates, replays, bursts of lost frames).
//                        WrongSequence keeps the reference; a second consecutive frame
//                        resynchronises and is accepted (can/codec/e2e.hpp).
//   WrongCrc, WrongLength
//                        counted, NOT used; on sensor frames SensedInput::e2e_rejected
//                        (-> kFaultE2e in the controller: SAFE).
//   OutOfRange           counted, NOT used; on sensor frames SensedInput::invalid_frames
//                        (-> kFaultInvalid: the plant's NaN/out-of-range sensor faults).
//   UnknownId, NotClassic, frames of other nodes   ignored (counted as foreign); frames on
//                        identifiers below 0x100 (undefined, higher priority than every rig
//                        frame: a babbling node) also go to SensedInput::foreign_frames.
// Plant telemetry (PlantElectrical 0x400 + PlantActuator 0x401, paired by their 8-bit counter
// with can::TelemetryAssembler): the newest complete report goes to SensedInput (has_actuator,
// res_applied_ohm, open_circuit, setpoint_lost) once; the controller checks it against its
// commands (kFaultActuator).
// Sensor samples are three frames (SensorAngle, SensorRate, SensorTime) with one 16-bit
// sample_counter; the node pairs them by counter with can::SensorJoiner (4 partial samples). A
// sample is delivered once, when complete; a complete sample with the counter of the sample
// delivered last is a re-publication (lockstep) and is not delivered again; a newer complete
// sample supersedes one the controller has not taken yet (counted).
// E2E timeouts: after `e2e_timeout_cycles` cycles without an accepted frame of a sensor part,
// its receiver state is reset (E2EReceiverState::timeout()), so that the first frame after a
// dropout is Initial rather than WrongSequence.
// Heartbeat (plant, 0x720; wall time): plant_alive is false when no plant heartbeat was accepted
// for heartbeat_timeout_ns (also when none has been seen that long after start) AND no new
// complete sensor sample (E2E-accepted parts, a counter other than the last delivered one) was
// delivered for that long: fresh samples are liveness evidence too (in lockstep the 1 Hz wall
// heartbeat is ~1000 cycles apart, so after a plant freeze the first new sample proves the
// plant alive ~1 s of wall time before its next heartbeat does); a restart is
// a heartbeat with state BootUp after a non-BootUp one, or uptime going back.
// Authentication (can/codec/secoc.hpp), when NodeConfig::keys holds keys: every consumed frame
// (OperatorCommand, OperatorLaw, and the plant's SensorAngle, SensorRate, SensorTime, PlantElectrical,
// PlantActuator, ConfigDigest, HeartbeatPlant) is verified before the codec sees it (held until
// its authenticator; rejections counted in auth_counters(), the frame then has no effect: a
// forged sensor frame never reaches the joiner, a forged digest never the comparison, a forged
// heartbeat never the liveness or restart logic); every ResistorSetpoint and SimStep (and
// OperatorCommand, for tether-cmd) put into the outbox is followed by its authenticator. The
// freshness clock is now_ns + NodeConfig::freshness_offset_ns (the newest now_ns the node was
// given). Without keys: no authenticator is sent and frames are used as before.
// Configuration digest (plant, ConfigDigest 0x500, one frame per shared value; see
// common/config_digest.hpp): each accepted frame stores its hash under its index in
// plant_digest(); a frame with another item_count than the ones before starts the digest
// afresh. The node only collects: the comparison with the controller's own values is the
// caller's (fw_app: a complete digest that differs stops tether-fw before it commands anything
// further).
// Operator commands (0x200) go into a fixed queue of 8 (overflow counted). They are sporadic and
// every tether-cmd run starts its alive counter afresh, so the operator E2E state times out at
// every cycle: the first operator frame of a cycle is Initial (CRC still checked), further
// frames within the same cycle are sequence-checked. Operator law commands (OperatorLaw 0x202,
// the law of the next maneuvers) are handled the same way, in a queue of their own (pop_law();
// overflow counted in op_queue_overflow); whether the controller takes them is
// Controller::request()'s rule (firmware/controller.hpp).
// Status (send_status): ControllerStatus, ControllerResistance, ControllerLoop and
// ControllerEstimate (0x303: the estimate of ControllerOutput, EstimatorMode from its
// estimator_running / estimating / coasting flags, all 0 with state Off while the estimator is
// off) go out together; a value outside the estimate frame's signal range is clamped (the
// frame's comment says the display ranges).
#pragma once

#include <linux/can.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "can/codec/assembler.hpp"
#include "can/codec/endpoint.hpp"
#include "can/codec/messages.hpp"
#include "can/codec/secoc.hpp"
#include "firmware/controller.hpp"
#include "firmware/rate_loop.hpp"

namespace tether::fw {

struct NodeConfig {
  int64_t heartbeat_timeout_ns = 3'500'000'000;  // 3.5 heartbeat periods of 1 s
  uint32_t e2e_timeout_cycles = 3;
  can::secoc::KeySet keys{};         // no key: frames neither signed nor verified
  int64_t freshness_offset_ns = 0;   // freshness clock = now_ns + this (wall_minus_monotonic_ns())
};

struct DecodeCounts {
  std::array<uint64_t, can::kDecodeStatusCount> by_status{};
  uint64_t total() const;
  uint64_t rejected() const;  // not accepted()
};

struct NodeCounters {
  DecodeCounts sensor, heartbeat, op, other;
  uint64_t lost_frames = 0;             // from OkSomeLost
  uint64_t samples_complete = 0;
  uint64_t samples_republished = 0;     // same counter as the last delivered sample
  uint64_t samples_superseded = 0;      // complete but overwritten before being taken
  uint64_t samples_incomplete = 0;      // partial samples evicted from the pairing table
  uint64_t op_queue_overflow = 0;
  uint64_t plant_restarts = 0;
  uint64_t heartbeat_losses = 0;
  uint64_t tx_frames = 0;               // frames put into the outbox
  uint64_t tx_failed = 0;               // outbox full, or the caller's send failed (count_send_failures)
  uint64_t encode_clamped = 0;
  uint64_t encode_refused = 0;          // NaN given (never expected: the guard runs first)
  uint64_t rx_errors = 0;               // the caller's receive failed (count_receive_error)
  uint64_t foreign_high_priority = 0;   // frames on undefined ids below 0x100
  uint64_t actuator_reports = 0;        // complete plant telemetry reports
  uint64_t actuator_incomplete = 0;     // telemetry parts discarded unpaired
};

// Operator command as understood by the firmware. OperatorCommand has no presence bits, so:
// mode_request 0 (Boot) = mode unchanged; target_rad == kTargetUnchanged (-pi, never a valid
// target) = target unchanged; wn_rad_s == 0 and zeta == 0 = gains unchanged.
inline constexpr double kTargetUnchanged = -3.14159265358979323846;
OperatorRequest to_request(const can::OperatorCommand& c);
can::OperatorCommand to_command(const OperatorRequest& r);
// OperatorLaw: always a law request; target_rad == kTargetUnchanged = target unchanged.
OperatorRequest to_request(const can::OperatorLaw& c);
can::OperatorLaw to_law_command(Law law, bool set_target, double target_rad);


// The plant's configuration digest as received so far.
struct PlantDigest {
  static constexpr std::size_t kMaxItems = 32;
  uint8_t count = 0;                       // item_count of the frames received (0: none yet)
  uint32_t seen_mask = 0;                  // bit i: hash of item i received
  std::array<uint32_t, kMaxItems> hash{};  // by item index
  uint64_t frames = 0;                     // ConfigDigest frames accepted
  // Every item of the announced count received (a count above kMaxItems is complete at once:
  // it cannot match, and the comparison says so).
  bool complete() const {
    if (count == 0) return false;
    if (count > kMaxItems) return true;
    const uint32_t all = count == 32 ? ~0u : ((1u << count) - 1u);
    return (seen_mask & all) == all;
  }
};

struct SampleInfo {
  bool valid = false;
  uint16_t counter = 0;
  double time_s = 0.0;
};

class FwNode {
 public:
  // Frames one control cycle can produce before the caller flushes: setpoint, four status
  // frames, heartbeat, SimStep and its re-sends, with room to spare. A full outbox refuses a
  // frame (counted in tx_failed).
  static constexpr std::size_t kOutboxCapacity = 32;

  FwNode(const NodeConfig& cfg, int64_t start_ns);

  // Receive filters for what the controller reads: the catalogue frames it consumes (sensor
  // frames, plant heartbeat, operator commands, plant telemetry: actuator check and lockstep
  // progress, the plant's configuration digest) and identifiers 0x000-0x0FF (foreign high-priority frames, counted).
  static std::span<const ::can_filter> rx_filters();
  // rx_filters() plus the authenticators of every consumed frame (for a node with keys).
  static std::span<const ::can_filter> rx_filters_with_auth();

  // Handles one received frame (receive time now_ns).
  void on_frame(const ::can_frame& f, int64_t now_ns);

  // Builds the controller input of this cycle and resets the per-cycle counts.
  SensedInput take_input(int64_t now_ns);
  bool sample_pending() const { return join_.pending(); }
  const SampleInfo& newest_sample() const { return newest_; }  // newest complete (taken or not)
  bool pop_operator(can::OperatorCommand& out);
  bool pop_law(can::OperatorLaw& out);

  // Transmit side: encode into the outbox. Return false when no frame was produced (NaN,
  // no valid setpoint, outbox full; counted).
  bool send_setpoint(const ControllerOutput& o, uint16_t sample_counter);
  bool send_status(const ControllerOutput& o, uint64_t cycle_slips, int64_t worst_exec_ns);
  bool send_heartbeat(can::NodeState state, uint32_t uptime_s);
  bool send_sim_step(uint32_t step_index, double dt_s);
  bool send_operator(const can::OperatorCommand& c);  // tether-cmd

  // Frames to send, in order; the caller sends them and calls clear_outbox().
  std::span<const ::can_frame> outbox() const { return {outbox_.data(), outbox_size_}; }
  void clear_outbox() { outbox_size_ = 0; }
  // I/O outcomes the caller saw (the node does none itself): frames of the outbox the bus
  // refused, and a receive that ended with an error.
  void count_send_failures(std::size_t n) { c_.tx_failed += n; }
  void count_receive_error() { ++c_.rx_errors; }

  const PlantDigest& plant_digest() const { return digest_; }
  bool plant_alive(int64_t now_ns) const;
  // Lockstep progress evidence: the plant published sample k (any accepted sensor part with
  // counter k mod 2^16, or plant telemetry with counter k mod 2^8), even if no complete valid
  // sample came (sensor dropout, NaN/out-of-range readings). Wall time of the first evidence.
  bool plant_reached(uint32_t k) const;
  int64_t reached_since_ns() const { return reached_ns_; }
  // Wall time of the newest sensor or telemetry frame the plant sent that passed the E2E CRC,
  // repeats (a re-publication of frames already taken) included: the plant answering a
  // re-publication request, whether or not the sample it re-sends is complete.
  int64_t last_part_ns() const { return last_part_ns_; }
  const NodeCounters& counters() const { return c_; }
  const can::RxCounters& rx_counters() const { return rx_.counters(); }
  bool authenticating() const { return signer_.enabled(); }
  const can::secoc::VerifierCounters& auth_counters() const { return verifier_.counters(); }
  uint64_t auth_signed() const { return signer_.signed_frames(); }

 private:
  void count(DecodeCounts& d, can::DecodeStatus s, bool sensor_frame);
  bool push(const ::can_frame& f);
  bool push_one(const ::can_frame& f);
  uint64_t fv_clock_us() const { return can::secoc::freshness_clock_us(now_ns_, cfg_.freshness_offset_ns); }
  template <class M> bool encode_push(const M& m, bool count_clamped = false);
  template <class M> void sensor_part(const M& m, int64_t now_ns);
  template <class M> void telemetry_part(const M& m, int64_t now_ns);
  void heartbeat(const can::Heartbeat& m, int64_t now_ns);
  void operator_command(const can::OperatorCommand& m);
  void operator_law(const can::OperatorLaw& m);
  void config_digest(const can::ConfigDigest& m);
  void saw_counter16(uint16_t c, int64_t now_ns);
  void saw_counter8(uint8_t c, int64_t now_ns);

  NodeConfig cfg_;
  int64_t start_ns_;

  can::Receiver rx_;
  can::Sender tx_;
  can::secoc::Signer signer_;
  can::secoc::Verifier verifier_;
  int64_t now_ns_ = 0;  // newest now_ns given (freshness clock of the frames signed)
  std::array<::can_frame, kOutboxCapacity> outbox_{};
  std::size_t outbox_size_ = 0;

  can::SensorJoiner join_;
  can::TelemetryAssembler telemetry_;
  bool actuator_pending_ = false;
  uint32_t foreign_cycle_ = 0;
  std::array<uint32_t, 3> cycles_since_part_{};  // SensorAngle, SensorRate, SensorTime

  SampleInfo newest_{};
  uint32_t e2e_rejected_cycle_ = 0;
  uint32_t invalid_cycle_ = 0;
  uint32_t e2e_sequence_cycle_ = 0;

  bool seen16_ = false, seen8_ = false;
  uint16_t seen_counter16_ = 0;
  uint8_t seen_counter8_ = 0;
  int64_t reached_ns_ = 0;
  int64_t last_part_ns_ = 0;

  bool hb_seen_ = false;
  int64_t hb_last_ns_ = 0;
  bool sample_seen_ = false;    // a new complete sample was delivered (liveness evidence)
  int64_t sample_last_ns_ = 0;
  uint32_t hb_uptime_ = 0;
  can::NodeState hb_state_ = can::NodeState::BootUp;
  bool restart_cycle_ = false;
  bool was_alive_ = true;

  PlantDigest digest_{};
  std::array<can::OperatorCommand, 8> op_queue_{};
  size_t op_head_ = 0, op_count_ = 0;
  std::array<can::OperatorLaw, 8> law_queue_{};
  size_t law_head_ = 0, law_count_ = 0;
  uint8_t status_cycle_ = 0;
  NodeCounters c_{};
};

}  // namespace tether::fw
