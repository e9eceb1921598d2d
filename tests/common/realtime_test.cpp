// common/realtime: --cpu validation, pinning of the calling thread only, memory locking and
// SCHED_FIFO (each either takes effect or is reported in the warning, never silently).
#include "common/realtime.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>

#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <thread>

namespace tether {
namespace {

cpu_set_t own_cpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  EXPECT_EQ(sched_getaffinity(0, sizeof set, &set), 0);
  return set;
}

int first_cpu(const cpu_set_t& set) {
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &set)) return c;
  return -1;
}

TEST(Realtime, CheckCpuAcceptsTheProcesssCpusAndNamesThemOtherwise) {
  const cpu_set_t set = own_cpus();
  std::string why;
  EXPECT_TRUE(check_cpu(first_cpu(set), why)) << why;
  for (long bad : {-1L, static_cast<long>(CPU_SETSIZE), 100000L}) {
    EXPECT_FALSE(check_cpu(bad, why)) << bad;
    EXPECT_NE(why.find(std::to_string(first_cpu(set))), std::string::npos) << why;
    EXPECT_EQ(why.find('\n'), std::string::npos);
  }
}

TEST(Realtime, PinningAppliesToTheCallingThreadOnly) {
  const cpu_set_t before = own_cpus();
  int cpu = -1;
  for (int c = CPU_SETSIZE - 1; c >= 0; --c)
    if (CPU_ISSET(c, &before)) {
      cpu = c;  // the last allowed CPU: a change is visible on any multi-CPU machine
      break;
    }
  ASSERT_GE(cpu, 0);
  RealtimeResult res;
  cpu_set_t inside;
  int ran_on = -2;
  std::thread t([&] {
    RealtimeRequest r;
    r.cpu = cpu;
    res = apply_realtime(r);
    CPU_ZERO(&inside);
    pthread_getaffinity_np(pthread_self(), sizeof inside, &inside);
    ran_on = current_cpu();
  });
  t.join();
  EXPECT_TRUE(res.pinned) << res.warning;
  EXPECT_TRUE(res.warning.empty()) << res.warning;
  EXPECT_FALSE(res.locked);  // not asked for
  EXPECT_FALSE(res.fifo);
  EXPECT_EQ(CPU_COUNT(&inside), 1);
  EXPECT_TRUE(CPU_ISSET(cpu, &inside));
  EXPECT_EQ(ran_on, cpu);
  const cpu_set_t after = own_cpus();  // this thread: untouched
  EXPECT_TRUE(CPU_EQUAL(&before, &after));
}

// Root (or CAP_SYS_NICE / CAP_IPC_LOCK with limits) gets FIFO and locked memory; anyone else a
// warning naming what was refused. Either way the result says exactly what took effect.
// The SCHED_OTHER slice request (step 5) is the calling thread's only, clamped to the kernel's
// 100 us minimum; on a kernel that ignores it (before 6.12) the result says so.
TEST(Realtime, FairSliceRequestAppliesToTheCallingThreadOrIsReported) {
  const int64_t before = current_fair_slice_ns();
  RealtimeResult res, low;
  int64_t got = -2, got_low = -2;
  std::thread t([&] {
    RealtimeRequest r;
    r.fair_slice_ns = 250'000;
    res = apply_realtime(r);
    got = current_fair_slice_ns();
    RealtimeRequest tiny;
    tiny.fair_slice_ns = 1;  // below the kernel's minimum: asked as 100 us
    low = apply_realtime(tiny);
    got_low = current_fair_slice_ns();
  });
  t.join();
  if (res.fair_slice) {
    EXPECT_TRUE(res.warning.empty()) << res.warning;
    EXPECT_EQ(got, 250'000);
    EXPECT_TRUE(low.fair_slice) << low.warning;
    EXPECT_EQ(got_low, kFairSliceMinNs);
  } else {
    EXPECT_NE(res.warning.find("slice request"), std::string::npos) << res.warning;
  }
  EXPECT_EQ(current_fair_slice_ns(), before);  // the test's own thread keeps its slice
}

// The one rule for a slice given in us (tether-fw --slice-us, rig_slice_exec SLICE_US): 0 or
// 100..100000, the kernel's range; anything else is refused with a reason naming the bound.
TEST(Realtime, FairSliceUsRuleIsZeroOrTheKernelsRange) {
  for (uint64_t ok : {0ull, 100ull, 101ull, 250ull, 99'999ull, 100'000ull}) {
    EXPECT_EQ(fair_slice_us_error(ok), "") << ok;
  }
  for (uint64_t low : {1ull, 50ull, 99ull}) {
    EXPECT_EQ(fair_slice_us_error(low), "0 or at least 100 (the kernel's minimum)") << low;
  }
  for (uint64_t high : {100'001ull, 1'000'000ull, ~0ull}) {
    EXPECT_EQ(fair_slice_us_error(high), "at most 100000 (the kernel's maximum)") << high;
  }
}

TEST(Realtime, FifoAndMemoryLockEitherTakeEffectOrAreReported) {
  RealtimeResult res;
  int policy = -1;
  sched_param sp{};
  int slack = -1;
  std::thread t([&] {
    RealtimeRequest r;
    r.lock_memory = true;
    r.fifo_priority = 10;
    r.prefault_heap_bytes = 1 << 20;
    res = apply_realtime(r);
    pthread_getschedparam(pthread_self(), &policy, &sp);
    slack = prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0);
  });
  t.join();
  if (res.fifo) {
    EXPECT_EQ(policy, SCHED_FIFO);
    EXPECT_EQ(sp.sched_priority, 10);
  } else {
    EXPECT_EQ(policy, SCHED_OTHER);
    EXPECT_NE(res.warning.find("SCHED_FIFO"), std::string::npos) << res.warning;
  }
  if (res.locked) {
    std::ifstream st("/proc/self/status");
    std::string line, locked;
    while (std::getline(st, line))
      if (line.rfind("VmLck:", 0) == 0) locked = line;
    EXPECT_NE(locked, "") << "no VmLck line";
    EXPECT_EQ(locked.find(" 0 kB"), std::string::npos) << locked;
    munlockall();  // the rest of the test process need not stay locked
  } else {
    EXPECT_NE(res.warning.find("mlockall"), std::string::npos) << res.warning;
  }
  // Always permitted: 1 ns (a SCHED_FIFO thread reads 0 on kernels that ignore slack for RT).
  EXPECT_GE(slack, 0);
  EXPECT_LE(slack, 1);
  EXPECT_NE(prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0), 1);  // the test's own thread: default slack
  if (res.dma_latency) {  // the PM QoS request is held: the aggregated value reads 0
    std::ifstream q("/dev/cpu_dma_latency", std::ios::binary);
    int32_t v = -1;
    q.read(reinterpret_cast<char*>(&v), sizeof v);
    EXPECT_TRUE(q.good());
    EXPECT_EQ(v, 0);
  } else {
    EXPECT_NE(res.warning.find("cpu_dma_latency"), std::string::npos) << res.warning;
  }
  int other = -1;
  sched_param osp{};
  pthread_getschedparam(pthread_self(), &other, &osp);
  EXPECT_EQ(other, SCHED_OTHER);  // the test's own thread kept its scheduler
}

}  // namespace
}  // namespace tether
