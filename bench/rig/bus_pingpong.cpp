// Raw ping-pong rate of a project bus between two processes: one classic CAN frame each way,
// through open_bus() (the same transport and code path the rig uses), blocking receive.
// The baseline for the rig's lockstep steps per second (a lockstep step needs at least one
// such round trip, plus the frames and work of both processes).
//
// Both sides wait as the rig's processes do: a blocking recvmmsg() under the socket's receive
// timeout (the bus's TimedReceiver "long wait"; tether-fw's lockstep wait and tether-plant's
// are long waits too), one send() per message.
//
// usage: rig_bus_pingpong SPEC ROUNDS [CPU_A CPU_B [RT_A RT_B]]
//   e.g. rig_bus_pingpong unix:pp-123 20000 0 1 80 70
//   CPU_A CPU_B: pin the sender (parent) to CPU_A and the echo (child) to CPU_B, as
//   scripts/bench-rig.sh pins tether-fw and tether-plant, so the baseline has the same placement.
//   RT_A RT_B: each side applies the rig's --rt recipe (common/realtime.hpp: SCHED_FIFO at that
//   priority, mlockall with pre-faulted memory, timer slack 1 ns, /dev/cpu_dma_latency held at 0),
//   the sender as tether-fw --rt-priority RT_A, the echo as tether-plant --rt-priority RT_B.
//   The PM QoS request matters most: without it an idle CPU halts (in a VM: a halted vCPU that a
//   cross-CPU wake-up must kick), with it the idle CPUs poll, and a cross-CPU round trip costs
//   a fraction (scripts/bench-rig.sh, README "Rig"). chrt -f alone gives FIFO without it.
// The numbers are plain decimal integers (common/cli_number.hpp, DecimalUnsigned, then a range);
// anything else: one line "rig_bus_pingpong: error: ..." and exit 2.
// prints: {"bus":"unix:pp-123","rounds":20000,"wall_s":...,"round_trips_per_s":...}
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "can/bus/bus.hpp"
#include "common/cli_error.hpp"
#include "common/clock.hpp"
#include "common/cli_number.hpp"
#include "common/realtime.hpp"

namespace {
bool pin(long cpu) {
  if (cpu < 0) return true;
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(static_cast<int>(cpu), &set);
  return sched_setaffinity(0, sizeof set, &set) == 0;
}

// The rig's --rt recipe on this side (prio 0: none). False with the warning on stderr.
bool realtime(long cpu, long prio, const char* side) {
  if (prio <= 0) return pin(cpu);
  tether::RealtimeRequest r;
  r.cpu = static_cast<int>(cpu);
  r.lock_memory = true;
  r.fifo_priority = static_cast<int>(prio);
  const tether::RealtimeResult res = tether::apply_realtime(r);
  if (!res.warning.empty()) std::fprintf(stderr, "rig_bus_pingpong: warning: %s: --rt: %s\n", side, res.warning.c_str());
  return cpu < 0 || res.pinned;
}

}  // namespace

int main(int argc, char** argv) {
  constexpr const char* kProgram = "rig_bus_pingpong";
  CLI::App app{"raw ping-pong rate of a project bus between two processes", kProgram};
  std::string spec;
  uint64_t rounds = 0, cpu_a = 0, cpu_b = 0, rt_a = 0, rt_b = 0;
  app.add_option("SPEC", spec, "bus spec (e.g. unix:pp-123)")->required();
  app.add_option("ROUNDS", rounds, "round trips")->required()->check(tether::cli::DecimalUnsigned())->check(CLI::Range(uint64_t{1}, uint64_t{100000000}));
  auto* oa = app.add_option("CPU_A", cpu_a, "the sender's CPU")->check(tether::cli::DecimalUnsigned())->check(CLI::Range(uint64_t{0}, uint64_t{CPU_SETSIZE - 1}));
  auto* ob = app.add_option("CPU_B", cpu_b, "the echo's CPU")->check(tether::cli::DecimalUnsigned())->check(CLI::Range(uint64_t{0}, uint64_t{CPU_SETSIZE - 1}));
  auto* ra = app.add_option("RT_A", rt_a, "the sender's SCHED_FIFO priority (the --rt recipe)")->check(tether::cli::DecimalUnsigned())->check(CLI::Range(uint64_t{1}, uint64_t{99}));
  auto* rb = app.add_option("RT_B", rt_b, "the echo's SCHED_FIFO priority")->check(tether::cli::DecimalUnsigned())->check(CLI::Range(uint64_t{1}, uint64_t{99}));
  if (const int rc = tether::cli::parse_or_exit_code(app, argc, argv, kProgram); rc >= 0) return rc;
  if (oa->count() != ob->count() || ra->count() != rb->count()) {
    return tether::cli::usage_error(kProgram, "give CPU_A with CPU_B and RT_A with RT_B (usage: SPEC ROUNDS [CPU_A CPU_B [RT_A RT_B]])");
  }
  const bool pinned = oa->count() > 0;
  const long cpu_sender = pinned ? static_cast<long>(cpu_a) : -1, cpu_echo = pinned ? static_cast<long>(cpu_b) : -1;
  const long prio_sender = static_cast<long>(rt_a), prio_echo = static_cast<long>(rt_b);
  int ready[2];
  if (pipe(ready) != 0) return 1;
  const pid_t child = fork();
  if (child < 0) return 1;
  if (child == 0) {  // echo
    if (!realtime(cpu_echo, prio_echo, "echo")) {
      std::fprintf(stderr, "rig_bus_pingpong: error: cannot pin the echo to CPU %ld\n", cpu_echo);
      _exit(2);
    }
    auto o = tether::can::open_bus(spec);
    if (!o.bus) {
      std::fprintf(stderr, "rig_bus_pingpong: error: %s\n", o.error.c_str());
      _exit(1);
    }
    char c = 'r';
    if (write(ready[1], &c, 1) != 1) _exit(1);
    tether::can::RxFrame rx{};
    for (uint64_t i = 0; i < rounds; ++i) {
      if (o.bus->receive(rx, 5'000'000'000) != tether::can::BusStatus::Ok) _exit(3);
      rx.frame.can_id = 0x201;
      if (o.bus->send(rx.frame) != tether::can::BusStatus::Ok) _exit(4);
    }
    _exit(0);
  }
  if (!realtime(cpu_sender, prio_sender, "sender")) {
    std::fprintf(stderr, "rig_bus_pingpong: error: cannot pin the sender to CPU %ld\n", cpu_sender);
    kill(child, SIGKILL);
    return 2;
  }
  auto o = tether::can::open_bus(spec);
  if (!o.bus) {
    std::fprintf(stderr, "rig_bus_pingpong: error: %s\n", o.error.c_str());
    kill(child, SIGKILL);
    return 1;
  }
  char c = 0;
  if (read(ready[0], &c, 1) != 1) return 1;
  usleep(20000);  // the child's socket is registered on the bus
  ::can_frame f{};
  f.can_id = 0x200;
  f.len = 8;
  tether::can::RxFrame rx{};
  const int64_t t0 = tether::monotonic_ns();
  for (uint64_t i = 0; i < rounds; ++i) {
    f.data[0] = static_cast<uint8_t>(i);
    if (o.bus->send(f) != tether::can::BusStatus::Ok ||
        o.bus->receive(rx, 5'000'000'000) != tether::can::BusStatus::Ok) {
      std::fprintf(stderr, "rig_bus_pingpong: error: round %llu failed\n", static_cast<unsigned long long>(i));
      kill(child, SIGKILL);
      waitpid(child, nullptr, 0);
      return 1;
    }
  }
  const double wall_s = static_cast<double>(tether::monotonic_ns() - t0) * 1e-9;
  int status = 0;
  waitpid(child, &status, 0);
  std::printf("{\"bus\":\"%s\",\"rounds\":%llu,\"wall_s\":%.4f,\"round_trips_per_s\":%.1f}\n",
              spec.c_str(), static_cast<unsigned long long>(rounds), wall_s, static_cast<double>(rounds) / wall_s);
  return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? 0 : 1;
}
