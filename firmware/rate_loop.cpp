#include "firmware/rate_loop.hpp"

#include "common/realtime.hpp"

#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace tether::fw {

DeadlineAdvance advance_deadline(int64_t deadline_ns, int64_t period_ns, int64_t now_ns) {
  DeadlineAdvance r{deadline_ns + period_ns, 0};
  if (period_ns <= 0) return r;
  const int64_t late = now_ns - deadline_ns;
  if (late <= period_ns) return r;
  const int64_t periods = (late + period_ns - 1) / period_ns;  // ceil(late / period)
  r.missed = static_cast<uint64_t>(periods - 1);
  r.next_deadline_ns = deadline_ns + periods * period_ns;
  return r;
}

SlipSplit split_slips(int64_t deadline_ns, int64_t period_ns, int64_t wake_ns, int64_t end_ns) {
  const uint64_t total = advance_deadline(deadline_ns, period_ns, end_ns).missed;
  const uint64_t woke = advance_deadline(deadline_ns, period_ns, std::min(wake_ns, end_ns)).missed;
  return SlipSplit{woke, total - woke};
}

WakePlan plan_wake(int64_t deadline_ns, int64_t spin_ns, int64_t now_ns) {
  if (spin_ns <= 0 || now_ns >= deadline_ns) return WakePlan{deadline_ns, true, 0};
  const int64_t until = deadline_ns - spin_ns;
  return WakePlan{until, until > now_ns, std::min(spin_ns, deadline_ns - now_ns)};
}

int64_t choose_spin_ns(int64_t period_ns, bool rt, int64_t spin_flag_us, int64_t rt_spin_us) {
  if (spin_flag_us >= 0) return spin_flag_us * 1000;
  if (!rt || rt_spin_us <= 0) return 0;
  return period_ns >= kSpinPeriodFactor * rt_spin_us * 1000 ? rt_spin_us * 1000 : 0;
}

void note_spin(LoopStats& s, int64_t deadline_ns, int64_t slept_ns, int64_t end_ns) {
  if (slept_ns >= deadline_ns) {
    ++s.spins_late;
    return;
  }
  ++s.spins_early;
  s.spin_ns_total += std::max<int64_t>(0, end_ns - slept_ns);
}

int64_t loop_period_ns(double control_period_s, double time_scale) {
  if (!std::isfinite(control_period_s) || !std::isfinite(time_scale) || control_period_s <= 0 ||
      time_scale <= 0) {
    return 0;
  }
  const double ns = control_period_s / time_scale * 1e9;
  if (!(ns >= 1e3) || ns > 1e15) return 0;
  return static_cast<int64_t>(std::llround(ns));
}

void LatencyHistogram::add(int64_t ns) {
  if (ns < 0) ns = 0;
  size_t bin = static_cast<size_t>(ns / 1000);
  if (bin >= kBins) bin = kBins - 1;
  ++bins_[bin];
  ++count_;
  if (ns > max_ns_) max_ns_ = ns;
}

int64_t LatencyHistogram::quantile_ns(double q) const {
  if (count_ == 0) return 0;
  if (q < 0) q = 0;
  if (q > 1) q = 1;
  const auto rank = static_cast<uint64_t>(std::ceil(q * static_cast<double>(count_)));
  uint64_t acc = 0;
  for (size_t i = 0; i < kBins; ++i) {
    acc += bins_[i];
    if (acc >= rank && acc > 0) {
      return i == kBins - 1 ? max_ns_ : static_cast<int64_t>((i + 1) * 1000);
    }
  }
  return max_ns_;
}

void note_wake(LoopStats& s, int64_t start_ns, int64_t deadline_ns, int64_t period_ns, int64_t wake_ns) {
  const int64_t latency = wake_ns - deadline_ns;
  s.wake_latency.add(latency);
  if (latency > s.worst_wake_latency_ns) s.worst_wake_latency_ns = latency;
  if (period_ns <= 0 || latency < period_ns) return;
  if (s.late_wakeups < LoopStats::kLateLog) s.late_log[s.late_wakeups] = LateWake{deadline_ns - start_ns, latency};
  ++s.late_wakeups;
}

namespace {
inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  _mm_pause();
#elif defined(__aarch64__)
  asm volatile("yield" ::: "memory");
#endif
}
}  // namespace

void RateLoop::start() {
  start_ns_ = monotonic_now_ns();
  deadline_ns_ = start_ns_ + period_ns_;
  in_cycle_ = false;
}

uint64_t RateLoop::wait_next(const std::atomic<bool>* stop) {
  uint64_t periods = 1;
  if (in_cycle_) {
    const int64_t now = monotonic_now_ns();
    const int64_t exec = now - wake_ns_;
    stats_.last_exec_ns = exec;
    stats_.exec_time.add(exec);
    if (exec > stats_.worst_exec_ns) stats_.worst_exec_ns = exec;
    const DeadlineAdvance a = advance_deadline(deadline_ns_, period_ns_, now);
    stats_.slips += a.missed;
    const SlipSplit split = split_slips(deadline_ns_, period_ns_, wake_ns_, now);
    stats_.slips_late_wake += split.by_wake;
    stats_.slips_overrun += split.by_exec;
    periods = 1 + a.missed;
    deadline_ns_ = a.next_deadline_ns;
  }
  const WakePlan plan =
      spin_ns_ > 0 ? plan_wake(deadline_ns_, spin_ns_, monotonic_now_ns()) : WakePlan{deadline_ns_, true, 0};
  if (plan.sleep) {
    const timespec ts = to_timespec(plan.sleep_until_ns);
    for (;;) {
      const int rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
      if (rc == 0) break;
      if (rc != EINTR) break;
      if (stop != nullptr && stop->load(std::memory_order_relaxed)) return 0;
    }
  }
  wake_ns_ = monotonic_now_ns();
  if (spin_ns_ > 0) {
    const int64_t slept = wake_ns_;
    if (plan.sleep) stats_.sleep_latency.add(slept - plan.sleep_until_ns);
    while (wake_ns_ < deadline_ns_) {
      cpu_relax();
      wake_ns_ = monotonic_now_ns();
    }
    note_spin(stats_, deadline_ns_, slept, wake_ns_);
  }
  note_wake(stats_, start_ns_, deadline_ns_, period_ns_, wake_ns_);
  ++stats_.cycles;
  in_cycle_ = true;
  return periods;
}

bool apply_realtime(int priority, std::string& warning, int cpu) {
  RealtimeRequest r;
  r.cpu = cpu;
  r.lock_memory = true;
  r.fifo_priority = priority;
  const RealtimeResult res = tether::apply_realtime(r);
  warning = res.warning;
  return res.warning.empty();
}

}  // namespace tether::fw
