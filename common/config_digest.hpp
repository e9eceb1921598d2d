// The configuration digest: the values controller and plant must agree on, hashed one by one so
// that each node can tell the other which value it holds without a wire format per value.
//
// The plant sends one can::ConfigDigest frame per entry of kSharedValues (index, count, hash);
// the controller hashes its own copy of the same list and compares (firmware/fw_app.cpp: a full
// digest that differs ends tether-fw with exit 2, naming the first value that differs).
// Both nodes build the list from this one table, so adding a value here adds it on both sides.
//
// Hash: 32-bit FNV-1a over the value's name followed by the 8 bytes (little-endian) of its IEEE
// double bit pattern; -0 is hashed as +0. A hash says only "equal" or "differs": the value
// itself does not travel.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "common/params.hpp"

namespace tether {

// What a node's shared values are computed from: its parameters and its timing mode.
struct SharedConfig {
  const Params& params;
  bool lockstep = false;
};

struct SharedValue {
  std::string_view name;             // as --set spells it ("mode.lockstep": the --lockstep flag)
  double (*get)(const SharedConfig&);
};

inline constexpr std::array<SharedValue, 5> kSharedValues{{
    {"actuator.res_u_max_ohm", [](const SharedConfig& c) { return c.params.actuator.res_u_max_ohm; }},
    {"controller.period_s", [](const SharedConfig& c) { return c.params.controller.period_s; }},
    {"sensor.period_s", [](const SharedConfig& c) { return c.params.sensor.period_s; }},
    {"plant.step_s", [](const SharedConfig& c) { return c.params.plant.step_s; }},
    {"mode.lockstep", [](const SharedConfig& c) { return c.lockstep ? 1.0 : 0.0; }},
}};
static_assert(kSharedValues.size() <= 32, "the received digest is tracked in a 32-bit mask");

// Hash of entry `index` of kSharedValues for `c` (index < kSharedValues.size()).
uint32_t shared_value_hash(std::size_t index, const SharedConfig& c);

// The comparison of a received digest with this node's own values. `count` is the item_count
// the other node sent, `hashes[i]` its hash of item i (hashes.size() >= min(count, ours)).
// Returns "" when they agree, else one line naming what differs, e.g.
// "actuator.res_u_max_ohm (here 100000)" or "the number of shared values (here 5, the plant's 4)".
std::string describe_digest_mismatch(std::size_t count, std::span<const uint32_t> hashes,
                                     const SharedConfig& mine, std::string_view other);

}  // namespace tether
