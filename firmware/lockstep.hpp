// LockstepDriver: the controller's side of the lockstep protocol as a pure state machine (no
// clock, no bus, no I/O). The caller polls it with wall time now_ns and what its node has seen;
// it answers what to do. docs/rig.md and README ("Protocol between the processes") describe the
// rig; this is the protocol as tether-fw drives it:
//
//   1. Start: wait for the plant's first complete sample (no SimStep sent yet; the plant
//      re-publishes its current sample while idle).
//   2. With sample k in hand: run the control cycle (the caller sends the setpoint computed from
//      it), then SimStep(k); the step index k is the sample's simulation time / dt, so a
//      restarted plant or controller resynchronises from the sample itself.
//   3. Wait for sample k+1:
//      - a new complete sample is pending                -> run the cycle (back to 2);
//      - the plant shows it reached k+1 (a sensor part or its telemetry counter, reached_next)
//        but no complete valid sample followed for kNoSampleGraceNs after the newest of: that
//        evidence, the plant's newest sensor or telemetry frame (evidence.last_part_ns), and
//        SimStep(k)'s send: re-send SimStep(k) (the plant re-publishes k+1: lost frames
//        recovered), at most kRepublishTries times; then step on without a sample
//        (steps_without_sample: sensor dropout or invalid readings; the controller detects
//        stale/invalid) and the next SimStep is k+1. A re-publication request counts as tried
//        only when the plant answered it (a frame of its arrived after the request): a rig
//        that is merely descheduled (a loaded host, a process that stalls for tens of
//        milliseconds) never makes the controller step over a sample the plant did publish in
//        full; an unanswered request is followed by the step timeout's re-send below. So only
//        what the plant sent decides whether a step runs without its sample, never how fast
//        the host ran, and lockstep results do not depend on wall time;
//      - otherwise, resend_after_ns without the sample: re-send SimStep(k) (step_resends; the
//        SimStep or the sample was lost);
//      - re-synchronisation: when that timeout has passed more than kResyncAfterTimeouts times in
//        a row and the newest complete sample the node holds (evidence.newest_*, taken or not,
//        whatever the controller made of it) has an index j beyond k+1 (j - k in 2 .. 2^31,
//        modulo 2^32), the plant is ahead of where SimStep(k) expects it (the plant ignores any
//        index but its current one and the one before), so the step index becomes j and
//        SimStep(j) is sent (step_resyncs). Never backwards: a newest sample behind k is an old
//        one (the last valid sample before a stretch of invalid readings the rig stepped on
//        through), and stepping back to it would make the plant ignore every SimStep. This
//        ends the desync the step index alone cannot: a sample delivered hundreds of steps late
//        (a delayed re-publication) moves k back (sample times going back are accepted: a
//        restarted plant), the plant ignores SimStep(k), and the sample it re-publishes every
//        republish period is ahead of the controller's clock by more than its time-jump limit,
//        so the controller does not accept its time and k would never move again. The plant's
//        periodic re-publication (plant/plant_node.hpp) is the answer this relies on; a forged
//        far-ahead sample can at worst cost one resync, after which the plant's own sample is
//        again the newest. Clean runs never time out, so they never resync.
//      - while waiting, once per kIdleCyclePeriodNs of wall time, a zero-length control cycle
//        (dt = 0), so that heartbeat loss or a plant restart still drives the mode logic.
//   4. Stop when the last sample's time, or the step index times dt, reaches duration_s
//      (duration_s 0: never; a stop signal is the caller's). Only samples whose time the
//      controller accepted count (cycle_done's has_sample): a forged sample time far ahead
//      neither ends the run nor moves the plant's step.
//
// Calling contract, one iteration of the caller's loop:
//   receive frames until the first arrives, for at most wait_ns(now, evidence) (the time until
//   poll() has something to do on its own, at most kMaxWaitNs; the caller may wait less for
//   its own duties); now = clock; a = driver.poll(now, evidence);
//   if (a.send_step) send SimStep(driver.step_index(), dt) (step_index() is the step to send);
//   if (a.idle_cycle) run a dt = 0 control cycle;
//   if (a.run_cycle) { take the input, run the cycle with dt,
//                      if (driver.cycle_done(now2, time accepted, in.sample_time_s) == Stop)
//                        stop;
//                      else send SimStep(driver.step_index(), dt); }
// evidence.reached_next is node.plant_reached(driver.awaited_sample()); evidence.newest_* is
// node.newest_sample().
#pragma once

#include <cstdint>

#include "common/params.hpp"  // check_lockstep_period: the periods both programs accept
#include "firmware/controller.hpp"

namespace tether::fw {

struct LockstepConfig {
  double dt_s = 1.0;                        // controller.period_s: simulation time per step
  int64_t resend_after_ns = 100'000'000;    // --step-timeout-s: wall wait before re-sending
  double duration_s = 0.0;                  // 0: no duration stop
};

// What the node shows at the time of the poll.
struct LockstepEvidence {
  bool sample_pending = false;   // a new complete sample waits to be taken
  bool reached_next = false;     // plant_reached(awaited_sample())
  int64_t reached_since_ns = 0;  // wall time of that first evidence
  int64_t last_part_ns = 0;      // wall time of the plant's newest sensor/telemetry frame
                                 // (repeats included: FwNode::last_part_ns())
  bool newest_valid = false;     // the node holds a complete sample (FwNode::newest_sample())
  double newest_time_s = 0.0;    // that sample's simulation time
};

struct LockstepActions {
  bool send_step = false;   // send SimStep(step_index()) now
  bool idle_cycle = false;  // run a zero-length (dt = 0) control cycle now
  bool run_cycle = false;   // run the control cycle with dt (a sample is pending, or stepping on)
};

class LockstepDriver {
 public:
  static constexpr int64_t kPollWaitNs = 2'000'000;          // receive wait before the first sample
  static constexpr int64_t kMaxWaitNs = 100'000'000;         // longest receive wait
  static constexpr int64_t kNoSampleGraceNs = 10'000'000;    // reached k+1, no sample: wait
  static constexpr int kRepublishTries = 2;                  // re-publication requests per step
  static constexpr int64_t kIdleCyclePeriodNs = 1'000'000'000;
  static constexpr int kResyncAfterTimeouts = 2;              // step timeouts before a resync

  enum class AfterCycle : uint8_t { SendStep, Stop };
  enum class Phase : uint8_t { AwaitFirst, AwaitNext, Cycle, Stopped };

  LockstepDriver(const LockstepConfig& cfg, int64_t now_ns);

  LockstepActions poll(int64_t now_ns, const LockstepEvidence& ev);
  // How long the caller may wait for frames before poll() has something to do without new
  // evidence (a re-send, the end of a no-sample grace, an idle cycle): 0 .. kMaxWaitNs, and
  // kPollWaitNs before the first sample. Waiting longer than the old fixed kPollWaitNs lets the
  // bus block in one receive call instead of a poll and a receive.
  int64_t wait_ns(int64_t now_ns, const LockstepEvidence& ev) const;
  // The caller ran the control cycle poll() asked for; has_sample / sample_time_s describe its
  // input. Stop when the duration is reached, else send SimStep(step_index()).
  // has_sample: the cycle had a sample whose TIME the controller accepted
  // (ControllerOutput::sample_time_plausible; its reading may have been rejected).
  AfterCycle cycle_done(int64_t now_ns, bool has_sample, double sample_time_s);

  Phase phase() const { return phase_; }
  uint32_t step_index() const { return k_; }            // the SimStep to send / last sent
  uint32_t awaited_sample() const { return k_ + 1u; }  // what SimStep(k) makes the plant publish
  uint64_t step_resends() const { return step_resends_; }
  uint64_t steps_without_sample() const { return steps_without_sample_; }
  uint64_t idle_cycles() const { return idle_cycles_; }
  uint64_t step_resyncs() const { return step_resyncs_; }

 private:
  // The step index of a sample time (time / dt, rounded); false when not a step.
  bool step_of(double sample_time_s, uint32_t& k) const;
  // The no-sample grace: running (the plant reached k+1 and, after a re-publication request,
  // answered it) and its end (kNoSampleGraceNs after the newest evidence or send).
  bool grace_running(const LockstepEvidence& ev) const;
  int64_t grace_end_ns(const LockstepEvidence& ev) const;

  LockstepConfig cfg_;
  Phase phase_ = Phase::AwaitFirst;
  uint32_t k_ = 0;
  int64_t t0_ns_;          // SimStep(k) last sent (or the wait began)
  int64_t last_idle_ns_;   // last idle cycle (or the wait began)
  int republish_requests_ = 0;
  int timeouts_ = 0;       // step timeouts in a row for the step in flight
  bool have_sample_ = false;
  double last_sample_time_s_ = 0.0;
  uint64_t step_resends_ = 0, steps_without_sample_ = 0, idle_cycles_ = 0, step_resyncs_ = 0;
};

// The evidence of the calling contract, read from the controller's node (FwNode, or any type
// with the same plant_reached(k), reached_since_ns(), last_part_ns(), sample_pending() and
// newest_sample()).
template <class Node>
LockstepEvidence lockstep_evidence(const Node& node, const LockstepDriver& d) {
  LockstepEvidence ev;
  ev.sample_pending = node.sample_pending();
  ev.reached_next = node.plant_reached(d.awaited_sample());
  ev.reached_since_ns = node.reached_since_ns();
  ev.last_part_ns = node.last_part_ns();
  ev.newest_valid = node.newest_sample().valid;
  ev.newest_time_s = node.newest_sample().time_s;
  return ev;
}

// What the caller's control cycle tells the driver (cycle_done's arguments).
struct LockstepCycle {
  int64_t end_ns = 0;          // wall time at the end of the cycle (the SimStep's send time)
  bool sample_accepted = false;  // the cycle had a sample whose time the controller accepted
  double sample_time_s = 0.0;    // that sample's time
};

enum class LockstepIteration : uint8_t {
  Waited,   // no control cycle this time (perhaps a re-sent SimStep or an idle cycle)
  Stepped,  // a control cycle ran and SimStep(step_index()) was sent after it
  Stopped,  // a control cycle ran and the duration is reached: no SimStep (the caller stops)
  Aborted,  // run_cycle returned false (the caller stops, e.g. the configuration differs)
};

// One iteration of the calling contract above, after the receive, at now_ns (the ONE place
// that sequence is written; tether-fw and the socket-free rig tests call it):
//   a = d.poll(now_ns, ev); a.send_step -> send_step(); a.idle_cycle -> idle_cycle();
//   a.run_cycle -> run_cycle(LockstepCycle&) (false: Aborted), then d.cycle_done(...):
//   Stop -> Stopped, else send_step() -> Stepped.
// send_step() sends SimStep(d.step_index(), dt); idle_cycle() runs a dt = 0 control cycle;
// run_cycle(c) takes the input, runs the control cycle with dt and fills c.
template <class SendStep, class IdleCycle, class RunCycle>
LockstepIteration lockstep_iteration(LockstepDriver& d, int64_t now_ns, const LockstepEvidence& ev,
                                     SendStep&& send_step, IdleCycle&& idle_cycle, RunCycle&& run_cycle) {
  const LockstepActions a = d.poll(now_ns, ev);
  if (a.send_step) send_step();
  if (a.idle_cycle) idle_cycle();
  if (!a.run_cycle) return LockstepIteration::Waited;
  LockstepCycle c;
  if (!run_cycle(c)) return LockstepIteration::Aborted;
  if (d.cycle_done(c.end_ns, c.sample_accepted, c.sample_time_s) == LockstepDriver::AfterCycle::Stop)
    return LockstepIteration::Stopped;
  send_step();
  return LockstepIteration::Stepped;
}

// When to send the controller status frames. Real time: every cycle. Lockstep runs thousands
// of cycles per wall second: at most every kLockstepPeriodNs of wall time there, and always when
// the mode or the fault flags changed since the previous cycle.
class StatusPacer {
 public:
  static constexpr int64_t kLockstepPeriodNs = 10'000'000;
  explicit StatusPacer(bool lockstep) : lockstep_(lockstep) {}
  // One control cycle's output; true when its status is to be sent.
  bool due(int64_t now_ns, Mode mode, uint16_t fault_flags);

 private:
  bool lockstep_;
  bool sent_any_ = false;
  int64_t last_sent_ns_ = 0;
  Mode prev_mode_ = Mode::Boot;
  uint16_t prev_flags_ = 0;
};

}  // namespace tether::fw
