// A stall detector that says when: one thread sleeps to absolute deadlines every PERIOD_US on
// CLOCK_MONOTONIC, LOOPS times (as cyclictest -i PERIOD_US -l LOOPS does: the next deadline is
// the last one plus the period, however late the wake-up), and keeps every wake-up at least one
// period late with its deadline's CLOCK_MONOTONIC time. scripts/bench-rig.sh runs it beside
// tether-fw in each jitter block and sets tether-fw's late wake-ups (its JSON summary:
// loop_start_mono_ns + late_wakeups_first) beside these one by one: a late wake-up of tether-fw
// whose interval [deadline, wake-up] overlaps one of the detector's was the machine's (both
// threads were held at once: steal, a hypervisor exit, an interrupt storm), else the rig's.
//
// usage: rig_stall_detector PERIOD_US LOOPS [CPU [FIFO_PRIO]]
//   CPU: pin the thread there; FIFO_PRIO: the rig's --rt recipe at that priority
//   (common/realtime.hpp: SCHED_FIFO, mlockall, /dev/cpu_dma_latency 0), as cyclictest -a CPU
//   -p PRIO -m. Without them: SCHED_OTHER, unpinned, no PM QoS request (cyclictest --laptop).
// The numbers are plain decimal integers (common/cli_number.hpp); anything else: one line
// "rig_stall_detector: error: ..." and exit 2.
// prints one JSON line: {"period_us":P,"loops":N,"late":K,"max_us":M,"late_first":[[deadline_ns,latency_ns],...]}
// (the first kLog late wake-ups; "late" counts all of them).
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "common/cli_error.hpp"
#include "common/clock.hpp"
#include "common/cli_number.hpp"
#include "common/json.hpp"
#include "common/realtime.hpp"

namespace {
constexpr std::size_t kLog = 4096;

using tether::to_timespec;
}  // namespace

int main(int argc, char** argv) {
  constexpr const char* kProgram = "rig_stall_detector";
  CLI::App app{"a stall detector that records when its late wake-ups happened", kProgram};
  uint64_t period_us = 0, loops = 0, cpu = 0, prio = 0;
  app.add_option("PERIOD_US", period_us, "wake-up period, us")->required()->check(tether::cli::DecimalUnsigned())->check(CLI::Range(uint64_t{10}, uint64_t{10'000'000}));
  app.add_option("LOOPS", loops, "wake-ups")->required()->check(tether::cli::DecimalUnsigned())->check(CLI::Range(uint64_t{1}, uint64_t{100'000'000}));
  auto* oc = app.add_option("CPU", cpu, "pin to this CPU")->check(tether::cli::DecimalUnsigned())->check(CLI::Range(uint64_t{0}, uint64_t{CPU_SETSIZE - 1}));
  app.add_option("FIFO_PRIO", prio, "SCHED_FIFO priority (the --rt recipe)")->check(tether::cli::DecimalUnsigned())->check(CLI::Range(uint64_t{1}, uint64_t{99}))->needs(oc);
  if (const int rc = tether::cli::parse_or_exit_code(app, argc, argv, kProgram); rc >= 0) return rc;
  if (oc->count() > 0) {
    std::string why;
    if (!tether::check_cpu(static_cast<long>(cpu), why)) {
      return tether::cli::usage_error(kProgram, "CPU " + std::to_string(cpu) + ": " + why);
    }
    tether::RealtimeRequest r;
    r.cpu = static_cast<int>(cpu);
    r.lock_memory = prio > 0;
    r.fifo_priority = static_cast<int>(prio);
    const tether::RealtimeResult res = tether::apply_realtime(r);
    if (!res.warning.empty()) std::fprintf(stderr, "%s: warning: %s\n", kProgram, res.warning.c_str());
  }
  const auto period_ns = static_cast<int64_t>(period_us) * 1000;
  std::vector<std::pair<int64_t, int64_t>> late;
  late.reserve(kLog);  // before the loop: no allocation in it
  uint64_t n_late = 0;
  int64_t max_ns = 0;
  int64_t deadline = tether::monotonic_ns() + period_ns;
  for (uint64_t i = 0; i < loops; ++i) {
    const timespec ts = to_timespec(deadline);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    const int64_t lat = tether::monotonic_ns() - deadline;
    max_ns = std::max(max_ns, lat);
    if (lat >= period_ns) {
      if (late.size() < kLog) late.emplace_back(deadline, lat);
      ++n_late;
    }
    deadline += period_ns;
  }
  tether::Json first = tether::Json::array();
  for (const auto& [d, l] : late) first.push_back(tether::Json::array({d, l}));
  const tether::Json j = {{"period_us", period_us}, {"loops", loops}, {"late", n_late},
                          {"max_us", static_cast<double>(max_ns) / 1e3}, {"late_first", first}};
  if (!tether::write_json_line(stdout, j)) {
    std::fprintf(stderr, "%s: error: stdout: the summary could not be written\n", kProgram);
    return 1;
  }
  return 0;
}
