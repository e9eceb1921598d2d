// A double as text that parses back (strtod, parse_finite_double) to the same bits: printf's
// "%.17g" (17 significant digits, exponent form below 1e-4 and from 1e17; "inf", "nan" as printf
// spells them). The one formatter for numbers the programs print to be read back: fault specs,
// tether-mc's plant arguments, parameter files, rerun messages. Deliberately not std::to_chars'
// shortest form (0.1 is "0.10000000000000001" here): those outputs were "%.17g" and stay byte
// for byte what they were.
#pragma once

#include <cstdio>
#include <string>

namespace tether {

inline std::string round_trip_text(double v) {
  char b[32];  // "-1.2345678901234567e-308": 24 characters
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

}  // namespace tether
