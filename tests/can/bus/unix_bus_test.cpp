// unix:NAME -- single-process checks of the AF_UNIX datagram bus (the multi-process ones are in
// unix_bus_multiprocess_test.cpp).
#include "can/bus/unix_bus.hpp"

#include <fcntl.h>
#include <grp.h>
#include <gtest/gtest.h>
#include <pwd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <optional>
#include <thread>
#include <vector>

#include "tests/can/bus/unix_test_util.hpp"

namespace tether::can {
namespace {

using test::make_frame;

using test::open_unix;
using test::raw_send_to;
using test::raw_socket_at;

TEST(UnixBus, NodesReceiveEachOthersFramesNotTheirOwn) {
  test::TempBusDir d;
  auto a = open_unix(d, "pair"), b = open_unix(d, "pair"), c = open_unix(d, "pair");
  EXPECT_EQ(a->peer_count(), 2u);
  const auto f = make_frame(0x321, {1, 2, 3});
  ASSERT_EQ(a->send(f), BusStatus::Ok);
  ASSERT_EQ(b->send(make_frame(0x322, {4})), BusStatus::Ok);
  RxFrame rx{};
  ASSERT_EQ(b->receive(rx, 1'000'000'000), BusStatus::Ok);
  EXPECT_TRUE(test::same_frame(rx.frame, f));
  ASSERT_EQ(c->receive(rx, 1'000'000'000), BusStatus::Ok);
  EXPECT_TRUE(test::same_frame(rx.frame, f));
  ASSERT_EQ(c->receive(rx, 1'000'000'000), BusStatus::Ok);
  EXPECT_EQ(rx.frame.can_id, 0x322u);
  ASSERT_EQ(a->receive(rx, 1'000'000'000), BusStatus::Ok);
  EXPECT_EQ(rx.frame.can_id, 0x322u);  // a sees b's frame, never its own
  EXPECT_EQ(a->receive(rx, 0), BusStatus::Timeout);
  EXPECT_EQ(b->receive(rx, 0), BusStatus::Timeout);
  EXPECT_EQ(a->name(), "unix:pair");
}

TEST(UnixBus, DatagramsOnTheWireAreExactlyTheSixteenCanFrameBytes) {
  test::TempBusDir d;
  auto a = open_unix(d, "wire");
  const int raw = raw_socket_at(a->bus_directory() + "/listener.sock");
  ASSERT_GE(raw, 0);
  auto f = make_frame(0x1ABCDEF | CAN_EFF_FLAG, {0xDE, 0xAD, 0xBE, 0xEF, 0, 1, 2, 3});
  ASSERT_EQ(a->send(f), BusStatus::Ok);
  unsigned char buf[64];
  const ssize_t n = ::recv(raw, buf, sizeof buf, 0);
  ASSERT_EQ(n, 16);
  ::can_frame w{};
  std::memcpy(&w, buf, 16);
  EXPECT_EQ(std::memcmp(&w, &f, sizeof f), 0);
  ::close(raw);
}

TEST(UnixBus, MalformedDatagramsAreCountedAndSkipped) {
  test::TempBusDir d;
  auto a = open_unix(d, "bad");
  const char shortd[5] = {1, 2, 3, 4, 5};
  char longd[20] = {};
  auto bad_dlc = make_frame(0x10, {});
  bad_dlc.can_dlc = 12;
  ASSERT_TRUE(raw_send_to(a->socket_path(), shortd, sizeof shortd));
  ASSERT_TRUE(raw_send_to(a->socket_path(), longd, sizeof longd));
  ASSERT_TRUE(raw_send_to(a->socket_path(), &bad_dlc, sizeof bad_dlc));
  const auto good = make_frame(0x11, {7});
  ASSERT_TRUE(raw_send_to(a->socket_path(), &good, sizeof good));
  RxFrame rx{};
  ASSERT_EQ(a->receive(rx, 1'000'000'000), BusStatus::Ok);
  EXPECT_TRUE(test::same_frame(rx.frame, good));
  EXPECT_EQ(a->counters().rx_malformed, 3u);
  EXPECT_EQ(a->counters().rx_frames, 1u);
}

TEST(UnixBus, FiltersAreAppliedOnReceive) {
  test::TempBusDir d;
  auto a = open_unix(d, "filt"), b = open_unix(d, "filt");
  const can_filter fl[] = {{0x700 | CAN_INV_FILTER, 0x700}};  // everything outside 7xx
  ASSERT_TRUE(b->set_filters(fl));
  for (canid_t id : {0x701u, 0x123u, 0x7FFu, 0x124u}) a->send(make_frame(id, {}));
  RxFrame rx{};
  ASSERT_EQ(b->receive(rx, 1'000'000'000), BusStatus::Ok);
  EXPECT_EQ(rx.frame.can_id, 0x123u);
  ASSERT_EQ(b->receive(rx, 1'000'000'000), BusStatus::Ok);
  EXPECT_EQ(rx.frame.can_id, 0x124u);
  EXPECT_EQ(b->receive(rx, 0), BusStatus::Timeout);
  EXPECT_EQ(b->counters().rx_filtered, 2u);
}

TEST(UnixBus, TimestampsAreKernelRealtimeAndNonDecreasing) {
  test::TempBusDir d;
  auto a = open_unix(d, "ts"), b = open_unix(d, "ts");
  const int64_t before = test::realtime_ns();
  int64_t last = 0;
  RxFrame rx{};
  for (uint32_t i = 0; i < 200; ++i) {
    ASSERT_EQ(a->send(test::seq_frame(0x10, i)), BusStatus::Ok);
    ASSERT_EQ(b->receive(rx, 1'000'000'000), BusStatus::Ok);
    EXPECT_EQ(test::seq_of(rx.frame), i);
    EXPECT_GE(rx.timestamp_ns, last);
    last = rx.timestamp_ns;
  }
  EXPECT_GE(last, before);
  EXPECT_LE(last, test::realtime_ns());
}

TEST(UnixBus, ANodeThatJoinsLaterGetsTheNextFrame) {
  test::TempBusDir d;
  auto a = open_unix(d, "join");
  EXPECT_EQ(a->peer_count(), 0u);
  EXPECT_EQ(a->send(make_frame(0x1, {})), BusStatus::Ok);  // nobody listening: fine, as on vcan
  auto b = open_unix(d, "join");
  ASSERT_EQ(a->send(make_frame(0x2, {})), BusStatus::Ok);
  RxFrame rx{};
  ASSERT_EQ(b->receive(rx, 1'000'000'000), BusStatus::Ok);
  EXPECT_EQ(rx.frame.can_id, 0x2u);
  EXPECT_EQ(a->peer_count(), 1u);
}

TEST(UnixBus, TheSendPathRescansTheFolderOnlyWhenItChanged) {
  test::TempBusDir d;
  auto a = open_unix(d, "quiet"), b = open_unix(d, "quiet");
  ASSERT_TRUE(a->watches_folder()) << "inotify not available (fs.inotify.max_user_instances?)";
  ASSERT_EQ(a->send(make_frame(0x1, {})), BusStatus::Ok);
  const uint64_t before = a->rescans();
  RxFrame rx{};
  const int64_t t0 = test::monotonic_ns();
  while (test::monotonic_ns() - t0 < 1'200'000'000) {  // longer than the old once-a-second rescan
    ASSERT_EQ(a->send(make_frame(0x2, {})), BusStatus::Ok);
    while (b->receive(rx, 0) == BusStatus::Ok) {
    }
    ::usleep(2000);
  }
  EXPECT_EQ(a->rescans(), before);
  // A socket that appears without touching .members is seen at the next check all the same.
  const int raw = raw_socket_at(a->bus_directory() + "/4242-0-00000000.sock");
  ASSERT_GE(raw, 0);
  ::usleep(2 * kUnixBusMembershipCheckNs / 1000);
  const auto f = make_frame(0x3, {3});
  ASSERT_EQ(a->send(f), BusStatus::Ok);
  EXPECT_GT(a->rescans(), before);
  unsigned char buf[64];
  EXPECT_EQ(::recv(raw, buf, sizeof buf, MSG_DONTWAIT), 16);
  ::close(raw);
}

TEST(UnixBus, ANodeThatLeavesIsRemovedAndItsSocketFileDeleted) {
  test::TempBusDir d;
  auto a = open_unix(d, "leave");
  auto b = open_unix(d, "leave");
  EXPECT_EQ(a->peer_count(), 1u);
  EXPECT_EQ(d.socket_files("leave"), 2u);
  b.reset();
  EXPECT_EQ(d.socket_files("leave"), 1u);
  EXPECT_EQ(a->peer_count(), 0u);
  EXPECT_EQ(a->counters().peers_pruned, 0u);  // it left cleanly
}

TEST(UnixBus, StaleSocketFileOfADeadNodeIsPruned) {
  test::TempBusDir d;
  auto a = open_unix(d, "stale");
  const std::string stale = a->bus_directory() + "/99999-0-deadbeef.sock";
  const int fd = raw_socket_at(stale);  // bound, then closed without unlink: like a crash
  ASSERT_GE(fd, 0);
  ::close(fd);
  EXPECT_EQ(a->peer_count(), 0u);  // connect() refused -> pruned
  EXPECT_EQ(a->counters().peers_pruned, 1u);
  struct stat st {};
  EXPECT_NE(::stat(stale.c_str(), &st), 0);
}

TEST(UnixBus, APeerThatDiesAfterJoiningIsPrunedOnSend) {
  test::TempBusDir d;
  auto a = open_unix(d, "dies");
  const std::string path = a->bus_directory() + "/88888-0-0000cafe.sock";
  const int fd = raw_socket_at(path);
  ASSERT_GE(fd, 0);
  EXPECT_EQ(a->peer_count(), 1u);
  ::close(fd);  // dies, the file stays
  EXPECT_EQ(a->send(make_frame(0x5, {})), BusStatus::Ok);
  EXPECT_EQ(a->counters().peers_pruned, 1u);
  EXPECT_EQ(a->peer_count(), 0u);
  struct stat st {};
  EXPECT_NE(::stat(path.c_str(), &st), 0);
}

// What the slow peer's full queue refused is not waited on: it is retained for that peer (the
// Retention rule, unix_bus.hpp) or, past the retain queue, dropped; either way counted. How much
// the queue takes first depends on net.unix.max_dgram_qlen (10 by default, 512 in scripts/test.sh).
TEST(UnixBus, AFullPeerQueueNeverBlocksASendAndWhatItRefusedIsCounted) {
  test::TempBusDir d;
  auto a = open_unix(d, "full"), slow = open_unix(d, "full"), fast = open_unix(d, "full");
  constexpr uint32_t kFrames = 60;
  RxFrame rx{};
  for (uint32_t i = 0; i < kFrames; ++i) {
    ASSERT_EQ(a->send(test::seq_frame(0x10, i)), BusStatus::Ok);
    ASSERT_EQ(fast->receive(rx, 1'000'000'000), BusStatus::Ok);  // the fast one gets all
    EXPECT_EQ(test::seq_of(rx.frame), i);
  }
  uint32_t got = 0;
  while (slow->receive(rx, 0) == BusStatus::Ok) EXPECT_EQ(test::seq_of(rx.frame), got++);
  const auto cap = static_cast<uint32_t>(test::unix_dgram_queue_capacity());
  EXPECT_EQ(got, std::min(cap, kFrames));
  EXPECT_EQ(a->counters().tx_retained + a->counters().tx_peer_dropped, kFrames - got);
  EXPECT_EQ(a->counters().tx_peer_dropped, 0u);  // 60 frames fit the retain queue
  EXPECT_EQ(a->counters().tx_frames, kFrames);
}

TEST(UnixBus, ReceiveHonoursShortLongAndUnlimitedTimeouts) {
  test::TempBusDir d;
  auto a = open_unix(d, "tmo"), b = open_unix(d, "tmo");
  RxFrame rx{};
  EXPECT_EQ(b->receive(rx, 0), BusStatus::Timeout);
  for (int64_t t : {int64_t{5'000'000}, int64_t{30'000'000}, int64_t{120'000'000}}) {
    const int64_t t0 = test::monotonic_ns();
    EXPECT_EQ(b->receive(rx, t), BusStatus::Timeout);
    const int64_t waited = test::monotonic_ns() - t0;
    EXPECT_GE(waited, t);
    EXPECT_LT(waited, t + 1'000'000'000);  // not a speed check: it must not hang
  }
  // A frame arriving during a long wait, and during an unlimited one, ends the wait.
  for (int64_t t : {int64_t{3'000'000'000}, int64_t{-1}}) {
    std::thread th([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(30));
      a->send(make_frame(0x77, {7}));
    });
    ASSERT_EQ(b->receive(rx, t), BusStatus::Ok);
    EXPECT_EQ(rx.frame.can_id, 0x77u);
    th.join();
  }
}

TEST(UnixBus, FilteredFramesDoNotEndAWaitEarly) {
  test::TempBusDir d;
  auto a = open_unix(d, "fwait"), b = open_unix(d, "fwait");
  const can_filter only_200[] = {{0x200, CAN_SFF_MASK}};
  b->set_filters(only_200);
  std::thread th([&] {
    for (int i = 0; i < 5; ++i) a->send(make_frame(0x100, {}));
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    a->send(make_frame(0x200, {}));
  });
  RxFrame rx{};
  ASSERT_EQ(b->receive(rx, 3'000'000'000), BusStatus::Ok);
  EXPECT_EQ(rx.frame.can_id, 0x200u);
  th.join();
  EXPECT_EQ(b->counters().rx_filtered, 5u);
}

TEST(UnixBus, InvalidDlcIsRejectedAndCounted) {
  test::TempBusDir d;
  auto a = open_unix(d, "dlc");
  auto f = make_frame(0x1, {});
  f.can_dlc = 9;
  EXPECT_EQ(a->send(f), BusStatus::Error);
  EXPECT_EQ(a->counters().tx_invalid, 1u);
}

TEST(UnixBus, TooLongSocketPathGivesOneLineError) {
  const std::string deep = "/tmp/" + std::string(90, 'x');
  auto r = open_unix_bus("n", UnixBusOptions{deep});
  EXPECT_FALSE(r.bus);
  EXPECT_NE(r.error.find("too long"), std::string::npos) << r.error;
  EXPECT_EQ(r.error.find('\n'), std::string::npos);
  std::error_code ec;
  std::filesystem::remove_all(deep, ec);
}

TEST(UnixBus, UnwritableDirectoryGivesOneLineError) {
  auto r = open_unix_bus("n", UnixBusOptions{"/proc/no-such-dir"});
  EXPECT_FALSE(r.bus);
  EXPECT_NE(r.error.find("cannot create"), std::string::npos) << r.error;
}


// ---- trust model: private folders, no links, safe .members, sender uids, member limit ----

mode_t mode_of(const std::string& p) {
  struct stat st {};
  return ::lstat(p.c_str(), &st) == 0 ? (st.st_mode & 07777) : 0;
}

std::string read_all(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

void expect_refused(const OpenResult& r, std::string_view why) {
  EXPECT_FALSE(r.bus);
  EXPECT_NE(r.error.find(why), std::string::npos) << r.error;
  EXPECT_EQ(r.error.find('\n'), std::string::npos) << r.error;
}

// Sets (or unsets, nullopt) an environment variable for one scope.
struct ScopedEnv {
  std::string name;
  std::optional<std::string> old;
  ScopedEnv(const char* n, std::optional<std::string> v) : name(n) {
    if (const char* o = std::getenv(n)) old = o;
    if (v)
      ::setenv(n, v->c_str(), 1);
    else
      ::unsetenv(n);
  }
  ~ScopedEnv() {
    if (old)
      ::setenv(name.c_str(), old->c_str(), 1);
    else
      ::unsetenv(name.c_str());
  }
};

std::optional<uid_t> nobody_uid() {
  const passwd* pw = ::getpwnam("nobody");
  if (!pw || pw->pw_uid == ::geteuid()) return std::nullopt;
  return pw->pw_uid;
}

// Runs body in a forked child under uid/gid nobody; returns its exit status (-1: not run).
template <class F>
int run_as_nobody(uid_t nobody, F body) {
  const pid_t pid = ::fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    ::alarm(20);
    if (::setgroups(0, nullptr) != 0 || ::setgid(static_cast<gid_t>(nobody)) != 0 || ::setuid(nobody) != 0)
      ::_exit(90);
    ::_exit(body());
  }
  int st = 0;
  ::waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

TEST(UnixBusTrust, DefaultFolderIsPerUserUnderXdgRuntimeDirOrTmp) {
  ScopedEnv no_override("TETHER_BUS_DIR", std::nullopt);
  const std::string own_tmp = "/tmp/tether-bus-" + std::to_string(::geteuid());
  {
    ScopedEnv no_xdg("XDG_RUNTIME_DIR", std::nullopt);
    EXPECT_EQ(unix_bus_default_directory(), own_tmp);
  }
  test::TempBusDir xdg;  // mkdtemp: 0700, ours
  {
    ScopedEnv e("XDG_RUNTIME_DIR", xdg.path);
    EXPECT_EQ(unix_bus_default_directory(), xdg.path + "/tether-bus");
  }
  ASSERT_EQ(::chmod(xdg.path.c_str(), 0770), 0);
  {
    ScopedEnv e("XDG_RUNTIME_DIR", xdg.path);  // group-writable: not usable
    EXPECT_EQ(unix_bus_default_directory(), own_tmp);
  }
  {
    ScopedEnv e("XDG_RUNTIME_DIR", "relative/dir");
    EXPECT_EQ(unix_bus_default_directory(), own_tmp);
  }
  ScopedEnv o("TETHER_BUS_DIR", "/some/where");
  EXPECT_EQ(unix_bus_default_directory(), "/some/where");
  EXPECT_EQ(unix_bus_directory(true), "/some/where");
}

TEST(UnixBusTrust, FoldersAreCreatedPrivate) {
  test::TempBusDir d;
  const std::string parent = d.path + "/fresh";
  {
    const mode_t old = ::umask(0);  // the modes must not depend on the umask
    auto r = open_unix_bus("priv", UnixBusOptions{parent});
    ::umask(old);
    ASSERT_TRUE(r.bus) << r.error;
  }
  EXPECT_EQ(mode_of(parent), 0700u);
  EXPECT_EQ(mode_of(parent + "/priv"), 0700u);
  EXPECT_EQ(mode_of(parent + "/priv/.members"), 0600u);
}

TEST(UnixBusTrust, GroupOrWorldWritableFoldersAreRefused) {
  test::TempBusDir d;
  for (const mode_t m : {mode_t{0770}, mode_t{0777}, mode_t{01777}, mode_t{0720}, mode_t{0702}}) {
    ASSERT_EQ(::chmod(d.path.c_str(), m), 0);
    expect_refused(open_unix_bus("gw", UnixBusOptions{d.path}), "writable by group or others");
  }
  ASSERT_EQ(::chmod(d.path.c_str(), 0755), 0);  // readable by others is fine
  { ASSERT_TRUE(open_unix_bus("gw", UnixBusOptions{d.path}).bus); }
  ASSERT_EQ(::chmod((d.path + "/gw").c_str(), 0777), 0);  // the per-bus folder too
  expect_refused(open_unix_bus("gw", UnixBusOptions{d.path}), "writable by group or others");
  // TETHER_BUS_DIR gets the same checks.
  ScopedEnv e("TETHER_BUS_DIR", d.path);
  expect_refused(open_bus("unix:gw"), "writable by group or others");
}

TEST(UnixBusTrust, FoldersOwnedByAnotherUserAreRefused) {
  const auto nobody = nobody_uid();
  if (::geteuid() != 0 || !nobody) GTEST_FAIL() << "cannot run: needs root (chown to nobody)";
  test::TempBusDir d;
  const std::string other = d.path + "/other";
  ASSERT_EQ(::mkdir(other.c_str(), 0700), 0);
  ASSERT_EQ(::chown(other.c_str(), *nobody, static_cast<gid_t>(-1)), 0);
  expect_refused(open_unix_bus("own", UnixBusOptions{other}), "is owned by uid " + std::to_string(*nobody));
  ASSERT_EQ(::mkdir((d.path + "/bus").c_str(), 0700), 0);  // the per-bus folder of another user
  ASSERT_EQ(::chown((d.path + "/bus").c_str(), *nobody, static_cast<gid_t>(-1)), 0);
  expect_refused(open_unix_bus("bus", UnixBusOptions{d.path}), "is owned by uid " + std::to_string(*nobody));
}

TEST(UnixBusTrust, SymlinkedFoldersAreNotFollowed) {
  test::TempBusDir d, real;
  ASSERT_EQ(::symlink(real.path.c_str(), (d.path + "/link").c_str()), 0);
  expect_refused(open_unix_bus("sl", UnixBusOptions{d.path + "/link"}), "symbolic link");
  expect_refused(open_unix_bus("sl", UnixBusOptions{d.path + "/link/"}), "symbolic link");
  ASSERT_EQ(::symlink(real.path.c_str(), (d.path + "/name").c_str()), 0);  // the per-bus folder
  expect_refused(open_unix_bus("name", UnixBusOptions{d.path}), "symbolic link");
  EXPECT_TRUE(std::filesystem::is_empty(real.path));
}

TEST(UnixBusTrust, ASymlinkedMembersFileIsNotFollowedAndItsTargetIsUntouched) {
  test::TempBusDir d, elsewhere;
  const std::string target = elsewhere.path + "/precious";
  { std::ofstream(target) << "precious data"; }
  ASSERT_EQ(::mkdir((d.path + "/m").c_str(), 0700), 0);
  ASSERT_EQ(::symlink(target.c_str(), (d.path + "/m/.members").c_str()), 0);
  expect_refused(open_unix_bus("m", UnixBusOptions{d.path}), "symbolic link");
  EXPECT_EQ(read_all(target), "precious data");
  // A hard link to another file, or something that is not a regular file, is refused as well.
  ASSERT_EQ(::unlink((d.path + "/m/.members").c_str()), 0);
  ASSERT_EQ(::link(target.c_str(), (d.path + "/m/.members").c_str()), 0);
  expect_refused(open_unix_bus("m", UnixBusOptions{d.path}), "hard links");
  EXPECT_EQ(read_all(target), "precious data");
  ASSERT_EQ(::unlink((d.path + "/m/.members").c_str()), 0);
  ASSERT_EQ(::mkfifo((d.path + "/m/.members").c_str(), 0600), 0);
  expect_refused(open_unix_bus("m", UnixBusOptions{d.path}), "not a regular file");
}

TEST(UnixBusTrust, ATruncatedMembersFileNeverCrashesAndIsRewritten) {
  test::TempBusDir d;
  auto a = open_unix(d, "trunc"), b = open_unix(d, "trunc");
  const std::string members = a->bus_directory() + "/.members";
  for (off_t len : {0, 3}) {
    ASSERT_EQ(::truncate(members.c_str(), len), 0);
    ASSERT_EQ(a->send(make_frame(0x10, {1})), BusStatus::Ok);  // was SIGBUS with a mapped file
    RxFrame rx{};
    ASSERT_EQ(b->receive(rx, 1'000'000'000), BusStatus::Ok);
    EXPECT_EQ(rx.frame.can_id, 0x10u);
    EXPECT_EQ(a->peer_count(), 1u);                      // re-reads it at once
    EXPECT_GE(std::filesystem::file_size(members), 8u);  // rewritten
    auto c = open_unix(d, "trunc");  // a truncated file is no obstacle to joining either
    ASSERT_TRUE(c);
    ASSERT_EQ(a->send(make_frame(0x11, {})), BusStatus::Ok);
    ASSERT_EQ(c->receive(rx, 1'000'000'000), BusStatus::Ok);
    EXPECT_EQ(rx.frame.can_id, 0x11u);
    ASSERT_EQ(b->receive(rx, 1'000'000'000), BusStatus::Ok);
  }
  b.reset();
  a.reset();
  ASSERT_EQ(::truncate(members.c_str(), 5), 0);  // truncated while nobody is on the bus
  auto e = open_unix(d, "trunc");
  ASSERT_TRUE(e);
  EXPECT_GE(std::filesystem::file_size(members), 8u);
}

TEST(UnixBusTrust, FramesFromAnotherUidAreDroppedAndCounted) {
  const auto nobody = nobody_uid();
  if (::geteuid() != 0 || !nobody) GTEST_FAIL() << "cannot run: needs root (a sender running as nobody)";
  test::TempBusDir d;
  auto a = open_unix(d, "uid");
  // Let nobody reach the socket of this private bus (as a mistaken chmod would).
  ASSERT_EQ(::chmod(d.path.c_str(), 0711), 0);
  ASSERT_EQ(::chmod(a->bus_directory().c_str(), 0711), 0);
  ASSERT_EQ(::chmod(a->socket_path().c_str(), 0666), 0);
  const auto forged = make_frame(0x110, {0xEE});
  const std::string path = a->socket_path();
  EXPECT_EQ(run_as_nobody(*nobody, [&] { return raw_send_to(path, &forged, sizeof forged) ? 0 : 1; }), 0);
  const auto genuine = make_frame(0x111, {1});
  ASSERT_TRUE(raw_send_to(path, &genuine, sizeof genuine));
  RxFrame rx{};
  ASSERT_EQ(a->receive(rx, 1'000'000'000), BusStatus::Ok);
  EXPECT_EQ(rx.frame.can_id, 0x111u);  // the forged one never came out
  EXPECT_EQ(a->receive(rx, 0), BusStatus::Timeout);
  EXPECT_EQ(a->counters().rx_foreign_uid, 1u);
  EXPECT_EQ(a->counters().rx_frames, 1u);
  EXPECT_EQ(a->counters().rx_malformed, 0u);
}

TEST(UnixBusTrust, ASharedBusIsExplicitAndItsReceiversChooseWhichUidsTheyAccept) {
  const auto nobody = nobody_uid();
  if (::geteuid() != 0 || !nobody) GTEST_FAIL() << "cannot run: needs root (a member running as nobody)";
  test::TempBusDir d;
  ASSERT_EQ(::chmod(d.path.c_str(), 0711), 0);
  const std::string dir = d.path + "/shared";
  UnixBusOptions any{dir};
  any.shared = true;
  UnixBusOptions own_only = any;
  own_only.allowed_uids = {::getuid()};
  auto ra = open_unix_bus("sh", any), ro = open_unix_bus("sh", own_only);
  ASSERT_TRUE(ra.bus) << ra.error;
  ASSERT_TRUE(ro.bus) << ro.error;
  EXPECT_EQ(ra.bus->name(), "unix:sh?shared");
  EXPECT_EQ(mode_of(dir), 01777u);
  EXPECT_EQ(mode_of(dir + "/sh"), 01777u);
  EXPECT_EQ(mode_of(dir + "/sh/.members"), 0666u);
  EXPECT_EQ(mode_of(static_cast<UnixBus*>(ra.bus.get())->socket_path()), 0666u);
  // A private bus refuses the shared folder.
  expect_refused(open_unix_bus("sh", UnixBusOptions{dir}), "writable by group or others");
  const int rc = run_as_nobody(*nobody, [&] {
    UnixBusOptions o{dir};
    o.shared = true;
    auto r = open_unix_bus("sh", o);
    if (!r.bus) return 2;
    return r.bus->send(make_frame(0x120, {7})) == BusStatus::Ok ? 0 : 3;
  });
  ASSERT_EQ(rc, 0);
  RxFrame rx{};
  ASSERT_EQ(ra.bus->receive(rx, 1'000'000'000), BusStatus::Ok);  // any uid accepted
  EXPECT_EQ(rx.frame.can_id, 0x120u);
  EXPECT_EQ(ro.bus->receive(rx, 100'000'000), BusStatus::Timeout);  // own uid only: dropped
  EXPECT_EQ(ro.bus->counters().rx_foreign_uid, 1u);
  EXPECT_EQ(ra.bus->counters().rx_foreign_uid, 0u);
  // The spec form.
  ScopedEnv e("TETHER_BUS_DIR", dir);
  auto s = open_bus("unix:sh?shared");
  ASSERT_TRUE(s.bus) << s.error;
  EXPECT_EQ(s.bus->name(), "unix:sh?shared");
}

TEST(UnixBusTrust, BadSharedSpecsGiveOneLineErrors) {
  for (std::string_view spec : {"unix:x?", "unix:x?share", "unix:x?shared?shared", "unix:?shared", "mem:x?shared"}) {
    const OpenResult r = open_bus(spec);
    EXPECT_FALSE(r.bus) << spec;
    EXPECT_FALSE(r.error.empty()) << spec;
    EXPECT_EQ(r.error.find('\n'), std::string::npos) << r.error;
  }
}

TEST(UnixBusTrust, TheMemberCountIsBoundedAndExtraSocketsAreIgnoredAndCounted) {
  test::TempBusDir d;
  auto a = open_unix(d, "lim");
  std::vector<int> raw;
  auto plant = [&](std::size_t i) {
    char name[64];
    std::snprintf(name, sizeof name, "/1-%zu-raw.sock", i);
    const int fd = raw_socket_at(a->bus_directory() + name);
    if (fd >= 0) raw.push_back(fd);
    return fd >= 0;
  };
  for (std::size_t i = 0; i + 1 < kUnixBusMaxMembers; ++i) ASSERT_TRUE(plant(i));
  a->refresh_peers();
  EXPECT_EQ(a->peer_count(), kUnixBusMaxMembers - 1);  // 64 members: a and 63 others
  auto r = open_unix_bus("lim", UnixBusOptions{d.path});
  expect_refused(r, "bus is full");
  EXPECT_NE(r.error.find("the limit is " + std::to_string(kUnixBusMaxMembers)), std::string::npos) << r.error;
  ASSERT_TRUE(plant(1000));  // one socket too many, planted behind the limit's back
  a->refresh_peers();
  EXPECT_EQ(a->peer_count(), kUnixBusMaxMembers - 1);
  EXPECT_EQ(a->counters().peers_over_limit, 1u);
  a->refresh_peers();
  EXPECT_EQ(a->counters().peers_over_limit, 1u);  // each ignored file counted once
  for (std::size_t i = 0; i < 2; ++i) {  // two members leave (a crash: the file stays)
    ::close(raw.back());
    raw.pop_back();
  }
  auto b = open_unix_bus("lim", UnixBusOptions{d.path});
  EXPECT_TRUE(b.bus) << b.error;
  for (int fd : raw) ::close(fd);
}

}  // namespace
}  // namespace tether::can
