// The one mapping between the wire enumerations (can/codec/messages.hpp) and the controller's
// domain enumerations (firmware/controller.hpp, common/control.hpp). Every conversion between
// them in the firmware goes through these functions; the static_asserts pin the values, so a
// change on either side is a compile error here rather than a silent mismatch on the bus.
//
//   fw::Mode           <-> can::ControllerMode  (ControllerStatus::mode)
//   fw::ModeRequest    <-> can::ControllerMode  (OperatorCommand::mode_request; None travels
//                                                as Boot, "mode unchanged")
//   tether::Saturation <-> can::SaturationCode  (ControllerStatus::saturation)
//   fw::Law            <-> can::LawCode         (ControllerStatus::law, OperatorLaw::law_request)
//   ControllerOutput    -> can::EstimatorMode, can::ControllerEstimate (the estimate frame)
//
// Printed names are can::to_string() of the wire value (one set of names for every program):
// mode_name(), saturation_name().
#pragma once

#include <cstdint>
#include <optional>

#include "can/codec/messages.hpp"
#include "common/control.hpp"
#include "firmware/controller.hpp"

namespace tether::fw {

namespace wire_detail {
template <class A, class B> constexpr bool same_value(A a, B b) {
  return static_cast<uint8_t>(a) == static_cast<uint8_t>(b);
}
}  // namespace wire_detail

static_assert(wire_detail::same_value(Mode::Boot, can::ControllerMode::Boot));
static_assert(wire_detail::same_value(Mode::Standby, can::ControllerMode::Standby));
static_assert(wire_detail::same_value(Mode::Hold, can::ControllerMode::Hold));
static_assert(wire_detail::same_value(Mode::Maneuver, can::ControllerMode::Maneuver));
static_assert(wire_detail::same_value(Mode::Safe, can::ControllerMode::Safe));
static_assert(wire_detail::same_value(ModeRequest::None, can::ControllerMode::Boot));
static_assert(wire_detail::same_value(ModeRequest::Standby, can::ControllerMode::Standby));
static_assert(wire_detail::same_value(ModeRequest::Hold, can::ControllerMode::Hold));
static_assert(wire_detail::same_value(ModeRequest::Maneuver, can::ControllerMode::Maneuver));
static_assert(wire_detail::same_value(ModeRequest::Safe, can::ControllerMode::Safe));
static_assert(wire_detail::same_value(Saturation::None, can::SaturationCode::None));
static_assert(wire_detail::same_value(Saturation::Low, can::SaturationCode::Low));
static_assert(wire_detail::same_value(Saturation::High, can::SaturationCode::High));
static_assert(wire_detail::same_value(Saturation::OpenCircuit, can::SaturationCode::OpenCircuit));

constexpr can::ControllerMode to_wire(Mode m) {
  switch (m) {
    case Mode::Boot: return can::ControllerMode::Boot;
    case Mode::Standby: return can::ControllerMode::Standby;
    case Mode::Hold: return can::ControllerMode::Hold;
    case Mode::Maneuver: return can::ControllerMode::Maneuver;
    case Mode::Safe: return can::ControllerMode::Safe;
  }
  return can::ControllerMode::Boot;
}

// A wire mode outside the enumeration (decode passes 0..7 through): nullopt.
constexpr std::optional<Mode> mode_from_wire(can::ControllerMode m) {
  switch (m) {
    case can::ControllerMode::Boot: return Mode::Boot;
    case can::ControllerMode::Standby: return Mode::Standby;
    case can::ControllerMode::Hold: return Mode::Hold;
    case can::ControllerMode::Maneuver: return Mode::Maneuver;
    case can::ControllerMode::Safe: return Mode::Safe;
  }
  return std::nullopt;
}

constexpr can::ControllerMode to_wire(ModeRequest r) {
  switch (r) {
    case ModeRequest::None: return can::ControllerMode::Boot;
    case ModeRequest::Standby: return can::ControllerMode::Standby;
    case ModeRequest::Hold: return can::ControllerMode::Hold;
    case ModeRequest::Maneuver: return can::ControllerMode::Maneuver;
    case ModeRequest::Safe: return can::ControllerMode::Safe;
  }
  return can::ControllerMode::Boot;
}

// OperatorCommand::mode_request as a request. The 3-bit field carries 0..7; a value outside
// the enumeration passes through unchanged, so that Controller::request() rejects it (BadMode)
// rather than the node silently turning it into another request.
constexpr ModeRequest request_from_wire(can::ControllerMode m) {
  return static_cast<ModeRequest>(static_cast<uint8_t>(m));
}

constexpr can::SaturationCode to_wire(Saturation s) {
  switch (s) {
    case Saturation::None: return can::SaturationCode::None;
    case Saturation::Low: return can::SaturationCode::Low;
    case Saturation::High: return can::SaturationCode::High;
    case Saturation::OpenCircuit: return can::SaturationCode::OpenCircuit;
  }
  return can::SaturationCode::None;
}

constexpr Saturation saturation_from_wire(can::SaturationCode s) {
  switch (s) {
    case can::SaturationCode::None: return Saturation::None;
    case can::SaturationCode::Low: return Saturation::Low;
    case can::SaturationCode::High: return Saturation::High;
    case can::SaturationCode::OpenCircuit: return Saturation::OpenCircuit;
  }
  return Saturation::None;
}

// Printed names (never nullptr: a domain value always has a wire name).
constexpr const char* mode_name(Mode m) { return can::to_string(to_wire(m)); }
constexpr const char* saturation_name(Saturation s) { return can::to_string(to_wire(s)); }

constexpr can::LawCode to_wire(Law l) { return l == Law::MinTime ? can::LawCode::MinTime : can::LawCode::Eq13; }
static_assert(wire_detail::same_value(Law::Eq13, can::LawCode::Eq13) &&
              wire_detail::same_value(Law::MinTime, can::LawCode::MinTime));

// What the estimator is doing: Off (estimator.enabled = 0 or not started), Estimating (FDI
// Estimate), Coasting (FDI Coast), FailedSafe (running, FDI Safe: coasting ran out).
constexpr can::EstimatorMode estimator_mode(const ControllerOutput& o) {
  if (!o.estimator_running) return can::EstimatorMode::Off;
  if (o.coasting) return can::EstimatorMode::Coasting;
  if (o.estimating) return can::EstimatorMode::Estimating;
  return can::EstimatorMode::FailedSafe;
}
// The estimate of one cycle at full precision (the frame's encoder quantises); all 0 when Off.
constexpr can::ControllerEstimate to_estimate(const ControllerOutput& o) {
  can::ControllerEstimate e;
  e.state = estimator_mode(o);
  if (e.state == can::EstimatorMode::Off) return e;
  e.theta_hat_rad = o.theta_hat_rad;
  e.sigma_theta_rad = o.sigma_theta_rad;
  e.bias_hat_rad = o.bias_hat_rad;
  e.res_i_hat_ohm = o.res_i_hat_ohm;
  return e;
}

static_assert(mode_from_wire(to_wire(Mode::Maneuver)) == Mode::Maneuver);
static_assert(request_from_wire(to_wire(ModeRequest::Hold)) == ModeRequest::Hold);
static_assert(saturation_from_wire(to_wire(Saturation::OpenCircuit)) == Saturation::OpenCircuit);

}  // namespace tether::fw
