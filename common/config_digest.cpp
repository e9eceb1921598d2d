#include "common/config_digest.hpp"

#include <algorithm>
#include <charconv>
#include <cstring>

namespace tether {

namespace {
std::string shortest(double v) {
  char buf[64];
  const double a = v < 0 ? -v : v;
  const bool plain = a == 0.0 || (a >= 1e-4 && a < 1e15);  // 100000, not 1e+05
  const auto r = plain ? std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed)
                       : std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}
}  // namespace

uint32_t shared_value_hash(std::size_t index, const SharedConfig& c) {
  const SharedValue& v = kSharedValues.at(index);
  uint32_t h = 2166136261u;
  auto mix = [&h](uint8_t b) {
    h ^= b;
    h *= 16777619u;
  };
  for (char ch : v.name) mix(static_cast<uint8_t>(ch));
  double x = v.get(c);
  if (x == 0.0) x = 0.0;  // -0 hashes as +0
  uint64_t bits = 0;
  std::memcpy(&bits, &x, sizeof bits);
  for (int i = 0; i < 8; ++i) mix(static_cast<uint8_t>(bits >> (8 * i)));
  return h;
}

std::string describe_digest_mismatch(std::size_t count, std::span<const uint32_t> hashes,
                                     const SharedConfig& mine, std::string_view other) {
  const std::size_t n = std::min(count, kSharedValues.size());
  std::string out;
  for (std::size_t i = 0; i < n && i < hashes.size(); ++i) {
    if (hashes[i] == shared_value_hash(i, mine)) continue;
    if (!out.empty()) out += ", ";
    out += std::string(kSharedValues[i].name) + " (here " + shortest(kSharedValues[i].get(mine)) + ", " +
           std::string(other) + "'s differs)";
  }
  if (count != kSharedValues.size()) {
    if (!out.empty()) out += ", ";
    out += "the number of shared values (here " + std::to_string(kSharedValues.size()) + ", " +
           std::string(other) + "'s " + std::to_string(count) + ")";
  }
  return out;
}

}  // namespace tether
