#include "firmware/fw_node.hpp"

#include <cmath>
#include <type_traits>
#include <variant>

#include "firmware/wire_map.hpp"

namespace tether::fw {

namespace {
using can::DecodeStatus;
using can::FrameId;

constexpr uint32_t kForeignBelowId = 0x100;  // no rig frame has a lower (higher-priority) id
constexpr canid_t kForeignFilterMask = CAN_SFF_MASK & ~static_cast<canid_t>(kForeignBelowId - 1);

// The catalogue frames FwNode::on_frame() consumes (anything else is counted as other).
constexpr std::array kConsumed{FrameId::SensorAngle,    FrameId::SensorRate,
                               FrameId::SensorTime,     FrameId::HeartbeatPlant,
                               FrameId::OperatorCommand, FrameId::PlantElectrical,
                               FrameId::PlantActuator,   FrameId::ConfigDigest,
                               FrameId::OperatorLaw};

constexpr bool consumed_frames_are_for_the_controller() {
  for (FrameId id : kConsumed) {
    const can::FrameSpec& f = can::frame_spec(id);
    if ((f.receivers & can::node_bit(can::Node::Controller)) == 0) return false;
    if (f.sender == can::Node::Controller) return false;
    if (f.can_id < kForeignBelowId) return false;
  }
  return true;
}
static_assert(consumed_frames_are_for_the_controller(),
              "FwNode consumes a frame the catalogue does not address to the controller");

constexpr std::array<::can_filter, kConsumed.size() + 1> make_filters() {
  std::array<::can_filter, kConsumed.size() + 1> f{};
  for (std::size_t i = 0; i < kConsumed.size(); ++i) {
    f[i] = ::can_filter{can::frame_spec(kConsumed[i]).can_id, CAN_SFF_MASK};
  }
  f[kConsumed.size()] = ::can_filter{0x000, kForeignFilterMask};  // 0x000-0x0FF: foreign, counted
  return f;
}
constexpr std::array<::can_filter, kConsumed.size() + 1> kFilters = make_filters();
// The consumed frames whose authenticity the controller checks when it has keys: every one
// (operator commands; the plant's sensor frames, telemetry, digest and heartbeat).
constexpr std::array<FrameId, 9> kVerified{FrameId::OperatorCommand, FrameId::SensorAngle,   FrameId::SensorRate,
                                           FrameId::SensorTime,      FrameId::PlantElectrical, FrameId::PlantActuator,
                                           FrameId::ConfigDigest,    FrameId::HeartbeatPlant,  FrameId::OperatorLaw};
constexpr bool verified_frames_are_consumed_and_protected() {
  for (FrameId v : kVerified) {
    bool consumed = false;
    for (FrameId c : kConsumed) consumed = consumed || c == v;
    if (!consumed || can::secoc::protected_index(v) < 0) return false;
  }
  return kVerified.size() == kConsumed.size();
}
static_assert(verified_frames_are_consumed_and_protected(),
              "with keys, every frame the controller consumes is a protected frame it verifies");
constexpr std::array<::can_filter, kConsumed.size() + 1 + kVerified.size()> make_auth_filters() {
  std::array<::can_filter, kConsumed.size() + 1 + kVerified.size()> f{};
  for (std::size_t i = 0; i < kFilters.size(); ++i) f[i] = kFilters[i];
  for (std::size_t i = 0; i < kVerified.size(); ++i)
    f[kFilters.size() + i] = ::can_filter{can::secoc::auth_can_id(kVerified[i]), CAN_SFF_MASK};
  return f;
}
constexpr auto kAuthFilters = make_auth_filters();

constexpr bool is_consumed(uint32_t can_id) {
  for (FrameId id : kConsumed) {
    if (can::frame_spec(id).can_id == can_id) return true;
  }
  return false;
}

bool corrupt(DecodeStatus s) { return s == DecodeStatus::WrongCrc || s == DecodeStatus::WrongLength; }

constexpr std::array<FrameId, 3> kSensorParts{FrameId::SensorAngle, FrameId::SensorRate,
                                              FrameId::SensorTime};
template <class M> constexpr std::size_t part_index() {
  if constexpr (std::is_same_v<M, can::SensorAngle>) return 0;
  if constexpr (std::is_same_v<M, can::SensorRate>) return 1;
  return 2;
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
    if (!can::accepted(static_cast<DecodeStatus>(i))) t += by_status[i];
  }
  return t;
}

OperatorRequest to_request(const can::OperatorCommand& c) {
  OperatorRequest r;
  r.mode = request_from_wire(c.mode_request);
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

OperatorRequest to_request(const can::OperatorLaw& c) {
  OperatorRequest r;
  r.set_law = true;
  r.law = static_cast<Law>(static_cast<uint8_t>(c.law));
  if (!(c.target_rad <= kTargetUnchanged + 1e-6)) {
    r.set_target = true;
    r.target_rad = c.target_rad;
  }
  return r;
}

can::OperatorLaw to_law_command(Law law, bool set_target, double target_rad) {
  can::OperatorLaw c;
  c.law = to_wire(law);
  c.target_rad = set_target ? target_rad : kTargetUnchanged;
  return c;
}

can::OperatorCommand to_command(const OperatorRequest& r) {
  can::OperatorCommand c;
  c.mode_request = to_wire(r.mode);
  c.target_rad = r.set_target ? r.target_rad : kTargetUnchanged;
  c.wn_rad_s = r.set_gains ? r.wn_rad_s : 0.0;
  c.zeta = r.set_gains ? r.zeta : 0.0;
  return c;
}

FwNode::FwNode(const NodeConfig& cfg, int64_t start_ns)
    : cfg_(cfg), start_ns_(start_ns), signer_(cfg.keys), verifier_(cfg.keys, kVerified), now_ns_(start_ns) {}

std::span<const ::can_filter> FwNode::rx_filters() { return kFilters; }
std::span<const ::can_filter> FwNode::rx_filters_with_auth() { return kAuthFilters; }

void FwNode::count(DecodeCounts& d, DecodeStatus s, bool sensor_frame) {
  ++d.by_status[static_cast<size_t>(s)];
  if (s == DecodeStatus::OkSomeLost) ++c_.lost_frames;
  if (sensor_frame && corrupt(s)) ++e2e_rejected_cycle_;
  if (sensor_frame && (s == DecodeStatus::Repeated || s == DecodeStatus::WrongSequence)) {
    ++e2e_sequence_cycle_;
  }
  if (sensor_frame && s == DecodeStatus::OutOfRange) ++invalid_cycle_;
}

template <class M>
void FwNode::sensor_part(const M& m, int64_t now_ns) {
  saw_counter16(m.sample_counter, now_ns);
  cycles_since_part_[part_index<M>()] = 0;
  const can::SensorJoiner::Result r = join_.add(m);
  const can::SensorJoiner::Counters& jc = join_.counters();
  c_.samples_complete = jc.complete;
  c_.samples_republished = jc.republished;
  c_.samples_superseded = jc.superseded;
  c_.samples_incomplete = jc.incomplete;
  if (r != can::SensorJoiner::Result::New) return;
  const can::SensorState& s = join_.newest();
  sample_seen_ = true;
  sample_last_ns_ = now_ns;
  newest_ = SampleInfo{true, s.sample_counter, s.sim_time_s};
}

template <class M>
void FwNode::telemetry_part(const M& m, int64_t now_ns) {
  saw_counter8(m.sample_counter, now_ns);
  if (!telemetry_.add(m)) return;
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

void FwNode::heartbeat(const can::Heartbeat& m, int64_t now_ns) {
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
}

void FwNode::operator_command(const can::OperatorCommand& m) {
  if (op_count_ == op_queue_.size()) {
    ++c_.op_queue_overflow;
    return;
  }
  op_queue_[(op_head_ + op_count_) % op_queue_.size()] = m;
  ++op_count_;
}

void FwNode::operator_law(const can::OperatorLaw& m) {
  if (law_count_ == law_queue_.size()) {
    ++c_.op_queue_overflow;
    return;
  }
  law_queue_[(law_head_ + law_count_) % law_queue_.size()] = m;
  ++law_count_;
}

void FwNode::config_digest(const can::ConfigDigest& m) {
  ++digest_.frames;
  if (m.item_count != digest_.count) {
    digest_.count = m.item_count;
    digest_.seen_mask = 0;
    digest_.hash.fill(0);
  }
  if (m.item_index >= m.item_count || m.item_index >= PlantDigest::kMaxItems) return;
  digest_.hash[m.item_index] = m.item_hash;
  digest_.seen_mask |= 1u << m.item_index;
}

void FwNode::on_frame(const ::can_frame& in, int64_t now_ns) {
  now_ns_ = now_ns;
  const ::can_frame* authentic = verifier_.on_frame(in, fv_clock_us());
  if (authentic == nullptr) return;  // held for its authenticator, or rejected (counted)
  const ::can_frame& f = *authentic;
  const uint32_t id = f.can_id;
  if ((id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) != 0) {
    ++c_.other.by_status[static_cast<size_t>(DecodeStatus::NotClassic)];
    return;
  }
  if (!is_consumed(id)) {
    ++c_.other.by_status[static_cast<size_t>(can::find_frame(id) ? DecodeStatus::Ok
                                                                    : DecodeStatus::UnknownId)];
    if (id < kForeignBelowId) {
      ++c_.foreign_high_priority;
      ++foreign_cycle_;
    }
    return;
  }
  can::AnyMessage msg;
  FrameId which = FrameId::Count;
  const DecodeStatus s = rx_.receive(f, msg, &which);
  const bool answered = can::accepted(s) || s == DecodeStatus::Repeated;
  switch (which) {
    case FrameId::SensorAngle:
    case FrameId::SensorRate:
    case FrameId::SensorTime:
      if (answered) last_part_ns_ = now_ns;
      count(c_.sensor, s, true);
      break;
    case FrameId::PlantElectrical:
    case FrameId::PlantActuator:
      if (answered) last_part_ns_ = now_ns;
      count(c_.other, s, false);
      break;
    case FrameId::HeartbeatPlant: count(c_.heartbeat, s, false); break;
    case FrameId::OperatorCommand:
    case FrameId::OperatorLaw: count(c_.op, s, false); break;
    default: count(c_.other, s, false); break;
  }
  if (!can::accepted(s)) return;
  std::visit(
      [&](const auto& m) {
        using M = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<M, can::SensorAngle> || std::is_same_v<M, can::SensorRate> ||
                      std::is_same_v<M, can::SensorTime>) {
          sensor_part(m, now_ns);
        } else if constexpr (std::is_same_v<M, can::PlantElectrical> ||
                             std::is_same_v<M, can::PlantActuator>) {
          telemetry_part(m, now_ns);
        } else if constexpr (std::is_same_v<M, can::Heartbeat>) {
          heartbeat(m, now_ns);
        } else if constexpr (std::is_same_v<M, can::OperatorCommand>) {
          operator_command(m);
        } else if constexpr (std::is_same_v<M, can::ConfigDigest>) {
          config_digest(m);
        } else if constexpr (std::is_same_v<M, can::OperatorLaw>) {
          operator_law(m);
        }
      },
      msg);
}

bool FwNode::plant_alive(int64_t now_ns) const {
  int64_t since = hb_seen_ ? hb_last_ns_ : start_ns_;
  if (sample_seen_ && sample_last_ns_ > since) since = sample_last_ns_;
  return now_ns - since < cfg_.heartbeat_timeout_ns;
}

SensedInput FwNode::take_input(int64_t now_ns) {
  now_ns_ = now_ns;
  verifier_.expire(fv_clock_us());
  SensedInput in;
  can::SensorState s;
  if (join_.take(s)) {
    in.has_sample = true;
    in.sample_counter = s.sample_counter;
    in.sample_time_s = s.sim_time_s;
    in.x = TetherState{s.theta_rad, s.rate_rad_s};
  }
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
    in.actuator_sample_counter = t.sample_counter;
    in.res_applied_ohm = t.res_applied_ohm;
    in.open_circuit = t.open_circuit;
    in.setpoint_lost = t.setpoint_lost;
    actuator_pending_ = false;
  }
  in.foreign_frames = foreign_cycle_;
  foreign_cycle_ = 0;

  rx_.timeout(FrameId::OperatorCommand);
  rx_.timeout(FrameId::OperatorLaw);
  for (size_t i = 0; i < kSensorParts.size(); ++i) {
    if (++cycles_since_part_[i] == cfg_.e2e_timeout_cycles + 1) rx_.timeout(kSensorParts[i]);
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

bool FwNode::pop_law(can::OperatorLaw& out) {
  if (law_count_ == 0) return false;
  out = law_queue_[law_head_];
  law_head_ = (law_head_ + 1) % law_queue_.size();
  --law_count_;
  return true;
}

bool FwNode::push(const ::can_frame& f) {
  if (!push_one(f)) return false;
  ::can_frame auth{};
  if (signer_.enabled() && signer_.sign(f, fv_clock_us(), auth)) push_one(auth);
  return true;
}

bool FwNode::push_one(const ::can_frame& f) {
  if (outbox_size_ == outbox_.size()) {
    ++c_.tx_failed;
    return false;
  }
  outbox_[outbox_size_++] = f;
  ++c_.tx_frames;
  return true;
}

template <class M>
bool FwNode::encode_push(const M& m, bool count_clamped) {
  if (outbox_size_ == outbox_.size()) {  // refused before the alive counter moves
    ++c_.tx_failed;
    return false;
  }
  ::can_frame f{};
  const can::EncodeStatus e = tx_.encode(m, f);
  if (e == can::EncodeStatus::NotANumber) {
    ++c_.encode_refused;
    return false;
  }
  if (count_clamped && e == can::EncodeStatus::Clamped) ++c_.encode_clamped;
  return push(f);
}

bool FwNode::send_setpoint(const ControllerOutput& o, uint16_t sample_counter) {
  if (!o.setpoint_valid) return false;
  can::ResistorSetpoint m;
  m.open_circuit = o.command.open_circuit;
  m.res_u_ohm = o.command.open_circuit ? 0.0 : o.command.res_u_ohm;
  m.sample_counter = sample_counter;
  return encode_push(m, true);
}

bool FwNode::send_status(const ControllerOutput& o, uint64_t cycle_slips, int64_t worst_exec_ns) {
  ++status_cycle_;
  can::ControllerStatus st;
  st.mode = to_wire(o.mode);
  st.target_rad = o.target_rad;
  st.saturation = to_wire(o.saturation);
  st.cycle_counter = status_cycle_;
  st.fault_flags = o.fault_flags;
  st.law = static_cast<uint8_t>(o.law);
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
  // Four separate frames: a NaN target (never expected) refuses only its own frame.
  bool ok = encode_push(st);
  ok = encode_push(r) && ok;
  ok = encode_push(l) && ok;
  ok = encode_push(to_estimate(o)) && ok;
  return ok;
}

bool FwNode::send_heartbeat(can::NodeState state, uint32_t uptime_s) {
  can::Heartbeat h;
  h.node = can::Node::Controller;
  h.state = state;
  h.uptime_s = uptime_s;
  return encode_push(h);
}

bool FwNode::send_sim_step(uint32_t step_index, double dt_s) {
  can::SimStep s;
  s.step_index = step_index;
  s.dt_s = dt_s;
  return encode_push(s);
}

bool FwNode::send_operator(const can::OperatorCommand& c) { return encode_push(c); }

}  // namespace tether::fw
