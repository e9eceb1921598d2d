// Real-time setup of a process's loop thread, the usual recipe of real-time rigs (the Linux
// real-time wiki's "HOWTO build a simple RT application"; cyclictest does the same):
//   1. pin the calling thread to one CPU (--cpu N): sched_setaffinity of this thread only;
//   2. mlockall(MCL_CURRENT | MCL_FUTURE); malloc keeps freed memory (M_TRIM_THRESHOLD -1) and
//      never uses mmap (M_MMAP_MAX 0); then prefault_stack_bytes of stack and
//      prefault_heap_bytes of heap are touched once, so the loop takes no page fault;
//   3. SCHED_FIFO at `priority` for the calling thread only, and its timer slack 1 ns
//      (PR_SET_TIMERSLACK; the SCHED_OTHER default lets a sleep end up to 50 us late);
//   4. with step 2, /dev/cpu_dma_latency held at 0 for the life of the process (PM QoS: the
//      CPUs stay out of deep idle states, whose exit adds to every wake-up; cyclictest does it).
//   5. without SCHED_FIFO (step 3 not asked), fair_slice_ns > 0: the calling thread's EEVDF
//      slice request (sched_setattr, SCHED_OTHER with sched_runtime = fair_slice_ns, Linux >= 6.12;
//      unprivileged; the kernel accepts 100 us .. 100 ms). A waking SCHED_OTHER thread
//      preempts the running one only if its virtual deadline (eligible time + slice / weight) is
//      earlier; with the default slice (0.7 ms x (1 + log2 CPUs)) a thread that slept a period
//      often is not earlier than a CPU-bound task's, and waits for the next scheduler tick
//      (4 ms at HZ=250). A short slice makes its deadline early, so it wakes and preempts (the
//      kernel's PREEMPT_SHORT), still within its fair share (it is not given more CPU).
//      Older kernels ignore sched_runtime for SCHED_OTHER: fair_slice says whether the kernel
//      reports the slice back (sched_getattr).
// A thread that sleeps to deadlines on an idle CPU otherwise pays the idle exit each wake-up.
// Call it from the loop thread AFTER the helper threads (writers, loggers, savers) exist: they
// keep SCHED_OTHER and all CPUs, i.e. they run below every SCHED_FIFO loop thread of the rig
// (tether-fw's control loop at --rt-priority 80 above tether-plant's at 70).
// No step is fatal: what was not permitted is said in `warning` (one line) and the loop runs.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace tether {

struct RealtimeRequest {
  int cpu = -1;          // >= 0: pin the calling thread to this CPU
  bool lock_memory = false;  // step 2
  int fifo_priority = 0;     // 1..99: step 3; 0: keep the scheduler
  std::size_t prefault_stack_bytes = 512 * 1024;
  std::size_t prefault_heap_bytes = 8 * 1024 * 1024;
  int64_t fair_slice_ns = 0;  // > 0 and fifo_priority == 0: step 5
};

// The kernel's range of a SCHED_OTHER slice request (kernel/sched/syscalls.c).
inline constexpr int64_t kFairSliceMinNs = 100'000;
inline constexpr int64_t kFairSliceMaxNs = 100'000'000;

// The rule for a slice request given in us (tether-fw --slice-us, rig_slice_exec SLICE_US):
// 0 (the kernel's default: nothing is set) or kFairSliceMinNs/1000 <= us <= kFairSliceMaxNs/1000,
// i.e. 0 or 100..100000 us. Returns "" for a valid request, else why not (one phrase, for
// "PROGRAM: error: --slice-us V: why").
inline std::string fair_slice_us_error(uint64_t us) {
  if (us == 0) return "";
  if (us < static_cast<uint64_t>(kFairSliceMinNs / 1000)) return "0 or at least 100 (the kernel's minimum)";
  if (us > static_cast<uint64_t>(kFairSliceMaxNs / 1000)) return "at most 100000 (the kernel's maximum)";
  return "";
}

struct RealtimeResult {
  bool pinned = false, locked = false, fifo = false, dma_latency = false, fair_slice = false;
  std::string warning;  // empty when everything requested took effect
};

RealtimeResult apply_realtime(const RealtimeRequest& r);

// Checks a --cpu value: true when `cpu` is one of the CPUs this process may run on; otherwise
// false and `why` says which ones it may use (for "PROGRAM: error: --cpu N: why").
bool check_cpu(long cpu, std::string& why);

// The calling thread's EEVDF slice as the kernel reports it (sched_getattr's sched_runtime for a
// SCHED_OTHER thread, ns), or -1 when it cannot be read.
int64_t current_fair_slice_ns();

// The CPU the calling thread is running on now (-1 if unknown).
int current_cpu();

}  // namespace tether
