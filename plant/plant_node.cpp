#include "plant/plant_node.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <span>
#include <variant>

#include "can/codec/signal_codec.hpp"
#include "common/config_digest.hpp"

namespace tether::plant {

namespace cc = tether::can;

namespace {
constexpr double kEps = 1e-9;

// Writes `raw` into the signal `name` of an already encoded E2E frame and re-seals the CRC:
// used only by the sensor NaN / out-of-range fault hooks, which must put values on the bus
// that the encoder (rightly) refuses to produce.
void overwrite_raw(::can_frame& f, cc::FrameId id, std::size_t signal, int64_t raw) {
  const cc::FrameSpec& spec = cc::frame_spec(id);
  const cc::SignalSpec& s = spec.signals[signal];
  const uint64_t mask = s.bit_length >= 64 ? ~0ull : ((1ull << s.bit_length) - 1);
  std::span<uint8_t, 8> data(f.data, 8);
  cc::set_bits(data, s.start_bit, s.bit_length, static_cast<uint64_t>(raw) & mask);
  f.data[0] = cc::e2e_crc(spec.data_id, std::span<const uint8_t>(f.data, f.len));
}
}  // namespace

std::vector<::can_filter> receive_filters() {
  std::vector<::can_filter> f;
  f.reserve(kConsumedFrames.size());
  for (cc::FrameId id : kConsumedFrames) f.push_back({cc::frame_spec(id).can_id, CAN_SFF_MASK});
  return f;
}

std::vector<::can_filter> auth_receive_filters() {
  std::vector<::can_filter> f;
  for (cc::FrameId id : kVerifiedFrames) f.push_back({cc::secoc::auth_can_id(id), CAN_SFF_MASK});
  return f;
}

PlantNode::PlantNode(const Params& p, const NodeConfig& cfg)
    : params_(p),
      cfg_(cfg),
      plant_(p, cfg.from_rad, equilibrium_input(Physics(p), cfg.from_rad)),
      schedule_(cfg.faults),
      verifier_(cfg.keys, kVerifiedFrames),
      signer_(cfg.keys) {
  if (cfg.from_rate_rad_s != 0.0) plant_.set_initial_rate(cfg.from_rate_rad_s);
  outbox_.reserve(64);
  rows_.reserve(64);
}

bool PlantNode::finished() const {
  return cfg_.duration_s > 0.0 && plant_.state().t_s >= cfg_.duration_s - kEps;
}

template <class M>
bool PlantNode::encode(const M& msg, ::can_frame& f) {
  const cc::EncodeStatus st = tx_.encode(msg, f);
  if (st == cc::EncodeStatus::NotANumber) {
    ++c_.encode_refused;
    return false;
  }
  if (st == cc::EncodeStatus::Clamped) ++c_.encode_clamped;
  return true;
}

void PlantNode::push(const ::can_frame& f) {
  outbox_.push_back(f);
  ::can_frame auth{};
  if (signer_.enabled() &&
      signer_.sign(f, cc::secoc::freshness_clock_us(now_ns_, cfg_.freshness_offset_ns), auth))
    outbox_.push_back(auth);
}

template <class M>
void PlantNode::emit(const M& msg) {
  ::can_frame f{};
  if (encode(msg, f)) push(f);
}

void PlantNode::send_heartbeat(int64_t wall_ns, cc::NodeState state) {
  cc::Heartbeat hb;
  hb.node = cc::Node::Plant;
  hb.state = state;
  hb.uptime_s = static_cast<uint32_t>(std::max<int64_t>(0, wall_ns - wall0_ns_) / 1'000'000'000);
  emit(hb);
  ++c_.heartbeats;
  send_config_digest();
}

void PlantNode::send_config_digest() {
  const SharedConfig mine{params_, cfg_.lockstep};
  for (std::size_t i = 0; i < kSharedValues.size(); ++i) {
    cc::ConfigDigest d;
    d.item_index = static_cast<uint8_t>(i);
    d.item_count = static_cast<uint8_t>(kSharedValues.size());
    d.item_hash = shared_value_hash(i, mine);
    emit(d);
  }
  ++c_.config_digests;
}

void PlantNode::start(int64_t wall_ns) {
  started_ = true;
  wall0_ns_ = wall_ns;
  send_heartbeat(wall_ns, cc::NodeState::BootUp);
  next_heartbeat_ns_ = wall_ns + cfg_.heartbeat_period_ns;
  next_republish_ns_ = wall_ns + cfg_.republish_period_ns;
  next_sample_s_ = 0.0;
  reach_sample(true);  // sample 0 at t = 0
}

void PlantNode::publish_sensor(const SensorReading& r, bool have) {
  if (!have) return;  // dropout
  const uint16_t k = static_cast<uint16_t>(sample_ & 0xFFFFu);
  const SensorFault sf = plant_.sensor_fault().kind;
  cc::SensorAngle a;
  a.sample_counter = k;
  if (sf == SensorFault::NotANumber || sf == SensorFault::OutOfRange) {
    // Encode a placeholder, then put the faulty raw value in (see the header), then sign it.
    a.theta_rad = 0.0;
    ::can_frame f{};
    if (!encode(a, f)) return;
    const cc::SignalSpec& s = cc::frame_spec(cc::FrameId::SensorAngle).signals[1];
    int64_t raw = cc::raw_max(s) + 1;  // NaN: first raw value beyond +pi
    if (sf == SensorFault::OutOfRange) {
      const double lim = std::ldexp(1.0, s.bit_length - 1) - 1.0;
      const double v = std::isfinite(r.theta_rad) ? r.theta_rad / s.factor : lim;
      raw = static_cast<int64_t>(std::llround(std::clamp(v, -lim, lim)));
    }
    overwrite_raw(f, cc::FrameId::SensorAngle, 1, raw);
    push(f);
  } else {
    a.theta_rad = r.theta_rad;
    emit(a);
  }
  cc::SensorRate rt;
  rt.sample_counter = k;
  rt.rate_rad_s = r.rate_rad_s;
  emit(rt);
  cc::SensorTime tm;
  tm.sample_counter = k;
  tm.sim_time_s = r.t_s;
  emit(tm);
}

void PlantNode::publish_telemetry() {
  const uint8_t k = static_cast<uint8_t>(sample_ & 0xFFu);
  // The resistor as it was at the sample instant (the row), not now: a setpoint that arrived
  // after the instant, before this publication (real-time catch-up), acts from the next step.
  const ActuatorStatus& as = plant_.actuator();
  cc::PlantElectrical e;
  e.sample_counter = k;
  e.current_A = last_row_.current_A;
  e.emf_V = last_row_.emf_V;
  e.setpoint_lost = last_row_.setpoint_lost;
  e.open_circuit = last_row_.open_circuit;
  e.fault_active = plant_.sensor_fault().kind != SensorFault::None ||
                   plant_.actuator_fault().kind != ActuatorFault::None;
  e.res_clamped = as.res_clamped;
  emit(e);
  cc::PlantActuator pa;
  pa.sample_counter = k;
  pa.res_applied_ohm = last_row_.open_circuit ? 0.0 : last_row_.res_applied_ohm;
  pa.power_W = last_row_.power_W;
  emit(pa);
  cc::PlantThermal pt;
  pt.sample_counter = k;
  pt.tether_K = last_row_.tether_K;
  pt.res_i_ohm = last_row_.res_i_ohm;
  pt.bank_K = last_row_.bank_K;
  pt.bank_power_W = last_row_.bank_power_W;
  pt.bank_derated = last_row_.bank_derated;
  emit(pt);
}

void PlantNode::publish_current() {
  publish_telemetry();  // first: a receiver that has the whole sensor sample has its telemetry too
  publish_sensor(last_reading_.value_or(SensorReading{}), last_reading_.has_value());
  ++c_.samples_published;
}

void ThermalExtremes::add(const TelemetryRow& r) {
  if (!have) {
    have = true;
    min_tether_K = max_tether_K = r.tether_K;
    min_res_i_ohm = max_res_i_ohm = r.res_i_ohm;
    max_bank_K = r.bank_K;
    max_bank_power_W = r.bank_power_W;
  }
  min_tether_K = std::min(min_tether_K, r.tether_K);
  max_tether_K = std::max(max_tether_K, r.tether_K);
  min_res_i_ohm = std::min(min_res_i_ohm, r.res_i_ohm);
  max_res_i_ohm = std::max(max_res_i_ohm, r.res_i_ohm);
  max_bank_K = std::max(max_bank_K, r.bank_K);
  max_bank_power_W = std::max(max_bank_power_W, r.bank_power_W);
  if (r.bank_derated) ++derated_samples;
}

void PlantNode::reach_sample(bool publish) {
  schedule_.apply_due(plant_.state().t_s, [this](const ScheduledFault& f) {
    inject(f.kind, f.value, f.duration_s);
    ++c_.faults_scheduled;
  });
  const PlantState& st = plant_.state();
  last_reading_ = plant_.sense();
  const Electrical el = plant_.electrical();
  const ActuatorStatus& as = plant_.actuator();
  TelemetryRow r{};
  r.t_s = st.t_s;
  r.sample = sample_;
  r.theta_rad = st.x.theta_rad;
  r.rate_rad_s = st.x.rate_rad_s;
  r.sensed_theta_rad = last_reading_ ? last_reading_->theta_rad : std::nan("");
  r.sensed_rate_rad_s = last_reading_ ? last_reading_->rate_rad_s : std::nan("");
  r.res_applied_ohm = as.applied.res_u_ohm;
  r.open_circuit = as.applied.open_circuit;
  r.res_commanded_ohm = as.commanded.open_circuit ? std::nan("") : as.commanded.res_u_ohm;
  r.setpoint_lost = as.setpoint_lost;
  r.current_A = el.current_A;
  r.emf_V = el.emf_V;
  r.power_W = el.power_W;
  r.sensor_fault = plant_.sensor_fault().kind;
  r.actuator_fault = plant_.actuator_fault().kind;
  r.published = publish;
  r.tether_K = st.th.tether_K;
  r.res_i_ohm = plant_.res_i_ohm();
  r.bank_K = st.th.bank_K;
  r.bank_power_W = plant_.bank_power_W();
  r.bank_derated = st.bank_derated;
  thermal_.add(r);
  last_row_ = r;
  ++c_.samples;
  if (publish) {
    rows_.push_back(r);
    publish_current();
    return;
  }
  if (held_) {
    rows_.push_back(*held_);
    ++c_.samples_skipped;
  }
  held_ = r;
}

void PlantNode::publish_held() {
  held_->published = true;
  rows_.push_back(*held_);
  held_.reset();
  publish_current();
}

double PlantNode::realtime_target_s(int64_t wall_ns) const {
  return cfg_.time_scale * static_cast<double>(wall_ns - wall0_ns_) * 1e-9;
}

void PlantNode::advance_realtime(double target_s, bool publish) {
  if (cfg_.duration_s > 0.0) target_s = std::min(target_s, cfg_.duration_s);
  const double h = params_.plant.step_s;
  const double period = params_.sensor.period_s;
  for (;;) {
    const double t = plant_.state().t_s;
    const double next_sample = static_cast<double>(sample_ + 1) * period;
    const double next_step = (std::floor(t / h + kEps) + 1.0) * h;
    const double t_next = std::min(next_sample, next_step);
    if (t_next > target_s + kEps) break;
    plant_.step(t_next - t);
    if (std::abs(t_next - next_sample) <= kEps * std::max(1.0, next_sample)) {
      ++sample_;
      reach_sample(false);
    }
  }
  if (publish && held_) publish_held();
}

void PlantNode::tick(int64_t wall_ns) {
  now_ns_ = wall_ns;
  if (!started_) start(wall_ns);
  verifier_.expire(cc::secoc::freshness_clock_us(wall_ns, cfg_.freshness_offset_ns));
  if (!cfg_.lockstep) {
    advance_realtime(realtime_target_s(wall_ns), true);
  } else if (wall_ns >= next_republish_ns_) {
    publish_current();
    ++c_.republished;
    next_republish_ns_ = wall_ns + cfg_.republish_period_ns;
  }
  if (wall_ns >= next_heartbeat_ns_) {
    send_heartbeat(wall_ns, cc::NodeState::Operational);
    next_heartbeat_ns_ += cfg_.heartbeat_period_ns;
    if (next_heartbeat_ns_ <= wall_ns) next_heartbeat_ns_ = wall_ns + cfg_.heartbeat_period_ns;
  }
}

int64_t PlantNode::next_deadline_ns() const {
  if (!started_) return INT64_MIN;
  int64_t d = next_heartbeat_ns_;
  if (cfg_.lockstep) {
    d = std::min(d, next_republish_ns_);
  } else if (!finished()) {
    const double h = params_.plant.step_s;
    const double t = plant_.state().t_s;
    const double next_sim = std::min((std::floor(t / h + kEps) + 1.0) * h,
                                      static_cast<double>(sample_ + 1) * params_.sensor.period_s);
    const double wall_off_ns = next_sim / cfg_.time_scale * 1e9;
    d = std::min(d, wall0_ns_ + static_cast<int64_t>(std::ceil(wall_off_ns)));
  }
  return d;
}

void PlantNode::on_step(const cc::SimStep& m, int64_t wall_ns) {
  if (!cfg_.lockstep) {
    ++c_.steps_in_realtime;
    return;
  }
  const uint32_t cur = static_cast<uint32_t>(sample_ & 0xFFFFFFFFu);
  if (m.step_index == static_cast<uint32_t>(cur - 1u) && sample_ > 0) {
    publish_current();
    ++c_.steps_republished;
    ++c_.republished;
    next_republish_ns_ = wall_ns + cfg_.republish_period_ns;
    return;
  }
  if (m.step_index != cur) {
    ++c_.steps_ignored;
    return;
  }
  if (!(m.dt_s > 0.0)) {
    ++c_.steps_bad_dt;
    return;
  }
  if (finished()) {
    ++c_.steps_after_end;
    return;
  }
  if (std::abs(m.dt_s - params_.controller.period_s) > 1e-3) ++c_.dt_mismatch;
  plant_.step(m.dt_s);
  ++sample_;
  ++c_.steps;
  reach_sample(true);
  next_republish_ns_ = wall_ns + cfg_.republish_period_ns;
}

bool PlantNode::apply_fault(const cc::FaultInject& m) {
  const std::optional<FaultKind> kind = fault_kind_from_wire(m.fault_kind);
  if (!kind) {
    ++c_.faults_rejected;
    return false;
  }
  const SensorFault sf = sensor_fault_of(*kind);
  const ActuatorFault af = actuator_fault_of(*kind);
  if (!m.enable) {
    const bool all = *kind == FaultKind::All;
    const bool sensor_match = all || (sf != SensorFault::None && plant_.sensor_fault().kind != SensorFault::None);
    const bool actuator_match =
        all || (af != ActuatorFault::None && plant_.actuator_fault().kind != ActuatorFault::None);
    if (sensor_match) plant_.set_sensor_fault(SensorFault::None, 0.0, 0.0);
    if (actuator_match) plant_.set_actuator_fault(ActuatorFault::None, 0.0, 0.0);
    ++c_.faults_cleared;
    return true;
  }
  // Value checks per kind (units as in the header); kinds without a value ignore it.
  if (!fault_value_valid(*kind, m.value, params_.actuator.res_u_max_ohm)) {
    ++c_.faults_rejected;
    return false;
  }
  inject(*kind, fault_takes_value(*kind) ? m.value : 0.0, 0.0);
  ++c_.faults_applied;
  return true;
}

void PlantNode::inject(FaultKind kind, double value, double duration_s) {
  const SensorFault sf = sensor_fault_of(kind);
  if (sf != SensorFault::None) plant_.set_sensor_fault(sf, value, duration_s);
  else plant_.set_actuator_fault(actuator_fault_of(kind), value, duration_s);
}

void PlantNode::on_report(const cc::ControllerReport& r) {
  ctl_.have_status = true;
  ctl_.mode = r.mode;
  ctl_.target_rad = r.target_rad;
  ctl_.fault_flags = r.fault_flags;
  ctl_.res_u_cmd_ohm = r.res_u_cmd_ohm;
  ctl_.cycle_slips = r.cycle_slips;
  ctl_.worst_exec_us = r.worst_exec_us;
}

void PlantNode::on_heartbeat(const cc::Heartbeat& m) {
  // A controller that has just booted gets the digest at once rather than with the next
  // heartbeat (it checks it before its first step); once per boot-up, not per repeat.
  if (m.state == cc::NodeState::BootUp &&
      (!ctl_.have_heartbeat || ctl_.heartbeat_state != cc::NodeState::BootUp))
    send_config_digest();
  if (ctl_.have_heartbeat &&
      (m.uptime_s < ctl_.uptime_s ||
       (m.state == cc::NodeState::BootUp && ctl_.heartbeat_state != cc::NodeState::BootUp)))
    ++ctl_.restarts_seen;
  ctl_.have_heartbeat = true;
  ctl_.uptime_s = m.uptime_s;
  ctl_.heartbeat_state = m.state;
}

void PlantNode::on_frame(const ::can_frame& in, int64_t wall_ns, int64_t rx_wall_ns) {
  if (!cfg_.lockstep && started_) {
    const double before_s = plant_.state().t_s;
    advance_realtime(realtime_target_s(std::min(rx_wall_ns, wall_ns)), false);
    if (plant_.state().t_s > before_s) ++c_.frames_caught_up;
  }
  on_frame(in, wall_ns);
}

void PlantNode::on_frame(const ::can_frame& in, int64_t wall_ns) {
  now_ns_ = wall_ns;
  if (!started_) start(wall_ns);
  const ::can_frame* authentic =
      verifier_.on_frame(in, cc::secoc::freshness_clock_us(wall_ns, cfg_.freshness_offset_ns));
  if (authentic == nullptr) return;  // held for its authenticator, or rejected (counted)
  const ::can_frame& f = *authentic;
  const cc::FrameSpec* spec = cc::find_frame(f.can_id & CAN_SFF_MASK);
  if (spec == nullptr || (f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) != 0) {
    ++c_.unknown_id;
    return;
  }
  if (!consumes(spec->key)) {
    ++c_.not_for_us;
    return;
  }
  auto reject = [&](cc::DecodeStatus st) {
    ++c_.rejected[static_cast<std::size_t>(spec->key)][static_cast<std::size_t>(st)];
    ++c_.rejected_total;
  };
  cc::AnyMessage msg;
  cc::DecodeStatus st = rx_.receive(f, msg);
  if (spec->key == cc::FrameId::HeartbeatController &&
      (st == cc::DecodeStatus::WrongSequence || st == cc::DecodeStatus::Repeated)) {
    // A restarted controller starts its alive counter afresh: its BootUp heartbeat can look
    // repeated or out of sequence. Counted as rejected, then re-synchronised (CRC still
    // checked) so that the restart is seen.
    reject(st);
    ++ctl_.heartbeat_resyncs;
    rx_.e2e_state(spec->key).timeout();
    st = rx_.receive(f, msg);
  }
  if (!cc::accepted(st)) return reject(st);
  if (const auto* m = std::get_if<cc::ResistorSetpoint>(&msg)) {
    ++c_.setpoints;
    if (!plant_.command(ResistorInput{m->open_circuit, m->res_u_ohm})) ++c_.setpoints_rejected;
  } else if (const auto* step = std::get_if<cc::SimStep>(&msg)) {
    on_step(*step, wall_ns);
  } else if (const auto* fault = std::get_if<cc::FaultInject>(&msg)) {
    apply_fault(*fault);
  } else if (const auto* status = std::get_if<cc::ControllerStatus>(&msg)) {
    if (report_.add(*status)) on_report(report_.sample());
  } else if (const auto* res = std::get_if<cc::ControllerResistance>(&msg)) {
    if (report_.add(*res)) on_report(report_.sample());
  } else if (const auto* loop = std::get_if<cc::ControllerLoop>(&msg)) {
    if (report_.add(*loop)) on_report(report_.sample());
  } else if (const auto* hb = std::get_if<cc::Heartbeat>(&msg)) {
    on_heartbeat(*hb);
  }
}

void RunStats::add(const TelemetryRow& r, bool have_setpoint, const ControllerView& ctl) {
  if (have_setpoint && !r.open_circuit) {
    if (!have_res) {
      min_res_applied_ohm = max_res_applied_ohm = r.res_applied_ohm;
      have_res = true;
    }
    min_res_applied_ohm = std::min(min_res_applied_ohm, r.res_applied_ohm);
    max_res_applied_ohm = std::max(max_res_applied_ohm, r.res_applied_ohm);
  }
  if (ctl.have_status) {
    have_target = true;
    target_rad = ctl.target_rad;
  }
  if (have_target) {
    settle.add(r.t_s, r.theta_rad, target_rad);
  } else {
    settle.add_without_target(r.t_s);
  }
}

}  // namespace tether::plant
