// LockstepDriver, the controller's side of the lockstep protocol, driven with synthetic wall
// times and node evidence: normal advance, SimStep re-sent after the step timeout, lost-frame
// recovery (re-publication requests, then stepping on without a sample), idle cycles while the
// plant is silent, a restarted plant resynchronising the step index, and the stop conditions.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "firmware/lockstep.hpp"

namespace tether::fw {
namespace {

constexpr int64_t kMs = 1'000'000;
using D = LockstepDriver;

LockstepConfig config(double duration_s = 0.0) {
  LockstepConfig c;
  c.dt_s = 1.0;
  c.resend_after_ns = 100 * kMs;
  c.duration_s = duration_s;
  return c;
}

LockstepEvidence pending() {
  LockstepEvidence e;
  e.sample_pending = true;
  return e;
}

LockstepEvidence nothing() { return {}; }

LockstepEvidence reached(int64_t since_ns) {
  LockstepEvidence e;
  e.reached_next = true;
  e.reached_since_ns = since_ns;
  return e;
}

// The plant's evidence: it reached the awaited sample at since_ns, and its newest frame (an answer
// to a re-publication request, repeats included) arrived at last_part_ns.
LockstepEvidence answered(int64_t since_ns, int64_t last_part_ns) {
  LockstepEvidence e = reached(since_ns);
  e.last_part_ns = last_part_ns;
  return e;
}

bool none(const LockstepActions& a) { return !a.send_step && !a.idle_cycle && !a.run_cycle; }

TEST(LockstepDriver, WaitsForTheFirstSampleWithoutSendingASimStep) {
  D d(config(), 0);
  EXPECT_EQ(d.phase(), D::Phase::AwaitFirst);
  for (int64_t t = 0; t < 900 * kMs; t += 2 * kMs) EXPECT_TRUE(none(d.poll(t, nothing()))) << t;
  // Even with progress evidence and long waits, nothing is re-sent before the first sample.
  EXPECT_TRUE(none(d.poll(500 * kMs, reached(0))));
  const LockstepActions a = d.poll(2 * kMs + 900 * kMs, pending());
  EXPECT_TRUE(a.run_cycle);
  EXPECT_FALSE(a.send_step);
  EXPECT_EQ(d.step_resends(), 0u);
}

TEST(LockstepDriver, NormalAdvanceStepsFromTheSampleTime) {
  D d(config(), 0);
  int64_t t = 0;
  for (uint32_t k = 0; k < 5; ++k) {
    ASSERT_TRUE(d.poll(t, pending()).run_cycle);
    EXPECT_EQ(d.phase(), D::Phase::Cycle);
    EXPECT_TRUE(none(d.poll(t, pending()))) << "one cycle at a time";
    ASSERT_EQ(d.cycle_done(t, true, static_cast<double>(k)), D::AfterCycle::SendStep);
    EXPECT_EQ(d.step_index(), k) << "SimStep(k) after sample k";
    EXPECT_EQ(d.awaited_sample(), k + 1);
    t += kMs;
    EXPECT_TRUE(none(d.poll(t, nothing())));
    t += kMs;
  }
  EXPECT_EQ(d.step_resends(), 0u);
  EXPECT_EQ(d.steps_without_sample(), 0u);
}

TEST(LockstepDriver, SimStepIsResentAfterTheStepTimeout) {
  D d(config(), 0);
  ASSERT_TRUE(d.poll(0, pending()).run_cycle);
  ASSERT_EQ(d.cycle_done(0, true, 7.0), D::AfterCycle::SendStep);
  EXPECT_TRUE(none(d.poll(99 * kMs, nothing())));
  LockstepActions a = d.poll(100 * kMs, nothing());
  EXPECT_TRUE(a.send_step);
  EXPECT_EQ(d.step_index(), 7u) << "the same step again";
  EXPECT_TRUE(none(d.poll(150 * kMs, nothing()))) << "the timeout restarts at the re-send";
  a = d.poll(200 * kMs, nothing());
  EXPECT_TRUE(a.send_step);
  EXPECT_EQ(d.step_resends(), 2u);
  ASSERT_TRUE(d.poll(201 * kMs, pending()).run_cycle);
  ASSERT_EQ(d.cycle_done(201 * kMs, true, 8.0), D::AfterCycle::SendStep);
  EXPECT_EQ(d.step_index(), 8u);
}

TEST(LockstepDriver, LostFramesAreRecoveredByRepublicationRequests) {
  D d(config(), 0);
  ASSERT_TRUE(d.poll(0, pending()).run_cycle);
  ASSERT_EQ(d.cycle_done(0, true, 3.0), D::AfterCycle::SendStep);
  // The plant published part of sample 4 at 1 ms; the rest was lost.
  EXPECT_TRUE(none(d.poll(5 * kMs, reached(1 * kMs)))) << "within the grace time";
  EXPECT_TRUE(none(d.poll(10 * kMs, reached(1 * kMs)))) << "evidence 9 ms old";
  EXPECT_TRUE(d.poll(11 * kMs, reached(1 * kMs)).send_step) << "first re-publication request";
  EXPECT_EQ(d.step_index(), 3u);
  EXPECT_TRUE(none(d.poll(15 * kMs, reached(1 * kMs)))) << "request sent 4 ms ago";
  // The re-published sample arrives complete.
  ASSERT_TRUE(d.poll(16 * kMs, pending()).run_cycle);
  EXPECT_EQ(d.steps_without_sample(), 0u);
  ASSERT_EQ(d.cycle_done(16 * kMs, true, 4.0), D::AfterCycle::SendStep);
  EXPECT_EQ(d.step_index(), 4u);
  EXPECT_EQ(d.step_resends(), 1u);
}

TEST(LockstepDriver, WithoutAValidSampleTheRigStepsOnAfterTheRepublishTries) {
  D d(config(), 0);
  ASSERT_TRUE(d.poll(0, pending()).run_cycle);
  ASSERT_EQ(d.cycle_done(0, true, 100.0), D::AfterCycle::SendStep);
  int64_t t = 0;
  int requests = 0;
  int64_t last_part = 1 * kMs;
  LockstepActions a;
  do {  // sensor dropout: only the telemetry shows the plant at 101, re-sent 1 ms after each request
    t += 2 * kMs;
    a = d.poll(t, answered(1 * kMs, last_part));
    if (a.send_step) {
      ++requests;
      last_part = t + 1 * kMs;
    }
  } while (!a.run_cycle && t < 1000 * kMs);
  ASSERT_TRUE(a.run_cycle);
  EXPECT_EQ(requests, D::kRepublishTries);
  EXPECT_EQ(d.steps_without_sample(), 1u);
  EXPECT_LT(t, 100 * kMs) << "well before the step timeout";
  ASSERT_EQ(d.cycle_done(t, false, 0.0), D::AfterCycle::SendStep);
  EXPECT_EQ(d.step_index(), 101u) << "the next step follows the one the plant made";
  EXPECT_EQ(d.awaited_sample(), 102u);
  // The next wait starts afresh: the tries are per step.
  int64_t since = t + kMs;
  last_part = since;
  requests = 0;
  do {
    t += 2 * kMs;
    a = d.poll(t, answered(since, last_part));
    if (a.send_step) {
      ++requests;
      last_part = t + 1 * kMs;
    }
  } while (!a.run_cycle && t < 2000 * kMs);
  ASSERT_TRUE(a.run_cycle);
  EXPECT_EQ(requests, D::kRepublishTries);
  EXPECT_EQ(d.steps_without_sample(), 2u);
}

// A rig that stalls (a loaded host descheduling the plant or the gateway for longer than the
// grace) after publishing part of the sample: the request goes unanswered, so it does not count
// as tried; the step timeout re-sends, and the complete sample, once it comes, is taken. The
// rig never steps over a sample for want of CPU.
TEST(LockstepDriver, AnUnansweredRepublicationRequestNeverStepsOverTheSample) {
  D d(config(), 0);
  ASSERT_TRUE(d.poll(0, pending()).run_cycle);
  ASSERT_EQ(d.cycle_done(0, true, 100.0), D::AfterCycle::SendStep);
  int requests = 0;
  int64_t t = 0;
  for (; t < 450 * kMs; t += kMs) {  // the plant's angle frame at 1 ms, then nothing for 450 ms
    const LockstepActions a = d.poll(t, answered(1 * kMs, 1 * kMs));
    ASSERT_FALSE(a.run_cycle) << "stepped over the sample at " << t / kMs << " ms";
    if (a.send_step) ++requests;
  }
  EXPECT_EQ(d.steps_without_sample(), 0u);
  EXPECT_EQ(requests, 5) << "one request after the grace, then one per 100 ms step timeout";
  ASSERT_TRUE(d.poll(t, pending()).run_cycle) << "the stall ends: the sample arrives complete";
  ASSERT_EQ(d.cycle_done(t, true, 101.0), D::AfterCycle::SendStep);
  EXPECT_EQ(d.step_index(), 101u);
  EXPECT_EQ(d.steps_without_sample(), 0u);
}

// A part that arrives during the grace restarts it: the grace runs from the plant's newest frame.
TEST(LockstepDriver, TheNoSampleGraceRunsFromThePlantsNewestFrame) {
  D d(config(), 0);
  ASSERT_TRUE(d.poll(0, pending()).run_cycle);
  ASSERT_EQ(d.cycle_done(0, true, 3.0), D::AfterCycle::SendStep);
  EXPECT_TRUE(none(d.poll(12 * kMs, answered(1 * kMs, 8 * kMs)))) << "newest frame 4 ms ago";
  EXPECT_EQ(d.wait_ns(12 * kMs, answered(1 * kMs, 8 * kMs)), 6 * kMs);
  EXPECT_TRUE(d.poll(18 * kMs, answered(1 * kMs, 8 * kMs)).send_step);
  EXPECT_EQ(d.step_resends(), 1u);
}

TEST(LockstepDriver, IdleCyclesOncePerSecondWhileThePlantIsSilent) {
  D d(config(), 0);
  EXPECT_TRUE(d.poll(1000 * kMs, nothing()).idle_cycle) << "before the first sample too";
  EXPECT_FALSE(d.poll(1500 * kMs, nothing()).idle_cycle);
  ASSERT_TRUE(d.poll(1600 * kMs, pending()).run_cycle);
  ASSERT_EQ(d.cycle_done(1600 * kMs, true, 0.0), D::AfterCycle::SendStep);
  int idle = 0, resends = 0;
  for (int64_t t = 1600 * kMs; t <= 4600 * kMs; t += 2 * kMs) {
    const LockstepActions a = d.poll(t, nothing());
    idle += a.idle_cycle;
    resends += a.send_step;
    EXPECT_FALSE(a.run_cycle);
  }
  EXPECT_EQ(idle, 3) << "one per wall second of waiting";
  EXPECT_EQ(resends, 30) << "and SimStep re-sent every 100 ms";
  EXPECT_EQ(d.idle_cycles(), 4u);
}

TEST(LockstepDriver, ARestartedPlantResynchronisesTheStepFromItsSample) {
  D d(config(), 0);
  ASSERT_TRUE(d.poll(0, pending()).run_cycle);
  ASSERT_EQ(d.cycle_done(0, true, 500.0), D::AfterCycle::SendStep);
  EXPECT_EQ(d.step_index(), 500u);
  // The plant restarted from its initial state: it publishes sample 0 again.
  ASSERT_TRUE(d.poll(300 * kMs, pending()).run_cycle);
  ASSERT_EQ(d.cycle_done(300 * kMs, true, 0.0), D::AfterCycle::SendStep);
  EXPECT_EQ(d.step_index(), 0u) << "SimStep(0): the plant's step, not ours";
  ASSERT_TRUE(d.poll(301 * kMs, pending()).run_cycle);
  ASSERT_EQ(d.cycle_done(301 * kMs, true, 1.0), D::AfterCycle::SendStep);
  EXPECT_EQ(d.step_index(), 1u);
}

LockstepEvidence newest(double time_s) {
  LockstepEvidence e;
  e.newest_valid = true;
  e.newest_time_s = time_s;
  return e;
}

// The plant ignores SimStep(k) (a stale sample moved k back): after kResyncAfterTimeouts plain
// re-sends, the step index is taken from the newest sample the node holds, counted as a resync.
TEST(LockstepDriver, ResynchronisesTheStepFromTheNewestSampleWhenThePlantDoesNotAnswer) {
  D d(config(), 0);
  ASSERT_TRUE(d.poll(0, pending()).run_cycle);
  ASSERT_EQ(d.cycle_done(0, true, 60.0), D::AfterCycle::SendStep);  // a stale sample: k = 60
  int64_t t = 0;
  for (int i = 1; i <= D::kResyncAfterTimeouts; ++i) {
    t += 100 * kMs;
    ASSERT_TRUE(d.poll(t, newest(171.0)).send_step) << i;
    EXPECT_EQ(d.step_index(), 60u) << "a plain re-send first";
  }
  EXPECT_EQ(d.step_resyncs(), 0u);
  EXPECT_TRUE(none(d.poll(t + 50 * kMs, newest(171.0))));
  t += 100 * kMs;
  ASSERT_TRUE(d.poll(t, newest(171.0)).send_step);
  EXPECT_EQ(d.step_index(), 171u) << "SimStep(171): the plant's own step";
  EXPECT_EQ(d.step_resyncs(), 1u);
  EXPECT_EQ(d.step_resends(), static_cast<uint64_t>(D::kResyncAfterTimeouts));
  // The plant answers with 172: normal again.
  ASSERT_TRUE(d.poll(t + kMs, pending()).run_cycle);
  ASSERT_EQ(d.cycle_done(t + kMs, true, 172.0), D::AfterCycle::SendStep);
  EXPECT_EQ(d.step_index(), 172u);
}

// No resync while the newest sample is the step in flight or the awaited one (a lost SimStep or
// a sample whose time the controller refused), or behind them, nor without a usable sample.
TEST(LockstepDriver, NoResyncWhileTheNewestSampleIsTheCurrentOrAwaitedStep) {
  // 7, 8: the step in flight and the awaited one; 2, 6: older samples (the last valid one
  // before invalid readings the rig stepped on through): never a step back.
  for (double newest_s : {7.0, 8.0, 2.0, 6.0, std::nan(""), -3.0}) {
    D d(config(), 0);
    ASSERT_TRUE(d.poll(0, pending()).run_cycle);
    ASSERT_EQ(d.cycle_done(0, true, 7.0), D::AfterCycle::SendStep);
    for (int i = 1; i <= 10; ++i) ASSERT_TRUE(d.poll(i * 100 * kMs, newest(newest_s)).send_step);
    EXPECT_EQ(d.step_index(), 7u) << newest_s;
    EXPECT_EQ(d.step_resyncs(), 0u) << newest_s;
    EXPECT_EQ(d.step_resends(), 10u) << newest_s;
  }
  D d(config(), 0);
  ASSERT_TRUE(d.poll(0, pending()).run_cycle);
  ASSERT_EQ(d.cycle_done(0, true, 7.0), D::AfterCycle::SendStep);
  LockstepEvidence none_held = newest(50.0);
  none_held.newest_valid = false;
  for (int i = 1; i <= 10; ++i) ASSERT_TRUE(d.poll(i * 100 * kMs, none_held).send_step);
  EXPECT_EQ(d.step_resyncs(), 0u) << "no sample held";
}

// The receive wait ends when poll() next has something to do on its own: the re-send, the end
// of the no-sample grace once the plant shows progress, the idle cycle; kPollWaitNs before the
// first sample, never more than kMaxWaitNs, never negative.
TEST(LockstepDriver, TheReceiveWaitEndsAtTheNextThingPollHasToDo) {
  LockstepConfig c = config();
  c.resend_after_ns = 250 * kMs;
  D d(c, 0);
  EXPECT_EQ(d.wait_ns(0, nothing()), D::kPollWaitNs) << "before the first sample";
  ASSERT_TRUE(d.poll(0, pending()).run_cycle);
  ASSERT_EQ(d.cycle_done(10 * kMs, true, 3.0), D::AfterCycle::SendStep);
  EXPECT_EQ(d.wait_ns(10 * kMs, nothing()), D::kMaxWaitNs) << "re-send at 260 ms: capped";
  EXPECT_EQ(d.wait_ns(200 * kMs, nothing()), 60 * kMs) << "until the re-send";
  EXPECT_EQ(d.wait_ns(300 * kMs, nothing()), 0) << "overdue: no wait";
  EXPECT_EQ(d.wait_ns(12 * kMs, reached(11 * kMs)), 9 * kMs) << "grace from the first evidence";
  EXPECT_EQ(d.wait_ns(12 * kMs, reached(5 * kMs)), 8 * kMs) << "grace from the SimStep at 10 ms";
  // Polling at the time wait_ns() gives does what it announced.
  const int64_t t = 200 * kMs + d.wait_ns(200 * kMs, nothing());
  EXPECT_FALSE(d.poll(t - 1, nothing()).send_step);
  EXPECT_TRUE(d.poll(t, nothing()).send_step);
  // While the plant is silent long enough, the idle cycle is the next thing.
  LockstepConfig slow = config();
  slow.resend_after_ns = 10'000 * kMs;
  D e(slow, 0);
  ASSERT_TRUE(e.poll(0, pending()).run_cycle);
  ASSERT_EQ(e.cycle_done(0, true, 1.0), D::AfterCycle::SendStep);
  EXPECT_EQ(e.wait_ns(950 * kMs, nothing()), 50 * kMs);
  EXPECT_TRUE(e.poll(1000 * kMs, nothing()).idle_cycle);
}

TEST(LockstepDriver, StopsWhenTheSampleTimeOrTheStepReachesTheDuration) {
  D d(config(3.0), 0);
  for (double t : {0.0, 1.0, 2.0}) {
    ASSERT_TRUE(d.poll(0, pending()).run_cycle);
    ASSERT_EQ(d.cycle_done(0, true, t), D::AfterCycle::SendStep) << t;
  }
  ASSERT_TRUE(d.poll(0, pending()).run_cycle);
  EXPECT_EQ(d.cycle_done(0, true, 3.0), D::AfterCycle::Stop);
  EXPECT_EQ(d.phase(), D::Phase::Stopped);
  EXPECT_TRUE(none(d.poll(0, pending()))) << "stopped for good";

  // Stepping on without samples also reaches the duration (by step index).
  D e(config(2.0), 0);
  ASSERT_TRUE(e.poll(0, pending()).run_cycle);
  ASSERT_EQ(e.cycle_done(0, true, 1.0), D::AfterCycle::SendStep);
  int64_t t = 0;
  int64_t last_part = 0;
  LockstepActions a;
  do {  // the plant answers each re-publication request 1 ms later, never with a valid sample
    t += 2 * kMs;
    a = e.poll(t, answered(0, last_part));
    if (a.send_step) last_part = t + 1 * kMs;
  } while (!a.run_cycle && t < 1000 * kMs);
  ASSERT_TRUE(a.run_cycle);
  EXPECT_EQ(e.cycle_done(t, false, 0.0), D::AfterCycle::Stop) << "step 2 * dt = 2 s";

  D forever(config(0.0), 0);
  ASSERT_TRUE(forever.poll(0, pending()).run_cycle);
  EXPECT_EQ(forever.cycle_done(0, true, 1e9), D::AfterCycle::SendStep) << "duration 0: no stop";
}

// A sample time the controller did not accept (cycle_done's has_sample false) moves neither the
// step nor the duration; a non-finite or negative time never moves the step.
TEST(LockstepDriver, OnlyAcceptedSampleTimesMoveTheStepAndTheDuration) {
  D d(config(100.0), 0);
  ASSERT_TRUE(d.poll(0, pending()).run_cycle);
  ASSERT_EQ(d.cycle_done(0, true, 10.0), D::AfterCycle::SendStep);
  ASSERT_TRUE(d.poll(kMs, pending()).run_cycle);
  EXPECT_EQ(d.cycle_done(kMs, false, 1e6), D::AfterCycle::SendStep) << "a forged time ends the run";
  EXPECT_EQ(d.step_index(), 10u) << "a forged time moves the plant's step";
  for (double bad : {std::nan(""), -5.0, 1e300}) {
    ASSERT_TRUE(d.poll(2 * kMs, pending()).run_cycle);
    d.cycle_done(2 * kMs, true, bad);
    EXPECT_EQ(d.step_index(), 10u) << bad;
  }
  ASSERT_TRUE(d.poll(3 * kMs, pending()).run_cycle);
  EXPECT_EQ(d.cycle_done(3 * kMs, true, 100.0), D::AfterCycle::Stop);
}

// lockstep_iteration: the calling contract's order, written once for tether-fw and the rig tests.
struct Calls {
  std::string log;  // s = send_step, i = idle_cycle, c = run_cycle
  double sample_time_s = 0.0;
  bool accept = true, run = true;
  auto step() {
    return [this] { log += 's'; };
  }
  auto idle() {
    return [this] { log += 'i'; };
  }
  auto cycle() {
    return [this](LockstepCycle& c) {
      log += 'c';
      c = LockstepCycle{0, accept, sample_time_s};
      return run;
    };
  }
};

TEST(LockstepIteration, ACycleIsFollowedByItsSimStepAndStepsFromTheSample) {
  D d(config(), 0);
  Calls k;
  k.sample_time_s = 4.0;
  EXPECT_EQ(lockstep_iteration(d, 0, pending(), k.step(), k.idle(), k.cycle()), LockstepIteration::Stepped);
  EXPECT_EQ(k.log, "cs") << "the cycle, then SimStep(k)";
  EXPECT_EQ(d.step_index(), 4u);
  EXPECT_EQ(lockstep_iteration(d, kMs, nothing(), k.step(), k.idle(), k.cycle()), LockstepIteration::Waited);
  EXPECT_EQ(k.log, "cs") << "nothing to do";
  EXPECT_EQ(lockstep_iteration(d, 100 * kMs, nothing(), k.step(), k.idle(), k.cycle()),
            LockstepIteration::Waited);
  EXPECT_EQ(k.log, "css") << "the step timeout re-sends SimStep(k) without a cycle";
  EXPECT_EQ(d.step_resends(), 1u);
}

TEST(LockstepIteration, IdleCyclesRunWithoutASimStepWhileThePlantIsSilent) {
  D d(config(), 0);
  Calls k;
  ASSERT_EQ(lockstep_iteration(d, 0, pending(), k.step(), k.idle(), k.cycle()), LockstepIteration::Stepped);
  const int64_t long_after = D::kIdleCyclePeriodNs + D::kMaxWaitNs;
  lockstep_iteration(d, long_after, nothing(), k.step(), k.idle(), k.cycle());
  EXPECT_NE(k.log.find('i'), std::string::npos) << k.log;
  EXPECT_EQ(k.log.find('c', 1), std::string::npos) << "no control cycle with dt: " << k.log;
}

TEST(LockstepIteration, TheLastCycleSendsNoSimStepAndAnAbortedCycleNothing) {
  D d(config(3.0), 0);
  Calls k;
  k.sample_time_s = 3.0;
  EXPECT_EQ(lockstep_iteration(d, 0, pending(), k.step(), k.idle(), k.cycle()), LockstepIteration::Stopped);
  EXPECT_EQ(k.log, "c") << "the duration is reached: no SimStep after the cycle";
  EXPECT_EQ(d.phase(), D::Phase::Stopped);

  D e(config(), 0);
  Calls a;
  a.run = false;
  EXPECT_EQ(lockstep_iteration(e, 0, pending(), a.step(), a.idle(), a.cycle()), LockstepIteration::Aborted);
  EXPECT_EQ(a.log, "c");
  EXPECT_EQ(e.phase(), D::Phase::Cycle) << "cycle_done is not called for an aborted cycle";
}

TEST(LockstepIteration, AnUnacceptedSampleTimeDoesNotMoveTheStep) {
  D d(config(), 0);
  Calls k;
  k.sample_time_s = 5.0;
  ASSERT_EQ(lockstep_iteration(d, 0, pending(), k.step(), k.idle(), k.cycle()), LockstepIteration::Stepped);
  k.accept = false;
  k.sample_time_s = 1e6;
  EXPECT_EQ(lockstep_iteration(d, kMs, pending(), k.step(), k.idle(), k.cycle()), LockstepIteration::Stepped);
  EXPECT_EQ(d.step_index(), 5u);
}

struct FakeNode {
  bool pending = false;
  uint32_t reached_k = 0;
  int64_t since_ns = 0;
  int64_t part_ns = 0;
  struct Newest {
    bool valid;
    double time_s;
  } newest{false, 0.0};
  bool sample_pending() const { return pending; }
  bool plant_reached(uint32_t k) const { return k == reached_k; }
  int64_t reached_since_ns() const { return since_ns; }
  int64_t last_part_ns() const { return part_ns; }
  const Newest& newest_sample() const { return newest; }
};

TEST(LockstepEvidence, IsReadFromTheNodeForTheAwaitedSample) {
  D d(config(), 0);
  ASSERT_TRUE(d.poll(0, pending()).run_cycle);
  ASSERT_EQ(d.cycle_done(0, true, 7.0), D::AfterCycle::SendStep);
  FakeNode n{true, 8, 42, 45, {true, 7.0}};
  LockstepEvidence ev = lockstep_evidence(n, d);
  EXPECT_TRUE(ev.sample_pending);
  EXPECT_TRUE(ev.reached_next) << "the plant reached k + 1 = 8";
  EXPECT_EQ(ev.reached_since_ns, 42);
  EXPECT_EQ(ev.last_part_ns, 45);
  EXPECT_TRUE(ev.newest_valid);
  EXPECT_EQ(ev.newest_time_s, 7.0);
  n.reached_k = 7;
  EXPECT_FALSE(lockstep_evidence(n, d).reached_next) << "k itself is not the awaited sample";
}

TEST(LockstepPeriod, WholeMillisecondsOnly) {
  std::string err;
  for (double p : {0.001, 0.1, 1.0, 1.001, 10.0, 1048.0}) EXPECT_TRUE(check_lockstep_period(p, err)) << p;
  for (double p : {1.0005, 0.0005, 0.0, -1.0, 2.0000001}) {
    err.clear();
    EXPECT_FALSE(check_lockstep_period(p, err)) << p;
    EXPECT_NE(err.find("milliseconds"), std::string::npos) << err;
  }
}

TEST(StatusPacer, RealTimeSendsEveryCycleLockstepEvery10msOrOnAChange) {
  StatusPacer rt(false);
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(rt.due(0, Mode::Hold, 0));
  StatusPacer ls(true);
  EXPECT_TRUE(ls.due(0, Mode::Boot, 0)) << "the first status";
  EXPECT_FALSE(ls.due(1 * kMs, Mode::Boot, 0));
  EXPECT_TRUE(ls.due(2 * kMs, Mode::Standby, 0)) << "mode changed";
  EXPECT_FALSE(ls.due(3 * kMs, Mode::Standby, 0));
  EXPECT_TRUE(ls.due(4 * kMs, Mode::Standby, kFaultStale)) << "fault flags changed";
  EXPECT_TRUE(ls.due(5 * kMs, Mode::Standby, 0)) << "and changed back";
  EXPECT_FALSE(ls.due(14 * kMs, Mode::Standby, 0));
  EXPECT_TRUE(ls.due(15 * kMs, Mode::Standby, 0)) << "10 ms since the last one sent";
}

}  // namespace
}  // namespace tether::fw
