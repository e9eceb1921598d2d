// Ping-pong round trip between two processes, one 16-byte CAN frame each way:
//   * raw AF_UNIX SOCK_DGRAM sockets, blocking send/recv: the transport's floor;
//   * the project's unix: bus (UnixBus send / receive with timeout);
//   * when vcan0 exists: raw CAN_RAW sockets (floor) and the SocketCAN bus on vcan0.
// Blocks of each transport are interleaved in one run so that both see the same machine load.
// Prints p50 / p99 / max in microseconds and the p99 ratio to the floor (target <= 1.5).
// Under qemu (TCG) the vcan numbers are labelled emulated: they say nothing about hardware.
//
// usage: tether_bench_pingpong [--rounds N] [--blocks B] [--vcan IFNAME|--no-vcan]
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "can/bus/bus.hpp"
#include "can/bus/unix_bus.hpp"
#include "common/clock.hpp"

namespace {

using namespace tether::can;


// One side of a ping-pong link.
struct Endpoint {
  virtual ~Endpoint() = default;
  virtual bool send(const can_frame& f) = 0;
  virtual bool recv(can_frame& f) = 0;  // blocking, up to a few seconds
};

struct RawFd final : Endpoint {
  int fd;
  explicit RawFd(int f) : fd(f) {
    const timeval tv{5, 0};  // a lost peer fails the run instead of hanging it
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  ~RawFd() override { ::close(fd); }
  bool send(const can_frame& f) override { return ::send(fd, &f, sizeof f, 0) == static_cast<ssize_t>(sizeof f); }
  bool recv(can_frame& f) override { return ::recv(fd, &f, sizeof f, 0) == static_cast<ssize_t>(sizeof f); }
};

struct BusEp final : Endpoint {
  std::unique_ptr<Bus> bus;
  explicit BusEp(std::unique_ptr<Bus> b) : bus(std::move(b)) {}
  bool send(const can_frame& f) override { return bus->send(f) == BusStatus::Ok; }
  bool recv(can_frame& f) override {
    RxFrame rx{};
    if (bus->receive(rx, 5'000'000'000) != BusStatus::Ok) return false;
    f = rx.frame;
    return true;
  }
};

struct Link {
  std::string label;
  bool floor;       // the reference for the next non-floor links
  bool emulated;
  // Each side opens its endpoint after fork (the parent side = 0, the child side = 1).
  std::unique_ptr<Endpoint> (*open)(int side, const std::string& arg, canid_t want);
  std::string arg;
  std::vector<double> rtt_us;
};

std::unique_ptr<Endpoint> open_raw_unix(int side, const std::string& dir, canid_t) {
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  auto addr = [&](int s) {
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::snprintf(a.sun_path, sizeof a.sun_path, "%s/raw%d.sock", dir.c_str(), s);
    return a;
  };
  sockaddr_un me = addr(side), peer = addr(1 - side);
  ::unlink(me.sun_path);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&me), sizeof me) != 0) return nullptr;
  for (int i = 0; i < 500; ++i) {  // wait for the other side to bind
    if (::connect(fd, reinterpret_cast<sockaddr*>(&peer), sizeof peer) == 0) return std::make_unique<RawFd>(fd);
    ::usleep(2000);
  }
  return nullptr;
}

std::unique_ptr<Endpoint> open_unix_bus_ep(int, const std::string& dir, canid_t) {
  auto r = open_unix_bus("pingpong", UnixBusOptions{dir});
  if (!r.bus) {
    std::fprintf(stderr, "%s\n", r.error.c_str());
    return nullptr;
  }
  auto* u = static_cast<UnixBus*>(r.bus.get());
  for (int i = 0; i < 500 && u->peer_count() == 0; ++i) ::usleep(2000);
  if (u->peer_count() == 0) return nullptr;
  return std::make_unique<BusEp>(std::move(r.bus));
}

// The CAN links share vcan0: each socket takes only the identifier its partner sends, so
// the traffic of the other link never queues up in it.
std::unique_ptr<Endpoint> open_raw_can(int, const std::string& ifname, canid_t want) {
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) return nullptr;
  const can_filter f{want, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG};
  ::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, &f, sizeof f);
  sockaddr_can a{};
  a.can_family = AF_CAN;
  a.can_ifindex = static_cast<int>(::if_nametoindex(ifname.c_str()));
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return nullptr;
  }
  return std::make_unique<RawFd>(fd);
}

std::unique_ptr<Endpoint> open_can_bus_ep(int, const std::string& ifname, canid_t want) {
  auto r = open_bus(ifname);
  if (!r.bus) {
    std::fprintf(stderr, "%s\n", r.error.c_str());
    return nullptr;
  }
  const can_filter f[] = {{want, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG}};
  r.bus->set_filters(f);
  return std::make_unique<BusEp>(std::move(r.bus));
}

// Link k: side 0 pings with id 0x100+16k and times, side 1 pongs with 0x101+16k.
canid_t ping_id(std::size_t link) { return static_cast<canid_t>(0x100 + 16 * link); }
canid_t my_id(std::size_t link, int side) { return ping_id(link) + static_cast<canid_t>(side); }
canid_t partner_id(std::size_t link, int side) { return ping_id(link) + static_cast<canid_t>(1 - side); }

bool run_block(Endpoint& ep, std::size_t link, int side, int rounds, std::vector<double>* out) {
  can_frame ping{}, in{};
  ping.can_id = my_id(link, side);
  ping.can_dlc = 8;
  const canid_t want = partner_id(link, side);
  for (int i = 0; i < rounds; ++i) {
    std::memcpy(ping.data, &i, sizeof i);
    if (side == 0) {
      const int64_t t0 = tether::monotonic_ns();
      if (!ep.send(ping)) return false;
      do {
        if (!ep.recv(in)) return false;
      } while (in.can_id != want);
      if (out) out->push_back(static_cast<double>(tether::monotonic_ns() - t0) / 1000.0);
    } else {
      do {
        if (!ep.recv(in)) return false;
      } while (in.can_id != want);
      std::memcpy(ping.data, in.data, 8);
      if (!ep.send(ping)) return false;
    }
  }
  return true;
}

double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const auto k = static_cast<std::size_t>(p / 100.0 * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(k, v.size() - 1)];
}

// The vcan VM (scripts/vcan-vm.sh) is qemu: its DMI vendor says so. (These hosts are VMs too,
// but with hardware virtualisation, so only qemu's software emulation is flagged.)
bool under_qemu() {
  std::ifstream f("/sys/class/dmi/id/sys_vendor");
  std::string s;
  std::getline(f, s);
  return s.find("QEMU") != std::string::npos;
}

}  // namespace

int main(int argc, char** argv) {
  int rounds = 20000, blocks = 4;
  std::string vcan = "vcan0";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--rounds" && i + 1 < argc) {
      rounds = std::atoi(argv[++i]);
    } else if (a == "--blocks" && i + 1 < argc) {
      blocks = std::atoi(argv[++i]);
    } else if (a == "--vcan" && i + 1 < argc) {
      vcan = argv[++i];
    } else if (a == "--no-vcan") {
      vcan.clear();
    } else {
      std::fprintf(stderr, "usage: %s [--rounds N] [--blocks B] [--vcan IFNAME|--no-vcan]\n", argv[0]);
      return 2;
    }
  }
  if (rounds < 100 || blocks < 1 || rounds % blocks != 0) {
    std::fprintf(stderr, "pingpong: --rounds must be >= 100 and a multiple of --blocks\n");
    return 2;
  }
  char tmpl[] = "/tmp/pingpong-XXXXXX";
  if (!::mkdtemp(tmpl)) {
    std::perror("mkdtemp");
    return 1;
  }
  const std::string dir = tmpl;
  const bool emulated = under_qemu();
  std::vector<Link> links;
  links.push_back({"raw AF_UNIX dgram (floor)", true, emulated, open_raw_unix, dir, {}});
  links.push_back({"unix: bus (UnixBus)", false, emulated, open_unix_bus_ep, dir, {}});
  std::string vcan_note;
  if (!vcan.empty()) {
    const int probe = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (probe >= 0 && ::if_nametoindex(vcan.c_str()) != 0) {
      links.push_back({"raw CAN_RAW " + vcan + " (floor)", true, emulated, open_raw_can, vcan, {}});
      links.push_back({"SocketCAN bus " + vcan, false, emulated, open_can_bus_ep, vcan, {}});
    } else {
      vcan_note = probe < 0 ? "no CAN in this kernel" : vcan + " absent";
    }
    if (probe >= 0) ::close(probe);
  }

  const pid_t child = ::fork();
  if (child < 0) {
    std::perror("fork");
    return 1;
  }
  const int side = child == 0 ? 1 : 0;
  std::vector<std::unique_ptr<Endpoint>> eps;
  for (std::size_t i = 0; i < links.size(); ++i) {
    const auto& l = links[i];
    eps.push_back(l.open(side, l.arg, partner_id(i, side)));
    if (!eps.back()) {
      std::fprintf(stderr, "pingpong: cannot open %s\n", l.label.c_str());
      if (child == 0) ::_exit(1);
      ::kill(child, SIGKILL);
      ::waitpid(child, nullptr, 0);
      return 1;
    }
  }
  const int per_block = rounds / blocks;
  bool ok = true;
  for (std::size_t i = 0; i < links.size() && ok; ++i) ok = run_block(*eps[i], i, side, 1000, nullptr);  // warm-up
  for (int b = 0; b < blocks && ok; ++b)
    for (std::size_t i = 0; i < links.size() && ok; ++i)
      ok = run_block(*eps[i], i, side, per_block, side == 0 ? &links[i].rtt_us : nullptr);
  eps.clear();
  if (child == 0) ::_exit(ok ? 0 : 1);
  int st = 0;
  ::waitpid(child, &st, 0);
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  if (!ok || !WIFEXITED(st) || WEXITSTATUS(st) != 0) {
    std::fprintf(stderr, "pingpong: a round trip failed\n");
    return 1;
  }

  std::printf("ping-pong round trip, 2 processes, 16-byte CAN frames, %d round trips per transport (%d interleaved blocks)\n",
              rounds, blocks);
  std::printf("%-34s %8s %9s %9s %9s %11s %11s\n", "transport", "rounds", "p50_us", "p99_us", "max_us", "p50/floor",
              "p99/floor");
  double floor_p50 = 0, floor_p99 = 0;
  bool target_met = true;
  for (const auto& l : links) {
    const double p50 = pct(l.rtt_us, 50), p99 = pct(l.rtt_us, 99), mx = pct(l.rtt_us, 100);
    char ratio[32] = "-", ratio50[32] = "-";
    if (l.floor) {
      floor_p50 = p50;
      floor_p99 = p99;
    } else if (floor_p99 > 0) {
      std::snprintf(ratio50, sizeof ratio50, "%.2fx", p50 / floor_p50);
      std::snprintf(ratio, sizeof ratio, "%.2fx", p99 / floor_p99);
      if (!l.emulated && p99 / floor_p99 > 1.5) target_met = false;
    }
    std::printf("%-34s %8zu %9.1f %9.1f %9.1f %11s %11s%s\n", l.label.c_str(), l.rtt_us.size(), p50, p99, mx, ratio50,
                ratio,
                l.emulated ? "  (emulated: qemu TCG)" : "");
  }
  if (!vcan_note.empty()) std::printf("vcan: not measured (%s)\n", vcan_note.c_str());
  if (emulated)
    std::printf("target p99 <= 1.5x floor: not evaluated (emulated machine)\n");
  else
    std::printf("target p99 <= 1.5x floor: %s\n", target_met ? "met" : "NOT met");
  return 0;
}
