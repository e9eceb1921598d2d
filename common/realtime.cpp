#include "common/realtime.hpp"

#include <fcntl.h>
#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>

// AddressSanitizer intercepts mlockall() as a no-op that returns 0 (locking its shadow memory
// would take terabytes): under it, memory is never locked, and apply_realtime says so.
#if defined(__SANITIZE_ADDRESS__)
#define TETHER_MLOCK_IS_NOOP 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define TETHER_MLOCK_IS_NOOP 1
#endif
#endif
#ifdef TETHER_MLOCK_IS_NOOP
constexpr bool kMlockIsNoop = true;
#else
constexpr bool kMlockIsNoop = false;
#endif

namespace tether {
namespace {

// struct sched_attr of sched_setattr(2) (glibc 2.36 has no wrapper; the kernel accepts this
// size, SCHED_ATTR_SIZE_VER1).
struct SchedAttr {
  uint32_t size;
  uint32_t sched_policy;
  uint64_t sched_flags;
  int32_t sched_nice;
  uint32_t sched_priority;
  uint64_t sched_runtime;
  uint64_t sched_deadline;
  uint64_t sched_period;
  uint32_t sched_util_min;
  uint32_t sched_util_max;
};

bool get_attr(SchedAttr& a) {
  a = SchedAttr{};
  return syscall(SYS_sched_getattr, 0, &a, sizeof a, 0) == 0;
}

[[gnu::noinline]] void touch_stack(std::size_t bytes) {
  constexpr std::size_t kChunk = 16 * 1024;
  volatile unsigned char buf[kChunk];
  for (std::size_t i = 0; i < kChunk; i += 4096) buf[i] = 0;
  if (bytes > kChunk) touch_stack(bytes - kChunk);
  buf[kChunk - 1] = buf[0];  // live after the call: no tail call, every frame is touched
}

std::string allowed_list(const cpu_set_t& set) {
  std::string s;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (!CPU_ISSET(c, &set)) continue;
    if (!s.empty()) s += ' ';
    s += std::to_string(c);
  }
  return s.empty() ? "none" : s;
}

}  // namespace

bool check_cpu(long cpu, std::string& why) {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) != 0) {
    why = std::string("cannot read this process's CPUs: ") + std::strerror(errno);
    return false;
  }
  if (cpu < 0 || cpu >= CPU_SETSIZE || !CPU_ISSET(static_cast<int>(cpu), &set)) {
    why = "not one of the CPUs this process may use (" + allowed_list(set) + ")";
    return false;
  }
  return true;
}

int current_cpu() { return sched_getcpu(); }

int64_t current_fair_slice_ns() {
  SchedAttr a{};
  if (!get_attr(a) || a.sched_policy != SCHED_OTHER) return -1;
  return static_cast<int64_t>(a.sched_runtime);
}

RealtimeResult apply_realtime(const RealtimeRequest& r) {
  RealtimeResult res;
  auto warn = [&res](const std::string& w) { res.warning += (res.warning.empty() ? "" : "; ") + w; };
  if (r.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(r.cpu, &set);
    const int rc = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    if (rc == 0) {
      res.pinned = true;
    } else {
      warn("pinning to CPU " + std::to_string(r.cpu) + " failed (" + std::strerror(rc) + ")");
    }
  }
  if (r.lock_memory) {
    if (kMlockIsNoop) {
      warn("mlockall is a no-op under AddressSanitizer: memory may be paged");
    } else if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      res.locked = true;
    } else {
      warn(std::string("mlockall failed (") + std::strerror(errno) + "): memory may be paged");
    }
    static int qos_fd = -1;  // open until the process exits: closing it ends the request
    if (qos_fd < 0) {
      const int fd = ::open("/dev/cpu_dma_latency", O_WRONLY | O_CLOEXEC);
      const int32_t zero = 0;
      if (fd >= 0 && ::write(fd, &zero, sizeof zero) == static_cast<ssize_t>(sizeof zero)) {
        qos_fd = fd;
      } else {
        if (fd >= 0) ::close(fd);
        warn(std::string("/dev/cpu_dma_latency not set (") + std::strerror(errno) + "): deep idle states stay allowed");
      }
    }
    res.dma_latency = qos_fd >= 0;
    mallopt(M_TRIM_THRESHOLD, -1);
    mallopt(M_MMAP_MAX, 0);
    touch_stack(r.prefault_stack_bytes);
    if (r.prefault_heap_bytes > 0) {
      auto* p = static_cast<volatile unsigned char*>(std::malloc(r.prefault_heap_bytes));
      if (p != nullptr) {
        for (std::size_t i = 0; i < r.prefault_heap_bytes; i += 4096) p[i] = 0;
        std::free(const_cast<unsigned char*>(p));
      }
    }
  }
  if (r.fifo_priority > 0) {
    prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);  // this thread's timers expire on time
    sched_param sp{};
    sp.sched_priority = r.fifo_priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (rc == 0) {
      res.fifo = true;
    } else {
      warn("SCHED_FIFO priority " + std::to_string(r.fifo_priority) + " not permitted (" + std::strerror(rc) +
           "): running with the default scheduler (needs root or CAP_SYS_NICE / rtprio limit)");
    }
  }
  if (r.fifo_priority <= 0 && r.fair_slice_ns > 0) {
    SchedAttr a{};
    if (!get_attr(a) || a.sched_policy != SCHED_OTHER) {
      warn("slice request skipped: the thread is not SCHED_OTHER");
    } else {
      const int64_t want = std::clamp(r.fair_slice_ns, kFairSliceMinNs, kFairSliceMaxNs);
      a.size = sizeof a;
      a.sched_flags = 0;
      a.sched_runtime = static_cast<uint64_t>(want);
      if (syscall(SYS_sched_setattr, 0, &a, 0) != 0) {
        warn(std::string("slice request of ") + std::to_string(want / 1000) + " us refused (" + std::strerror(errno) + ")");
      } else if (current_fair_slice_ns() != want) {
        warn("slice request of " + std::to_string(want / 1000) + " us ignored (a kernel before 6.12)");
      } else {
        res.fair_slice = true;
      }
    }
  }
  return res;
}

}  // namespace tether
