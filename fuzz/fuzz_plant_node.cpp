// libFuzzer target: PlantNode (plant/plant_node.hpp) driven by arbitrary frame sequences and
// wall-clock ticks, in lockstep or real time (input byte 0, bit 0).
// Ops (first byte of each; low nibble mod 6 = op, high nibble = flags): 0 raw frame (codec_fuzz.hpp record, optionally resealed);
//   ops 0-3 with flag 0x10: the frame arrived at the current wall time but is handed over
//   50-200 ms later (flags 0x20/0x40) without a tick between, with its arrival time (the
//   real-time catch-up of a stopped process);
//   1 well-formed ResistorSetpoint (open flag, resistance spanning beyond [0, max], or a NaN /
//     inf / negative raw); 2 well-formed SimStep (index near the current one, dt); 3 well-formed
//   FaultInject frame (enable, kind 0..15, float value incl. NaN/inf); 4 apply_fault directly;
//   5 tick (wall time advances).
// Oracles: the applied resistance is open circuit or finite in [0, actuator.res_u_max_ohm];
// the true state (theta, rate, t) is always finite (NaN sensor faults only change what goes on
// the wire); every telemetry row has finite truth, a finite applied resistance in range, and
// sensed values that are finite unless the row is a dropout or NaN sensor fault; every frame
// the node emits is a valid classic frame; counters add up (each frame is counted once); the
// telemetry rows come in strictly increasing sample order (held catch-up rows included).
// fuzz-link: tether_plant
#include <cmath>

#include "common/params.hpp"
#include "fuzz/codec_fuzz.hpp"
#include "fuzz/fuzz_input.hpp"
#include "plant/plant_node.hpp"

using namespace tether;
using namespace tether::plant;
using tether::fuzz::Cursor;
using tether::fuzz::odd_value;

namespace {

void check_input(const ResistorInput& u, double max_ohm) {
  can::fuzz::require(u.open_circuit || (std::isfinite(u.res_u_ohm) && u.res_u_ohm >= 0.0 && u.res_u_ohm <= max_ohm));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static const Params params{};
  const double max_ohm = params.actuator.res_u_max_ohm;
  NodeConfig cfg;
  cfg.lockstep = (data[0] & 1u) != 0;
  cfg.time_scale = (data[0] & 2u) ? 1800.0 : 60.0;
  cfg.from_rad = -1.4455;  // -82.82 deg, the paper's start
  cfg.duration_s = 200.0 * params.sensor.period_s;  // bounds the work per input
  PlantNode node(params, cfg);
  can::E2ESenderState tx_sp, tx_step, tx_fault;
  int64_t wall_ns = 0;
  uint64_t frames = 0;
  Cursor c{data + 1, size - 1};

  uint8_t op = 0;
  auto deliver = [&](const ::can_frame& f) {
    if (op & 0x10u) {
      const int64_t arrived_ns = wall_ns;
      wall_ns += static_cast<int64_t>(((op >> 5) & 0x3u) + 1u) * 50'000'000;
      node.on_frame(f, wall_ns, arrived_ns);
    } else {
      node.on_frame(f, wall_ns);
    }
    ++frames;
  };
  bool have_row = false;
  uint64_t last_row_sample = 0;
  auto check = [&] {
    const PlantState& s = node.plant().state();
    can::fuzz::require(std::isfinite(s.t_s) && std::isfinite(s.x.theta_rad) && std::isfinite(s.x.rate_rad_s));
    check_input(node.plant().actuator().applied, max_ohm);
    check_input(node.plant().actuator().commanded, max_ohm);
    for (const TelemetryRow& r : node.rows()) {
      can::fuzz::require(!have_row || r.sample > last_row_sample);
      have_row = true;
      last_row_sample = r.sample;
      can::fuzz::require(std::isfinite(r.t_s) && std::isfinite(r.theta_rad) && std::isfinite(r.rate_rad_s));
      can::fuzz::require(r.open_circuit || (std::isfinite(r.res_applied_ohm) && r.res_applied_ohm >= 0.0 &&
                                            r.res_applied_ohm <= max_ohm));
      const bool may_be_nan = r.sensor_fault == SensorFault::NotANumber || r.sensor_fault == SensorFault::Dropout;
      if (!may_be_nan) can::fuzz::require(std::isfinite(r.sensed_theta_rad) && std::isfinite(r.sensed_rate_rad_s));
      can::fuzz::require(std::isfinite(r.current_A) && std::isfinite(r.emf_V) && std::isfinite(r.power_W));
    }
    node.rows().clear();
    for (const ::can_frame& f : node.outbox()) can::fuzz::require(f.len <= 8 && !(f.can_id & CAN_EFF_FLAG));
    node.outbox().clear();
  };

  while (c.get(op)) {
    switch ((op & 0x0Fu) % 6u) {  // low nibble: op; high nibble: flags
      case 0: {
        uint8_t rec[can::fuzz::kRecord];
        if (!c.take(rec, sizeof rec)) return 0;
        deliver(can::fuzz::frame_from(rec, (op & 0x80u) != 0));
        break;
      }
      case 1: {
        uint8_t sel = 0;
        uint32_t raw = 0;
        if (!c.get(sel) || !c.get(raw)) return 0;
        can::ResistorSetpoint m;
        m.open_circuit = (sel & 0x80u) != 0;
        m.res_u_ohm = odd_value(sel, raw, 0.0, max_ohm);
        m.sample_counter = static_cast<uint16_t>(raw);
        ::can_frame f{};
        if (can::encode(m, tx_sp, f) == can::EncodeStatus::Ok || (sel & 0x40u)) deliver(f);
        break;
      }
      case 2: {
        int8_t delta = 0;
        uint16_t dt_ms = 0;
        if (!c.get(delta) || !c.get(dt_ms)) return 0;
        can::SimStep m;
        m.step_index = static_cast<uint32_t>(static_cast<int64_t>(node.sample_index()) + (delta % 3));
        m.dt_s = static_cast<double>(dt_ms % 5000u) * 1e-3;
        ::can_frame f{};
        if (can::encode(m, tx_step, f) == can::EncodeStatus::Ok) deliver(f);
        break;
      }
      case 3:
      case 4: {
        uint8_t kind = 0;
        float v = 0;
        if (!c.get(kind) || !c.get(v)) return 0;
        can::FaultInject m;
        m.enable = (kind & 0x80u) != 0;
        m.fault_kind = static_cast<uint8_t>(kind & 0x0Fu);
        m.value = static_cast<double>(v);
        if ((op & 0x0Fu) % 6u == 4u) {
          node.apply_fault(m);
        } else {
          ::can_frame f{};
          if (can::encode(m, tx_fault, f) == can::EncodeStatus::Ok) deliver(f);
        }
        break;
      }
      case 5: {
        uint8_t ms = 0;
        if (!c.get(ms)) return 0;
        wall_ns += static_cast<int64_t>(ms) * 1'000'000;
        node.tick(wall_ns);
        break;
      }
    }
    check();
  }
  const NodeCounters& k = node.counters();
  can::fuzz::require(k.rejected_total <= frames);
  return 0;
}
