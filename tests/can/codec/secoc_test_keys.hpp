// Test keys and the freshness clock shared by the node tests of the SecOC layer
// (tests/firmware/fw_node_secoc_test.cpp, tests/plant/plant_node_secoc_test.cpp).
#pragma once

#include <cstdint>

#include "can/codec/secoc.hpp"

namespace tether::can::secoc::testing {

inline constexpr int64_t kMs = 1'000'000;
inline constexpr int64_t kWallOffsetNs = 1'781'000'000'000'000'000;  // the nodes' "CLOCK_REALTIME - CLOCK_MONOTONIC"

// Every protected frame keyed with bytes seed, seed+1, ...
inline KeySet keys_of(uint8_t seed) {
  KeySet ks;
  Key k{};
  for (std::size_t i = 0; i < k.size(); ++i) k[i] = static_cast<uint8_t>(seed + i);
  for (auto& slot : ks.keys) slot = k;
  return ks;
}
inline uint64_t fv_at(int64_t now_ns) { return freshness_clock_us(now_ns, kWallOffsetNs); }

}  // namespace tether::can::secoc::testing
