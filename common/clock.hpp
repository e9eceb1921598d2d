// The process clocks as int64 nanoseconds, for mains, transports and tools (never an
// algorithm's library: those take time as an argument). One definition instead of a copy per
// program: CLOCK_MONOTONIC for deadlines and intervals, CLOCK_REALTIME where a wall date is
// needed, and the timespec conversions for clock_nanosleep (TIMER_ABSTIME).
#pragma once

#include <time.h>

#include <cstdint>

namespace tether {

constexpr int64_t kClockNsPerS = 1'000'000'000;

inline int64_t to_ns(const timespec& t) { return int64_t{t.tv_sec} * kClockNsPerS + t.tv_nsec; }

// ns >= 0 (a clock reading); tv_nsec in [0, 1e9).
inline timespec to_timespec(int64_t ns) {
  timespec t{};
  t.tv_sec = static_cast<time_t>(ns / kClockNsPerS);
  t.tv_nsec = static_cast<long>(ns % kClockNsPerS);
  return t;
}

inline int64_t monotonic_ns() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return to_ns(t);
}

inline int64_t realtime_ns() {
  timespec t{};
  clock_gettime(CLOCK_REALTIME, &t);
  return to_ns(t);
}

}  // namespace tether
