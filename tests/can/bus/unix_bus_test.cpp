// unix:NAME -- single-process checks of the AF_UNIX datagram bus (the multi-process ones are in
// unix_bus_multiprocess_test.cpp).
#include "can/bus/unix_bus.hpp"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstring>
#include <thread>

#include "tests/can/bus/test_util.hpp"

namespace tether::can {
namespace {

using test::make_frame;

std::unique_ptr<UnixBus> open_unix(const test::TempBusDir& d, std::string_view name) {
  auto r = open_unix_bus(name, UnixBusOptions{d.path});
  EXPECT_TRUE(r.bus) << r.error;
  return std::unique_ptr<UnixBus>(static_cast<UnixBus*>(r.bus.release()));
}

int raw_socket_at(const std::string& path) {
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
  if (fd >= 0 && ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

bool raw_send_to(const std::string& path, const void* p, std::size_t n) {
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
  const bool ok = ::sendto(fd, p, n, 0, reinterpret_cast<sockaddr*>(&a), sizeof a) == static_cast<ssize_t>(n);
  ::close(fd);
  return ok;
}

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

TEST(UnixBus, AFullPeerQueueIsADropForThatPeerNeverABlockedSend) {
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
  EXPECT_EQ(a->counters().tx_peer_dropped, kFrames - got);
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

}  // namespace
}  // namespace tether::can
