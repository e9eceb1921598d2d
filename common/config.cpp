#include "common/config.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

#include <toml++/toml.h>

namespace tether {
namespace {

std::string_view trim(std::string_view s) {
  const auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  while (!s.empty() && blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && blank(s.back())) s.remove_suffix(1);
  return s;
}

std::string fmt_double(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

// The shortest text that reads back as v (2.5, 3.0000001): what a user typed, not rounded.
std::string fmt_exact(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

// Printable, single-line, bounded copy of user text for error messages.
std::string quote(std::string_view s) {
  std::string out = "'";
  for (char c : s.substr(0, 80)) {
    const auto u = static_cast<unsigned char>(c);
    out += (u < 0x20 || u == 0x7f) ? '?' : c;
  }
  if (s.size() > 80) out += "...";
  out += "'";
  return out;
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0U : 1U)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::string join_sections() {
  std::string s;
  for (auto sec : param_sections()) {
    if (!s.empty()) s += ", ";
    s += sec;
  }
  return s;
}

// " (did you mean tether.length_m?)" or "".
std::string suggestion(std::string_view key) {
  const ParamSpec* best = nullptr;
  std::size_t best_d = 0;
  const auto name_of = [](std::string_view k) { return k.substr(k.find('.') + 1); };
  for (const auto& spec : param_table()) {
    std::size_t d = edit_distance(key, spec.key);
    if (name_of(key) == name_of(spec.key)) d = std::min<std::size_t>(d, 1);
    if (best == nullptr || d < best_d) {
      best = &spec;
      best_d = d;
    }
  }
  if (best != nullptr && best_d <= std::max<std::size_t>(3, key.size() / 4)) {
    return " (did you mean " + std::string(best->key) + "?)";
  }
  return "";
}

bool is_section(std::string_view name) {
  const auto secs = param_sections();
  return std::find(secs.begin(), secs.end(), name) != secs.end();
}

// Resolve "section.name" to a spec, or fill err with a precise reason.
const ParamSpec* resolve_key(std::string_view key, std::string_view context, ConfigError& err) {
  if (const ParamSpec* spec = find_param(key)) return spec;
  const auto dot = key.find('.');
  if (dot == std::string_view::npos || dot == 0 || dot + 1 == key.size()) {
    err.message = std::string(context) + ": parameter " + quote(key) +
                  " is not of the form section.key" + suggestion(key);
  } else if (!is_section(key.substr(0, dot))) {
    err.message = std::string(context) + ": unknown section " + quote(key.substr(0, dot)) +
                  " (sections: " + join_sections() + ")" + suggestion(key);
  } else {
    err.message = std::string(context) + ": unknown parameter " + quote(key) + suggestion(key);
  }
  return nullptr;
}

std::string describe_node_type(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string: return "a string";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::array: return "an array";
    case toml::node_type::table: return "a table";
    case toml::node_type::date: return "a date";
    case toml::node_type::time: return "a time";
    case toml::node_type::date_time: return "a date-time";
    default: return "not a number";
  }
}

std::string where(std::string_view source_name, const toml::node& n) {
  const auto& b = n.source().begin;
  return std::string(source_name) + ":" + std::to_string(b.line) + ":" + std::to_string(b.column);
}

}  // namespace

std::vector<std::string_view> param_sections() {
  std::vector<std::string_view> out;
  for (const auto& spec : param_table()) {
    const auto sec = spec.key.substr(0, spec.key.find('.'));
    if (std::find(out.begin(), out.end(), sec) == out.end()) out.push_back(sec);
  }
  return out;
}

bool parse_finite_double(std::string_view text, double& out) {
  text = trim(text);
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  if (text.empty() || text.front() == '+') return false;
  // Only decimal notation: from_chars(general) would also accept "inf"/"nan".
  for (char c : text) {
    const bool ok = (c >= '0' && c <= '9') || c == '.' || c == 'e' || c == 'E' || c == '-' ||
                    c == '+';
    if (!ok) return false;
  }
  double v = 0.0;
  const auto* first = text.data();
  const auto* last = text.data() + text.size();
  const auto res = std::from_chars(first, last, v, std::chars_format::general);
  if (res.ec != std::errc{} || res.ptr != last || !std::isfinite(v)) return false;
  out = v;
  return true;
}

bool check_param_value(const ParamSpec& spec, double value, std::string_view context,
                       ConfigError& err) {
  if (!std::isfinite(value)) {
    err.message = std::string(context) + ": " + std::string(spec.key) + " is not finite";
    return false;
  }
  if (spec.kind == ParamKind::Integer && value != std::floor(value)) {
    err.message = std::string(context) + ": " + std::string(spec.key) + " = " +
                  fmt_exact(value) + " must be an integer";
    return false;
  }
  if (value < spec.min || value > spec.max) {
    err.message = std::string(context) + ": " + std::string(spec.key) + " = " +
                  fmt_double(value) + " is out of range [" + fmt_double(spec.min) + ", " +
                  fmt_double(spec.max) + "] " + std::string(spec.unit);
    return false;
  }
  return true;
}

bool apply_set(Params& p, std::string_view assignment, ConfigError& err) {
  const std::string context = "--set " + quote(assignment);
  const auto eq = assignment.find('=');
  if (eq == std::string_view::npos) {
    err.message = context + ": expected section.key=value";
    return false;
  }
  const auto key = trim(assignment.substr(0, eq));
  const auto text = trim(assignment.substr(eq + 1));
  const ParamSpec* spec = resolve_key(key, context, err);
  if (spec == nullptr) return false;
  if (text.empty()) {
    err.message = context + ": missing value for " + std::string(spec->key);
    return false;
  }
  double v = 0.0;
  if (!parse_finite_double(text, v)) {
    err.message = context + ": value " + quote(text) + " for " + std::string(spec->key) +
                  " is not a finite number";
    return false;
  }
  if (!check_param_value(*spec, v, context, err)) return false;
  spec->set(p, v);
  return true;
}

bool apply_config_text(Params& p, std::string_view toml_text, std::string_view source_name,
                       ConfigError& err) {
  toml::table root;
  try {
    root = toml::parse(toml_text, source_name);
  } catch (const toml::parse_error& e) {
    std::string desc(e.description());
    for (char& c : desc) {
      const auto u = static_cast<unsigned char>(c);
      if (u < 0x20 || u == 0x7f) c = (c == '\n' || c == '\t') ? ' ' : '?';
    }
    err.message = std::string(source_name) + ":" + std::to_string(e.source().begin.line) + ":" +
                  std::to_string(e.source().begin.column) + ": TOML syntax error: " + desc;
    return false;
  } catch (const std::exception& e) {  // e.g. bad_alloc; never let it escape
    err.message = std::string(source_name) + ": cannot parse: " + e.what();
    return false;
  }

  Params next = p;  // transactional: commit only when every entry is good
  for (const auto& [sec_key, sec_node] : root) {
    const std::string sec(sec_key.str());
    if (!sec_node.is_table()) {
      err.message = where(source_name, sec_node) + ": " + quote(sec) +
                    " is outside any section; put it under one of [" + join_sections() + "]" +
                    suggestion(sec);
      return false;
    }
    if (!is_section(sec)) {
      err.message = where(source_name, sec_node) + ": unknown section [" +
                    quote(sec).substr(1, quote(sec).size() - 2) + "] (sections: " +
                    join_sections() + ")";
      return false;
    }
    for (const auto& [name_key, node] : *sec_node.as_table()) {
      const std::string full = sec + "." + std::string(name_key.str());
      const std::string ctx = where(source_name, node);
      const ParamSpec* spec = resolve_key(full, ctx, err);
      if (spec == nullptr) return false;
      double v = 0.0;
      if (const auto* f = node.as_floating_point()) {
        v = f->get();
      } else if (const auto* i = node.as_integer()) {
        v = static_cast<double>(i->get());
      } else {
        err.message = ctx + ": " + full + " must be a number, got " + describe_node_type(node);
        return false;
      }
      if (!check_param_value(*spec, v, ctx, err)) return false;
      spec->set(next, v);
    }
  }
  p = next;
  return true;
}

bool apply_config_file(Params& p, const std::string& path, ConfigError& err) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    err.message = "cannot read config file " + quote(path) + ": it is a directory";
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    err.message = "cannot read config file " + quote(path) + ": " +
                  std::error_code(errno, std::generic_category()).message();
    return false;
  }
  std::ostringstream buf;
  buf << in.rdbuf();
  if (in.bad()) {
    err.message = "cannot read config file " + quote(path) + ": read error";
    return false;
  }
  return apply_config_text(p, buf.str(), path, err);
}

bool validate(const Params& p, ConfigError& err) {
  for (const auto& spec : param_table()) {
    if (!check_param_value(spec, spec.get(p), "parameters", err)) return false;
  }
  // The same geometric limits hold for the truth and for the controller's model.
  struct Geometry {
    const char* radius_key;
    const char* eccentricity_key;
    const char* length_key;
    const OrbitParams& orbit;
    const TetherParams& tether;
  };
  for (const Geometry& g :
       {Geometry{"orbit.radius_m", "orbit.eccentricity", "tether.length_m", p.orbit, p.tether},
        Geometry{"model.orbit_radius_m", "model.orbit_eccentricity", "model.tether_length_m",
                 p.model.orbit, p.model.tether}}) {
    const double perigee_m = g.orbit.radius_m * (1.0 - g.orbit.eccentricity);
    if (perigee_m < kMinPerigeeRadius_m) {
      err.message = std::string("parameters: perigee radius ") + g.radius_key + " * (1 - " +
                    g.eccentricity_key + ") = " + fmt_double(perigee_m) + " m is below " +
                    fmt_double(kMinPerigeeRadius_m) + " m (100 km altitude)";
      return false;
    }
    if (g.tether.length_m > kMaxLengthOverRadius * perigee_m) {
      err.message = std::string("parameters: ") + g.length_key + " = " +
                    fmt_double(g.tether.length_m) + " m exceeds " +
                    fmt_double(kMaxLengthOverRadius) +
                    " of the perigee radius; the model (Eq. 8) needs L/r << 1";
      return false;
    }
  }
  if (!(p.actuator.bank_derate_start_K < p.actuator.bank_max_K)) {
    err.message = "parameters: actuator.bank_derate_start_K = " +
                  fmt_double(p.actuator.bank_derate_start_K) +
                  " must be below actuator.bank_max_K = " + fmt_double(p.actuator.bank_max_K);
    return false;
  }
  if (!(p.safety.resume_theta_min_deg < p.safety.resume_theta_max_deg)) {
    err.message = "parameters: safety.resume_theta_min_deg = " +
                  fmt_double(p.safety.resume_theta_min_deg) + " must be below safety.resume_theta_max_deg = " +
                  fmt_double(p.safety.resume_theta_max_deg);
    return false;
  }
  return true;
}

}  // namespace tether
