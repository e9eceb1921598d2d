#include "firmware/fw_node.hpp"

#include <cmath>

namespace tether::fw {

namespace {
constexpr uint32_t id_of(can::FrameId f) { return can::frame_spec(f).can_id; }
constexpr int kAngle = 0, kRate = 1, kTime = 2;
constexpr uint8_t kAllParts = 0x7;
constexpr uint32_t kForeignBelowId = 0x100;  // no rig frame has a lower (higher-priority) id
constexpr canid_t kForeignFilterMask = CAN_SFF_MASK & ~static_cast<canid_t>(kForeignBelowId - 1);

bool corrupt(can::DecodeStatus s) {
  using can::DecodeStatus;
  return s == DecodeStatus::WrongCrc || s == DecodeStatus::WrongLength;
}
}  // namespace

uint64_t DecodeCounts::total() const {
  uint64_t t = 0;
  for (auto v : by_status) t += v;
  return t;
}

uint64_t DecodeCounts::rejected() const {
  uint64_t t = 0;
  for (size_t i = 0; i < by_status.size(); ++i) {
    if (!can::accepted(static_cast<can::DecodeStatus>(i))) t += by_status[i];
  }
  return t;
}

OperatorRequest to_request(const can::OperatorCommand& c) {
  OperatorRequest r;
  r.mode = static_cast<ModeRequest>(static_cast<uint8_t>(c.mode_request));
  if (!(c.target_rad <= kTargetUnchanged + 1e-6)) {
    r.set_target = true;
    r.target_rad = c.target_rad;
  }
  if (c.wn_rad_s != 0.0 || c.zeta != 0.0) {
    r.set_gains = true;
    r.wn_rad_s = c.wn_rad_s;
    r.zeta = c.zeta;
  }
  return r;
}

can::OperatorCommand to_command(const OperatorRequest& r) {
  can::OperatorCommand c;
  c.mode_request = static_cast<can::ControllerMode>(static_cast<uint8_t>(r.mode));
  c.target_rad = r.set_target ? r.target_rad : kTargetUnchanged;
  c.wn_rad_s = r.set_gains ? r.wn_rad_s : 0.0;
  c.zeta = r.set_gains ? r.zeta : 0.0;
  return c;
}

FwNode::FwNode(can::Bus& bus, const NodeConfig& cfg, int64_t start_ns)
    : bus_(bus), cfg_(cfg), start_ns_(start_ns) {}

void FwNode::count(DecodeCounts& d, can::DecodeStatus s, bool sensor_frame) {
  ++d.by_status[static_cast<size_t>(s)];
  if (s == can::DecodeStatus::OkSomeLost) ++c_.lost_frames;
  if (sensor_frame && corrupt(s)) ++e2e_rejected_cycle_;
  if (sensor_frame && (s == can::DecodeStatus::Repeated || s == can::DecodeStatus::WrongSequence)) {
    ++e2e_sequence_cycle_;
  }
  if (sensor_frame && s == can::DecodeStatus::OutOfRange) ++invalid_cycle_;
}

FwNode::Partial& FwNode::slot_for(uint16_t counter) {
  Partial* oldest = &partials_[0];
  for (auto& p : partials_) {
    if (p.used && p.counter == counter) return p;
  }
  for (auto& p : partials_) {
    if (!p.used) {
      oldest = &p;
      break;
    }
    if (p.age < oldest->age) oldest = &p;
  }
  if (oldest->used) ++c_.samples_incomplete;
  *oldest = Partial{};
  oldest->used = true;
  oldest->counter = counter;
  return *oldest;
}

void FwNode::part_arrived(uint16_t counter, int part, double value) {
  Partial& p = slot_for(counter);
  p.age = ++arrival_;
  if (part == kAngle) p.theta_rad = value;
  if (part == kRate) p.rate_rad_s = value;
  if (part == kTime) p.time_s = value;
  p.have = static_cast<uint8_t>(p.have | (1u << part));
  cycles_since_part_[static_cast<size_t>(part)] = 0;
  if (p.have != kAllParts) return;

  p.used = false;
  ++c_.samples_complete;
  if (delivered_any_ && counter == last_delivered_) {
    ++c_.samples_republished;
    return;
  }
  // Partial samples with an older counter can no longer become the newest: drop them.
  for (auto& q : partials_) {
    if (q.used && static_cast<int16_t>(static_cast<uint16_t>(q.counter - counter)) < 0) {
      q.used = false;
      ++c_.samples_incomplete;
    }
  }
  if (pending_.valid) ++c_.samples_superseded;
  pending_.valid = true;
  pending_sample_.has_sample = true;
  pending_sample_.sample_counter = counter;
  pending_sample_.sample_time_s = p.time_s;
  pending_sample_.x = TetherState{p.theta_rad, p.rate_rad_s};
  delivered_any_ = true;
  last_delivered_ = counter;
  sample_seen_ = true;
  sample_last_ns_ = rx_now_ns_;
  newest_ = SampleInfo{true, counter, p.time_s};
}

template <class M, class OnAccepted>
void FwNode::decode_part(const ::can_frame& f, can::E2EReceiverState& rx, DecodeCounts& counts,
                         bool sensor_frame, OnAccepted&& on_accepted) {
  M m;
  const can::DecodeStatus s = can::decode(f, rx, m);
  count(counts, s, sensor_frame);
  if (can::accepted(s)) on_accepted(m);
}

template <class M>
void FwNode::telemetry_part(const M& m, int64_t now_ns) {
  saw_counter8(m.sample_counter, now_ns);
  if (telemetry_.add(m)) telemetry_done();
}

void FwNode::telemetry_done() {
  ++c_.actuator_reports;
  c_.actuator_incomplete = telemetry_.tracker().incomplete();
  actuator_pending_ = true;
}

void FwNode::saw_counter16(uint16_t c, int64_t now_ns) {
  if (!seen16_ || c != seen_counter16_) reached_ns_ = now_ns;
  seen16_ = true;
  seen_counter16_ = c;
}

void FwNode::saw_counter8(uint8_t c, int64_t now_ns) {
  if (!seen8_ || c != seen_counter8_) reached_ns_ = now_ns;
  seen8_ = true;
  seen_counter8_ = c;
}

bool FwNode::plant_reached(uint32_t k) const {
  return (seen16_ && seen_counter16_ == static_cast<uint16_t>(k & 0xFFFFu)) ||
         (seen8_ && seen_counter8_ == static_cast<uint8_t>(k & 0xFFu));
}

void FwNode::handle(const ::can_frame& f, int64_t now_ns) {
  using can::DecodeStatus;
  const uint32_t id = f.can_id;
  rx_now_ns_ = now_ns;
  if ((id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) != 0) {
    ++c_.other.by_status[static_cast<size_t>(DecodeStatus::NotClassic)];
    return;
  }
  if (id == id_of(can::FrameId::SensorAngle)) {
    decode_part<can::SensorAngle>(f, rx_angle_, c_.sensor, true, [&](const can::SensorAngle& m) {
      saw_counter16(m.sample_counter, now_ns);
      part_arrived(m.sample_counter, kAngle, m.theta_rad);
    });
  } else if (id == id_of(can::FrameId::SensorRate)) {
    decode_part<can::SensorRate>(f, rx_rate_, c_.sensor, true, [&](const can::SensorRate& m) {
      saw_counter16(m.sample_counter, now_ns);
      part_arrived(m.sample_counter, kRate, m.rate_rad_s);
    });
  } else if (id == id_of(can::FrameId::SensorTime)) {
    decode_part<can::SensorTime>(f, rx_time_, c_.sensor, true, [&](const can::SensorTime& m) {
      saw_counter16(m.sample_counter, now_ns);
      part_arrived(m.sample_counter, kTime, m.sim_time_s);
    });
  } else if (id == id_of(can::FrameId::HeartbeatPlant)) {
    can::Heartbeat m;
    const DecodeStatus s = can::decode(f, rx_hb_plant_, m);
    count(c_.heartbeat, s, false);
    if (!can::accepted(s)) return;
    const bool restart =
        hb_seen_ && ((m.state == can::NodeState::BootUp && hb_state_ != can::NodeState::BootUp) ||
                     m.uptime_s < hb_uptime_);
    if (restart) {
      restart_cycle_ = true;
      ++c_.plant_restarts;
    }
    hb_seen_ = true;
    hb_last_ns_ = now_ns;
    hb_uptime_ = m.uptime_s;
    hb_state_ = m.state;
  } else if (id == id_of(can::FrameId::PlantElectrical)) {
    decode_part<can::PlantElectrical>(f, rx_pe_, c_.other, false, [&](const auto& m) {
      telemetry_part(m, now_ns);
    });
  } else if (id == id_of(can::FrameId::PlantActuator)) {
    decode_part<can::PlantActuator>(f, rx_pa_, c_.other, false, [&](const auto& m) {
      telemetry_part(m, now_ns);
    });
  } else if (id == id_of(can::FrameId::OperatorCommand)) {
    can::OperatorCommand m;
    const DecodeStatus s = can::decode(f, rx_op_, m);
    count(c_.op, s, false);
    if (!can::accepted(s)) return;
    if (op_count_ == op_queue_.size()) {
      ++c_.op_queue_overflow;
      return;
    }
    op_queue_[(op_head_ + op_count_) % op_queue_.size()] = m;
    ++op_count_;
  } else {
    ++c_.other.by_status[static_cast<size_t>(can::find_frame(id) ? DecodeStatus::Ok
                                                                    : DecodeStatus::UnknownId)];
    if (id < kForeignBelowId) {
      ++c_.foreign_high_priority;
      ++foreign_cycle_;
    }
  }
}

bool FwNode::install_filters() {
  const ::can_filter filters[] = {
      {id_of(can::FrameId::SensorAngle), CAN_SFF_MASK},
      {id_of(can::FrameId::SensorRate), CAN_SFF_MASK},
      {id_of(can::FrameId::SensorTime), CAN_SFF_MASK},
      {id_of(can::FrameId::HeartbeatPlant), CAN_SFF_MASK},
      {id_of(can::FrameId::OperatorCommand), CAN_SFF_MASK},
      {id_of(can::FrameId::PlantElectrical), CAN_SFF_MASK},
      {id_of(can::FrameId::PlantActuator), CAN_SFF_MASK},
      {0x000, kForeignFilterMask},  // 0x000-0x0FF (standard ids): foreign, counted
  };
  return bus_.set_filters(filters);
}

int FwNode::drain(int64_t now_ns, int64_t wait_ns) {
  int n = 0;
  can::RxFrame rx{};
  int64_t timeout = wait_ns;
  for (;;) {
    const can::BusStatus s = bus_.receive(rx, timeout);
    if (s == can::BusStatus::Ok) {
      handle(rx.frame, now_ns);
      ++n;
      timeout = 0;
      continue;
    }
    if (s == can::BusStatus::Error || s == can::BusStatus::Closed) ++c_.rx_errors;
    break;
  }
  return n;
}

bool FwNode::plant_alive(int64_t now_ns) const {
  int64_t since = hb_seen_ ? hb_last_ns_ : start_ns_;
  if (sample_seen_ && sample_last_ns_ > since) since = sample_last_ns_;
  return now_ns - since < cfg_.heartbeat_timeout_ns;
}

SensedInput FwNode::take_input(int64_t now_ns) {
  SensedInput in;
  if (pending_.valid) in = pending_sample_;
  in.has_sample = pending_.valid;
  pending_.valid = false;
  in.e2e_rejected = e2e_rejected_cycle_;
  e2e_rejected_cycle_ = 0;
  in.e2e_sequence = e2e_sequence_cycle_;
  e2e_sequence_cycle_ = 0;
  in.invalid_frames = invalid_cycle_;
  invalid_cycle_ = 0;
  in.plant_alive = plant_alive(now_ns);
  if (was_alive_ && !in.plant_alive) ++c_.heartbeat_losses;
  was_alive_ = in.plant_alive;
  in.plant_restarted = restart_cycle_;
  restart_cycle_ = false;
  if (actuator_pending_) {
    const can::PlantTelemetry& t = telemetry_.sample();
    in.has_actuator = true;
    in.res_applied_ohm = t.res_applied_ohm;
    in.open_circuit = t.open_circuit;
    in.setpoint_lost = t.setpoint_lost;
    actuator_pending_ = false;
  }
  in.foreign_frames = foreign_cycle_;
  foreign_cycle_ = 0;

  rx_op_.timeout();

  can::E2EReceiverState* rx[3] = {&rx_angle_, &rx_rate_, &rx_time_};
  for (size_t i = 0; i < 3; ++i) {
    if (++cycles_since_part_[i] == cfg_.e2e_timeout_cycles + 1) rx[i]->timeout();
  }
  return in;
}

bool FwNode::pop_operator(can::OperatorCommand& out) {
  if (op_count_ == 0) return false;
  out = op_queue_[op_head_];
  op_head_ = (op_head_ + 1) % op_queue_.size();
  --op_count_;
  return true;
}

bool FwNode::send(const ::can_frame& f) {
  const can::BusStatus s = bus_.send(f);
  if (s != can::BusStatus::Ok) {
    ++c_.tx_failed;
    return false;
  }
  ++c_.tx_frames;
  return true;
}

template <class M>
bool FwNode::encode_send(const M& m, can::E2ESenderState& tx) {
  ::can_frame f{};
  const can::EncodeStatus e = can::encode(m, tx, f);
  if (e == can::EncodeStatus::NotANumber) {
    ++c_.encode_refused;
    return false;
  }
  return send(f);
}

bool FwNode::send_setpoint(const ControllerOutput& o, uint16_t sample_counter) {
  if (!o.setpoint_valid) return false;
  can::ResistorSetpoint m;
  m.open_circuit = o.command.open_circuit;
  m.res_u_ohm = o.command.open_circuit ? 0.0 : o.command.res_u_ohm;
  m.sample_counter = sample_counter;
  ::can_frame f{};
  const can::EncodeStatus e = can::encode(m, tx_setpoint_, f);
  if (e == can::EncodeStatus::NotANumber) {
    ++c_.encode_refused;
    return false;
  }
  if (e == can::EncodeStatus::Clamped) ++c_.encode_clamped;
  return send(f);
}

bool FwNode::send_status(const ControllerOutput& o, uint64_t cycle_slips, int64_t worst_exec_ns) {
  ++status_cycle_;
  can::ControllerStatus st;
  st.mode = static_cast<can::ControllerMode>(static_cast<uint8_t>(o.mode));
  st.target_rad = o.target_rad;
  st.saturation = static_cast<can::SaturationCode>(static_cast<uint8_t>(o.saturation));
  st.cycle_counter = status_cycle_;
  st.fault_flags = o.fault_flags;
  can::ControllerResistance r;
  r.cycle_counter = status_cycle_;
  r.res_u_cmd_ohm = o.setpoint_valid && !o.command.open_circuit ? o.command.res_u_ohm : 0.0;
  double unc = o.res_u_unclamped_ohm;
  if (std::isnan(unc)) unc = 5e5;  // 0/0 in Eq. 13: shown as "infinite"
  r.res_u_unclamped_ohm = unc;
  can::ControllerLoop l;
  l.cycle_counter = status_cycle_;
  l.cycle_slips = static_cast<uint32_t>(cycle_slips > 1048575u ? 1048575u : cycle_slips);
  const int64_t us = worst_exec_ns / 1000;
  l.worst_exec_us = static_cast<uint32_t>(us > 16777215 ? 16777215 : (us < 0 ? 0 : us));
  bool ok = encode_send(st, tx_status_);
  ok = encode_send(r, tx_res_) && ok;
  ok = encode_send(l, tx_loop_) && ok;
  return ok;
}

bool FwNode::send_heartbeat(can::NodeState state, uint32_t uptime_s) {
  can::Heartbeat h;
  h.node = can::Node::Controller;
  h.state = state;
  h.uptime_s = uptime_s;
  return encode_send(h, tx_hb_);
}

bool FwNode::send_sim_step(uint32_t step_index, double dt_s) {
  can::SimStep s;
  s.step_index = step_index;
  s.dt_s = dt_s;
  return encode_send(s, tx_step_);
}

bool FwNode::send_operator(const can::OperatorCommand& c) { return encode_send(c, tx_op_); }

}  // namespace tether::fw
