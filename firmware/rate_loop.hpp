// Fixed-rate loop of tether-fw: sleeps to ABSOLUTE deadlines on CLOCK_MONOTONIC
// (clock_nanosleep with TIMER_ABSTIME), counts cycle slips and execution times.
//
// Deadline arithmetic (advance_deadline, pure, testable without sleeping): a cycle scheduled at
// deadline d that finished its work at `now` sleeps to the first deadline d + i*period (i >= 1)
// that is not in the past, i.e. i = 1 + missed with
//   missed = 0                                  if now <= d + period
//   missed = ceil((now - d) / period) - 1       otherwise (deadlines strictly before now).
// Missed deadlines are cycle slips; the loop does not try to catch up (no burst of cycles), and
// the caller advances its simulation clock by (1 + missed) periods so that every timeout stays
// a simulation-time timeout.
//
// Execution time of a cycle = time from the wake-up to the next wait call; wake-up latency =
// wake-up time - deadline (jitter), both kept as worst values and in a fixed histogram of 1 us
// bins (no allocation after construction) from which p50/p99 are read; the time the caller
// spent sending the cycle's frames (record_send) has its own histogram. Where a cycle's time
// goes: wake-up latency + execution (of which send) <= period, else a slip.
//
// Late wake-ups (LoopStats::late_wakeups, note_wake): cycles whose wake-up latency was at least
// one period, i.e. wake_ns - deadline_ns >= period_ns. This is cyclictest's count of late
// wake-ups (its latency histogram at and above the interval), so the two compare like with like;
// a slip count is larger: one wake-up 4 periods late is 1 late wake-up but 4 missed deadlines
// (advance_deadline). The first kLateLog late wake-ups are kept with their time since the
// loop's start and their latency, to set beside a stall detector's (scripts/bench-rig.sh).
//
// Hybrid wake-up (tether-fw --spin-us, plan_wake): with a spin span s > 0 the loop sleeps
// (clock_nanosleep TIMER_ABSTIME) only to deadline - s, then polls the clock (a pause
// instruction between reads) until the deadline. On a host whose idle CPU halts and whose
// wake-up from halt is slow (a VM without a cpuidle driver: the host wakes the vCPU), the sleep's
// wake-up latency up to s is absorbed by the spin, and the cycle starts at the deadline plus one
// clock read. Cost: up to s of CPU per period (spin_ns_total). A sleep that ends at or after the
// deadline (its latency was more than s) spins not at all: spins_late; one that ends before it
// polls the rest: spins_early. cyclictest does not spin, so with s > 0 the two no longer
// measure the same wake-up (README, Performance).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <string>

#include "common/clock.hpp"

namespace tether::fw {

constexpr int64_t kNsPerS = 1'000'000'000;

struct DeadlineAdvance {
  int64_t next_deadline_ns;
  uint64_t missed;  // deadlines skipped (cycle slips)
};
DeadlineAdvance advance_deadline(int64_t deadline_ns, int64_t period_ns, int64_t now_ns);

// Which part of a cycle missed the deadlines it missed. The cycle was due at deadline_ns, woke
// at wake_ns and ended (called wait_next) at end_ns; of the advance_deadline(deadline_ns,
// period_ns, end_ns).missed deadlines
//   by_wake = advance_deadline(deadline_ns, period_ns, wake_ns).missed   had passed at the wake-up
//             (the thread was woken or scheduled late: the machine, or higher-priority work),
//   by_exec = the rest                                                   passed while it executed
//             (the cycle's own work: receive, control step, send; or the thread preempted
//             while it ran, which a SCHED_OTHER thread on a busy machine also counts here).
struct SlipSplit {
  uint64_t by_wake;
  uint64_t by_exec;
};
SlipSplit split_slips(int64_t deadline_ns, int64_t period_ns, int64_t wake_ns, int64_t end_ns);

// One wait of the hybrid wake-up, planned at now_ns for a deadline (pure; times in ns):
//   spin_ns <= 0 or now >= deadline:   sleep_until = deadline, spin = 0 (the plain sleep;
//                                       a deadline already past returns at once)
//   otherwise:                          sleep_until = deadline - spin_ns (sleep = it is after
//                                       now), spin = min(spin_ns, deadline - now) the span that
//                                       the poll is planned to cover.
struct WakePlan {
  int64_t sleep_until_ns;
  bool sleep;        // false: poll at once (already inside the spin window)
  int64_t spin_ns;   // planned poll span (0: none)
};
WakePlan plan_wake(int64_t deadline_ns, int64_t spin_ns, int64_t now_ns);

// The spin tether-fw's loop uses (ns, 0 = off), from its period, --rt, --spin-us and the params
// table's controller.rt_spin_us (pure):
//   --spin-us N given (spin_flag_us >= 0):   N us, with or without --rt;
//   else with --rt:                          rt_spin_us when the period is at least
//                                            kSpinPeriodFactor x rt_spin_us (so at most a tenth
//                                            of each period spins), else 0;
//   else:                                    0 (the plain sleep).
// At the default (rt_spin_us 500): 500 us at 100 Hz (up to 5 % of a CPU), 0 at 1 kHz, where the
// wake-up p99 is already below cyclictest's, the slips are late wake-ups of >= 1 period that no
// spin absorbs, and a 100 us spin would cost ~8 % of a CPU (README, Performance).
inline constexpr int64_t kSpinPeriodFactor = 10;
int64_t choose_spin_ns(int64_t period_ns, bool rt, int64_t spin_flag_us, int64_t rt_spin_us);

// Wall period of one control cycle: controller.period_s / time_scale (sim s per wall s).
// Returns 0 when the result is not a positive, finite number of nanoseconds >= 1 us.
int64_t loop_period_ns(double control_period_s, double time_scale);

// Fixed-bin latency histogram (1 us bins up to kBins-1 us; the last bin collects the rest).
class LatencyHistogram {
 public:
  static constexpr size_t kBins = 20000;
  void add(int64_t ns);
  uint64_t count() const { return count_; }
  // Upper edge (ns) of the bin holding quantile q in [0, 1]; 0 when empty.
  int64_t quantile_ns(double q) const;
  int64_t max_ns() const { return max_ns_; }

 private:
  std::array<uint32_t, kBins> bins_{};
  uint64_t count_ = 0;
  int64_t max_ns_ = 0;
};

struct LateWake {
  int64_t since_start_ns;  // the deadline, measured from RateLoop::start()
  int64_t latency_ns;      // wake-up - deadline (>= the period)
};

struct LoopStats {
  static constexpr size_t kLateLog = 64;
  uint64_t cycles = 0;
  uint64_t slips = 0;            // missed deadlines
  uint64_t slips_late_wake = 0;  // of those, passed before the cycle woke (SlipSplit::by_wake)
  uint64_t slips_overrun = 0;    // passed while it executed (SlipSplit::by_exec)
  int64_t worst_exec_ns = 0;
  int64_t last_exec_ns = 0;
  int64_t worst_wake_latency_ns = 0;
  uint64_t late_wakeups = 0;                  // wake-ups >= 1 period late (cyclictest's "late")
  std::array<LateWake, kLateLog> late_log{};  // the first min(late_wakeups, kLateLog) of them
  LatencyHistogram wake_latency;  // jitter
  LatencyHistogram exec_time;     // wake-up to the next wait call, per cycle
  LatencyHistogram send_time;     // the cycle's frames handed to the bus (record_send)
  // Hybrid wake-up (plan_wake; all 0 without a spin):
  uint64_t spins_early = 0;     // the sleep ended before the deadline: polled the rest
  uint64_t spins_late = 0;      // the sleep ended at or after it: nothing left to poll
  int64_t spin_ns_total = 0;    // wall time spent polling (a CPU busy for it)
  // With a spin: each sleep's wake-up minus its target (deadline - spin), i.e. the wake-up
  // latency that the spin is there to absorb (a spin longer than its p99 absorbs 99 %).
  LatencyHistogram sleep_latency;
};

// Closes one spin into the stats: the sleep ended at slept_ns, the poll at end_ns (pure).
void note_spin(LoopStats& s, int64_t deadline_ns, int64_t slept_ns, int64_t end_ns);

// One wake-up into the stats: its latency (wake_ns - deadline_ns) into wake_latency and
// worst_wake_latency_ns, and, when it is >= period_ns, into late_wakeups / late_log (deadline
// time since start_ns). Pure (no clock).
void note_wake(LoopStats& s, int64_t start_ns, int64_t deadline_ns, int64_t period_ns, int64_t wake_ns);

// The clock: CLOCK_MONOTONIC in ns (common/clock.hpp).
inline int64_t monotonic_now_ns() { return monotonic_ns(); }

class RateLoop {
 public:
  // spin_ns > 0: the hybrid wake-up (plan_wake) with this span; 0: the plain sleep.
  explicit RateLoop(int64_t period_ns, int64_t spin_ns = 0) : period_ns_(period_ns), spin_ns_(spin_ns) {}
  // Sets the first deadline one period from now.
  void start();
  // Ends the current cycle (records its execution time), then sleeps to the next absolute
  // deadline. Returns the number of periods since the previous deadline (1 + slips), or 0 if
  // *stop became true while sleeping (EINTR from a signal is retried otherwise).
  uint64_t wait_next(const std::atomic<bool>* stop);
  // The caller's time to send this cycle's frames (a part of the execution time).
  void record_send(int64_t ns) { stats_.send_time.add(ns); }
  const LoopStats& stats() const { return stats_; }
  int64_t period_ns() const { return period_ns_; }
  int64_t spin_ns() const { return spin_ns_; }
  // CLOCK_MONOTONIC at start(): LateWake::since_start_ns is measured from it.
  int64_t start_ns() const { return start_ns_; }

 private:
  int64_t period_ns_;
  int64_t spin_ns_;
  int64_t start_ns_ = 0;
  int64_t deadline_ns_ = 0;
  int64_t wake_ns_ = 0;
  bool in_cycle_ = false;
  LoopStats stats_;
};

// --rt: mlockall(MCL_CURRENT | MCL_FUTURE) with pre-faulted stack and heap, and SCHED_FIFO at
// `priority` for the calling thread (common/realtime.hpp); cpu >= 0 also pins it there. Returns
// true when all took effect; otherwise false and `warning` says what was not permitted (the
// loop still runs).
bool apply_realtime(int priority, std::string& warning, int cpu = -1);

}  // namespace tether::fw
