#include "mc/campaign.hpp"

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <fstream>
#include <sstream>
#include <toml++/toml.h>

#include "common/config.hpp"
#include "common/physics.hpp"
#include "mc/rng.hpp"

namespace tether::mc {

const char* to_string(Dist d) {
  switch (d) {
    case Dist::Normal: return "normal";
    case Dist::Uniform: return "uniform";
    case Dist::TruncatedNormal: return "truncated_normal";
  }
  return "?";
}

uint64_t fnv1a64(std::string_view bytes) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (const char ch : bytes) {
    h ^= static_cast<uint8_t>(ch);
    h *= 0x100000001b3ull;
  }
  return h;
}

bool known_metric(std::string_view m) {
  if (m == "ok_fraction" || m == "ok_fraction_lo" || m == "ok_fraction_hi" || m == "ok" ||
      m == "runs")
    return true;
  const auto dot = m.rfind('.');
  if (dot == std::string_view::npos) return false;
  const std::string_view stat = m.substr(dot + 1);
  if (stat != "p50" && stat != "p90" && stat != "p99" && stat != "max" && stat != "min")
    return false;
  return std::find(std::begin(kMetrics), std::end(kMetrics), m.substr(0, dot)) !=
         std::end(kMetrics);
}

namespace {

std::string json_number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

struct Ctx {
  std::string_view source;
  std::string& err;
  bool fail(const std::string& what) {
    err = std::string(source) + ": " + what;
    return false;
  }
};

bool get_number(Ctx& x, const toml::table& t, std::string_view section, std::string_view key,
                double& out, bool required) {
  const toml::node* n = t.get(key);
  if (n == nullptr) {
    if (required) return x.fail(std::string(section) + "." + std::string(key) + " is missing");
    return true;
  }
  if (const auto* i = n->as_integer()) {
    out = static_cast<double>(i->get());
  } else if (const auto* f = n->as_floating_point()) {
    out = f->get();
  } else {
    return x.fail(std::string(section) + "." + std::string(key) + " must be a number");
  }
  if (!std::isfinite(out))
    return x.fail(std::string(section) + "." + std::string(key) + " is not finite");
  return true;
}

bool only_keys(Ctx& x, const toml::table& t, std::string_view section,
               std::initializer_list<std::string_view> allowed) {
  for (const auto& [k, v] : t) {
    if (std::find(allowed.begin(), allowed.end(), k.str()) == allowed.end())
      return x.fail("unknown key " + std::string(section) + "." + std::string(k.str()));
  }
  return true;
}

bool parse_fault_kind(std::string_view kind, FaultSpec& f) {
  using plant::ActuatorFault;
  using plant::SensorFault;
  if (kind.starts_with("sensor.")) {
    const std::string_view n = kind.substr(7);
    for (const SensorFault s : {SensorFault::StuckAt, SensorFault::StuckHold, SensorFault::BiasStep,
                                SensorFault::NoiseBurst, SensorFault::NotANumber,
                                SensorFault::OutOfRange, SensorFault::Dropout}) {
      if (n == plant::to_string(s)) {
        f.sensor = true;
        f.sensor_kind = s;
        return true;
      }
    }
  } else if (kind.starts_with("actuator.")) {
    const std::string_view n = kind.substr(9);
    for (const ActuatorFault a : {ActuatorFault::StuckAt, ActuatorFault::StuckOpen}) {
      if (n == plant::to_string(a)) {
        f.sensor = false;
        f.actuator_kind = a;
        return true;
      }
    }
  }
  return false;
}

bool parse_criterion(std::string_view s, Criterion& c) {
  c.text = std::string(s);
  static constexpr std::pair<std::string_view, CmpOp> kOps[] = {
      {">=", CmpOp::Ge}, {"<=", CmpOp::Le}, {">", CmpOp::Gt}, {"<", CmpOp::Lt}};
  for (const auto& [tok, op] : kOps) {
    const auto at = s.find(tok);
    if (at == std::string_view::npos) continue;
    std::string_view lhs = s.substr(0, at), rhs = s.substr(at + tok.size());
    while (!lhs.empty() && lhs.back() == ' ') lhs.remove_suffix(1);
    while (!lhs.empty() && lhs.front() == ' ') lhs.remove_prefix(1);
    c.metric = std::string(lhs);
    c.op = op;
    return known_metric(c.metric) && parse_finite_double(rhs, c.value);
  }
  return false;
}

bool parse_dispersion(Ctx& x, const toml::table& t, size_t i, const Params& nominal,
                      Dispersion& d) {
  const std::string sec = "dispersion[" + std::to_string(i) + "]";
  if (!only_keys(x, t, sec,
                 {"key", "dist", "mean", "sigma", "rel_sigma", "lo", "hi", "rel_lo", "rel_hi"}))
    return false;
  const auto key = t["key"].value<std::string>();
  if (!key) return x.fail(sec + ".key is missing or not a string");
  d.key = *key;
  const ParamSpec* spec = find_param(d.key);
  if (spec == nullptr) return x.fail(sec + ": unknown parameter " + d.key);
  if (d.key == "sensor.seed")
    return x.fail(sec + ": sensor.seed is drawn per run and cannot be dispersed");
  if (spec->kind != ParamKind::Real)
    return x.fail(sec + ": " + d.key + " is an integer parameter and cannot be dispersed");
  const auto dist = t["dist"].value<std::string>();
  if (!dist) return x.fail(sec + ".dist is missing or not a string");
  if (*dist == "normal") d.dist = Dist::Normal;
  else if (*dist == "uniform") d.dist = Dist::Uniform;
  else if (*dist == "truncated_normal") d.dist = Dist::TruncatedNormal;
  else return x.fail(sec + ".dist = \"" + *dist + "\" (normal, uniform or truncated_normal)");
  const double nom = spec->get(nominal);
  d.mean = nom;
  if (!get_number(x, t, sec, "mean", d.mean, false)) return false;
  double sigma = NAN, rel_sigma = NAN, lo = NAN, hi = NAN, rel_lo = NAN, rel_hi = NAN;
  for (auto [k, v] : {std::pair{"sigma", &sigma}, {"rel_sigma", &rel_sigma}, {"lo", &lo},
                      {"hi", &hi}, {"rel_lo", &rel_lo}, {"rel_hi", &rel_hi}}) {
    if (!get_number(x, t, sec, k, *v, false)) return false;
  }
  if (!std::isnan(rel_sigma)) sigma = rel_sigma * std::abs(nom);
  if (!std::isnan(rel_lo)) lo = nom * (1.0 + rel_lo);
  if (!std::isnan(rel_hi)) hi = nom * (1.0 + rel_hi);
  char rb[96];
  std::snprintf(rb, sizeof rb, "[%g, %g]", spec->min, spec->max);
  const std::string range(rb);
  if (d.dist != Dist::Uniform) {
    if (std::isnan(sigma) || !(sigma > 0.0))
      return x.fail(sec + " (" + d.key + "): sigma or rel_sigma must be given and > 0");
    d.sigma = sigma;
  }
  if (d.dist != Dist::Normal) {
    if (std::isnan(lo) || std::isnan(hi) || !(lo < hi))
      return x.fail(sec + " (" + d.key + "): lo < hi (or rel_lo < rel_hi) must be given");
    if (lo < spec->min || hi > spec->max)
      return x.fail(sec + " (" + d.key + "): bounds [" + json_number(lo) + ", " +
                    json_number(hi) + "] leave the parameter's range " + range);
    d.lo = lo;
    d.hi = hi;
  } else if (d.mean - 6.0 * d.sigma < spec->min || d.mean + 6.0 * d.sigma > spec->max) {
    return x.fail(sec + " (" + d.key + "): normal(" + json_number(d.mean) + ", " +
                  json_number(d.sigma) + ") leaves the parameter's range " + range +
                  " within 6 sigma (use truncated_normal with lo/hi)");
  }
  if (d.dist == Dist::TruncatedNormal && (d.mean < d.lo || d.mean > d.hi))
    return x.fail(sec + " (" + d.key + "): mean outside [lo, hi]");
  // keeps the rejection sampler's acceptance above ~4 % (draw_run)
  if (d.dist == Dist::TruncatedNormal && d.hi - d.lo < 0.1 * d.sigma)
    return x.fail(sec + " (" + d.key + "): [lo, hi] narrower than sigma / 10 (use uniform)");
  return true;
}

}  // namespace

bool parse_campaign(std::string_view text, std::string_view source, Campaign& out,
                    std::string& err) {
  Ctx x{source, err};
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream m;
    m << "bad TOML at line " << e.source().begin.line << ": " << e.description();
    return x.fail(m.str());
  }
  Campaign c;
  c.digest = fnv1a64(text);
  for (const auto& [k, v] : root) {
    const std::string_view s = k.str();
    if (s != "campaign" && s != "params" && s != "initial" && s != "dispersion" && s != "fault" &&
        s != "correlation")
      return x.fail("unknown section [" + std::string(s) + "]");
  }
  const toml::table* cam = root["campaign"].as_table();
  if (cam == nullptr) return x.fail("[campaign] is missing");
  if (!only_keys(x, *cam, "campaign",
                 {"name", "runs", "seed", "from_deg", "to_deg", "wn_rad_s", "zeta", "hours",
                  "settle_tol_deg", "max_settle_h", "criteria"}))
    return false;
  const auto name = (*cam)["name"].value<std::string>();
  if (!name) return x.fail("campaign.name is missing or not a string");
  c.name = *name;
  const auto runs = (*cam)["runs"].value<int64_t>();
  if (!runs || *runs < 1 || *runs > 100'000'000)
    return x.fail("campaign.runs must be a whole number in [1, 1e8]");
  c.runs = static_cast<uint64_t>(*runs);
  const auto seed = (*cam)["seed"].value<int64_t>();
  if (!seed || *seed < 0 || *seed > (int64_t{1} << 53))
    return x.fail("campaign.seed must be a whole number in [0, 2^53]");
  c.seed = static_cast<uint64_t>(*seed);

  if (const toml::node* pn = root.get("params")) {
    const toml::table* pt = pn->as_table();
    if (pt == nullptr) return x.fail("[params] must be a table");
    std::ostringstream ss;
    ss << *pt;
    ConfigError ce;
    if (!apply_config_text(c.nominal, ss.str(), std::string(source) + " [params]", ce))
      return x.fail(ce.message);
  }
  double from_deg = 0, to_deg = 0, hours = 0, tol_deg = 0.1;
  double wn = c.nominal.controller.wn_rad_s, zeta = c.nominal.controller.zeta;
  if (!get_number(x, *cam, "campaign", "from_deg", from_deg, true) ||
      !get_number(x, *cam, "campaign", "to_deg", to_deg, true) ||
      !get_number(x, *cam, "campaign", "hours", hours, true) ||
      !get_number(x, *cam, "campaign", "wn_rad_s", wn, false) ||
      !get_number(x, *cam, "campaign", "zeta", zeta, false) ||
      !get_number(x, *cam, "campaign", "settle_tol_deg", tol_deg, false))
    return false;
  if (!(from_deg > -180.0 && from_deg <= 180.0) || !(to_deg > -180.0 && to_deg <= 180.0))
    return x.fail("campaign.from_deg and to_deg must be in (-180, 180]");
  if (!(hours > 0.0 && hours <= 24.0 * 400.0)) return x.fail("campaign.hours must be in (0, 9600]");
  if (!(tol_deg > 0.0 && tol_deg < 180.0)) return x.fail("campaign.settle_tol_deg must be in (0, 180)");
  double max_settle_h = hours;
  if (!get_number(x, *cam, "campaign", "max_settle_h", max_settle_h, false)) return false;
  if (!(max_settle_h > 0.0)) return x.fail("campaign.max_settle_h must be > 0");
  for (auto [key, val] : {std::pair{"controller.target_deg", to_deg},
                          {"controller.wn_rad_s", wn}, {"controller.zeta", zeta}}) {
    ConfigError ce;
    if (!check_param_value(*find_param(key), val, std::string(source) + " [campaign]", ce)) {
      err = ce.message;
      return false;
    }
  }
  c.nominal.controller.target_deg = to_deg;
  c.nominal.controller.wn_rad_s = wn;
  c.nominal.controller.zeta = zeta;
  c.from_rad = deg_to_rad(from_deg);
  c.duration_s = hours * 3600.0;
  c.settle_tol_rad = deg_to_rad(tol_deg);
  c.max_settle_s = max_settle_h * 3600.0;
  {
    ConfigError ce;
    if (!validate(c.nominal, ce)) return x.fail("nominal parameters: " + ce.message);
    std::string le;
    if (!check_lockstep_period(c.nominal.controller.period_s, le)) return x.fail(le);
    if (c.nominal.sensor.period_s != c.nominal.controller.period_s)
      return x.fail("sensor.period_s must equal controller.period_s (one sample per step)");
    const double steps = c.duration_s / c.nominal.controller.period_s;
    if (std::abs(steps - std::round(steps)) > 1e-9)
      return x.fail("campaign.hours must be a whole number of controller periods");
  }
  if (const toml::node* cn = cam->get("criteria")) {
    const toml::array* arr = cn->as_array();
    if (arr == nullptr) return x.fail("campaign.criteria must be an array of strings");
    for (const toml::node& e : *arr) {
      const auto s = e.value<std::string>();
      Criterion cr;
      if (!s || !parse_criterion(*s, cr))
        return x.fail("campaign.criteria: cannot read \"" + (s ? *s : std::string("?")) +
                      "\" (METRIC OP NUMBER: ok_fraction, ok_fraction_lo, settle_time_h.p99, "
                      "...; OP one of >= <= > <)");
      c.criteria.push_back(cr);
    }
  }
  if (const toml::node* in = root.get("initial")) {
    const toml::table* it = in->as_table();
    if (it == nullptr) return x.fail("[initial] must be a table");
    if (!only_keys(x, *it, "initial", {"theta_sigma_deg", "rate_deg_s", "rate_sigma_deg_s"}))
      return false;
    double s = 0, rate = 0, rate_sigma = 0;
    if (!get_number(x, *it, "initial", "theta_sigma_deg", s, false) ||
        !get_number(x, *it, "initial", "rate_deg_s", rate, false) ||
        !get_number(x, *it, "initial", "rate_sigma_deg_s", rate_sigma, false))
      return false;
    if (!(s >= 0.0 && s <= 10.0)) return x.fail("initial.theta_sigma_deg must be in [0, 10]");
    if (!(std::abs(rate) <= 0.1)) return x.fail("initial.rate_deg_s must be in [-0.1, 0.1]");
    if (!(rate_sigma >= 0.0 && rate_sigma <= 0.1))
      return x.fail("initial.rate_sigma_deg_s must be in [0, 0.1]");
    c.theta_sigma_rad = deg_to_rad(s);
    c.rate_mean_rad_s = deg_to_rad(rate);
    c.rate_sigma_rad_s = deg_to_rad(rate_sigma);
  }
  if (const toml::node* dn = root.get("dispersion")) {
    const toml::array* arr = dn->as_array();
    if (arr == nullptr || !arr->is_array_of_tables())
      return x.fail("dispersion must be an array of tables ([[dispersion]])");
    for (size_t i = 0; i < arr->size(); ++i) {
      Dispersion d;
      if (!parse_dispersion(x, *arr->get(i)->as_table(), i, c.nominal, d)) return false;
      for (const Dispersion& e : c.dispersions)
        if (e.key == d.key) return x.fail("dispersion[" + std::to_string(i) + "]: " + d.key + " is dispersed twice");
      c.dispersions.push_back(d);
    }
  }
  if (const toml::node* kn = root.get("correlation")) {
    const toml::array* arr = kn->as_array();
    if (arr == nullptr || !arr->is_array_of_tables())
      return x.fail("correlation must be an array of tables ([[correlation]])");
    std::vector<bool> paired(c.dispersions.size(), false);
    for (size_t i = 0; i < arr->size(); ++i) {
      const toml::table& t = *arr->get(i)->as_table();
      const std::string sec = "correlation[" + std::to_string(i) + "]";
      if (!only_keys(x, t, sec, {"keys", "rho"})) return false;
      const toml::array* keys = t["keys"].as_array();
      if (keys == nullptr || keys->size() != 2 || !keys->get(0)->is_string() ||
          !keys->get(1)->is_string())
        return x.fail(sec + ".keys must be an array of two parameter keys");
      size_t ab[2];
      for (int k = 0; k < 2; ++k) {
        const std::string key = *keys->get(static_cast<size_t>(k))->value<std::string>();
        const auto it = std::find_if(c.dispersions.begin(), c.dispersions.end(),
                                     [&](const Dispersion& d) { return d.key == key; });
        if (it == c.dispersions.end()) return x.fail(sec + ": " + key + " is not dispersed");
        if (it->dist != Dist::Normal)
          return x.fail(sec + ": " + key + " is " + to_string(it->dist) +
                        "; correlated pairs take normal dispersions");
        ab[k] = static_cast<size_t>(it - c.dispersions.begin());
      }
      if (ab[0] == ab[1]) return x.fail(sec + ": the two keys must differ");
      if (paired[ab[0]] || paired[ab[1]])
        return x.fail(sec + ": a dispersion may be in one correlated pair only");
      double rho = NAN;
      if (!get_number(x, t, sec, "rho", rho, true)) return false;
      if (!(rho > -1.0 && rho < 1.0)) return x.fail(sec + ".rho must be in (-1, 1)");
      paired[ab[0]] = paired[ab[1]] = true;
      c.correlations.push_back({ab[0], ab[1], rho});
    }
  }
  if (const toml::node* fn = root.get("fault")) {
    const toml::array* arr = fn->as_array();
    if (arr == nullptr || !arr->is_array_of_tables())
      return x.fail("fault must be an array of tables ([[fault]])");
    for (size_t i = 0; i < arr->size(); ++i) {
      const toml::table& t = *arr->get(i)->as_table();
      const std::string sec = "fault[" + std::to_string(i) + "]";
      if (!only_keys(x, t, sec, {"kind", "value", "duration_s", "probability", "t_min_h", "t_max_h"}))
        return false;
      FaultSpec f;
      const auto kind = t["kind"].value<std::string>();
      if (!kind || !parse_fault_kind(*kind, f))
        return x.fail(sec + ".kind: unknown fault (sensor.stuck_at, sensor.stuck_hold, "
                            "sensor.bias_step, sensor.noise_burst, sensor.nan, "
                            "sensor.out_of_range, sensor.dropout, actuator.stuck_at, "
                            "actuator.stuck_open)");
      f.kind = *kind;
      double tmin = 0, tmax = hours;
      if (!get_number(x, t, sec, "value", f.value, false) ||
          !get_number(x, t, sec, "duration_s", f.duration_s, false) ||
          !get_number(x, t, sec, "probability", f.probability, false) ||
          !get_number(x, t, sec, "t_min_h", tmin, false) ||
          !get_number(x, t, sec, "t_max_h", tmax, false))
        return false;
      if (!(f.probability >= 0.0 && f.probability <= 1.0))
        return x.fail(sec + ".probability must be in [0, 1]");
      if (!(f.duration_s >= 0.0)) return x.fail(sec + ".duration_s must be >= 0 (0: to the end)");
      if (!(tmin >= 0.0 && tmin <= tmax && tmax <= hours))
        return x.fail(sec + ": need 0 <= t_min_h <= t_max_h <= campaign.hours");
      if (!f.sensor && f.actuator_kind == plant::ActuatorFault::StuckAt &&
          !(f.value >= 0.0 && f.value <= c.nominal.actuator.res_u_max_ohm))
        return x.fail(sec + ".value must be a resistance in [0, actuator.res_u_max_ohm]");
      f.t_min_s = tmin * 3600.0;
      f.t_max_s = tmax * 3600.0;
      c.faults.push_back(f);
    }
  }
  out = std::move(c);
  return true;
}

bool load_campaign(const std::string& path, Campaign& c, std::string& err) {
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    err = path + ": cannot read the campaign file";
    return false;
  }
  std::ostringstream ss;
  ss << f.rdbuf();
  if (f.bad()) {
    err = path + ": cannot read the campaign file";
    return false;
  }
  if (!parse_campaign(ss.str(), path, c, err)) return false;
  c.path = path;
  return true;
}

RunSetup draw_run(const Campaign& c, uint64_t index) {
  RunSetup r;
  r.index = index;
  r.p = c.nominal;
  r.seed = Stream(c.seed, index, kSeedSlot).next_u64();
  r.p.sensor.seed = static_cast<double>(r.seed % 4'000'000'000ull);
  // Held in degrees as tether-plant's --from takes it, so a rig run starts bit for bit there.
  double from_deg = rad_to_deg(c.from_rad);
  if (c.theta_sigma_rad > 0.0)
    from_deg += rad_to_deg(c.theta_sigma_rad) * Stream(c.seed, index, kInitialSlot).normal();
  r.from_deg = from_deg;
  r.from_rad = deg_to_rad(from_deg);
  double rate_deg_s = rad_to_deg(c.rate_mean_rad_s);
  if (c.rate_sigma_rad_s > 0.0)
    rate_deg_s += rad_to_deg(c.rate_sigma_rad_s) * Stream(c.seed, index, kInitialRateSlot).normal();
  r.from_rate_deg_s = rate_deg_s;
  r.from_rate_rad_s = deg_to_rad(rate_deg_s);
  // Standard normals of the normal dispersions, then the correlated pairs' Cholesky factor.
  std::vector<double> z(c.dispersions.size(), 0.0);
  for (size_t i = 0; i < c.dispersions.size(); ++i)
    if (c.dispersions[i].dist == Dist::Normal) z[i] = Stream(c.seed, index, static_cast<uint32_t>(i)).normal();
  for (const Correlation& k : c.correlations)
    z[k.b] = k.rho * z[k.a] + std::sqrt(1.0 - k.rho * k.rho) * z[k.b];
  r.values.reserve(c.dispersions.size());
  for (size_t i = 0; i < c.dispersions.size(); ++i) {
    const Dispersion& d = c.dispersions[i];
    Stream s(c.seed, index, static_cast<uint32_t>(i));
    double v = 0.0;
    switch (d.dist) {
      case Dist::Normal: v = d.mean + d.sigma * z[i]; break;
      case Dist::Uniform: v = d.lo + (d.hi - d.lo) * s.uniform(); break;
      case Dist::TruncatedNormal:
        // Rejection; the bounds hold the mean, so the acceptance is >= 1/2 per bound side.
        for (int tries = 0;; ++tries) {
          v = d.mean + d.sigma * s.normal();
          if (v >= d.lo && v <= d.hi) break;
          if (tries > 10000) {
            v = std::clamp(v, d.lo, d.hi);
            break;
          }
        }
        break;
    }
    find_param(d.key)->set(r.p, v);
    r.values.push_back(v);
  }
  for (size_t i = 0; i < c.faults.size(); ++i) {
    const FaultSpec& f = c.faults[i];
    Stream s(c.seed, index, kFaultSlotBase + static_cast<uint32_t>(i));
    if (s.uniform() >= f.probability) continue;
    const double dt = c.nominal.controller.period_s;
    const double t = f.t_min_s + (f.t_max_s - f.t_min_s) * s.uniform();
    r.faults.push_back({&f, std::floor(t / dt) * dt});
  }
  return r;
}

}  // namespace tether::mc
