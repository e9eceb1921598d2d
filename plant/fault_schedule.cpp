#include "plant/fault_schedule.hpp"

#include <cstdio>

#include "common/config.hpp"
#include "common/round_trip.hpp"

namespace tether::plant {

namespace {

std::string kind_names() {
  std::string s;
  for (const can::FaultKindInfo& i : can::kFaultKinds) {
    if (i.kind == can::FaultKind::All) continue;
    s += (s.empty() ? "" : ", ") + std::string(i.name);
  }
  return s;
}

// The first '+' at or after `from` that does not follow an exponent's 'e' / 'E'.
std::size_t duration_plus(std::string_view s, std::size_t from) {
  for (std::size_t i = from; i < s.size(); ++i) {
    if (s[i] == '+' && i > from && s[i - 1] != 'e' && s[i - 1] != 'E') return i;
  }
  return std::string_view::npos;
}

}  // namespace

std::string fault_value_rule(can::FaultKind k) {
  using can::FaultKind;
  switch (k) {
    case FaultKind::SensorStuckAt:
    case FaultKind::SensorBiasStep: return "|value| <= pi rad";
    case FaultKind::SensorNoiseBurst: return "value in [0, 1] rad";
    case FaultKind::SensorOutOfRange: return "a finite value in rad";
    case FaultKind::SensorDrift: return "|value| <= 0.01 rad/s";
    case FaultKind::ActuatorStuckAt: return "value in [0, actuator.res_u_max_ohm] ohm";
    default: break;
  }
  return "";
}

bool parse_fault_spec(std::string_view text, double res_u_max_ohm, ScheduledFault& f, std::string& err) {
  std::string shown = "--fault '";
  shown.append(text.substr(0, 80)).append(text.size() > 80 ? "...'" : "'");
  auto fail = [&](const std::string& why) {
    err = shown + ": " + why + " (expected KIND[:VALUE]@START_S[+DURATION_S])";
    return false;
  };
  const std::size_t at = text.find('@');
  if (at == std::string_view::npos) return fail("no '@START_S'");
  const std::string_view head = text.substr(0, at), tail = text.substr(at + 1);
  const std::size_t colon = head.find(':');
  const std::string_view name = head.substr(0, colon);
  const can::FaultKindInfo* info = can::fault_kind_named(name);
  if (info == nullptr || info->kind == can::FaultKind::All) return fail("unknown kind '" + std::string(name.substr(0, 40)) + "' (" + kind_names() + ")");
  ScheduledFault r;
  r.kind = info->kind;
  if (info->takes_value()) {
    if (colon == std::string_view::npos) return fail(std::string(info->name) + " needs a value in " + info->unit);
    if (!parse_finite_double(head.substr(colon + 1), r.value)) return fail("the value is not a finite decimal number");
    if (!fault_value_valid(r.kind, r.value, res_u_max_ohm))
      return fail(std::string(info->name) + ": value " + round_trip_text(r.value) + " outside " + fault_value_rule(r.kind));
  } else if (colon != std::string_view::npos) {
    return fail(std::string(info->name) + " takes no value");
  }
  const std::size_t plus = duration_plus(tail, 0);
  if (!parse_finite_double(tail.substr(0, plus), r.start_s) || !(r.start_s >= 0.0))
    return fail("START_S must be a finite decimal number >= 0 (s)");
  if (plus != std::string_view::npos &&
      (!parse_finite_double(tail.substr(plus + 1), r.duration_s) || !(r.duration_s >= 0.0)))
    return fail("DURATION_S must be a finite decimal number >= 0 (s)");
  f = r;
  return true;
}

std::string format_fault_spec(const ScheduledFault& f) {
  const can::FaultKindInfo* info = fault_kind_info(f.kind);
  std::string s = info != nullptr ? info->name : "?";
  if (fault_takes_value(f.kind)) s.append(":").append(round_trip_text(f.value));
  s.append("@").append(round_trip_text(f.start_s));
  if (f.duration_s > 0.0) s.append("+").append(round_trip_text(f.duration_s));
  return s;
}

}  // namespace tether::plant
