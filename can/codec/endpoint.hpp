// Per-node codec endpoints: a Sender keeps one E2E alive counter per frame; a Receiver keeps one
// E2E check state per frame, dispatches any received frame to its typed decoder and counts every
// outcome (RxCounters: rejections by reason). Neither touches a socket or a clock.
#pragma once

#include <linux/can.h>

#include <array>
#include <cstdint>
#include <variant>

#include "can/codec/messages.hpp"

namespace tether::can {

using AnyMessage = std::variant<std::monostate, ResistorSetpoint, SensorAngle, SensorRate, SensorTime, SimStep,
                                OperatorCommand, FaultInject, ControllerStatus, ControllerResistance,
                                ControllerLoop, PlantElectrical, PlantActuator, ConfigDigest, Heartbeat,
                                PlantThermal, OperatorLaw, ControllerEstimate>;

struct RxCounters {
  std::array<uint64_t, kDecodeStatusCount> by_status{};  // every receive(), by its result
  std::array<uint64_t, kFrameCount> accepted_by_frame{};
  std::array<uint64_t, kFrameCount> rejected_by_frame{};  // known id, rejected
  std::array<uint64_t, kFrameCount> timeouts_by_frame{};
  uint64_t count(DecodeStatus s) const { return by_status[static_cast<std::size_t>(s)]; }
  uint64_t total() const;
  uint64_t accepted_total() const;
  uint64_t rejected_total() const { return total() - accepted_total(); }
  uint64_t timeouts_total() const;
};

class Receiver {
 public:
  // Decodes f into out (out = the frame's message type when accepted, else unchanged).
  // `which` (optional) receives the catalogue frame when the id is known.
  DecodeStatus receive(const ::can_frame& f, AnyMessage& out, FrameId* which = nullptr);
  // The caller's deadline for frame `id` passed (its own time base): counted, E2E re-arms.
  E2EStatus timeout(FrameId id);
  E2EReceiverState& e2e_state(FrameId id) { return rx_[static_cast<std::size_t>(id)]; }
  const RxCounters& counters() const { return counters_; }

 private:
  std::array<E2EReceiverState, kFrameCount> rx_{};
  RxCounters counters_{};
};

struct TxCounters {
  uint64_t ok = 0, clamped = 0, not_a_number = 0;
};

class Sender {
 public:
  template <class M> EncodeStatus encode(const M& msg, ::can_frame& out) {
    return count(tether::can::encode(msg, tx_[static_cast<std::size_t>(FrameOf<M>::id)], out));
  }
  EncodeStatus encode(const Heartbeat& msg, ::can_frame& out) {
    return count(tether::can::encode(msg, tx_[static_cast<std::size_t>(heartbeat_frame(msg.node))], out));
  }
  E2ESenderState& e2e_state(FrameId id) { return tx_[static_cast<std::size_t>(id)]; }
  const TxCounters& counters() const { return counters_; }

  // A multi-frame sample, all or nothing: on NotANumber no frame is produced and no alive counter
  // moves; otherwise every part is written (Clamped if any part was clamped).
  EncodeStatus encode(const SensorState& s, std::array<::can_frame, 3>& out);
  EncodeStatus encode(const PlantTelemetry& t, std::array<::can_frame, 2>& out);
  EncodeStatus encode(const ControllerReport& r, std::array<::can_frame, 3>& out);

 private:
  EncodeStatus count(EncodeStatus s) {
    (s == EncodeStatus::Ok ? counters_.ok : s == EncodeStatus::Clamped ? counters_.clamped : counters_.not_a_number)++;
    return s;
  }
  std::array<E2ESenderState, kFrameCount> tx_{};
  TxCounters counters_{};
};

}  // namespace tether::can
