// Configuration of Params from TOML files and `--set section.key=value` overrides.
//
// Contract:
//  - The configurable parameters are exactly those of param_table() (common/params.hpp). A TOML
//    file holds one table per section ([orbit], [tether], [field], [actuator], [sensor],
//    [controller], [safety], [plant], and [model], the controller's
//    model of the physical parameters); each key of a section is the parameter's name without the section,
//    e.g.
//        [orbit]
//        radius_m = 7.0e6
//        [tether]
//        length_m = 10000
//  - Values must be TOML integers or floats (strings, booleans, arrays, dates are rejected),
//    finite, and inside the parameter's closed range [min, max]. A parameter of kind Integer
//    takes whole numbers only ("3" or "3.0"; "2.5" is an error), from a file as from --set.
//  - Unknown sections, unknown keys, keys outside a section, non-numeric or out-of-range
//    values, an unreadable file and TOML syntax errors are errors. Nothing is ever silently
//    ignored or defaulted.
//  - Every function here is transactional: on failure the Params passed in are left exactly as
//    they were, and `err.message` holds ONE line (no newline) naming the file / assignment, the
//    key and what is wrong. Nothing here throws.
//  - Order of application in the tools: defaults, then --config FILE, then each --set in the
//    order given (a later --set wins), then validate().
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "common/params.hpp"

namespace tether {

struct ConfigError {
  std::string message;  // one line
};

// Apply a TOML file. See the contract above.
bool apply_config_file(Params& p, const std::string& path, ConfigError& err);

// Apply TOML text; `source_name` is used in messages (e.g. the file name). Same rules as a file.
bool apply_config_text(Params& p, std::string_view toml_text, std::string_view source_name,
                       ConfigError& err);

// Apply one "section.key=value" assignment (spaces around '=' and the value are allowed).
bool apply_set(Params& p, std::string_view assignment, ConfigError& err);

// Cross-field and whole-set checks, run after all files and overrides:
//  - every table parameter passes check_param_value (Params may also be built in code);
//  - perigee radius a (1 - e) at least kMinPerigeeRadius_m (100 km above a 6371 km Earth);
//  - tether length at most kMaxLengthOverRadius of the perigee radius, because Eq. 8 drops
//    terms of order (L/r)^3 and the model assumes L/r << 1;
//  - both checks above for the truth (orbit.*, tether.*) and for the controller's model (model.*);
//  - the resume set non-empty: safety.resume_theta_min_deg < safety.resume_theta_max_deg.
bool validate(const Params& p, ConfigError& err);

inline constexpr double kMinPerigeeRadius_m = 6.471e6;
inline constexpr double kMaxLengthOverRadius = 0.01;

// Strict number parsing shared by --set and the tools' numeric options: the whole string (after
// trimming blanks) must be a finite decimal floating-point number ("1e-3", "-14.08", "+2").
// Returns false for empty text, trailing junk, hex, "nan", "inf" and overflow.
bool parse_finite_double(std::string_view text, double& out);

// The section names that appear in param_table(), in table order ("orbit", "tether", ...).
std::vector<std::string_view> param_sections();

// Check `value` against `spec`: finite, whole when spec.kind is Integer, within [min, max]. On
// failure fill err with one line: "<context>: <key> is not finite", "<context>: <key> = <value>
// must be an integer" or "<context>: <key> = <value> is out of range [min, max] <unit>".
bool check_param_value(const ParamSpec& spec, double value, std::string_view context,
                       ConfigError& err);

}  // namespace tether
