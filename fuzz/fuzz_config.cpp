// libFuzzer target: common/config.hpp on arbitrary text. Input byte 0 picks the entry point
// (even: apply_config_text on the rest, odd: apply_set on each line of the rest).
// Oracles (config.hpp contract): nothing throws (an exception aborts the fuzzer); on failure
// the Params are left bit-for-bit as they were and err.message is ONE non-empty line; on
// success every param_table() value is finite, inside its [min, max] and whole when its kind is
// Integer; validate() and parse_finite_double() never throw and parse_finite_double only yields
// finite values.
// fuzz-link: tether_common
#include <cmath>
#include <cstring>
#include <string_view>

#include "common/config.hpp"
#include "common/params.hpp"
#include "fuzz/codec_fuzz.hpp"

using namespace tether;

namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void require_unchanged(const Params& before, const Params& after) {
  for (const ParamSpec& s : param_table()) can::fuzz::require(same_bits(s.get(before), s.get(after)));
}

void require_in_range(const Params& p) {
  for (const ParamSpec& s : param_table()) {
    const double v = s.get(p);
    can::fuzz::require(std::isfinite(v) && v >= s.min && v <= s.max);
    if (s.kind == ParamKind::Integer) can::fuzz::require(v == std::floor(v));
  }
}

void require_one_line(const ConfigError& e) {
  can::fuzz::require(!e.message.empty());
  can::fuzz::require(e.message.find('\n') == std::string::npos);
  can::fuzz::require(e.message.find('\r') == std::string::npos);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  Params p{};
  if (data[0] & 2u) {  // start from a non-default but valid set, so "unchanged" is not "default"
    ConfigError e;
    can::fuzz::require(apply_set(p, "tether.length_m=10000", e));
  }
  ConfigError err;
  if ((data[0] & 1u) == 0) {
    const Params before = p;
    if (apply_config_text(p, text, "fuzz.toml", err)) {
      require_in_range(p);
    } else {
      require_one_line(err);
      require_unchanged(before, p);
    }
  } else {
    std::size_t start = 0;
    while (start <= text.size()) {
      std::size_t end = text.find('\n', start);
      if (end == std::string_view::npos) end = text.size();
      const std::string_view line = text.substr(start, end - start);
      const Params before = p;
      ConfigError e;
      if (apply_set(p, line, e)) {
        require_in_range(p);
      } else {
        require_one_line(e);
        require_unchanged(before, p);
      }
      double d = 0;
      if (parse_finite_double(line, d)) can::fuzz::require(std::isfinite(d));
      start = end + 1;
    }
  }
  ConfigError ve;
  if (!validate(p, ve)) require_one_line(ve);
  return 0;
}
