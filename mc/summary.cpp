#include "mc/summary.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "common/physics.hpp"
#include "common/round_trip.hpp"
#include "mc/rng.hpp"
#include "plant/fault_schedule.hpp"
#include "plant/plant_node.hpp"

namespace tether::mc {

namespace {

std::string hex64(uint64_t v) {
  char b[24];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
  return b;
}

double metric_of(const RunResult& r, std::string_view m) {
  if (m == "settle_time_h") return r.settle_time_h;
  if (m == "final_error_deg") return r.final_error_deg;
  if (m == "min_res_u_ohm") return r.min_res_u_ohm;
  if (m == "max_res_u_ohm") return r.max_res_u_ohm;
  if (m == "saturated_s") return r.saturated_s;
  return r.safe_s;
}

std::string xml_escape(std::string_view s) {
  std::string o;
  for (const char ch : s) {
    switch (ch) {
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '&': o += "&amp;"; break;
      case '"': o += "&quot;"; break;
      default: o += ch;
    }
  }
  return o;
}

}  // namespace

Json run_json(const Campaign& c, const RunResult& r) {
  Json j;
  j["index"] = r.index;
  j["seed"] = r.seed;
  j["from_deg"] = r.from_deg;
  Json v = Json::object();
  for (size_t i = 0; i < c.dispersions.size() && i < r.values.size(); ++i)
    v[c.dispersions[i].key] = r.values[i];
  j["values"] = v;
  Json f = Json::array();
  for (const auto& [kind, t] : r.faults) f.push_back(Json{{"kind", kind}, {"t_s", t}});
  j["faults"] = f;
  j["settle_time_h"] = r.settle_time_h;
  j["final_theta_deg"] = r.final_theta_deg;
  j["final_error_deg"] = r.final_error_deg;
  j["min_res_u_ohm"] = r.min_res_u_ohm;
  j["max_res_u_ohm"] = r.max_res_u_ohm;
  j["saturated_s"] = r.saturated_s;
  j["safe_s"] = r.safe_s;
  j["ok"] = r.ok;
  j["reason"] = r.reason;
  j["from_rate_deg_s"] = r.from_rate_deg_s;
  return j;
}

bool run_from_json(const Campaign& c, const Json& j, RunResult& r, std::string& err) {
  try {
    r.index = j.at("index").get<uint64_t>();
    r.seed = j.at("seed").get<uint64_t>();
    r.from_deg = j.at("from_deg").get<double>();
    const Json& v = j.at("values");
    r.values.clear();
    for (const Dispersion& d : c.dispersions) r.values.push_back(v.at(d.key).get<double>());
    r.faults.clear();
    for (const Json& f : j.at("faults"))
      r.faults.emplace_back(f.at("kind").get<std::string>(), f.at("t_s").get<double>());
    r.settle_time_h = j.at("settle_time_h").get<double>();
    r.final_theta_deg = j.at("final_theta_deg").get<double>();
    r.final_error_deg = j.at("final_error_deg").get<double>();
    r.min_res_u_ohm = j.at("min_res_u_ohm").get<double>();
    r.max_res_u_ohm = j.at("max_res_u_ohm").get<double>();
    r.saturated_s = j.at("saturated_s").get<double>();
    r.safe_s = j.at("safe_s").get<double>();
    r.ok = j.at("ok").get<bool>();
    r.reason = j.at("reason").get<std::string>();
    r.from_rate_deg_s = j.at("from_rate_deg_s").get<double>();
  } catch (const std::exception& e) {
    err = std::string("malformed run record: ") + e.what();
    return false;
  }
  return true;
}

double percentile_nearest_rank(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const auto n = static_cast<double>(v.size());
  auto rank = static_cast<size_t>(std::ceil(q * n - 1e-9));
  rank = std::clamp<size_t>(rank, 1, v.size());
  return v[rank - 1];
}

Interval wilson95(uint64_t ok, uint64_t n) {
  if (n == 0) return {0.0, 1.0};
  constexpr double z = 1.959963984540054;
  const double nn = static_cast<double>(n), p = static_cast<double>(ok) / nn;
  const double den = 1.0 + z * z / nn;
  const double centre = (p + z * z / (2.0 * nn)) / den;
  const double half = z * std::sqrt(p * (1.0 - p) / nn + z * z / (4.0 * nn * nn)) / den;
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

bool rig_capable(const Campaign& c, std::string* why) {
  // The initial rate as draw_run draws it (deg/s): mean + sigma z, |z| <= kNormalAbsMax.
  const double mean_deg_s = rad_to_deg(c.rate_mean_rad_s), sigma_deg_s = rad_to_deg(c.rate_sigma_rad_s);
  const double reach_deg_s = sigma_deg_s > 0.0 ? sigma_deg_s * kNormalAbsMax : 0.0;
  const double lo_deg_s = mean_deg_s - reach_deg_s, hi_deg_s = mean_deg_s + reach_deg_s;
  constexpr double kMax = plant::Plant::kInitialRateMaxDegS;
  if (!(lo_deg_s >= -kMax && hi_deg_s <= kMax)) {
    if (why != nullptr) {
      *why = "initial rate draws can reach [" + round_trip_text(lo_deg_s) + ", " + round_trip_text(hi_deg_s) +
             "] deg/s (mean +- " + round_trip_text(kNormalAbsMax) +
             " sigma, the largest normal draw), outside tether-plant's --rate-deg-s range [" +
             round_trip_text(-kMax) + ", " + round_trip_text(kMax) + "] deg/s";
    }
    return false;
  }
  for (size_t i = 0; i < c.faults.size(); ++i) {
    const FaultSpec& f = c.faults[i];
    const can::FaultKind k = f.sensor ? plant::fault_kind_of(f.sensor_kind) : plant::fault_kind_of(f.actuator_kind);
    if (plant::fault_takes_value(k) && !plant::fault_value_valid(k, f.value, c.nominal.actuator.res_u_max_ohm)) {
      if (why != nullptr) {
        *why = "fault[" + std::to_string(i) + "] (" + f.kind + ") value " + round_trip_text(f.value) +
               " is outside what tether-plant accepts (" + plant::fault_value_rule(k) + ")";
      }
      return false;
    }
  }
  return true;
}

std::vector<std::string> rig_plant_args(const RunSetup& s) {
  std::vector<std::string> a;
  for (const InjectedFault& f : s.faults) {
    plant::ScheduledFault e;
    e.kind = f.spec->sensor ? plant::fault_kind_of(f.spec->sensor_kind) : plant::fault_kind_of(f.spec->actuator_kind);
    e.value = plant::fault_takes_value(e.kind) ? f.spec->value : 0.0;
    e.start_s = f.t_s;
    e.duration_s = f.spec->duration_s;
    a.push_back("--fault");
    a.push_back(plant::format_fault_spec(e));
  }
  if (s.from_rate_deg_s != 0.0) {
    a.push_back("--rate-deg-s");
    a.push_back(round_trip_text(s.from_rate_deg_s));
  }
  return a;
}

std::string rerun_command(const Campaign& c, uint64_t index, bool rig) {
  return "tether-mc run " + c.path + " --only " + std::to_string(index) +
         (rig ? " --rig 1" : "") + " --out rerun-" + std::to_string(index);
}

Json summarize(const Campaign& c, const std::vector<RunResult>& runs, bool complete) {
  Json s;
  s["campaign"] = c.name;
  s["campaign_file"] = c.path;
  s["campaign_digest"] = hex64(c.digest);
  s["master_seed"] = c.seed;
  s["runs"] = runs.size();
  const auto ok = static_cast<uint64_t>(
      std::count_if(runs.begin(), runs.end(), [](const RunResult& r) { return r.ok; }));
  s["ok"] = ok;
  const double frac = runs.empty() ? 0.0 : static_cast<double>(ok) / static_cast<double>(runs.size());
  s["ok_fraction"] = frac;
  const Interval w = wilson95(ok, runs.size());
  s["ok_fraction_wilson95"] = Json::array({w.lo, w.hi});
  Json m = Json::object();
  for (const std::string_view name : kMetrics) {
    std::vector<double> v;
    v.reserve(runs.size());
    for (const RunResult& r : runs) v.push_back(metric_of(r, name));
    if (v.empty()) continue;
    Json e;
    e["min"] = *std::min_element(v.begin(), v.end());
    e["p50"] = percentile_nearest_rank(v, 0.50);
    e["p90"] = percentile_nearest_rank(v, 0.90);
    e["p99"] = percentile_nearest_rank(v, 0.99);
    e["max"] = *std::max_element(v.begin(), v.end());
    m[std::string(name)] = e;
  }
  s["metrics"] = m;
  std::vector<size_t> order(runs.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    if (runs[a].ok != runs[b].ok) return !runs[a].ok;
    return runs[a].final_error_deg > runs[b].final_error_deg;
  });
  Json worst = Json::array();
  for (size_t i = 0; i < order.size() && i < 10; ++i) {
    const RunResult& r = runs[order[i]];
    worst.push_back(Json{{"index", r.index},
                         {"seed", r.seed},
                         {"ok", r.ok},
                         {"reason", r.reason},
                         {"final_error_deg", r.final_error_deg},
                         {"settle_time_h", r.settle_time_h},
                         {"rerun", rerun_command(c, r.index, false)},
                         {"rerun_rig", rig_capable(c) ? Json(rerun_command(c, r.index, true))
                                                        : Json(nullptr)}});
  }
  s["worst"] = worst;
  if (!complete) {
    s["criteria"] = "not evaluated: not every run of the campaign is here (merge the shards)";
    s["pass"] = nullptr;
    return s;
  }
  Json crit = Json::array();
  bool all = true;
  for (const Criterion& cr : c.criteria) {
    double v = 0.0;
    if (cr.metric == "ok_fraction") v = frac;
    else if (cr.metric == "ok_fraction_lo") v = w.lo;
    else if (cr.metric == "ok_fraction_hi") v = w.hi;
    else if (cr.metric == "ok") v = static_cast<double>(ok);
    else if (cr.metric == "runs") v = static_cast<double>(runs.size());
    else {
      const auto dot = cr.metric.rfind('.');
      v = m[cr.metric.substr(0, dot)][cr.metric.substr(dot + 1)].get<double>();
    }
    bool pass = false;
    switch (cr.op) {
      case CmpOp::Ge: pass = v >= cr.value; break;
      case CmpOp::Le: pass = v <= cr.value; break;
      case CmpOp::Gt: pass = v > cr.value; break;
      case CmpOp::Lt: pass = v < cr.value; break;
    }
    all = all && pass;
    crit.push_back(Json{{"criterion", cr.text}, {"value", v}, {"pass", pass}});
  }
  s["criteria"] = crit;
  s["pass"] = all;
  return s;
}

bool summary_passed(const Json& s) { return !s.contains("pass") || !s["pass"].is_boolean() || s["pass"].get<bool>(); }

std::string junit_xml(const Campaign& c, const Json& s) {
  const Json& crit = s["criteria"];
  size_t n = 0, fails = 0;
  if (crit.is_array()) {
    n = crit.size();
    for (const Json& e : crit) fails += e["pass"].get<bool>() ? 0 : 1;
  }
  std::string x = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  x += "<testsuites><testsuite name=\"tether-mc." + xml_escape(c.name) + "\" tests=\"" +
       std::to_string(n) + "\" failures=\"" + std::to_string(fails) + "\">\n";
  if (crit.is_array()) {
    for (const Json& e : crit) {
      const std::string name = xml_escape(e["criterion"].get<std::string>());
      x += "  <testcase classname=\"tether-mc." + xml_escape(c.name) + "\" name=\"" + name + "\">";
      if (!e["pass"].get<bool>()) {
        x += "<failure message=\"" + name + ": value " + json_line(e["value"]) + "\"/>";
      }
      x += "</testcase>\n";
    }
  }
  x += "</testsuite></testsuites>\n";
  return x;
}

}  // namespace tether::mc
