// Input helpers shared by the stateful libFuzzer targets (fuzz_operator_command, fuzz_plant_node).
//
// Contract:
//   Cursor      reads the fuzz input front to back. take(out, k) copies exactly k bytes and
//               advances, or returns false and consumes nothing when fewer than k remain;
//               get(v) is take(&v, sizeof v) for a trivially copyable T (host byte order).
//   scaled      maps raw in [0, 2^32 - 1] linearly onto [lo - 0.1 * span, hi + 0.1 * span]
//               (span = hi - lo), so inputs reach a little beyond both ends of the valid range.
//   odd_value   sel % 8 picks: 0 NaN, 1 +inf, 2 -inf, 3 -raw, 4..7 scaled(raw, lo, hi).
// Pure functions of their arguments; no allocation, no global state.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>

namespace tether::fuzz {

struct Cursor {
  const uint8_t* p;
  std::size_t n;
  bool take(void* out, std::size_t k) {
    if (n < k) return false;
    std::memcpy(out, p, k);
    p += k;
    n -= k;
    return true;
  }
  template <class T> bool get(T& v) {
    static_assert(std::is_trivially_copyable_v<T>, "Cursor::get copies raw bytes");
    return take(&v, sizeof v);
  }
};

inline double scaled(uint32_t raw, double lo, double hi) {
  const double span = hi - lo;
  return lo - 0.1 * span + 1.2 * span * (static_cast<double>(raw) / 4294967295.0);
}

inline double odd_value(uint8_t sel, uint32_t raw, double lo, double hi) {
  switch (sel % 8) {
    case 0: return std::numeric_limits<double>::quiet_NaN();
    case 1: return std::numeric_limits<double>::infinity();
    case 2: return -std::numeric_limits<double>::infinity();
    case 3: return -static_cast<double>(raw);
    default: return scaled(raw, lo, hi);
  }
}

}  // namespace tether::fuzz
