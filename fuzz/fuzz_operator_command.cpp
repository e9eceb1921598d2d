// libFuzzer target: the controller's operator-command path as tether-fw runs it (fw_app.cpp):
// frames -> FwNode::on_frame -> pop_operator -> to_request -> Controller::request, interleaved
// with sensor samples and Controller::step cycles.
// Input: a stream of ops (first byte of each selects it):
//   (op byte: low nibble mod 5 = op, high nibble = flags)
//   0: raw frame (11-byte record of codec_fuzz.hpp, optionally resealed with a valid CRC)
//   1: well-formed OperatorCommand (mode byte 0..15, raw target / wn / zeta from the input)
//   2: well-formed sensor sample (angle, rate, time from the input; counter from the input)
//   3: control cycle: take_input, every queued command (and OperatorLaw, from raw frames on
//      0x202) to Controller::request, step(dt)
//   4: plant heartbeat (state byte, uptime)
// Oracles (controller.hpp, fw_node.hpp): the mode is always a valid Mode; a sent setpoint is
// open circuit or finite in [0, res_u_max]; the target always passes check_target and the
// gains check_gains (a rejected request changes nothing); an Accepted request with a target
// sets exactly that target; the node never refuses to encode a setpoint (guard runs first);
// every received frame is counted once; the outbox never overflows between two flushes.
// fuzz-link: tether_fw
#include <cmath>
#include <string>

#include "common/params.hpp"
#include "common/physics.hpp"
#include "firmware/controller.hpp"
#include "firmware/fw_node.hpp"
#include "fuzz/codec_fuzz.hpp"
#include "fuzz/fuzz_input.hpp"

using namespace tether;
using namespace tether::fw;
using tether::fuzz::Cursor;
using tether::fuzz::scaled;  // spans a bit beyond [lo, hi]

namespace {

void check_state(const Controller& ctl) {
  can::fuzz::require(static_cast<uint8_t>(ctl.mode()) <= static_cast<uint8_t>(Mode::Safe));
  can::fuzz::require(static_cast<uint8_t>(ctl.operator_mode()) <= static_cast<uint8_t>(ModeRequest::Safe));
  can::fuzz::require(std::isfinite(ctl.target_rad()));
  can::fuzz::require(check_target(ctl.physics(), ctl.target_rad()).ok);
  can::fuzz::require(check_gains(ctl.wn_rad_s(), ctl.zeta()));
  can::fuzz::require(std::isfinite(ctl.target_res_u_ohm()) && ctl.target_res_u_ohm() >= 0.0);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  static const Params params{};
  static const Physics ph(params);
  const double res_max = params.actuator.res_u_max_ohm;

  FwNode node(NodeConfig{}, 0);
  Controller ctl(ph, SafetyParams{}, ModeRequest::Standby);
  can::E2ESenderState tx_op, tx_angle, tx_rate, tx_time, tx_hb;
  int64_t now_ns = 0;
  uint64_t handled = 0;
  Cursor c{data, size};
  check_state(ctl);

  auto deliver = [&](const ::can_frame& f) {
    node.on_frame(f, now_ns);
    ++handled;
  };

  uint8_t op = 0;
  while (c.get(op)) {
    switch ((op & 0x0Fu) % 5u) {  // low nibble: op; high nibble: flags
      case 0: {
        uint8_t rec[can::fuzz::kRecord];
        if (!c.take(rec, sizeof rec)) return 0;
        deliver(can::fuzz::frame_from(rec, (op & 0x80u) != 0));
        break;
      }
      case 1: {
        uint8_t mode = 0;
        uint32_t t = 0, w = 0, z = 0;
        if (!c.get(mode) || !c.get(t) || !c.get(w) || !c.get(z)) return 0;
        can::OperatorCommand m;
        m.mode_request = static_cast<can::ControllerMode>(mode & 0x0Fu);  // raw wire value, on purpose
        m.target_rad = (op & 0x40u) ? kTargetUnchanged : scaled(t, -M_PI, M_PI);
        m.wn_rad_s = (op & 0x20u) ? 0.0 : scaled(w, 0.0, 6.5535e-3);
        m.zeta = (op & 0x20u) ? 0.0 : scaled(z, 0.0, 10.23);
        ::can_frame f{};
        if (can::encode(m, tx_op, f) != can::EncodeStatus::Ok && !(op & 0x10u)) break;
        deliver(f);
        break;
      }
      case 2: {
        uint16_t k = 0;
        uint32_t a = 0, r = 0, tt = 0;
        if (!c.get(k) || !c.get(a) || !c.get(r) || !c.get(tt)) return 0;
        ::can_frame f{};
        can::SensorAngle sa{k, scaled(a, -M_PI, M_PI)};
        if (can::encode(sa, tx_angle, f) == can::EncodeStatus::Ok || (op & 0x10u)) deliver(f);
        can::SensorRate sr{k, scaled(r, -0.004, 0.004)};
        if (can::encode(sr, tx_rate, f) == can::EncodeStatus::Ok || (op & 0x10u)) deliver(f);
        can::SensorTime st{k, static_cast<double>(tt % 100000u)};
        if (can::encode(st, tx_time, f) == can::EncodeStatus::Ok || (op & 0x10u)) deliver(f);
        break;
      }
      case 3: {
        uint8_t missed = 0;
        if (!c.get(missed)) return 0;
        const double dt_s = params.controller.period_s * (1.0 + (missed % 4u));
        now_ns += static_cast<int64_t>(dt_s * 1e9 / 1800.0);
        const SensedInput in = node.take_input(now_ns);
        can::OperatorCommand cmd;
        while (node.pop_operator(cmd)) {
          const OperatorRequest req = to_request(cmd);
          const double target_before = ctl.target_rad();
          const double wn_before = ctl.wn_rad_s(), zeta_before = ctl.zeta();
          const Mode mode_before = ctl.mode();
          const RequestResult res = ctl.request(req);
          can::fuzz::require(static_cast<uint8_t>(res) <= static_cast<uint8_t>(RequestResult::LawInManeuver));
          if (res != RequestResult::Accepted) {
            can::fuzz::require(ctl.target_rad() == target_before && ctl.wn_rad_s() == wn_before &&
                               ctl.zeta() == zeta_before && ctl.mode() == mode_before);
          } else if (req.set_target) {
            can::fuzz::require(ctl.target_rad() == req.target_rad);
          }
          check_state(ctl);
        }
        can::OperatorLaw law;
        while (node.pop_law(law)) {
          const OperatorRequest req = to_request(law);
          const Law law_before = ctl.law();
          const Mode mode_before = ctl.mode();
          const double target_before = ctl.target_rad();
          const RequestResult res = ctl.request(req);
          can::fuzz::require(static_cast<uint8_t>(res) <= static_cast<uint8_t>(RequestResult::LawInManeuver));
          if (res == RequestResult::Accepted) {
            can::fuzz::require(ctl.law() == req.law);
          } else {
            can::fuzz::require(ctl.law() == law_before && ctl.target_rad() == target_before);
          }
          if (res == RequestResult::LawInManeuver) {
            can::fuzz::require(mode_before == Mode::Maneuver && !req.set_target && req.law != law_before);
          }
          check_state(ctl);
        }
        const ControllerOutput out = ctl.step(in, dt_s);
        can::fuzz::require(static_cast<uint8_t>(out.mode) <= static_cast<uint8_t>(Mode::Safe));
        if (out.setpoint_valid) {
          can::fuzz::require(setpoint_in_range(out.command, res_max));
          can::fuzz::require(out.command.open_circuit || std::isfinite(out.command.res_u_ohm));
        }
        can::fuzz::require(std::isfinite(out.target_rad) && std::isfinite(out.time_s));
        check_state(ctl);
        node.send_setpoint(out, static_cast<uint16_t>(in.sample_counter));
        node.send_status(out, 0, 0);
        can::fuzz::require(node.counters().encode_refused == 0);
        can::fuzz::require(node.counters().tx_failed == 0);
        node.clear_outbox();  // what tether-fw's pump does after each cycle
        break;
      }
      case 4: {
        uint8_t st = 0;
        uint32_t up = 0;
        if (!c.get(st) || !c.get(up)) return 0;
        can::Heartbeat h;
        h.node = can::Node::Plant;
        h.state = static_cast<can::NodeState>(st & 0x7Fu);
        h.uptime_s = up % 100000u;
        ::can_frame f{};
        if (can::encode(h, tx_hb, f) == can::EncodeStatus::Ok) deliver(f);
        now_ns += 100'000'000;
        break;
      }
    }
  }
  const NodeCounters& k = node.counters();
  // Without keys the authentication layer passes every frame through except authenticator frames
  // (secoc::kAuthCanIds), which it drops and counts: every handled frame is counted
  // exactly once, by the decoder or as an ignored authenticator, and nothing is rejected.
  const auto& auth = node.auth_counters();
  can::fuzz::require(auth.rejected_total() == 0);
  can::fuzz::require(k.sensor.total() + k.heartbeat.total() + k.op.total() + k.other.total() +
                         auth.auth_ignored == handled);
  return 0;
}
