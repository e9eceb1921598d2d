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
// prints: {"bus":"unix:pp-123","rounds":20000,"wall_s":...,"round_trips_per_s":...}
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "can/bus/bus.hpp"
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

int64_t now_ns() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return int64_t{t.tv_sec} * 1'000'000'000 + t.tv_nsec;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 3 && argc != 5 && argc != 7) {
    std::fprintf(stderr, "usage: rig_bus_pingpong SPEC ROUNDS [CPU_A CPU_B [RT_A RT_B]]\n");
    return 2;
  }
  long cpu_a = -1, cpu_b = -1, rt_a = 0, rt_b = 0;
  if (argc == 7) {
    char* end = nullptr;
    rt_a = std::strtol(argv[5], &end, 10);
    const bool a_ok = *argv[5] != '\0' && *end == '\0';
    rt_b = std::strtol(argv[6], &end, 10);
    if (!a_ok || *argv[6] == '\0' || *end != '\0' || rt_a < 1 || rt_a > 99 || rt_b < 1 || rt_b > 99) {
      std::fprintf(stderr, "rig_bus_pingpong: error: RT_A and RT_B must be SCHED_FIFO priorities 1..99\n");
      return 2;
    }
  }
  if (argc >= 5) {
    char* end = nullptr;
    cpu_a = std::strtol(argv[3], &end, 10);
    const bool a_ok = *argv[3] != '\0' && *end == '\0';
    cpu_b = std::strtol(argv[4], &end, 10);
    if (!a_ok || *argv[4] == '\0' || *end != '\0' || cpu_a < 0 || cpu_b < 0 || cpu_a >= CPU_SETSIZE ||
        cpu_b >= CPU_SETSIZE) {
      std::fprintf(stderr, "rig_bus_pingpong: error: CPU_A and CPU_B must be CPU numbers\n");
      return 2;
    }
  }
  const std::string spec = argv[1];
  const long rounds = std::strtol(argv[2], nullptr, 10);
  if (rounds <= 0 || rounds > 100000000) {
    std::fprintf(stderr, "rig_bus_pingpong: error: ROUNDS must be in [1, 1e8]\n");
    return 2;
  }
  int ready[2];
  if (pipe(ready) != 0) return 1;
  const pid_t child = fork();
  if (child < 0) return 1;
  if (child == 0) {  // echo
    if (!realtime(cpu_b, rt_b, "echo")) {
      std::fprintf(stderr, "rig_bus_pingpong: error: cannot pin the echo to CPU %ld\n", cpu_b);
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
    for (long i = 0; i < rounds; ++i) {
      if (o.bus->receive(rx, 5'000'000'000) != tether::can::BusStatus::Ok) _exit(3);
      rx.frame.can_id = 0x201;
      if (o.bus->send(rx.frame) != tether::can::BusStatus::Ok) _exit(4);
    }
    _exit(0);
  }
  if (!realtime(cpu_a, rt_a, "sender")) {
    std::fprintf(stderr, "rig_bus_pingpong: error: cannot pin the sender to CPU %ld\n", cpu_a);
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
  const int64_t t0 = now_ns();
  for (long i = 0; i < rounds; ++i) {
    f.data[0] = static_cast<uint8_t>(i);
    if (o.bus->send(f) != tether::can::BusStatus::Ok ||
        o.bus->receive(rx, 5'000'000'000) != tether::can::BusStatus::Ok) {
      std::fprintf(stderr, "rig_bus_pingpong: round %ld failed\n", i);
      kill(child, SIGKILL);
      waitpid(child, nullptr, 0);
      return 1;
    }
  }
  const double wall_s = static_cast<double>(now_ns() - t0) * 1e-9;
  int status = 0;
  waitpid(child, &status, 0);
  std::printf("{\"bus\":\"%s\",\"rounds\":%ld,\"wall_s\":%.4f,\"round_trips_per_s\":%.1f}\n",
              spec.c_str(), rounds, wall_s, static_cast<double>(rounds) / wall_s);
  return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? 0 : 1;
}
