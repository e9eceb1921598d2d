// Rate-loop deadline arithmetic (pure, no sleeping), the hybrid wake-up's plan and spin choice,
// period conversion, the latency histogram,
// and one short real run of RateLoop checking causality (never wakes before its deadline),
// cycle and slip accounting -- not speed.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <thread>

#include "firmware/rate_loop.hpp"

namespace tether::fw {
namespace {

constexpr double kRateLoopInf = std::numeric_limits<double>::infinity();

constexpr int64_t kP = 1'000'000;  // 1 ms

TEST(DeadlineArithmetic, OnTimeGoesToTheNextPeriod) {
  const DeadlineAdvance a = advance_deadline(10 * kP, kP, 10 * kP + 200'000);
  EXPECT_EQ(a.next_deadline_ns, 11 * kP);
  EXPECT_EQ(a.missed, 0u);
}

TEST(DeadlineArithmetic, FinishingExactlyAtTheNextDeadlineIsNotASlip) {
  const DeadlineAdvance a = advance_deadline(10 * kP, kP, 11 * kP);
  EXPECT_EQ(a.next_deadline_ns, 11 * kP);
  EXPECT_EQ(a.missed, 0u);
}

TEST(DeadlineArithmetic, OneNanosecondLateIsOneSlip) {
  const DeadlineAdvance a = advance_deadline(10 * kP, kP, 11 * kP + 1);
  EXPECT_EQ(a.next_deadline_ns, 12 * kP);
  EXPECT_EQ(a.missed, 1u);
}

TEST(DeadlineArithmetic, LongStallSkipsAllPassedDeadlinesWithoutBursting) {
  // A 57.5-period stall (e.g. SIGSTOP): deadlines 11..67 passed, next is 68.
  const DeadlineAdvance a = advance_deadline(10 * kP, kP, 67 * kP + kP / 2);
  EXPECT_EQ(a.missed, 57u);
  EXPECT_EQ(a.next_deadline_ns, 68 * kP);
  EXPECT_GT(a.next_deadline_ns, 67 * kP + kP / 2) << "next deadline is in the future";
}

TEST(DeadlineArithmetic, ClockBeforeTheDeadlineIsOnTime) {
  const DeadlineAdvance a = advance_deadline(10 * kP, kP, 9 * kP);
  EXPECT_EQ(a.next_deadline_ns, 11 * kP);
  EXPECT_EQ(a.missed, 0u);
}

TEST(DeadlineArithmetic, SimulatedScheduleCountsEverySlipAndKeepsThePhase) {
  // Work times in periods per cycle; the deadline grid never drifts (absolute deadlines).
  const double work[] = {0.2, 0.9, 1.5, 0.1, 3.2, 0.5, 0.99, 2.0, 0.0};
  int64_t deadline = 0;
  uint64_t slips = 0, elapsed_periods = 0;
  for (double w : work) {
    const int64_t wake = deadline;  // woke on time
    const auto now = wake + static_cast<int64_t>(w * static_cast<double>(kP));
    const DeadlineAdvance a = advance_deadline(deadline, kP, now);
    EXPECT_EQ(a.next_deadline_ns % kP, 0) << "phase kept";
    EXPECT_GE(a.next_deadline_ns, now);
    slips += a.missed;
    elapsed_periods += 1 + a.missed;
    deadline = a.next_deadline_ns;
  }
  // 1.5 -> 1 slip, 3.2 -> 3, 2.0 -> 1 (exactly at a deadline boundary counts the passed one).
  EXPECT_EQ(slips, 5u);
  EXPECT_EQ(static_cast<int64_t>(elapsed_periods) * kP, deadline);
}

TEST(SlipSplit, OnTimeWakeUpAndShortCycleMissesNothing) {
  const SlipSplit s = split_slips(0, kP, kP / 10, kP / 2);
  EXPECT_EQ(s.by_wake, 0u);
  EXPECT_EQ(s.by_exec, 0u);
}

TEST(SlipSplit, LongCycleAfterAnOnTimeWakeUpIsAnOverrun) {
  const SlipSplit s = split_slips(0, kP, kP / 10, 3 * kP + kP / 2);  // woke on time, ran 3.4 periods
  EXPECT_EQ(s.by_wake, 0u);
  EXPECT_EQ(s.by_exec, 3u);
}

TEST(SlipSplit, LateWakeUpWithAShortCycleIsALateWake) {
  const SlipSplit s = split_slips(0, kP, 2 * kP + kP / 2, 2 * kP + kP / 2 + 1000);  // woke 2.5 late
  EXPECT_EQ(s.by_wake, 2u);
  EXPECT_EQ(s.by_exec, 0u);
}

TEST(SlipSplit, BothPartsAddUpToTheDeadlinesMissed) {
  // Every combination of wake-up latency and execution time on a grid of 0.3 periods: the two
  // parts are never negative and always sum to advance_deadline's count.
  for (int w = 0; w <= 20; ++w) {
    for (int e = 0; e <= 20; ++e) {
      const int64_t wake = w * kP * 3 / 10, end = wake + e * kP * 3 / 10;
      const SlipSplit s = split_slips(0, kP, wake, end);
      EXPECT_EQ(s.by_wake + s.by_exec, advance_deadline(0, kP, end).missed) << w << " " << e;
      EXPECT_EQ(s.by_wake, advance_deadline(0, kP, wake).missed) << w << " " << e;
    }
  }
}

TEST(HybridWake, NoSpinSleepsToTheDeadline) {
  const WakePlan w = plan_wake(10 * kP, 0, 9 * kP);
  EXPECT_EQ(w.sleep_until_ns, 10 * kP);
  EXPECT_TRUE(w.sleep);
  EXPECT_EQ(w.spin_ns, 0);
}

TEST(HybridWake, SleepsToTheDeadlineMinusTheSpinThenPollsTheSpan) {
  const WakePlan w = plan_wake(10 * kP, 300'000, 9 * kP);
  EXPECT_EQ(w.sleep_until_ns, 10 * kP - 300'000);
  EXPECT_TRUE(w.sleep);
  EXPECT_EQ(w.spin_ns, 300'000);
}

TEST(HybridWake, InsideTheSpinWindowPollsAtOnceOnlyWhatIsLeft) {
  const WakePlan w = plan_wake(10 * kP, 300'000, 10 * kP - 100'000);
  EXPECT_FALSE(w.sleep);
  EXPECT_EQ(w.spin_ns, 100'000);
}

TEST(HybridWake, APassedDeadlineNeitherSleepsLongNorSpins) {
  for (int64_t now : {10 * kP, 10 * kP + 1, 13 * kP}) {
    const WakePlan w = plan_wake(10 * kP, 300'000, now);
    EXPECT_EQ(w.sleep_until_ns, 10 * kP) << now;  // in the past: clock_nanosleep returns at once
    EXPECT_EQ(w.spin_ns, 0) << now;
  }
}

TEST(HybridWake, ASleepEndingBeforeTheDeadlineIsAnEarlySpinWithItsPollTime) {
  LoopStats s;
  note_spin(s, 10 * kP, 10 * kP - 250'000, 10 * kP + 40);
  EXPECT_EQ(s.spins_early, 1u);
  EXPECT_EQ(s.spins_late, 0u);
  EXPECT_EQ(s.spin_ns_total, 250'040);
}

TEST(HybridWake, ASleepEndingAtOrAfterTheDeadlineIsALateSpinWithoutPollTime) {
  LoopStats s;
  note_spin(s, 10 * kP, 10 * kP, 10 * kP);
  note_spin(s, 10 * kP, 10 * kP + 500'000, 10 * kP + 500'000);
  EXPECT_EQ(s.spins_early, 0u);
  EXPECT_EQ(s.spins_late, 2u);
  EXPECT_EQ(s.spin_ns_total, 0);
}

TEST(HybridWake, ChosenSpinFlagFirstThenTheRtDefaultWhereThePeriodAllowsIt) {
  constexpr int64_t k100Hz = 10 * kP, k1kHz = kP;
  EXPECT_EQ(choose_spin_ns(k100Hz, false, -1, 300), 0) << "without --rt: the plain sleep";
  EXPECT_EQ(choose_spin_ns(k100Hz, true, -1, 300), 300'000) << "--rt at 100 Hz: the default";
  EXPECT_EQ(choose_spin_ns(k1kHz, true, -1, 300), 0) << "--rt at 1 kHz: 300 us > a tenth of 1 ms";
  EXPECT_EQ(choose_spin_ns(3 * kP, true, -1, 300), 300'000) << "exactly 10x";
  EXPECT_EQ(choose_spin_ns(3 * kP - 1, true, -1, 300), 0);
  EXPECT_EQ(choose_spin_ns(k100Hz, true, -1, 0), 0) << "controller.rt_spin_us = 0: off";
  EXPECT_EQ(choose_spin_ns(k1kHz, true, 200, 300), 200'000) << "--spin-us wins at any period";
  EXPECT_EQ(choose_spin_ns(k100Hz, false, 50, 300), 50'000) << "--spin-us without --rt";
  EXPECT_EQ(choose_spin_ns(k100Hz, true, 0, 300), 0) << "--spin-us 0: off";
}

TEST(RateLoop, WithASpinItWakesNeverBeforeItsDeadlineAndCountsEverySpin) {
  RateLoop loop(2 * kP, 500'000);
  EXPECT_EQ(loop.spin_ns(), 500'000);
  loop.start();
  for (int i = 0; i < 10; ++i) {
    ASSERT_GE(loop.wait_next(nullptr), 1u);
    // Into the spin window (or, on a busy machine, past the deadline: a late sleep, a slip).
    if (i == 4) std::this_thread::sleep_for(std::chrono::microseconds(1700));
  }
  const LoopStats& s = loop.stats();
  EXPECT_EQ(s.cycles, 10u);
  EXPECT_EQ(s.spins_early + s.spins_late, 10u) << "one spin (or a late sleep) per wake-up";
  EXPECT_EQ(s.wake_latency.count(), 10u);
  EXPECT_GE(s.worst_wake_latency_ns, 0) << "the poll never returns before the deadline";
  // Polling time per early spin: at most the span (the sleep ended at or after deadline - span)
  // plus that wake-up's latency (the poll's last clock read is the wake-up).
  EXPECT_GE(s.spin_ns_total, 0);
  EXPECT_LE(s.spin_ns_total, static_cast<int64_t>(s.spins_early) * (500'000 + s.worst_wake_latency_ns));
  // Each planned sleep is in the sleep-latency histogram, at most one per wake-up: the first
  // (planned 1.5 ms ahead) always; one that started inside its spin window polled at once.
  EXPECT_GE(s.sleep_latency.count(), 1u);
  EXPECT_LE(s.sleep_latency.count(), 10u);
}

TEST(LoopPeriod, SimulationPeriodOverTimeScale) {
  EXPECT_EQ(loop_period_ns(1.0, 1.0), kNsPerS);
  EXPECT_EQ(loop_period_ns(1.0, 1000.0), kP);
  EXPECT_EQ(loop_period_ns(1.0, 3000.0), 333'333);
  EXPECT_EQ(loop_period_ns(1.0, 2e6), 0) << "below 1 us";
  EXPECT_EQ(loop_period_ns(0.0, 1.0), 0);
  EXPECT_EQ(loop_period_ns(1.0, 0.0), 0);
  EXPECT_EQ(loop_period_ns(1.0, -1.0), 0);
  EXPECT_EQ(loop_period_ns(std::numeric_limits<double>::quiet_NaN(), 1.0), 0);
  EXPECT_EQ(loop_period_ns(1.0, kRateLoopInf), 0);
}

TEST(LatencyHistogram, QuantilesAreBinUpperEdges) {
  LatencyHistogram h;
  EXPECT_EQ(h.quantile_ns(0.5), 0);
  for (int i = 0; i < 99; ++i) h.add(1'500);  // bin 1 (1-2 us)
  h.add(50'000'000);                         // beyond the last bin
  EXPECT_EQ(h.count(), 100u);
  EXPECT_EQ(h.quantile_ns(0.5), 2'000);
  EXPECT_EQ(h.quantile_ns(0.99), 2'000);
  EXPECT_EQ(h.quantile_ns(1.0), 50'000'000);
  EXPECT_EQ(h.max_ns(), 50'000'000);
  h.add(-5);  // clock oddity counts as 0
  EXPECT_EQ(h.count(), 101u);
}

TEST(LateWakeups, AWakeUpAtLeastOnePeriodLateCountsOnceWhateverItsLength) {
  // cyclictest's definition: latency >= interval is one late wake-up, however many deadlines
  // it skipped (the slip count of the same wake-up is larger).
  LoopStats s;
  const int64_t p = 1'000'000, t0 = 5'000'000'000;
  note_wake(s, t0, t0 + p, p, t0 + p + 20'000);          // 20 us: on time
  note_wake(s, t0, t0 + 2 * p, p, t0 + 2 * p + p - 1);   // 1 ns short of a period: not late
  note_wake(s, t0, t0 + 3 * p, p, t0 + 3 * p + p);       // exactly one period: late
  note_wake(s, t0, t0 + 5 * p, p, t0 + 5 * p + 4 * p);   // 4 ms late: still ONE late wake-up
  EXPECT_EQ(s.late_wakeups, 2u);
  EXPECT_EQ(s.wake_latency.count(), 4u);
  EXPECT_EQ(s.worst_wake_latency_ns, 4 * p);
  EXPECT_EQ(s.late_log[0].since_start_ns, 3 * p);
  EXPECT_EQ(s.late_log[0].latency_ns, p);
  EXPECT_EQ(s.late_log[1].since_start_ns, 5 * p);
  EXPECT_EQ(s.late_log[1].latency_ns, 4 * p);
  EXPECT_EQ(advance_deadline(t0 + 5 * p, p, t0 + 9 * p).missed, 3u) << "the same wake-up's slips";
}

TEST(LateWakeups, TheLogKeepsTheFirstOnesAndTheCountGoesOn) {
  LoopStats s;
  const int64_t p = 1'000'000;
  const auto n = LoopStats::kLateLog + 10;
  for (size_t i = 0; i < n; ++i) {
    const auto d = static_cast<int64_t>(i + 1) * 3 * p;
    note_wake(s, 0, d, p, d + p + static_cast<int64_t>(i));
  }
  EXPECT_EQ(s.late_wakeups, n);
  EXPECT_EQ(s.late_log.back().since_start_ns, static_cast<int64_t>(LoopStats::kLateLog) * 3 * p);
  EXPECT_EQ(s.late_log.back().latency_ns, p + static_cast<int64_t>(LoopStats::kLateLog) - 1);
}

TEST(LateWakeups, AnEarlyClockOrAZeroPeriodIsNeverLate) {
  LoopStats s;
  note_wake(s, 0, 1000, 1'000'000, 900);  // woke "before" the deadline: latency < 0
  note_wake(s, 0, 1000, 0, 5'000'000);    // no period: nothing is late
  EXPECT_EQ(s.late_wakeups, 0u);
  EXPECT_EQ(s.wake_latency.count(), 2u);
}

TEST(RateLoop, WakesNeverBeforeItsDeadlineAndCountsCyclesAndSlips) {
  RateLoop loop(2 * kP);
  loop.start();
  int64_t first_wake = 0;
  uint64_t periods = 0;
  for (int i = 0; i < 20; ++i) {
    const uint64_t n = loop.wait_next(nullptr);
    ASSERT_GE(n, 1u);
    periods += n;
    if (i == 0) first_wake = monotonic_now_ns();
    if (i == 10) std::this_thread::sleep_for(std::chrono::milliseconds(9));  // force slips
  }
  const int64_t end = monotonic_now_ns();
  EXPECT_EQ(loop.stats().cycles, 20u);
  EXPECT_GE(loop.stats().slips, 3u) << "a 9 ms stall at 2 ms misses at least 3 deadlines";
  EXPECT_EQ(loop.stats().slips_late_wake + loop.stats().slips_overrun, loop.stats().slips);
  EXPECT_GE(loop.stats().slips_overrun, 3u) << "the stall was in the cycle, after its wake-up";
  EXPECT_EQ(periods, 20u + loop.stats().slips);
  // Absolute deadlines: 19 + slips periods separate the first and the last wake-up.
  // (Wake-ups lag their deadlines by the wake latency, which differs per wake-up.)
  EXPECT_GE(end - first_wake + loop.stats().worst_wake_latency_ns,
            static_cast<int64_t>(periods - 1) * 2 * kP);
  EXPECT_GE(loop.stats().worst_exec_ns, 9 * kP);
  EXPECT_EQ(loop.stats().wake_latency.count(), 20u);
  EXPECT_GE(loop.stats().worst_wake_latency_ns, 0);
}

TEST(RateLoop, ExecutionAndSendTimesGoIntoTheirOwnHistograms) {
  RateLoop loop(2 * kP);
  loop.start();
  for (int i = 0; i < 6; ++i) {
    ASSERT_GE(loop.wait_next(nullptr), 1u);
    if (i == 3) std::this_thread::sleep_for(std::chrono::milliseconds(1));  // one long cycle
    loop.record_send(1500);
  }
  const LoopStats& s = loop.stats();
  EXPECT_EQ(s.exec_time.count(), 5u);  // every cycle that ended in a wait
  EXPECT_EQ(s.exec_time.max_ns(), s.worst_exec_ns);
  EXPECT_GE(s.exec_time.max_ns(), kP);
  EXPECT_LE(s.exec_time.quantile_ns(0.5), s.exec_time.max_ns());
  EXPECT_EQ(s.send_time.count(), 6u);
  EXPECT_EQ(s.send_time.max_ns(), 1500);
  EXPECT_EQ(s.send_time.quantile_ns(0.99), 2000);  // the 1 us bin holding 1.5 us
}

TEST(RateLoop, StopFlagIsHonouredOnlyAfterASignalInterruption) {
  // Without a signal the sleep completes normally even with stop set (the caller checks it).
  std::atomic<bool> stop{true};
  RateLoop loop(kP);
  loop.start();
  EXPECT_EQ(loop.wait_next(&stop), 1u);
}

}  // namespace
}  // namespace tether::fw
