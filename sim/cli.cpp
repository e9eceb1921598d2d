#include "sim/cli.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/cli_error.hpp"
#include "common/config.hpp"
#include "common/control.hpp"
#include "common/equilibria.hpp"
#include "common/field.hpp"
#include "common/json.hpp"
#include "common/params.hpp"
#include "common/physics.hpp"
#include "common/plan.hpp"
#include "common/plan_opt.hpp"
#include "common/round_trip.hpp"
#include "common/simulate.hpp"
#include "common/thermal.hpp"

namespace tether::sim {
namespace {

using cli::kExitInfeasible;
using cli::kExitIo;
using cli::kExitOk;
using cli::kExitUsage;

constexpr std::string_view kProgram = "tether-sim";

constexpr double kDay_s = 86400.0;
constexpr double kHour_s = 3600.0;
constexpr double kMaxDays = 3650.0;     // 10 years: longer natural runs are not a use case
constexpr double kMaxHours = 24.0 * 366.0;
constexpr double kMaxSteps = 2.0e8;     // fixed-step runs: bounds run time (~20 s)

// Fig. 4 defaults: the tether rests at the Res_u = 101.2 Ohm equilibrium near -82.82 deg.
constexpr double kNaturalFromResU_ohm = 101.2;
constexpr double kNaturalFromNear_deg = -82.82;
constexpr double kNaturalToResU_ohm = 545.8;
constexpr double kNaturalDays = 400.0;

const char* const kFooter =
    "Exit status: 0 success; 1 I/O or internal error; 2 usage or configuration error (unknown "
    "option, missing or non-numeric value, unknown section or key, value out of range, bad TOML, "
    "unreadable file, NaN/inf, bad angle, non-positive duration or step); 3 infeasible request "
    "(no positive resistance makes the angle an equilibrium, a resistance outside "
    "[0, actuator.res_u_max_ohm], a maneuver to where it starts). Errors are one line on stderr "
    "starting 'tether-sim: error: '.\n";

struct Failure {
  int code;
  std::string message;
};
[[noreturn]] void usage_error(std::string m) { throw Failure{kExitUsage, std::move(m)}; }
[[noreturn]] void infeasible(std::string m) { throw Failure{kExitInfeasible, std::move(m)}; }
[[noreturn]] void io_error(std::string m) { throw Failure{kExitIo, std::move(m)}; }

// printf into a string of whatever length the text needs.
[[gnu::format(printf, 1, 2)]] std::string format(const char* fmt, ...) {
  va_list args;
  va_start(args, fmt);
  va_list again;
  va_copy(again, args);
  const int n = std::vsnprintf(nullptr, 0, fmt, args);
  va_end(args);
  std::string s(n > 0 ? static_cast<std::size_t>(n) : 0U, '\0');
  if (n > 0) std::vsnprintf(s.data(), s.size() + 1, fmt, again);
  va_end(again);
  return s;
}

// A JSON number: non-finite values (which JSON cannot carry) become null, -0 becomes 0.
Json jnum(double v) {
  if (!std::isfinite(v)) return nullptr;
  return v == 0.0 ? 0.0 : v;
}

void print_json(std::ostream& out, const Json& j) { out << json_line(j) << '\n'; }

std::string num(double v, int digits = 10) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return format("%.*g", digits, v == 0.0 ? 0.0 : v);
}

std::string fixed(double v, int decimals) {
  if (!std::isfinite(v)) return num(v);
  return format("%.*f", decimals, v);
}

const char* stability_name(Stability s) {
  switch (s) {
    case Stability::Stable: return "stable";
    case Stability::Unstable: return "unstable";
    case Stability::Marginal: return "marginal";
  }
  return "?";
}

// ----- options shared by every subcommand -------------------------------------------------

struct Common {
  std::ostream* note = nullptr;  // where load_params reports ignored rig-only parameters
  std::string config;
  CLI::Option* config_opt = nullptr;
  std::vector<std::string> sets;
  bool json = false;
};

// A subcommand of app with the options every subcommand takes (--config, --set, --json), in
// that order ahead of its own; returns it for the subcommand's own options.
CLI::App* add_command(CLI::App& app, Common& c, const std::string& name,
                      const std::string& description) {
  CLI::App* sub = app.add_subcommand(name, description);
  c.config_opt = sub->add_option("--config", c.config,
                                 "TOML file: [section] tables of param_table keys "
                                 "(see 'tether-sim params')")
                     ->type_name("FILE.toml");
  sub->add_option("--set", c.sets,
                  "override one parameter, e.g. --set orbit.radius_m=7.0e6 (repeatable; "
                  "applied after --config, in order)")
      ->type_name("SECTION.KEY=VALUE")
      ->allow_extra_args(false);
  sub->add_flag("--json", c.json, "print one JSON object instead of text");
  return sub;
}

Params load_params(const Common& c) {
  Params p;
  ConfigError e;
  if (c.config_opt->count() > 0 && !apply_config_file(p, c.config, e)) usage_error(e.message);
  for (const auto& s : c.sets) {
    if (!apply_set(p, s, e)) usage_error(e.message);
  }
  if (!validate(p, e)) usage_error(e.message);
  // Parameters of the rig's sensor, actuator dynamics and control period: tether-sim has an
  // ideal sensor and resistor and controls every step. Say so instead of ignoring them silently.
  static constexpr std::string_view kRigOnly[] = {
      "actuator.quantization_ohm", "actuator.slew_ohm_per_s", "actuator.setpoint_timeout_s",
      "sensor.",                   "controller.period_s", "estimator."};
  std::string ignored;
  const Params defaults;
  for (const auto& spec : param_table()) {
    const bool rig_only = std::any_of(std::begin(kRigOnly), std::end(kRigOnly), [&](auto k) {
      return k.back() == '.' ? spec.key.substr(0, k.size()) == k : spec.key == k;
    });
    if (rig_only && spec.get(p) != spec.get(defaults)) {
      ignored += (ignored.empty() ? "" : ", ") + std::string(spec.key) + "=" + num(spec.get(p));
    }
  }
  if (!ignored.empty() && c.note != nullptr) {
    *c.note << "tether-sim: note: rig-only parameters are not modelled offline (ideal sensor "
               "and resistor, control every step) and are ignored: "
            << ignored << '\n';
  }
  return p;
}

// A numeric option kept as text so that parsing and messages are ours (strict, finite).
struct NumOpt {
  std::string name;
  std::string text;
  CLI::Option* opt = nullptr;
  bool given() const { return opt->count() > 0; }
  double value() const {
    double v = 0.0;
    if (!parse_finite_double(text, v)) {
      usage_error(name + ": '" + text.substr(0, 60) + "' is not a finite number");
    }
    return v;
  }
  double value_or(double fallback) const { return given() ? value() : fallback; }
};

NumOpt& add_num(CLI::App* sub, std::vector<std::unique_ptr<NumOpt>>& store,
                const std::string& name, const std::string& unit, const std::string& help) {
  store.push_back(std::make_unique<NumOpt>());
  NumOpt& n = *store.back();
  n.name = name;
  n.opt = sub->add_option(name, n.text, help)->type_name(unit);
  return n;
}

// What a subcommand with numeric options holds: the common options and its NumOpts (owned here,
// so the NumOpt* members of the derived command stay valid).
struct NumCmd {
  Common c;
  std::vector<std::unique_ptr<NumOpt>> nums;
};

double angle_deg(const NumOpt& o) {
  const double d = o.value();
  if (d < -180.0 || d > 180.0) {
    usage_error(o.name + " " + num(d) + ": angle must be in [-180, 180] deg");
  }
  return d;
}

double in_range(const NumOpt& o, double v, double lo, double hi, bool lo_open,
                const std::string& unit) {
  const bool low_bad = lo_open ? !(v > lo) : !(v >= lo);
  if (low_bad || v > hi) {
    usage_error(o.name + " " + num(v) + ": must be in " + (lo_open ? "(" : "[") + num(lo) + ", " +
                num(hi) + "] " + unit);
  }
  return v;
}

// A control resistance the actuator can set.
double res_u_value(const NumOpt& o, double fallback, const Params& p) {
  const double r = o.value_or(fallback);
  if (r < 0.0) usage_error(o.name + " " + num(r) + ": a resistance cannot be negative");
  if (r > p.actuator.res_u_max_ohm) {
    infeasible(o.name + " " + num(r) + " Ohm is beyond the actuator range [0, " +
               num(p.actuator.res_u_max_ohm) + "] Ohm (actuator.res_u_max_ohm)");
  }
  return r;
}

// Checks a value against a param_table entry (same range as the config key it stands for).
double as_param(const NumOpt& o, double fallback, std::string_view key) {
  const ParamSpec* spec = find_param(key);
  const double v = o.value_or(fallback);
  if (spec != nullptr && (v < spec->min || v > spec->max)) {
    usage_error(o.name + " " + num(v) + " is out of range [" + num(spec->min) + ", " +
                num(spec->max) + "] " + std::string(spec->unit) + " (the range of " +
                std::string(key) + ")");
  }
  return v;
}

// Eq. 11's equilibria, its inverse, Eqs. 16-17 and the phase portrait are circular-orbit results.
void require_circular(const Params& p, const char* what) {
  if (p.orbit.eccentricity != 0.0) {
    infeasible(std::string(what) + " exist only on a circular orbit (Sec. III), but "
               "orbit.eccentricity = " + num(p.orbit.eccentricity) + "; set it to 0");
  }
}

// The parameters where the controller's model differs from the plant's truth, as JSON:
// {"tether.length_m": {"model": 5000, "truth": 5500}, ...}; {} when the model is the truth.
Json mismatch_json(const Params& p) {
  Json j = Json::object();
  for (const ModelMismatch& m : model_mismatch(p)) {
    j[std::string(m.truth_key)] = Json{{"model", jnum(m.model)}, {"truth", jnum(m.truth)}};
  }
  return j;
}

// One text line naming every differing parameter, or "" when the model is the truth.
std::string mismatch_text(const Params& p) {
  const auto mm = model_mismatch(p);
  if (mm.empty()) return "";
  std::string s = "  the controller's model differs from the truth plant:";
  for (std::size_t i = 0; i < mm.size(); ++i) {
    s += (i == 0 ? " " : "; ") + std::string(mm[i].truth_key) + " truth " + num(mm[i].truth) +
         ", model (" + std::string(mm[i].model_key) + ") " + num(mm[i].model);
  }
  return s + "\n";
}

// One text line naming the truth effects switched on (common/physics.hpp), or "".
std::string effects_text(const Params& p, bool controlled) {
  const auto e = truth_effects(p);
  if (e.empty()) return "";
  std::string s = "  truth plant effects on:";
  for (std::size_t i = 0; i < e.size(); ++i) s += (i == 0 ? " " : ", ") + e[i];
  if (!controlled) return s + "\n";
  const auto m = truth_effects(model_params(p));
  std::string ms;
  for (const std::string& x : m) ms += (ms.empty() ? "" : ", ") + x;
  return s + " (the controller's model: " + (ms.empty() ? std::string("none") : ms) + ")\n";
}

// ----- CSV -------------------------------------------------------------------------------

class CsvFile {
 public:
  CsvFile(const std::string& opt_name, const std::string& path) : path_(path) {
    if (path.empty()) usage_error(opt_name + ": empty file name");
    f_.open(path, std::ios::out | std::ios::trunc);
    if (!f_) {
      usage_error(opt_name + " '" + path + "': cannot open for writing: " +
                  std::strerror(errno));
    }
  }
  void row(const std::vector<std::string>& cells) {
    for (std::size_t i = 0; i < cells.size(); ++i) {
      if (i > 0) f_ << ',';
      f_ << cells[i];
    }
    f_ << '\n';
    ++rows_;
  }
  long rows() const { return rows_ - 1; }  // without the header
  void close() {
    f_.flush();
    f_.close();
    if (f_.fail()) io_error("writing '" + path_ + "' failed (disk full?)");
  }

 private:
  std::string path_;
  std::ofstream f_;
  long rows_ = 0;
};

std::optional<CsvFile> open_csv(const CLI::Option* opt, const std::string& path) {
  std::optional<CsvFile> f;
  if (opt->count() > 0) f.emplace("--csv", path);
  return f;
}

// ----- equilibria ------------------------------------------------------------------------

struct EquilibriaCmd : NumCmd {
  NumOpt* res_u = nullptr;
};

void add_equilibria(CLI::App& app, EquilibriaCmd& cmd) {
  auto* sub = add_command(app, cmd.c, "equilibria",
                          "all equilibria of Eq. 11 in (-180, 180] deg for a control "
                          "resistance, with stability (eigenvalues) and Eq. 12");
  cmd.res_u = &add_num(sub, cmd.nums, "--res-u", "OHM", "control resistance Res_u");
  cmd.res_u->opt->required();
}

int run_equilibria(const EquilibriaCmd& cmd, std::ostream& out) {
  const Params p = load_params(cmd.c);
  require_circular(p, "equilibria of Eq. 11");
  const Physics ph(p);
  const double res_u = res_u_value(*cmd.res_u, 0.0, p);
  const auto eqs = equilibria(ph, res_u);
  const Eq12Approx ap = eq12_approx(ph, res_u);
  const double res_total = res_u + ph.derived().res_i_ohm;
  if (cmd.c.json) {
    Json list = Json::array();
    for (const auto& e : eqs) {
      Json ev = Json::array();
      for (const auto& v : e.eigenvalues) ev.push_back(Json::array({jnum(v.real()), jnum(v.imag())}));
      list.push_back(Json{{"theta_deg", jnum(rad_to_deg(e.theta_rad))},
                          {"stable", e.stable},
                          {"stability", stability_name(e.stability)},
                          {"double_root", e.double_root},
                          {"eigenvalues", ev}});
    }
    Json cos_branch = Json::array(), sin_branch = Json::array();
    for (double a : ap.cos_branch_rad) cos_branch.push_back(jnum(rad_to_deg(a)));
    if (ap.above_critical) {
      for (double a : ap.sin_branch_rad) sin_branch.push_back(jnum(rad_to_deg(a)));
    }
    Json j;
    j["res_u_ohm"] = jnum(res_u);
    j["res_total_ohm"] = jnum(res_total);
    j["res_i_ohm"] = jnum(ph.derived().res_i_ohm);
    j["equilibria"] = list;
    j["physics"] = truth_effects(p);
    j["eq12"] = Json{{"critical_res_ohm", jnum(ap.critical_res_ohm)},
                     {"above_critical", ap.above_critical},
                     {"cos_branch_deg", cos_branch},
                     {"sin_branch_deg", sin_branch}};
    print_json(out, j);
    return kExitOk;
  }
  out << "Res_u = " << num(res_u) << " Ohm, Res = Res_u + Res_i = " << fixed(res_total, 3)
      << " Ohm (critical resistance " << fixed(ap.critical_res_ohm, 3) << " Ohm)\n";
  const auto effects = truth_effects(p);
  if (effects.empty()) {
    out << "equilibria of Eq. 11 (circular orbit):\n";
  } else {
    std::string names;
    for (const std::string& e : effects) names += (names.empty() ? "" : ", ") + e;
    out << "equilibria of Eq. 11 (circular orbit) for the truth plant, whose electrodynamic terms the "
           "effects on scale (" << names << "); the critical resistance above is that of the scaled terms:\n";
  }
  for (const auto& e : eqs) {
    out << format("  theta2 = %9.3f deg  %-8s  eigenvalues %+.3e %+.3ei, %+.3e %+.3ei%s\n",
                  rad_to_deg(e.theta_rad), stability_name(e.stability),
                  e.eigenvalues[0].real(), e.eigenvalues[0].imag(), e.eigenvalues[1].real(),
                  e.eigenvalues[1].imag(), e.double_root ? "  (double root)" : "");
  }
  out << "Eq. 12 approximations: cos branch " << fixed(rad_to_deg(ap.cos_branch_rad[0]), 3)
      << ", " << fixed(rad_to_deg(ap.cos_branch_rad[1]), 3) << " deg";
  if (ap.above_critical) {
    out << "; sin branch " << fixed(rad_to_deg(ap.sin_branch_rad[0]), 3) << ", "
        << fixed(rad_to_deg(ap.sin_branch_rad[1]), 3) << " deg\n";
  } else {
    out << "; no sin branch (Res <= critical resistance)\n";
  }
  return kExitOk;
}

// ----- resistance ------------------------------------------------------------------------

struct ResistanceCmd : NumCmd {
  NumOpt* theta = nullptr;
};

void add_resistance(CLI::App& app, ResistanceCmd& cmd) {
  auto* sub = add_command(app, cmd.c, "resistance",
                          "control resistance Res_u that makes an angle an equilibrium "
                          "(inverse of Eq. 11); exit 3 if none exists");
  cmd.theta = &add_num(sub, cmd.nums, "--theta", "DEG", "tether angle theta2");
  cmd.theta->opt->required();
}

int run_resistance(const ResistanceCmd& cmd, std::ostream& out) {
  const Params p = load_params(cmd.c);
  require_circular(p, "equilibria of Eq. 11 (and so their resistance)");
  const Physics ph(p);
  const double theta_deg = angle_deg(*cmd.theta);
  const ResistanceResult r = equilibrium_resistance(ph, deg_to_rad(theta_deg));
  if (cmd.c.json) {
    Json j;
    j["theta_deg"] = jnum(theta_deg);
    j["res_u_ohm"] = jnum(r.res_u_ohm);
    j["feasible"] = r.feasible;
    j["stable"] = r.stable;
    if (!r.feasible) j["reason"] = r.reason;
    print_json(out, j);
  } else if (r.feasible) {
    out << "theta2 = " << num(theta_deg) << " deg is an equilibrium for Res_u = "
        << fixed(r.res_u_ohm, 3) << " Ohm (" << (r.stable ? "stable" : "unstable") << ")\n";
  }
  if (!r.feasible) {
    out.flush();
    infeasible("no control resistance makes theta2 = " + num(theta_deg) +
               " deg an equilibrium: " + r.reason);
  }
  return kExitOk;
}

// ----- natural ---------------------------------------------------------------------------

struct NaturalCmd : NumCmd {
  NumOpt *from = nullptr, *res_u = nullptr, *days = nullptr, *rtol = nullptr, *every = nullptr;
  std::string integrator = "bulirsch_stoer";
  std::string csv;
  CLI::Option* csv_opt = nullptr;
};

void add_natural(CLI::App& app, NaturalCmd& cmd) {
  auto* sub = add_command(
      app, cmd.c, "natural",
      "natural damping (Fig. 4): at rest at --from, Res_u stepped to --res-u and held; reports "
      "the equilibrium it heads for and the last times the error exceeded 5, 1, 0.1 deg");
  cmd.from = &add_num(sub, cmd.nums, "--from", "DEG",
                      "start angle, at rest (default: the stable Eq. 11 equilibrium at "
                      "Res_u = 101.2 Ohm nearest -82.82 deg)");
  cmd.res_u = &add_num(sub, cmd.nums, "--res-u", "OHM", "control resistance after the step (default 545.8)");
  cmd.days = &add_num(sub, cmd.nums, "--days", "N", "duration in days, (0, 3650] (default 400)");
  cmd.rtol = &add_num(sub, cmd.nums, "--rtol", "TOL",
                      "relative (= absolute, on theta and rate/omega) tolerance of the "
                      "integrator, [1e-14, 1e-2] (default 1e-10)");
  sub->add_option("--integrator", cmd.integrator,
                  "bulirsch_stoer (default: high order, for long and chaotic runs), dopri5 "
                  "(Dormand-Prince 5(4), SciPy's RK45) or rkf78 (Runge-Kutta-Fehlberg 7(8), "
                  "the fastest at tight tolerances)")
      ->type_name("NAME")
      ->check(CLI::IsMember({"bulirsch_stoer", "dopri5", "rkf78"}));
  cmd.every = &add_num(sub, cmd.nums, "--sample-every", "S",
                       "CSV row interval in seconds (default 300)");
  cmd.csv_opt = sub->add_option("--csv", cmd.csv, "write the trajectory as CSV")->type_name("FILE");
}

double natural_default_from_deg(const Physics& ph) {
  const auto eqs = equilibria(ph, kNaturalFromResU_ohm);
  double best = std::numeric_limits<double>::quiet_NaN();
  for (const auto& e : eqs) {
    const double d = rad_to_deg(e.theta_rad);
    if (e.stable && (std::isnan(best) ||
                     std::abs(d - kNaturalFromNear_deg) < std::abs(best - kNaturalFromNear_deg))) {
      best = d;
    }
  }
  if (std::isnan(best)) {
    infeasible("no stable equilibrium at Res_u = 101.2 Ohm with these parameters to start "
               "from; give --from");
  }
  return best;
}

int run_natural(const NaturalCmd& cmd, std::ostream& out) {
  const Params p = load_params(cmd.c);
  if (Thermal(p).any_on()) {
    usage_error("natural: the adaptive natural run does not integrate the thermal truth effects "
                "(tether.thermal, actuator.bank_thermal); use maneuver or ladder");
  }
  const Physics ph(p);
  const double from_deg = cmd.from->given() ? angle_deg(*cmd.from) : natural_default_from_deg(ph);
  const double res_u = res_u_value(*cmd.res_u, kNaturalToResU_ohm, p);
  const double days = in_range(*cmd.days, cmd.days->value_or(kNaturalDays), 0.0, kMaxDays, true, "days");
  const double rtol = in_range(*cmd.rtol, cmd.rtol->value_or(1e-10), 1e-14, 1e-2, false, "");
  const double duration_s = days * kDay_s;
  const double every_s =
      in_range(*cmd.every, cmd.every->value_or(300.0), 0.0, duration_s, true, "s");
  auto csv = open_csv(cmd.csv_opt, cmd.csv);
  std::function<void(const Sample&)> on_sample;
  if (csv) {
    csv->row({"t_s", "t_days", "theta_deg", "rate_rad_s", "res_u_ohm", "current_A", "emf_V",
              "power_W", "energy_per_inertia_rad2_s2"});
    on_sample = [&](const Sample& s) {
      csv->row({num(s.t_s), num(s.t_s / kDay_s), num(rad_to_deg(wrap_angle_rad(s.x.theta_rad))),
                num(s.x.rate_rad_s), num(res_u), num(s.e.current_A), num(s.e.emf_V),
                num(s.e.power_W), num(ph.libration_energy(s.x))});
    };
  }
  const NaturalMethod method = cmd.integrator == "dopri5"  ? NaturalMethod::Dopri5
                               : cmd.integrator == "rkf78" ? NaturalMethod::Fehlberg78
                                                           : NaturalMethod::BulirschStoer;
  const NaturalResult r = simulate_natural(ph, deg_to_rad(from_deg), res_u, duration_s, rtol,
                                           on_sample, every_s, method);
  if (csv) csv->close();
  // "Settled to 1 deg" = no excursion beyond 1 deg during the last day of the run.
  const bool within_1deg_last_day = r.last_above_1deg_s <= duration_s - std::min(kDay_s, duration_s / 2);
  if (cmd.c.json) {
    Json j;
    j["from_deg"] = jnum(from_deg);
    j["res_u_ohm"] = jnum(res_u);
    j["days"] = jnum(days);
    j["eccentricity"] = jnum(p.orbit.eccentricity);
    j["target_theta_deg"] = jnum(rad_to_deg(r.target_theta_rad));
    j["last_above_5deg_days"] = jnum(r.last_above_5deg_s / kDay_s);
    j["last_above_1deg_days"] = jnum(r.last_above_1deg_s / kDay_s);
    j["last_above_0p1deg_days"] = jnum(r.last_above_0p1deg_s / kDay_s);
    j["within_1deg_last_day"] = within_1deg_last_day;
    j["max_theta_deg"] = jnum(rad_to_deg(r.max_theta_rad));
    j["min_theta_deg"] = jnum(rad_to_deg(r.min_theta_rad));
    j["final_theta_deg"] = jnum(rad_to_deg(r.final_theta_rad));
    j["rtol"] = jnum(rtol);
    j["integrator"] = to_string(method);
    j["steps"] = r.steps;
    j["physics"] = truth_effects(p);
    if (csv) {
      j["csv"] = cmd.csv;
      j["csv_rows"] = csv->rows();
    }
    print_json(out, j);
    return kExitOk;
  }
  const auto when = [&](double t) {
    if (t >= duration_s) return std::string("still at the end (") + fixed(days, 1) + " d)";
    if (t <= 0.0) return std::string("never");
    return fixed(t / kDay_s, 3) + " d";
  };
  out << "natural damping: at rest at " << fixed(from_deg, 3) << " deg, Res_u stepped to "
      << num(res_u) << " Ohm, " << num(days) << " days\n";
  out << effects_text(p, false);
  out << "  heads for the equilibrium at " << fixed(rad_to_deg(r.target_theta_rad), 3)
      << " deg; swings between " << fixed(rad_to_deg(r.min_theta_rad), 2) << " and "
      << fixed(rad_to_deg(r.max_theta_rad), 2) << " deg\n";
  out << "  last error > 5 deg: " << when(r.last_above_5deg_s) << "; > 1 deg: "
      << when(r.last_above_1deg_s) << "; > 0.1 deg: " << when(r.last_above_0p1deg_s) << '\n';
  if (!within_1deg_last_day) {
    out << "  NOT settled: still swinging more than 1 deg from the target in the last day\n";
  }
  out << "  final angle " << fixed(rad_to_deg(r.final_theta_rad), 3) << " deg ("
      << r.steps << " adaptive steps of " << to_string(method) << ", rtol " << num(rtol)
      << ")\n";
  if (csv) out << "  wrote " << csv->rows() << " rows to " << cmd.csv << '\n';
  return kExitOk;
}

// ----- maneuver --------------------------------------------------------------------------

struct ManeuverCmd : NumCmd {
  NumOpt *from = nullptr, *to = nullptr, *wn = nullptr, *zeta = nullptr, *hours = nullptr,
         *dt = nullptr, *every = nullptr, *period = nullptr, *latency = nullptr;
  std::string csv;
  CLI::Option* csv_opt = nullptr;
  std::string law;
  CLI::Option* law_opt = nullptr;
};

// --law eq13|mintime, default controller.law.
bool mintime_law(const CLI::Option* opt, const std::string& law, const Params& p) {
  if (opt == nullptr || opt->count() == 0) return p.controller.law == 1;
  if (law == "eq13") return false;
  if (law == "mintime") return true;
  usage_error("--law '" + law.substr(0, 40) + "': one of eq13, mintime");
}

void add_maneuver(CLI::App& app, ManeuverCmd& cmd) {
  auto* sub = add_command(
      app, cmd.c, "maneuver",
      "equilibrium-to-equilibrium maneuver under the Eq. 13 law (Figs. 5-7): fixed-step RK4 of "
      "the truth plant, the law computed from the controller's model (model.*) sampled and held "
      "every step, command saturated to [0, actuator.res_u_max_ohm] or the open circuit");
  cmd.from = &add_num(sub, cmd.nums, "--from", "DEG", "start angle theta20, at rest");
  cmd.from->opt->required();
  cmd.to = &add_num(sub, cmd.nums, "--to", "DEG", "target angle theta2f (default controller.target_deg)");
  cmd.wn = &add_num(sub, cmd.nums, "--wn", "RAD_S", "natural frequency wn (default controller.wn_rad_s)");
  cmd.zeta = &add_num(sub, cmd.nums, "--zeta", "Z", "damping ratio (default controller.zeta)");
  cmd.hours = &add_num(sub, cmd.nums, "--hours", "H", "duration in hours (default 25)");
  cmd.dt = &add_num(sub, cmd.nums, "--dt", "S", "RK4 step and control period in s (default plant.step_s = 1)");
  cmd.every = &add_num(sub, cmd.nums, "--sample-every", "S",
                       "CSV row interval in seconds, 0 = every step (default 10)");
  cmd.csv_opt = sub->add_option("--csv", cmd.csv, "write the trajectory as CSV")->type_name("FILE");
  cmd.law_opt = sub->add_option("--law", cmd.law,
                                "eq13 (the paper's Eq. 13, default controller.law = 0) or mintime "
                                "(track the minimum-time plan of 'tether-sim plan')")
                    ->type_name("eq13|mintime");
  cmd.period = &add_num(sub, cmd.nums, "--control-period-s", "S",
                        "--law mintime: the controller samples and commands every S s, a whole "
                        "number of --dt steps (default --dt; the rig in real time: 10)");
  cmd.latency = &add_num(sub, cmd.nums, "--latency-s", "S",
                         "--law mintime: each command reaches the plant S s after its sample "
                         "(default 0, as in lockstep; in real time up to a control period)");
}

struct ManeuverSetup {
  double from_deg, to_deg, wn, zeta, hours, dt;
  double target_res_u_ohm;
};

// Validates a maneuver request; the target must be an equilibrium a passive resistor can hold.
ManeuverSetup check_maneuver(const Physics& ph, const Params& p, const NumOpt& from,
                             const NumOpt& to, const NumOpt& wn, const NumOpt& zeta,
                             const NumOpt& hours, const NumOpt& dt) {
  ManeuverSetup s{};
  s.from_deg = angle_deg(from);
  s.to_deg = to.given() ? angle_deg(to) : p.controller.target_deg;
  s.wn = as_param(wn, p.controller.wn_rad_s, "controller.wn_rad_s");
  s.zeta = as_param(zeta, p.controller.zeta, "controller.zeta");
  s.hours = in_range(hours, hours.value_or(25.0), 0.0, kMaxHours, true, "h");
  s.dt = as_param(dt, p.plant.step_s, "plant.step_s");
  if (s.hours * kHour_s / s.dt > kMaxSteps) {
    usage_error("--hours " + num(s.hours) + " with --dt " + num(s.dt) + " is more than " +
                num(kMaxSteps) + " steps");
  }
  const ResistanceResult rr = equilibrium_resistance(ph, deg_to_rad(s.to_deg));
  if (!rr.feasible) {
    infeasible("target " + num(s.to_deg) + " deg cannot be held: " + rr.reason);
  }
  s.target_res_u_ohm = rr.res_u_ohm;
  return s;
}

int run_maneuver(const ManeuverCmd& cmd, std::ostream& out) {
  const Params p = load_params(cmd.c);
  const Physics ph = truth_physics(p);     // the plant integrated
  const Physics model = model_physics(p);  // the controller's law and target check
  const ManeuverSetup s =
      check_maneuver(model, p, *cmd.from, *cmd.to, *cmd.wn, *cmd.zeta, *cmd.hours, *cmd.dt);
  const double duration_s = s.hours * kHour_s;
  const double every_s = in_range(*cmd.every, cmd.every->value_or(10.0), 0.0, duration_s, false, "s");
  auto csv = open_csv(cmd.csv_opt, cmd.csv);
  std::function<void(const Sample&)> on_sample;
  const double res_i = model.derived().res_i_ohm;
  if (csv) {
    csv->row({"t_s", "t_h", "theta_deg", "rate_rad_s", "res_u_ohm", "res_u_unclamped_ohm",
              "approx_res_u_ohm", "saturation", "open_circuit", "current_A", "emf_V", "power_W",
              "term1", "term2", "term3", "term4"});
    on_sample = [&](const Sample& x) {
      const ControlOutput& u = x.u;
      csv->row({num(x.t_s), num(x.t_s / kHour_s), num(rad_to_deg(wrap_angle_rad(x.x.theta_rad))),
                num(x.x.rate_rad_s), num(u.command.res_u_ohm), num(u.res_u_unclamped_ohm),
                num(u.term1 / u.term4 - res_i), to_string(u.saturation),
                u.command.open_circuit ? "1" : "0", num(x.e.current_A), num(x.e.emf_V),
                num(x.e.power_W), num(u.term1), num(u.term2), num(u.term3), num(u.term4)});
    };
  }
  const ControlGains g = ControlGains::from(s.zeta, s.wn);
  const bool mintime = mintime_law(cmd.law_opt, cmd.law, p);
  if (mintime && Thermal(p).any_on()) {
    usage_error("the minimum-time law's simulation does not integrate the thermal truth effects "
                "(tether.thermal, actuator.bank_thermal); use the Eq. 13 law");
  }
  ManeuverResult r;
  MinTimeManeuver mt;
  LoopTiming timing;
  if (!mintime && (cmd.period->given() || cmd.latency->given())) {
    usage_error("--control-period-s and --latency-s are options of --law mintime");
  }
  if (mintime) {
    timing.period_s = in_range(*cmd.period, cmd.period->value_or(s.dt), 0.0, 3600.0, true, "s");
    const double steps = timing.period_s / s.dt;
    if (std::fabs(steps - std::round(steps)) > 1e-9 || std::round(steps) < 1.0) {
      usage_error("--control-period-s " + num(timing.period_s) + " is not a whole number of --dt " +
                  num(s.dt) + " s steps");
    }
    timing.latency_s = in_range(*cmd.latency, cmd.latency->value_or(0.0), 0.0, 3600.0, false, "s");
    mt = simulate_mintime_maneuver(ph, model, deg_to_rad(s.from_deg), deg_to_rad(s.to_deg),
                                   mintime_config(p, timing.period_s), duration_s, s.dt, on_sample, every_s, timing);
    if (!mt.plan_ok) {
      infeasible("no minimum-time plan from " + num(s.from_deg) + " to " + num(s.to_deg) +
                 " deg: " + mt.plan.reason);
    }
    r = mt.result;
  } else {
    r = simulate_maneuver(ph, model, deg_to_rad(s.from_deg), deg_to_rad(s.to_deg), g, duration_s,
                          s.dt, on_sample, every_s);
  }
  if (csv) csv->close();
  if (cmd.c.json) {
    Json j;
    j["law"] = mintime ? "mintime" : "eq13";
    if (mintime) {
      j["plan_time_h"] = jnum(mt.plan.duration_s / kHour_s);
      j["plan_structure"] = plan_structure(mt.plan);
      j["replans"] = mt.replans;
      j["ed_scale_corrections"] = mt.corrections;
      j["ed_scale"] = jnum(mt.ed_scale);
      j["control_period_s"] = jnum(timing.period_s);
      j["latency_s"] = jnum(timing.latency_s);
      j["hold_compensation"] = p.controller.track_hold_comp != 0;
      j["ed_res_offset_ohm"] = jnum(mt.ed_res_offset_ohm);  // the corrected model's Res_i - the model's
    }
    j["from_deg"] = jnum(s.from_deg);
    j["to_deg"] = jnum(s.to_deg);
    j["wn_rad_s"] = jnum(s.wn);
    j["zeta"] = jnum(s.zeta);
    j["hours"] = jnum(s.hours);
    j["dt_s"] = jnum(s.dt);
    j["target_res_u_ohm"] = jnum(s.target_res_u_ohm);
    j["eccentricity"] = jnum(p.orbit.eccentricity);
    j["settle_time_h"] = jnum(r.settle_time_s / kHour_s);
    j["settled"] = r.settled;
    j["final_theta_deg"] = jnum(rad_to_deg(r.final_theta_rad));
    j["min_res_u_ohm"] = jnum(r.min_res_u_ohm);
    j["max_res_u_ohm"] = jnum(r.max_res_u_ohm);
    j["min_res_u_unclamped_ohm"] = jnum(r.min_res_u_unclamped_ohm);
    j["max_res_u_unclamped_ohm"] = jnum(r.max_res_u_unclamped_ohm);
    j["res_u_in_range"] = r.res_u_in_range;
    j["saturated_s"] = jnum(r.saturated_s);
    j["steps"] = r.steps;
    j["model_mismatch"] = mismatch_json(p);
    j["physics"] = truth_effects(p);
    j["min_tether_temp_K"] = jnum(r.min_tether_K);
    j["max_tether_temp_K"] = jnum(r.max_tether_K);
    j["min_res_i_ohm"] = jnum(r.min_res_i_ohm);
    j["max_res_i_ohm"] = jnum(r.max_res_i_ohm);
    j["max_bank_temp_K"] = jnum(r.max_bank_K);
    j["max_bank_power_W"] = jnum(r.max_bank_power_W);
    j["derated_s"] = jnum(r.derated_s);
    if (csv) {
      j["csv"] = cmd.csv;
      j["csv_rows"] = csv->rows();
    }
    print_json(out, j);
    return kExitOk;
  }
  out << "maneuver " << fixed(s.from_deg, 3) << " -> " << fixed(s.to_deg, 3)
      << " deg, wn = " << num(s.wn) << " rad/s, zeta = " << num(s.zeta) << ", " << num(s.hours)
      << " h at dt = " << num(s.dt) << " s (target holds at Res_u = "
      << fixed(s.target_res_u_ohm, 3) << " Ohm)\n";
  if (p.orbit.eccentricity > 0.0) {
    out << "  elliptic orbit (e = " << num(p.orbit.eccentricity)
        << "): the target is the circular-orbit equilibrium at the semi-major axis\n";
  }
  if (p.model.orbit.eccentricity > 0.0) {
    out << "  the controller's model orbit is elliptic (e = " << num(p.model.orbit.eccentricity)
        << "): its law is the exact feedback linearization of Eq. 9 along r(t), theta1(t), "
           "B(t)\n";
  } else if (p.orbit.eccentricity > 0.0) {
    out << "  the controller's model orbit is circular (model.orbit_eccentricity = 0): Eq. 13 "
           "as on a circle, against an elliptic truth\n";
  }
  out << mismatch_text(p) << effects_text(p, true);
  if (mintime) {
    out << "  law: minimum-time plan tracking (" << plan_structure(mt.plan) << ", planned "
        << fixed(mt.plan.duration_s / kHour_s, 3) << " h, authority "
        << num(p.controller.plan_authority) << ", " << mt.replans << " re-plans)\n";
  }
  if (r.settled) {
    out << "  within 0.1 deg of the target after " << fixed(r.settle_time_s / kHour_s, 2)
        << " h; final angle " << fixed(rad_to_deg(r.final_theta_rad), 3) << " deg\n";
  } else {
    out << "  NOT settled: final angle " << fixed(rad_to_deg(r.final_theta_rad), 3)
        << " deg (last error > 0.1 deg at " << fixed(r.settle_time_s / kHour_s, 2) << " h)\n";
  }
  out << "  Res_u commanded between " << fixed(r.min_res_u_ohm, 1) << " and "
      << fixed(r.max_res_u_ohm, 1) << " Ohm; Eq. 13 unclamped between "
      << fixed(r.min_res_u_unclamped_ohm, 1) << " and " << fixed(r.max_res_u_unclamped_ohm, 1)
      << " Ohm\n";
  if (!r.res_u_in_range) {
    out << "  NOTE: Eq. 13 left the actuator range [0, " << num(p.actuator.res_u_max_ohm)
        << "] Ohm";
    if (r.min_res_u_unclamped_ohm < 0.0) {
      out << " (it asked for a negative resistance, down to "
          << fixed(r.min_res_u_unclamped_ohm, 1) << " Ohm, which a passive resistor cannot be)";
    }
    out << "; the command was clamped (saturated) for " << fixed(r.saturated_s, 0) << " s\n";
  }
  if (p.tether.thermal != 0) {
    out << "  tether " << fixed(r.min_tether_K, 1) << " .. " << fixed(r.max_tether_K, 1)
        << " K, Res_i " << fixed(r.min_res_i_ohm, 2) << " .. " << fixed(r.max_res_i_ohm, 2)
        << " Ohm (the model's fixed Res_i " << fixed(model.derived().res_i_ohm, 2) << " Ohm)\n";
  }
  if (p.actuator.bank_thermal != 0) {
    out << "  resistor bank up to " << fixed(r.max_bank_K, 1) << " K, up to "
        << fixed(r.max_bank_power_W, 1) << " W; derated for " << fixed(r.derated_s, 0) << " s\n";
  }
  if (csv) out << "  wrote " << csv->rows() << " rows to " << cmd.csv << '\n';
  return kExitOk;
}

// ----- ladder ----------------------------------------------------------------------------

struct LadderCmd : NumCmd {
  NumOpt *hours = nullptr, *dt = nullptr, *tip = nullptr;
};

void add_ladder(CLI::App& app, LadderCmd& cmd) {
  auto* sub = add_command(
      app, cmd.c, "ladder",
      "the paper's three maneuvers (-82.82 -> -14.08 and -165.93 -> -14.08 at wn 1.7e-4, -176 -> "
      "-100 at wn 1e-3, zeta 1) under the Eq. 13 law of the controller's model, against the truth "
      "plant on every rung of the effect ladder (none, each effect alone, all together): settle "
      "time, final error, Res_u range and saturation as a Markdown table (the README's)");
  cmd.hours = &add_num(sub, cmd.nums, "--hours", "H", "duration of each maneuver (default 25)");
  cmd.dt = &add_num(sub, cmd.nums, "--dt", "S", "RK4 step and control period (default plant.step_s = 1)");
  cmd.tip = &add_num(sub, cmd.nums, "--tip-mass-kg", "KG",
                     "tip mass of the tip_mass rung (default 1; the range of tether.tip_mass_kg)");
}

struct Rung {
  std::string name;
  std::vector<std::string> sets;  // --set assignments applied on top of the loaded parameters
};

int run_ladder(const LadderCmd& cmd, std::ostream& out) {
  const Params base = load_params(cmd.c);
  require_circular(base, "the paper's three maneuvers (equilibria of Eq. 11)");
  const double hours = in_range(*cmd.hours, cmd.hours->value_or(25.0), 0.0, kMaxHours, true, "h");
  const double dt = as_param(*cmd.dt, base.plant.step_s, "plant.step_s");
  const double tip = as_param(*cmd.tip, 1.0, "tether.tip_mass_kg");
  if (!(tip > 0.0)) usage_error("--tip-mass-kg " + num(tip) + ": the tip_mass rung needs a mass > 0");
  const std::string tip_set = "tether.tip_mass_kg=" + num(tip, 17);
  // Effect 3: IGRF-14's centred dipole, then with Fraser-Smith's eccentric offset.
  const Vec3 off = igrf14_eccentric_offset_m();
  const std::vector<std::string> offset_sets{"field.dipole_offset_x_m=" + num(off[0], 17),
                                             "field.dipole_offset_y_m=" + num(off[1], 17),
                                             "field.dipole_offset_z_m=" + num(off[2], 17)};
  auto with = [](std::vector<std::string> a, const std::vector<std::string>& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
  };
  const std::vector<std::string> tilt_sets{"field.tilted_dipole=1"};
  const std::vector<Rung> rungs{
      {"none (the paper's physics)", {}},
      {"corotating_plasma", {"field.corotating_plasma=1"}},
      {"tilted_dipole (IGRF-14 2025)", tilt_sets},
      {"tilted_dipole + offset " + fixed(std::sqrt(off[0] * off[0] + off[1] * off[1] +
                                                   off[2] * off[2]) / 1e3, 0) + " km",
       with(tilt_sets, offset_sets)},
      {"oml_current (day 1e11, night 1e10 m^-3)", {"field.oml=1"}},
      {"tip_mass " + num(tip) + " kg", {tip_set}},
      {"tether_temperature", {"tether.thermal=1"}},
      {"bank_heat", {"actuator.bank_thermal=1"}},
      {"all of them",
       with(with(with({"field.corotating_plasma=1", tip_set}, tilt_sets), offset_sets),
            {"field.oml=1", "tether.thermal=1", "actuator.bank_thermal=1"})}};
  const double maneuvers = 3.0 * static_cast<double>(rungs.size());
  if (hours * kHour_s / dt * maneuvers > kMaxSteps) {
    usage_error("--hours " + num(hours) + " with --dt " + num(dt) + " is more than " +
                num(kMaxSteps) + " steps over the ladder's " + num(maneuvers) + " maneuvers");
  }
  struct Case {
    double from_deg, to_deg, wn;
  };
  const Case cases[] = {{-82.82, -14.08, 1.7e-4}, {-165.93, -14.08, 1.7e-4}, {-176.0, -100.0, 1e-3}};
  Json rows = Json::array();
  std::string table =
      "| truth effects | maneuver | wn (rad/s) | settled (0.1 deg) | settle time (h) | final error "
      "(deg) | Res_u commanded (Ohm) | Eq. 13 unclamped (Ohm) | saturated (s) | truth Res_u at "
      "target (Ohm) | truth Res_i (Ohm) |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Rung& rung : rungs) {
    Params p = base;
    for (const std::string& a : rung.sets) {
      ConfigError e;
      if (!apply_set(p, a, e) || !validate(p, e)) usage_error(e.message);
    }
    const Physics truth = truth_physics(p);
    const Physics model = model_physics(p);
    for (const Case& c : cases) {
      const ResistanceResult want = equilibrium_resistance(model, deg_to_rad(c.to_deg));
      if (!want.feasible) {
        infeasible("target " + num(c.to_deg) + " deg cannot be held by the model: " + want.reason);
      }
      // With the OML current the truth's equilibria are not Eq. 11's (common/physics.hpp).
      const bool oml = p.field.oml != 0;
      const ResistanceResult truth_need = equilibrium_resistance(truth, deg_to_rad(c.to_deg));
      const ControlGains g = ControlGains::from(1.0, c.wn);
      const ManeuverResult r = simulate_maneuver(truth, model, deg_to_rad(c.from_deg),
                                                 deg_to_rad(c.to_deg), g, hours * kHour_s, dt,
                                                 {}, 0.0);
      const double err_deg = rad_to_deg(wrap_angle_rad(r.final_theta_rad - deg_to_rad(c.to_deg)));
      Json j;
      j["rung"] = rung.name;
      j["physics"] = truth_effects(p);
      j["from_deg"] = jnum(c.from_deg);
      j["to_deg"] = jnum(c.to_deg);
      j["wn_rad_s"] = jnum(c.wn);
      j["settled"] = r.settled;
      j["settle_time_h"] = jnum(r.settle_time_s / kHour_s);
      j["final_error_deg"] = jnum(err_deg);
      j["min_res_u_ohm"] = jnum(r.min_res_u_ohm);
      j["max_res_u_ohm"] = jnum(r.max_res_u_ohm);
      j["min_res_u_unclamped_ohm"] = jnum(r.min_res_u_unclamped_ohm);
      j["max_res_u_unclamped_ohm"] = jnum(r.max_res_u_unclamped_ohm);
      j["saturated_s"] = jnum(r.saturated_s);
      j["model_target_res_u_ohm"] = jnum(want.res_u_ohm);
      j["truth_target_res_u_ohm"] = oml ? Json(nullptr) : jnum(truth_need.res_u_ohm);
      j["min_res_i_ohm"] = jnum(r.min_res_i_ohm);
      j["max_res_i_ohm"] = jnum(r.max_res_i_ohm);
      j["max_tether_temp_K"] = jnum(r.max_tether_K);
      j["max_bank_temp_K"] = jnum(r.max_bank_K);
      j["derated_s"] = jnum(r.derated_s);
      rows.push_back(j);
      table += "| " + rung.name + " | " + fixed(c.from_deg, 2) + " -> " + fixed(c.to_deg, 2) +
               " | " + num(c.wn) + " | " + (r.settled ? "yes" : "**NO**") + " | " +
               (r.settled ? fixed(r.settle_time_s / kHour_s, 2)
                          : "never (> 0.1 deg at " + fixed(r.settle_time_s / kHour_s, 1) + " h)") +
               " | " + fixed(err_deg, 3) + " | " + fixed(r.min_res_u_ohm, 1) + " .. " +
               fixed(r.max_res_u_ohm, 1) + " | " + fixed(r.min_res_u_unclamped_ohm, 1) + " .. " +
               fixed(r.max_res_u_unclamped_ohm, 1) + " | " + fixed(r.saturated_s, 0) + " | " +
               (oml ? std::string("n/a (not Eq. 11)") : fixed(truth_need.res_u_ohm, 1)) + " | " +
               (r.min_res_i_ohm == r.max_res_i_ohm
                    ? fixed(r.min_res_i_ohm, 1)
                    : fixed(r.min_res_i_ohm, 1) + " .. " + fixed(r.max_res_i_ohm, 1)) +
               " |\n";
    }
  }
  if (cmd.c.json) {
    Json j;
    j["hours"] = jnum(hours);
    j["dt_s"] = jnum(dt);
    j["zeta"] = 1.0;
    j["model_mismatch"] = mismatch_json(base);
    j["rows"] = std::move(rows);
    print_json(out, j);
    return kExitOk;
  }
  out << "Eq. 13 (zeta = 1) on the controller's model (model.*, no effects) against the truth "
         "plant, "
      << num(hours) << " h at dt = " << num(dt) << " s; model Res_u* for -14.08 deg = "
      << fixed(equilibrium_resistance(model_physics(base), deg_to_rad(-14.08)).res_u_ohm, 1)
      << " Ohm\n"
      << mismatch_text(base) << table;
  return kExitOk;
}

// ----- plan ------------------------------------------------------------------------------

struct PlanCmd : NumCmd {
  NumOpt *from = nullptr, *to = nullptr, *authority = nullptr;
  NumOpt *weight = nullptr, *power_limit = nullptr;
  std::string csv;
  CLI::Option* csv_opt = nullptr;
  std::string objective = "time";
  CLI::Option* objective_opt = nullptr;
};

void add_plan(CLI::App& app, PlanCmd& cmd) {
  auto* sub = add_command(
      app, cmd.c, "plan",
      "minimum-time rest-to-rest maneuver for the controller's model (model.*): bang-bang "
      "conductance 1/(Res_u + Res_i) inside the authority band of the actuator range, found by "
      "shooting (common/plan.hpp); exit 3 when no plan exists");
  cmd.from = &add_num(sub, cmd.nums, "--from", "DEG", "start angle, at rest");
  cmd.from->opt->required();
  cmd.to = &add_num(sub, cmd.nums, "--to", "DEG", "target equilibrium (default controller.target_deg)");
  cmd.authority = &add_num(sub, cmd.nums, "--authority", "F",
                           "fraction of the conductance range the plan may use (default "
                           "controller.plan_authority = 0.9)");
  cmd.csv_opt = sub->add_option("--csv", cmd.csv, "write the planned trajectory as CSV")
                    ->type_name("FILE");
  cmd.objective_opt =
      sub->add_option("--objective", cmd.objective,
                      "time (default: the bang-bang minimum-time plan), energy (least energy "
                      "within twice the minimum time) or weighted (time + W * energy); the "
                      "latter two, and a power limit, are solved with NLopt (common/plan_opt.hpp)")
          ->type_name("time|energy|weighted");
  cmd.weight = &add_num(sub, cmd.nums, "--weight", "S_PER_J",
                        "W of --objective weighted: seconds one joule is worth (>= 0)");
  cmd.power_limit = &add_num(sub, cmd.nums, "--power-limit-w", "W",
                             "the resistor's power limit: I^2 Res_u at most this along the plan");
}

// The optional objectives (--objective energy|weighted, --power-limit-w): the optimised plan, or
// none for the plain minimum-time request.
std::unique_ptr<OptPlan> plan_objective(const PlanCmd& cmd, const Physics& model, const TetherState& start,
                                        double to_deg, double authority, OptRequest& req) {
  if (cmd.objective == "time") {
    req.objective = PlanObjective::Time;
  } else if (cmd.objective == "energy") {
    req.objective = PlanObjective::Energy;
  } else if (cmd.objective == "weighted") {
    req.objective = PlanObjective::Weighted;
  } else {
    usage_error("--objective '" + cmd.objective.substr(0, 40) + "': one of time, energy, weighted");
  }
  if (cmd.weight->given() != (req.objective == PlanObjective::Weighted)) {
    usage_error("--weight goes with --objective weighted (and it needs one)");
  }
  if (cmd.weight->given()) {
    req.weight_s_per_J = cmd.weight->value();
    if (!(req.weight_s_per_J >= 0.0)) usage_error("--weight must be >= 0");
  }
  if (cmd.power_limit->given()) {
    req.power_limit_W = cmd.power_limit->value();
    if (!(req.power_limit_W > 0.0)) usage_error("--power-limit-w must be > 0");
  }
  if (req.objective == PlanObjective::Time && !cmd.power_limit->given()) return nullptr;
  req.authority = authority;
  auto o = std::make_unique<OptPlan>(plan_optimal(model, start, deg_to_rad(to_deg), req));
  if (!o->ok) {
    infeasible("no " + std::string(to_string(req.objective)) + " plan to " + num(to_deg) +
               " deg: " + o->reason);
  }
  return o;
}

int run_plan(const PlanCmd& cmd, std::ostream& out) {
  const Params p = load_params(cmd.c);
  const Physics model = model_physics(p);
  const double from_deg = angle_deg(*cmd.from);
  const double to_deg = cmd.to->given() ? angle_deg(*cmd.to) : p.controller.target_deg;
  const double authority =
      as_param(*cmd.authority, p.controller.plan_authority, "controller.plan_authority");
  const TetherState start{deg_to_rad(from_deg), 0.0};
  auto plan = std::make_unique<Plan>(plan_min_time(model, 0.0, start, deg_to_rad(to_deg), authority));
  if (!plan->ok) {
    infeasible("no plan from " + num(from_deg) + " to " + num(to_deg) + " deg: " + plan->reason);
  }
  OptRequest req;
  const std::unique_ptr<OptPlan> opt = plan_objective(cmd, model, start, to_deg, authority, req);
  auto cb = std::make_unique<Plan>(plan_coast_brake(model, 0.0, start, deg_to_rad(to_deg), authority));
  const double res_u_min = res_u_of_conductance(model, plan->bounds.g_hi_S);
  const double res_u_max = res_u_of_conductance(model, plan->bounds.g_lo_S);
  const auto res_of = [&](double g) { return res_u_of_conductance(model, g); };
  auto csv = open_csv(cmd.csv_opt, cmd.csv);
  if (csv && opt) {
    csv->row({"t_s", "t_h", "theta_deg", "rate_rad_s", "conductance_S", "res_u_ohm", "res_power_W"});
    plan_opt_nodes(model, *opt, start, [&](const OptSample& n) {
      csv->row({num(n.t_s), num(n.t_s / kHour_s), num(rad_to_deg(n.x.theta_rad)), num(n.x.rate_rad_s),
                num(n.conductance_S), num(res_of(n.conductance_S)), num(n.res_power_W)});
    });
    csv->close();
  } else if (csv) {
    csv->row({"t_s", "t_h", "theta_deg", "rate_rad_s", "conductance_S", "res_u_ohm"});
    for (int k = 0; k <= kPlanSamples; ++k) {
      const double t = k * plan->sample_dt_s;
      const PlanPoint pt = plan_point(model, *plan, k == kPlanSamples ? plan->duration_s : t);
      const TetherState& x = plan->samples[static_cast<size_t>(k)];
      csv->row({num(t), num(t / kHour_s), num(rad_to_deg(x.theta_rad)), num(x.rate_rad_s),
                num(pt.conductance_S), num(res_of(pt.conductance_S))});
    }
    csv->close();
  }
  if (cmd.c.json) {
    Json j;
    j["from_deg"] = jnum(from_deg);
    j["to_deg"] = jnum(to_deg);
    j["authority"] = jnum(authority);
    j["min_time_h"] = jnum(plan->duration_s / kHour_s);
    j["min_time_s"] = jnum(plan->duration_s);
    j["structure"] = plan_structure(*plan);
    Json arcs = Json::array();
    double t0 = 0.0;
    for (int i = 0; i < plan->n_arcs; ++i) {
      const PlanArc& a = plan->arcs[static_cast<size_t>(i)];
      Json arc;
      arc["start_s"] = jnum(t0);
      arc["duration_s"] = jnum(a.duration_s);
      arc["conductance_S"] = jnum(a.conductance_S);
      arc["res_u_ohm"] = jnum(res_of(a.conductance_S));
      arc["bound"] = a.conductance_S >= plan->bounds.g_hi_S ? "high" : "low";
      arcs.push_back(arc);
      t0 += a.duration_s;
    }
    j["arcs"] = arcs;
    j["res_u_min_ohm"] = jnum(res_u_min);
    j["res_u_max_ohm"] = jnum(res_u_max);
    j["target_res_u_ohm"] = jnum(plan->res_u_final_ohm);
    j["end_theta_deg"] = jnum(rad_to_deg(plan->end.theta_rad));
    j["end_rate_rad_s"] = jnum(plan->end.rate_rad_s);
    j["energy_J"] = jnum(plan->energy_J);
    if (cb->ok) {
      j["coast_brake_time_h"] = jnum(cb->duration_s / kHour_s);
    } else {
      j["coast_brake_time_h"] = nullptr;
    }
    j["objective"] = to_string(req.objective);
    if (opt) {
      j["weight_s_per_J"] = jnum(req.weight_s_per_J);
      j["power_limit_w"] = req.power_limit_W > 0.0 ? Json(jnum(req.power_limit_W)) : Json(nullptr);
      Json o;
      o["time_h"] = jnum(opt->duration_s / kHour_s);
      o["energy_J"] = jnum(opt->energy_J);
      o["max_res_power_w"] = jnum(opt->max_res_power_W);
      o["objective_value"] = jnum(opt->objective);
      o["end_theta_deg"] = jnum(rad_to_deg(opt->end.theta_rad));
      o["end_rate_rad_s"] = jnum(opt->end.rate_rad_s);
      Json segs = Json::array();
      for (double g : opt->conductance_S) segs.push_back(jnum(res_of(g)));
      o["segment_res_u_ohm"] = segs;
      o["segment_s"] = jnum(opt->duration_s / kOptSegments);
      o["solver"] = "nlopt_slsqp";
      o["evaluations"] = opt->evaluations;
      j["objective_plan"] = o;
    }
    if (csv) {
      j["csv"] = cmd.csv;
      j["csv_rows"] = csv->rows();
    }
    print_json(out, j);
    return kExitOk;
  }
  out << "plan " << fixed(from_deg, 3) << " -> " << fixed(to_deg, 3) << " deg (authority "
      << num(authority) << ", Res_u in [" << fixed(res_u_min, 2) << ", " << fixed(res_u_max, 2)
      << "] Ohm): minimum time " << fixed(plan->duration_s / kHour_s, 4) << " h, "
      << plan_structure(*plan) << '\n';
  double t0 = 0.0;
  for (int i = 0; i < plan->n_arcs; ++i) {
    const PlanArc& a = plan->arcs[static_cast<size_t>(i)];
    out << "  " << fixed(t0, 1) << " s: Res_u = " << fixed(res_of(a.conductance_S), 2)
        << " Ohm for " << fixed(a.duration_s, 1) << " s\n";
    t0 += a.duration_s;
  }
  out << "  then hold Res_u = " << fixed(plan->res_u_final_ohm, 3) << " Ohm; end state "
      << fixed(rad_to_deg(plan->end.theta_rad), 5) << " deg at " << num(plan->end.rate_rad_s)
      << " rad/s\n";
  if (cb->ok) {
    out << "  two-arc (coast and brake) solution: " << fixed(cb->duration_s / kHour_s, 4) << " h\n";
  } else {
    out << "  no two-arc (coast and brake) solution\n";
  }
  if (opt) {
    out << "  " << to_string(req.objective) << " plan (NLopt SLSQP, " << kOptSegments
        << " segments): " << fixed(opt->duration_s / kHour_s, 4) << " h, " << fixed(opt->energy_J, 0)
        << " J (minimum-time plan: " << fixed(plan->energy_J, 0) << " J), largest I^2 Res_u "
        << fixed(opt->max_res_power_W, 1) << " W\n";
  }
  if (csv) out << "  wrote " << csv->rows() << " rows to " << cmd.csv << '\n';
  return kExitOk;
}

// ----- phase -----------------------------------------------------------------------------

struct PhaseCmd : NumCmd {
  NumOpt *res_u = nullptr, *hours = nullptr, *dt = nullptr, *every = nullptr,
         *theta_step = nullptr, *rate_max = nullptr, *rate_step = nullptr;
  std::string csv;
  CLI::Option* csv_opt = nullptr;
};

void add_phase(CLI::App& app, PhaseCmd& cmd) {
  auto* sub = add_command(
      app, cmd.c, "phase",
      "phase-portrait data (Fig. 3): trajectories of Eq. 10 at a fixed Res_u from a grid of "
      "initial (theta2, theta2-dot), fixed-step RK4");
  cmd.res_u = &add_num(sub, cmd.nums, "--res-u", "OHM", "control resistance (default 545.8)");
  cmd.hours = &add_num(sub, cmd.nums, "--hours", "H", "duration of each trajectory (default 3)");
  cmd.dt = &add_num(sub, cmd.nums, "--dt", "S", "RK4 step (default 10)");
  cmd.every = &add_num(sub, cmd.nums, "--sample-every", "S", "CSV row interval (default 30)");
  cmd.theta_step = &add_num(sub, cmd.nums, "--theta-step", "DEG",
                            "grid step of the initial angle over [-180, 180) (default 15)");
  cmd.rate_max = &add_num(sub, cmd.nums, "--rate-max", "OMEGA",
                          "largest initial |rate| in units of the orbit rate omega (default 2.5)");
  cmd.rate_step = &add_num(sub, cmd.nums, "--rate-step", "OMEGA",
                           "grid step of the initial rate, units of omega (default 1.25)");
  cmd.csv_opt = sub->add_option("--csv", cmd.csv, "output CSV (required)")->type_name("FILE");
  cmd.csv_opt->required();
}

int run_phase(const PhaseCmd& cmd, std::ostream& out) {
  const Params p = load_params(cmd.c);
  require_circular(p, "the phase portrait's fixed equilibria");
  const Physics ph(p);
  const double res_u = res_u_value(*cmd.res_u, kNaturalToResU_ohm, p);
  const double hours = in_range(*cmd.hours, cmd.hours->value_or(3.0), 0.0, 240.0, true, "h");
  const double duration_s = hours * kHour_s;
  const double dt = in_range(*cmd.dt, cmd.dt->value_or(10.0), 0.0, 600.0, true, "s");
  const double every_s = in_range(*cmd.every, cmd.every->value_or(30.0), 0.0, duration_s, true, "s");
  const double theta_step = in_range(*cmd.theta_step, cmd.theta_step->value_or(15.0), 0.5, 180.0, false, "deg");
  const double rate_max = in_range(*cmd.rate_max, cmd.rate_max->value_or(2.5), 0.0, 20.0, false, "omega");
  const double rate_step = in_range(*cmd.rate_step, cmd.rate_step->value_or(1.25), 0.01, 20.0, false, "omega");
  if (duration_s / dt * (360.0 / theta_step) * (2.0 * rate_max / rate_step + 1.0) > kMaxSteps) {
    usage_error("phase grid and duration ask for more than " + num(kMaxSteps) + " RK4 steps");
  }
  const double omega = ph.derived().omega_rad_s;
  CsvFile csv("--csv", cmd.csv);
  csv.row({"traj", "t_s", "theta_deg", "rate_rad_s", "rate_over_omega"});
  const ResistorInput u{false, res_u};
  int traj = 0;
  const int n_theta = static_cast<int>(std::floor(360.0 / theta_step + 1e-9));
  const int n_rate = static_cast<int>(std::floor(rate_max / rate_step + 1e-9));
  for (int k = -n_rate; k <= n_rate; ++k) {
    for (int i = 0; i < n_theta; ++i) {
      TetherState x{deg_to_rad(-180.0 + i * theta_step), k * rate_step * omega};
      const std::string id = std::to_string(traj);
      double next_row = 0.0;
      const long steps = static_cast<long>(std::ceil(duration_s / dt - 1e-9));
      for (long n = 0; n <= steps; ++n) {
        const double t = std::min(static_cast<double>(n) * dt, duration_s);
        if (t >= next_row - 1e-9 || n == steps) {
          csv.row({id, num(t), num(rad_to_deg(wrap_angle_rad(x.theta_rad))), num(x.rate_rad_s),
                   num(x.rate_rad_s / omega)});
          next_row += every_s;
        }
        if (n < steps) x = rk4_step(ph, t, x, u, std::min(dt, duration_s - t));
      }
      ++traj;
    }
  }
  csv.close();
  const auto eqs = equilibria(ph, res_u);
  if (cmd.c.json) {
    Json list = Json::array();
    for (const auto& e : eqs) {
      list.push_back(Json{{"theta_deg", jnum(rad_to_deg(e.theta_rad))}, {"stable", e.stable}});
    }
    Json j;
    j["res_u_ohm"] = jnum(res_u);
    j["hours"] = jnum(hours);
    j["dt_s"] = jnum(dt);
    j["omega_rad_s"] = jnum(omega);
    j["trajectories"] = traj;
    j["csv"] = cmd.csv;
    j["csv_rows"] = csv.rows();
    j["equilibria"] = list;
    print_json(out, j);
    return kExitOk;
  }
  out << "phase portrait at Res_u = " << num(res_u) << " Ohm: " << traj << " trajectories of "
      << num(hours) << " h, " << csv.rows() << " rows written to " << cmd.csv << '\n';
  for (const auto& e : eqs) {
    out << "  equilibrium " << fixed(rad_to_deg(e.theta_rad), 3) << " deg "
        << stability_name(e.stability) << '\n';
  }
  return kExitOk;
}

// ----- gains -----------------------------------------------------------------------------

struct GainsCmd : NumCmd {
  NumOpt *from = nullptr, *to = nullptr, *hours = nullptr, *dt = nullptr;
};

void add_gains(CLI::App& app, GainsCmd& cmd) {
  auto* sub = add_command(
      app, cmd.c, "gains",
      "largest wn for a critically damped maneuver per Eqs. 16-17 (term2 <= term1/10, "
      "term3 <= term4/10), checked by simulating it at that wn (zeta = 1 by definition: "
      "controller.zeta is not used)");
  cmd.from = &add_num(sub, cmd.nums, "--from", "DEG", "start angle theta20");
  cmd.from->opt->required();
  cmd.to = &add_num(sub, cmd.nums, "--to", "DEG", "target angle theta2f");
  cmd.to->opt->required();
  cmd.hours = &add_num(sub, cmd.nums, "--hours", "H", "duration of the check run (default 25)");
  cmd.dt = &add_num(sub, cmd.nums, "--dt", "S", "RK4 step of the check run (default plant.step_s)");
}

int run_gains(const GainsCmd& cmd, std::ostream& out) {
  const Params p = load_params(cmd.c);
  require_circular(p, "the end equilibria of Eqs. 16-17");
  if (p.model.orbit.eccentricity != 0.0) {
    infeasible("the end equilibria of Eqs. 16-17 exist only on a circular orbit (Sec. III), but "
               "the controller's model.orbit_eccentricity = " +
               num(p.model.orbit.eccentricity) + "; set it to 0");
  }
  const Physics ph = model_physics(p);        // the gains are sized on the controller's model
  const Physics truth = truth_physics(p);     // and checked against the truth plant
  // The criterion is for a critically damped loop; the check runs exactly that.
  const double from_deg = angle_deg(*cmd.from);
  const double to_deg = angle_deg(*cmd.to);
  const double hours = in_range(*cmd.hours, cmd.hours->value_or(25.0), 0.0, kMaxHours, true, "h");
  const double dt = as_param(*cmd.dt, p.plant.step_s, "plant.step_s");
  if (hours * kHour_s / dt > kMaxSteps) usage_error("--hours with --dt is too many steps");
  const ResistanceResult rr = equilibrium_resistance(ph, deg_to_rad(to_deg));
  if (!rr.feasible) infeasible("target " + num(to_deg) + " deg cannot be held: " + rr.reason);
  if (std::abs(wrap_angle_rad(deg_to_rad(to_deg - from_deg))) < 1e-12) {
    infeasible("--from and --to are the same angle: there is no maneuver to size gains for");
  }
  const GainsReport g = gains_report(ph, deg_to_rad(from_deg), deg_to_rad(to_deg));
  if (!(g.wn_max_rad_s > 0.0) || !std::isfinite(g.wn_max_rad_s)) {
    infeasible("no positive wn satisfies Eqs. 16-17 for " + num(from_deg) + " -> " +
               num(to_deg) + " deg");
  }
  const ManeuverResult m =
      simulate_maneuver(truth, ph, deg_to_rad(from_deg), deg_to_rad(to_deg),
                        ControlGains::from(1.0, g.wn_max_rad_s), hours * kHour_s, dt, {}, 0.0);
  if (cmd.c.json) {
    Json check;
    check["wn_rad_s"] = jnum(g.wn_max_rad_s);
    check["zeta"] = 1.0;
    check["hours"] = jnum(hours);
    check["dt_s"] = jnum(dt);
    check["settle_time_h"] = jnum(m.settle_time_s / kHour_s);
    check["settled"] = m.settled;
    check["min_res_u_unclamped_ohm"] = jnum(m.min_res_u_unclamped_ohm);
    check["max_res_u_unclamped_ohm"] = jnum(m.max_res_u_unclamped_ohm);
    check["res_u_in_range"] = m.res_u_in_range;
    check["saturated_s"] = jnum(m.saturated_s);
    Json j;
    j["from_deg"] = jnum(from_deg);
    j["to_deg"] = jnum(to_deg);
    j["wn_max"] = jnum(g.wn_max_rad_s);
    j["wn_max_term2_rad_s"] = jnum(g.wn_max_term2_rad_s);
    j["wn_max_term3_rad_s"] = jnum(g.wn_max_term3_rad_s);
    j["term1_ref"] = jnum(g.term1_ref);
    j["term4_ref"] = jnum(g.term4_ref);
    j["path_crosses_singular"] = g.path_crosses_singular;
    j["check"] = check;
    j["model_mismatch"] = mismatch_json(p);
    j["physics"] = truth_effects(p);
    print_json(out, j);
    return kExitOk;
  }
  out << "gains for " << fixed(from_deg, 3) << " -> " << fixed(to_deg, 3)
      << " deg (critically damped, Eqs. 16-17): wn_max = " << num(g.wn_max_rad_s, 4)
      << " rad/s (term2 bound " << num(g.wn_max_term2_rad_s, 4) << ", term3 bound "
      << num(g.wn_max_term3_rad_s, 4) << ")\n";
  if (g.path_crosses_singular) {
    out << "  the path crosses cos(theta2) = -L/2r (near -90 deg) where term1 = 0: Eqs. 16-17 "
           "cannot guarantee Res_u >= 0 there\n";
  }
  out << "  check at wn_max: " << (m.settled ? "settles" : "does NOT settle") << " within 0.1 deg ";
  if (m.settled) out << "after " << fixed(m.settle_time_s / kHour_s, 2) << " h";
  out << "; Eq. 13 unclamped Res_u in [" << fixed(m.min_res_u_unclamped_ohm, 1) << ", "
      << fixed(m.max_res_u_unclamped_ohm, 1) << "] Ohm: "
      << (m.res_u_in_range ? "within the actuator range" : "OUT of the actuator range (clamped)")
      << '\n';
  out << mismatch_text(p);
  return kExitOk;
}

// ----- params ----------------------------------------------------------------------------

struct ParamsCmd {
  Common c;
  bool toml = false;
};

void add_params(CLI::App& app, ParamsCmd& cmd) {
  auto* sub = add_command(app, cmd.c, "params",
                          "list every configurable parameter (key, unit, range, value "
                          "after --config/--set) and the derived constants");
  sub->add_flag("--toml", cmd.toml,
                "print a complete config file with the effective values (for --config)");
}

// A parameter's value as a TOML literal: an integer for the Integer kind; for Real, "%.17g" made
// a float literal where it would not be one ("1e-07" needs a '.' in TOML: "1.0e-07").
std::string toml_value(const ParamSpec& s, double v) {
  if (s.kind == ParamKind::Integer) return format("%.0f", v);
  std::string t = round_trip_text(v);
  const auto e = t.find('e');
  if (e != std::string::npos && t.substr(0, e).find('.') == std::string::npos) t.insert(e, ".0");
  return t;
}

// A parameter's value (or range end) in JSON: an integer for the Integer kind.
Json param_json(const ParamSpec& s, double v) {
  if (s.kind == ParamKind::Integer) return static_cast<int64_t>(v);
  return jnum(v);
}

int run_params(const ParamsCmd& cmd, std::ostream& out) {
  const Params p = load_params(cmd.c);
  const Derived d = derive(p);
  if (cmd.toml) {
    if (cmd.c.json) usage_error("params: --toml and --json exclude each other");
    out << "# tether-sim parameters (tether-sim params --toml); ranges are closed intervals\n";
    std::string section;
    for (const auto& s : param_table()) {
      const std::string key(s.key);
      const std::string sec = key.substr(0, key.find('.'));
      if (sec != section) {
        out << (section.empty() ? "" : "\n") << '[' << sec << "]\n";
        section = sec;
      }
      out << key.substr(key.find('.') + 1) << " = " << toml_value(s, s.get(p)) << "  # "
          << s.unit << " [" << num(s.min) << ", " << num(s.max) << "] " << s.description
          << (s.kind == ParamKind::Integer ? " (integer)" : "") << '\n';
    }
    return kExitOk;
  }
  if (cmd.c.json) {
    Json list = Json::array();
    for (const auto& s : param_table()) {
      Json e;
      e["key"] = s.key;
      e["unit"] = s.unit;
      e["kind"] = to_string(s.kind);
      e["min"] = param_json(s, s.min);
      e["max"] = param_json(s, s.max);
      e["value"] = param_json(s, s.get(p));
      e["description"] = s.description;
      list.push_back(e);
    }
    Json derived;
    derived["mass_kg"] = jnum(d.mass_kg);
    derived["res_i_ohm"] = jnum(d.res_i_ohm);
    derived["field_T"] = jnum(d.field_T);
    derived["omega_rad_s"] = jnum(d.omega_rad_s);
    derived["critical_res_ohm"] = jnum(d.critical_res_ohm);
    derived["orbit_period_s"] = jnum(d.orbit_period_s);
    print_json(out, Json{{"params", list}, {"derived", derived}});
    return kExitOk;
  }
  for (const auto& s : param_table()) {
    out << format("%-34s = %-14s %-8s %-7s [%s, %s]  %s\n", std::string(s.key).c_str(),
                  num(s.get(p)).c_str(), std::string(s.unit).c_str(), to_string(s.kind),
                  num(s.min).c_str(), num(s.max).c_str(), std::string(s.description).c_str());
  }
  out << "derived: m_c = " << num(d.mass_kg, 6) << " kg, Res_i = " << num(d.res_i_ohm, 6)
      << " Ohm, B = " << num(d.field_T, 7) << " T, omega = " << num(d.omega_rad_s, 7)
      << " rad/s, critical resistance = " << num(d.critical_res_ohm, 6) << " Ohm\n";
  return kExitOk;
}

}  // namespace

int run_cli(int argc, const char* const* argv) {
  std::ostream& out = std::cout;
  const auto fail = [&](const std::string& m) {
    out.flush();
    cli::print_error(kProgram, m);
  };
  try {
    CLI::App app{"tether-sim: offline simulator of a rigid electrodynamic tether on a circular "
                 "equatorial orbit, controlled through a series resistor (no CAN)",
                 std::string(kProgram)};
    app.footer(kFooter);
    app.require_subcommand(1);
    app.set_help_all_flag("--help-all", "help for every subcommand");
    EquilibriaCmd eq;
    ResistanceCmd rs;
    NaturalCmd na;
    ManeuverCmd ma;
    PhaseCmd ph;
    GainsCmd ga;
    ParamsCmd pa;
    LadderCmd la;
    PlanCmd pl;
    add_equilibria(app, eq);
    add_resistance(app, rs);
    add_natural(app, na);
    add_maneuver(app, ma);
    add_phase(app, ph);
    add_gains(app, ga);
    add_params(app, pa);
    add_ladder(app, la);
    add_plan(app, pl);
    if (argc > 1 && argv[1][0] != '-') {
      std::string names;
      bool known = false;
      for (const auto* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
        names += (names.empty() ? "" : ", ") + sub->get_name();
        known = known || sub->get_name() == argv[1];
      }
      if (!known) {
        fail("unknown subcommand '" + std::string(argv[1]).substr(0, 60) + "' (one of: " + names + ")");
        return kExitUsage;
      }
    }
    if (const int rc = cli::parse_or_exit_code(app, argc, argv, kProgram); rc >= 0) return rc;
    for (Common* c : {&eq.c, &rs.c, &na.c, &ma.c, &ph.c, &ga.c, &la.c, &pl.c}) c->note = &std::cerr;
    int rc = kExitIo;
    if (app.got_subcommand("equilibria")) rc = run_equilibria(eq, out);
    else if (app.got_subcommand("resistance")) rc = run_resistance(rs, out);
    else if (app.got_subcommand("natural")) rc = run_natural(na, out);
    else if (app.got_subcommand("maneuver")) rc = run_maneuver(ma, out);
    else if (app.got_subcommand("phase")) rc = run_phase(ph, out);
    else if (app.got_subcommand("gains")) rc = run_gains(ga, out);
    else if (app.got_subcommand("params")) rc = run_params(pa, out);
    else if (app.got_subcommand("ladder")) rc = run_ladder(la, out);
    else if (app.got_subcommand("plan")) rc = run_plan(pl, out);
    out.flush();
    if (!out) {
      cli::print_error(kProgram, "writing standard output failed");
      return kExitIo;
    }
    return rc;
  } catch (const Failure& f) {
    fail(f.message);
    return f.code;
  } catch (const std::exception& e) {
    fail(std::string("internal error: ") + e.what());
    return kExitIo;
  } catch (...) {
    fail("internal error: unknown exception");
    return kExitIo;
  }
}

}  // namespace tether::sim
