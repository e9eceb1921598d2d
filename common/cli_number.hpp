// CLI11 validators for numeric options, shared by the programs' mains.
//
// CLI11's own conversion accepts "nan", "inf" and hex ("0x10") for double options, and
// CLI::Range lets NaN through (NaN < min and NaN > max are both false). Put these checks
// BEFORE any CLI::Range on the option: they run on the option's text, so the option's value
// is only converted once the text is a finite decimal number (common/config.hpp,
// parse_finite_double) or a plain decimal unsigned integer.
//
//   app.add_option("--time-scale", x)->check(tether::cli::FiniteDecimal())->check(CLI::Range(...));
//   app.add_option("--seed", seed)->check(tether::cli::DecimalUnsigned());
#pragma once

#include <CLI/CLI.hpp>

#include <cerrno>
#include <cstdlib>
#include <string>

#include "common/config.hpp"

namespace tether::cli {

inline std::string quoted_prefix(const std::string& s) {
  return "'" + s.substr(0, 60) + (s.size() > 60 ? "...'" : "'");
}

// Accepts exactly what parse_finite_double accepts: decimal, finite, no hex, no junk.
inline CLI::Validator FiniteDecimal() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        double v = 0.0;
        if (!tether::parse_finite_double(s, v)) {
          return quoted_prefix(s) + " is not a finite decimal number";
        }
        return {};
      },
      "NUMBER", "FiniteDecimal");
}

// Accepts only 1..20 decimal digits whose value fits an unsigned 64-bit integer.
inline CLI::Validator DecimalUnsigned() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        const std::string bad = quoted_prefix(s) + " is not a decimal unsigned 64-bit integer";
        if (s.empty() || s.size() > 20) return bad;
        for (char c : s) {
          if (c < '0' || c > '9') return bad;
        }
        errno = 0;
        char* end = nullptr;
        (void)std::strtoull(s.c_str(), &end, 10);
        if (errno == ERANGE || end == nullptr || *end != '\0') return bad;
        return {};
      },
      "UINT", "DecimalUnsigned");
}

}  // namespace tether::cli
