// unix:NAME between real processes (fork): broadcast to every other member, a stopped member
// does not block the others, a killed member is pruned.
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <string>
#include <vector>

#include "can/bus/unix_bus.hpp"
#include "tests/can/bus/test_util.hpp"

namespace tether::can {
namespace {

constexpr canid_t kBaseId = 0x100;

// A forked member. The parent talks to it through two pipes: one-byte commands down, text
// lines up. The child never returns into gtest: it _exit()s with 0 on success.
struct Child {
  pid_t pid = -1;
  int cmd_w = -1, rep_r = -1;

  void command(char c) const { [[maybe_unused]] auto n = ::write(cmd_w, &c, 1); }
  // Reads one line (without '\n'); empty string on timeout or EOF.
  std::string line(int timeout_ms = 20000) const {
    std::string s;
    char ch;
    for (;;) {
      pollfd p{rep_r, POLLIN, 0};
      if (::poll(&p, 1, timeout_ms) != 1) return s;
      if (::read(rep_r, &ch, 1) != 1) return s;
      if (ch == '\n') return s;
      s.push_back(ch);
    }
  }
  // Exit status, or -1 if it did not exit in time (then it is killed).
  int wait_exit(int timeout_ms = 20000) {
    for (int waited = 0; waited < timeout_ms; waited += 10) {
      int st = 0;
      if (::waitpid(pid, &st, WNOHANG) == pid) {
        pid = -1;
        return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      }
      ::usleep(10000);
    }
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    pid = -1;
    return -1;
  }
  ~Child() {
    if (pid > 0) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
    if (cmd_w >= 0) ::close(cmd_w);
    if (rep_r >= 0) ::close(rep_r);
  }
};

struct ChildIo {
  int cmd_r, rep_w;
  char wait_command() const {
    char c = 0;
    return ::read(cmd_r, &c, 1) == 1 ? c : 0;
  }
  void report(const std::string& s) const {
    const std::string l = s + "\n";
    [[maybe_unused]] auto n = ::write(rep_w, l.data(), l.size());
  }
};

template <class F>
void spawn(Child& c, F body) {
  int cmd[2], rep[2];
  ASSERT_EQ(::pipe(cmd), 0);
  ASSERT_EQ(::pipe(rep), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::close(cmd[1]);
    ::close(rep[0]);
    ::alarm(30);  // a hung child dies instead of hanging the test
    const int rc = body(ChildIo{cmd[0], rep[1]});
    ::_exit(rc);
  }
  ::close(cmd[0]);
  ::close(rep[1]);
  c.pid = pid;
  c.cmd_w = cmd[1];
  c.rep_r = rep[0];
}

// Lockstep exchange: in round r every active node sends (its id, r) once, then waits until it
// has round r from every other active node. Checks: never its own id, per-sender order,
// nothing missing, timestamps non-decreasing. Returns "" or a failure description.
std::string lockstep(Bus& bus, int self, const std::vector<int>& active, uint32_t rounds, uint32_t first_round) {
  std::vector<uint32_t> next(16, first_round);
  int64_t last_ts = 0;
  for (uint32_t r = first_round; r < first_round + rounds; ++r) {
    if (bus.send(test::seq_frame(kBaseId + static_cast<canid_t>(self), r)) != BusStatus::Ok)
      return "send failed: " + std::string(bus.last_error());
    for (;;) {
      bool all = true;
      for (int p : active)
        if (p != self && next[static_cast<std::size_t>(p)] <= r) all = false;
      if (all) break;
      RxFrame rx{};
      const BusStatus st = bus.receive(rx, 5'000'000'000);
      if (st != BusStatus::Ok) return "receive in round " + std::to_string(r) + ": " + to_string(st);
      const int from = static_cast<int>(rx.frame.can_id) - static_cast<int>(kBaseId);
      if (from == self) return "received its own frame";
      if (from < 0 || from >= 16) return "unexpected id " + std::to_string(rx.frame.can_id);
      const uint32_t seq = test::seq_of(rx.frame);
      if (seq != next[static_cast<std::size_t>(from)])
        return "from node " + std::to_string(from) + " got round " + std::to_string(seq) + ", expected " +
               std::to_string(next[static_cast<std::size_t>(from)]);
      ++next[static_cast<std::size_t>(from)];
      if (rx.timestamp_ns < last_ts) return "timestamp went backwards";
      last_ts = rx.timestamp_ns;
    }
  }
  return "";
}

std::unique_ptr<UnixBus> open_member(const std::string& dir, const char* name) {
  auto r = open_unix_bus(name, UnixBusOptions{dir});
  if (!r.bus) {
    std::fprintf(stderr, "child: %s\n", r.error.c_str());
    return nullptr;
  }
  return std::unique_ptr<UnixBus>(static_cast<UnixBus*>(r.bus.release()));
}

TEST(UnixBusProcesses, FourProcessesEachReceiveEveryOtherNodesFramesNotTheirOwn) {
  test::TempBusDir d;
  constexpr int kNodes = 4;
  constexpr uint32_t kRounds = 300;
  const std::vector<int> active{0, 1, 2, 3};
  Child kids[kNodes];
  for (int i = 0; i < kNodes; ++i)
    spawn(kids[i], [&, i](ChildIo io) {
      auto bus = open_member(d.path, "bcast");
      if (!bus) return 2;
      io.report("ready");
      if (io.wait_command() != 'g') return 3;
      const std::string err = lockstep(*bus, i, active, kRounds, 0);
      const auto& c = bus->counters();
      io.report(err.empty() ? "ok rx=" + std::to_string(c.rx_frames) + " tx=" + std::to_string(c.tx_frames) +
                                  " dropped=" + std::to_string(c.tx_peer_dropped)
                            : "FAIL " + err);
      return err.empty() ? 0 : 1;
    });
  for (auto& k : kids) ASSERT_EQ(k.line(), "ready");
  EXPECT_EQ(d.socket_files("bcast"), static_cast<std::size_t>(kNodes));
  for (auto& k : kids) k.command('g');
  const std::string expect = "ok rx=" + std::to_string((kNodes - 1) * kRounds) + " tx=" + std::to_string(kRounds) +
                             " dropped=0";
  for (auto& k : kids) EXPECT_EQ(k.line(), expect);
  for (auto& k : kids) EXPECT_EQ(k.wait_exit(), 0);
  EXPECT_EQ(d.socket_files("bcast"), 0u);  // members remove their sockets on exit
}

TEST(UnixBusProcesses, StoppedMemberDoesNotBlockOthersAndAKilledOneIsPruned) {
  test::TempBusDir d;
  constexpr uint32_t kRounds = 300;
  const std::vector<int> active{0, 1};
  Child a, b, sleeper;
  auto worker = [&](int self) {
    return [&, self](ChildIo io) {
      auto bus = open_member(d.path, "stop");
      if (!bus) return 2;
      io.report("ready");
      if (io.wait_command() != 'g') return 3;
      std::string err = lockstep(*bus, self, active, kRounds, 0);  // sleeper is SIGSTOPped
      io.report(err.empty() ? "dropped=" + std::to_string(bus->counters().tx_peer_dropped) + " retained=" +
                                  std::to_string(bus->retained())
                            : "FAIL " + err);
      if (!err.empty()) return 1;
      if (io.wait_command() != 'h') return 3;
      err = lockstep(*bus, self, active, 100, kRounds);  // sleeper is dead now
      io.report(err.empty() ? "pruned=" + std::to_string(bus->counters().peers_pruned) +
                                  " peers=" + std::to_string(bus->peer_count())
                            : "FAIL " + err);
      if (io.wait_command() != 'q') return 3;  // stay a member until the parent has looked
      return err.empty() ? 0 : 1;
    };
  };
  spawn(a, worker(0));
  spawn(b, worker(1));
  spawn(sleeper, [&](ChildIo io) {
    auto bus = open_member(d.path, "stop");
    if (!bus) return 2;
    io.report("ready");
    if (io.wait_command() != 'd') return 3;
    uint64_t n = 0;
    RxFrame rx{};
    while (bus->receive(rx, 200'000'000) == BusStatus::Ok) ++n;
    io.report("received=" + std::to_string(n));
    io.wait_command();  // until killed
    return 0;
  });
  for (Child* k : {&a, &b, &sleeper}) ASSERT_EQ(k->line(), "ready");
  ASSERT_EQ(::kill(sleeper.pid, SIGSTOP), 0);
  a.command('g');
  b.command('g');
  const std::string ra = a.line(), rb = b.line();
  ASSERT_EQ(ra.rfind("dropped=", 0), 0u) << ra;
  ASSERT_EQ(rb.rfind("dropped=", 0), 0u) << rb;
  const uint64_t dropped = std::stoull(ra.substr(8)) + std::stoull(rb.substr(8));
  const uint64_t retained = std::stoull(ra.substr(ra.find("retained=") + 9)) +
                            std::stoull(rb.substr(rb.find("retained=") + 9));
  // Resume the sleeper: what it received plus what the others kept for it (they send it only on
  // their next bus call, which comes after its death) and counted as dropped is every frame
  // they sent.
  ASSERT_EQ(::kill(sleeper.pid, SIGCONT), 0);
  sleeper.command('d');
  const std::string rs = sleeper.line();
  ASSERT_EQ(rs.rfind("received=", 0), 0u) << rs;
  const uint64_t received = std::stoull(rs.substr(9));
  EXPECT_GT(retained, 0u);
  EXPECT_EQ(dropped, 0u);  // 2 * kRounds frames are far fewer than the senders can retain
  EXPECT_EQ(received + retained + dropped, 2 * kRounds);
  EXPECT_LE(received, static_cast<uint64_t>(test::unix_dgram_queue_capacity()));
  // Kill it: the file stays behind until a sender notices.
  ::kill(sleeper.pid, SIGKILL);
  EXPECT_EQ(sleeper.wait_exit(), 128 + SIGKILL);
  EXPECT_EQ(d.socket_files("stop"), 3u);
  a.command('h');
  b.command('h');
  // Each survivor ends with one peer; at least one of them pruned the dead member (the other
  // may instead have seen its file vanish, which is not a prune of its own).
  const std::string pa = a.line(), pb = b.line();
  ASSERT_EQ(pa.rfind("pruned=", 0), 0u) << pa;
  ASSERT_EQ(pb.rfind("pruned=", 0), 0u) << pb;
  EXPECT_NE(pa.find(" peers=1"), std::string::npos) << pa;
  EXPECT_NE(pb.find(" peers=1"), std::string::npos) << pb;
  const uint64_t pruned = std::stoull(pa.substr(7)) + std::stoull(pb.substr(7));
  EXPECT_GE(pruned, 1u);
  EXPECT_LE(pruned, 2u);
  EXPECT_EQ(d.socket_files("stop"), 2u);  // the dead member's file is gone
  a.command('q');
  b.command('q');
  EXPECT_EQ(a.wait_exit(), 0);
  EXPECT_EQ(b.wait_exit(), 0);
  EXPECT_EQ(d.socket_files("stop"), 0u);
}

}  // namespace
}  // namespace tether::can
