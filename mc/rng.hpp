// Counter-based random numbers for Monte Carlo campaigns: every run's stream is a pure function
// of (master seed, run index, slot), so a run's draws never depend on threads, shards or order.
//
// Philox4x32-10 (J. K. Salmon, M. A. Moraes, R. O. Dror, D. E. Shaw, "Parallel random numbers:
// as easy as 1, 2, 3", SC'11, 2011; the Random123 library's reference constants): a 128-bit
// counter c and a 64-bit key k; one round maps
//   (hi0, lo0) = M0 * c0, (hi1, lo1) = M1 * c2   (32x32 -> 64-bit products)
//   c' = (hi1 ^ c1 ^ k0, lo1, hi0 ^ c3 ^ k1, lo0)
// and the key is bumped by the Weyl constants (W0, W1) between rounds; ten rounds. Debian's
// Boost.Random (1.74) has no counter-based engine and no Random123 package exists, hence this
// small one; tests/mc/rng_test.cpp checks it against Random123's known-answer vectors.
//
// Stream layout: key = the 64-bit master seed; counter = (run index low, run index high, slot,
// block). A slot is one consumer (one dispersion, the fault list, the sensor seed): adding a
// dispersion never moves another's values. Each block gives four 32-bit words.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

namespace tether::mc {

using Philox4x32 = std::array<uint32_t, 4>;

constexpr Philox4x32 philox4x32_10(Philox4x32 c, std::array<uint32_t, 2> k) {
  constexpr uint64_t kM0 = 0xD2511F53u, kM1 = 0xCD9E8D57u;
  constexpr uint32_t kW0 = 0x9E3779B9u, kW1 = 0xBB67AE85u;
  for (int r = 0; r < 10; ++r) {
    if (r > 0) {
      k[0] += kW0;
      k[1] += kW1;
    }
    const uint64_t p0 = kM0 * c[0];
    const uint64_t p1 = kM1 * c[2];
    c = {static_cast<uint32_t>(p1 >> 32) ^ c[1] ^ k[0], static_cast<uint32_t>(p1),
         static_cast<uint32_t>(p0 >> 32) ^ c[3] ^ k[1], static_cast<uint32_t>(p0)};
  }
  return c;
}

// The draws of one (seed, run, slot): uniform doubles in (0, 1) from 53-bit words, standard
// normals by Box-Muller (both values of a pair used, in order).
// The largest |normal()|: r = sqrt(-2 ln u1) with u1 >= 2^-54 is at most sqrt(108 ln 2) =
// 8.6521..., and |cos|, |sin| <= 1; rounded up (a bound, not a draw).
inline constexpr double kNormalAbsMax = 8.66;
class Stream {
 public:
  Stream(uint64_t seed, uint64_t run, uint32_t slot)
      : key_{static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32)},
        run_lo_(static_cast<uint32_t>(run)), run_hi_(static_cast<uint32_t>(run >> 32)),
        slot_(slot) {}

  uint64_t next_u64() {
    if (pos_ >= 4) {
      buf_ = philox4x32_10({run_lo_, run_hi_, slot_, block_++}, key_);
      pos_ = 0;
    }
    const uint64_t hi = buf_[pos_], lo = buf_[pos_ + 1];
    pos_ += 2;
    return (hi << 32) | lo;
  }
  // (0, 1): never 0 or 1, so log() below is finite.
  double uniform() { return (static_cast<double>(next_u64() >> 11) + 0.5) * 0x1.0p-53; }
  double normal() {
    if (have_spare_) {
      have_spare_ = false;
      return spare_;
    }
    const double u1 = uniform(), u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    constexpr double kTwoPi = 6.283185307179586476925286766559;
    spare_ = r * std::sin(kTwoPi * u2);
    have_spare_ = true;
    return r * std::cos(kTwoPi * u2);
  }

 private:
  std::array<uint32_t, 2> key_;
  uint32_t run_lo_, run_hi_, slot_;
  uint32_t block_ = 0;
  Philox4x32 buf_{};
  unsigned pos_ = 4;
  bool have_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace tether::mc
