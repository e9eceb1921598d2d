// Bus::send_batch / receive_batch: the unix bus (sendmmsg per peer, recvmmsg) against the
// one-frame calls it must behave like, and the default loops of the other backends (mem:).
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <thread>
#include <vector>

#include "can/bus/mem_bus.hpp"
#include "can/bus/unix_bus.hpp"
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

std::vector<::can_frame> seq_frames(canid_t id, uint32_t n) {
  std::vector<::can_frame> v;
  for (uint32_t i = 0; i < n; ++i) v.push_back(test::seq_frame(id, i));
  return v;
}

TEST(BusBatch, UnixSendBatchDeliversEveryFrameInOrderToEveryPeer) {
  test::TempBusDir d;
  auto a = open_unix(d, "b1"), b = open_unix(d, "b1"), c = open_unix(d, "b1");
  const uint32_t n = std::min<uint32_t>(9, static_cast<uint32_t>(test::unix_dgram_queue_capacity()));
  const auto frames = seq_frames(0x123, n);
  std::vector<BusStatus> st(n, BusStatus::Error);
  EXPECT_EQ(a->send_batch(frames, st), 0u);
  for (BusStatus s : st) EXPECT_EQ(s, BusStatus::Ok);
  EXPECT_EQ(a->counters().tx_frames, n);
  EXPECT_EQ(a->counters().tx_peer_dropped, 0u);
  for (UnixBus* rx : {b.get(), c.get()}) {
    RxFrame f{};
    for (uint32_t i = 0; i < n; ++i) {
      ASSERT_EQ(rx->receive(f, 1'000'000'000), BusStatus::Ok);
      EXPECT_EQ(f.frame.can_id, 0x123u);
      EXPECT_EQ(test::seq_of(f.frame), i);
    }
    EXPECT_EQ(rx->receive(f, 0), BusStatus::Timeout);
  }
}

TEST(BusBatch, UnixBatchDatagramsAreStillTheSixteenCanFrameBytesEach) {
  test::TempBusDir d;
  auto a = open_unix(d, "b2");
  const int raw = raw_socket_at(a->bus_directory() + "/listener.sock");
  ASSERT_GE(raw, 0);
  a->refresh_peers();
  const std::array<::can_frame, 3> frames{make_frame(0x1, {1}), make_frame(0x2, {2, 2}), make_frame(0x3, {})};
  std::array<BusStatus, 3> st{};
  ASSERT_EQ(a->send_batch(frames, st), 0u);
  for (const auto& f : frames) {
    unsigned char buf[64];
    ASSERT_EQ(::recv(raw, buf, sizeof buf, 0), 16);
    EXPECT_EQ(std::memcmp(buf, &f, 16), 0);
  }
  ::close(raw);
}

TEST(BusBatch, AnInvalidFrameInABatchIsRejectedAndTheRestAreSent) {
  test::TempBusDir d;
  auto a = open_unix(d, "b3"), b = open_unix(d, "b3");
  auto bad = make_frame(0x5, {});
  bad.can_dlc = 9;
  const std::array<::can_frame, 3> frames{make_frame(0x4, {4}), bad, make_frame(0x6, {6})};
  std::array<BusStatus, 3> st{};
  EXPECT_EQ(a->send_batch(frames, st), 1u);
  EXPECT_EQ(st[0], BusStatus::Ok);
  EXPECT_EQ(st[1], BusStatus::Error);
  EXPECT_EQ(st[2], BusStatus::Ok);
  EXPECT_EQ(a->counters().tx_invalid, 1u);
  EXPECT_EQ(a->counters().tx_frames, 2u);
  std::array<RxFrame, 8> out{};
  std::size_t n = 0;
  EXPECT_EQ(b->receive_batch(out, n, 1'000'000'000), BusStatus::Timeout);
  ASSERT_EQ(n, 2u);
  EXPECT_EQ(out[0].frame.can_id, 0x4u);
  EXPECT_EQ(out[1].frame.can_id, 0x6u);
}

TEST(BusBatch, ReceiveBatchTakesWhatIsPendingAndSaysTimeoutWhenDrainedOkWhenFull) {
  test::TempBusDir d;
  auto a = open_unix(d, "b4"), b = open_unix(d, "b4");
  const uint32_t n = std::min<uint32_t>(7, static_cast<uint32_t>(test::unix_dgram_queue_capacity()));
  for (const auto& f : seq_frames(0x10, n)) ASSERT_EQ(a->send(f), BusStatus::Ok);
  std::array<RxFrame, 3> small{};
  std::size_t got = 0;
  EXPECT_EQ(b->receive_batch(small, got, 0), BusStatus::Ok);  // full: more may be pending
  ASSERT_EQ(got, 3u);
  for (uint32_t i = 0; i < 3; ++i) EXPECT_EQ(test::seq_of(small[i].frame), i);
  std::array<RxFrame, 32> big{};
  EXPECT_EQ(b->receive_batch(big, got, 0), BusStatus::Timeout);  // drained
  ASSERT_EQ(got, n - 3);
  for (uint32_t i = 0; i < got; ++i) EXPECT_EQ(test::seq_of(big[i].frame), i + 3);
  EXPECT_GT(big[0].timestamp_ns, 0);
  EXPECT_EQ(b->receive_batch(big, got, 0), BusStatus::Timeout);
  EXPECT_EQ(got, 0u);
  EXPECT_EQ(b->counters().rx_frames, n);
}

TEST(BusBatch, ReceiveBatchWaitsAtMostItsTimeoutAndFilteredOrMalformedFramesDoNotEndTheWait) {
  test::TempBusDir d;
  auto a = open_unix(d, "b5"), b = open_unix(d, "b5");
  std::array<RxFrame, 4> out{};
  std::size_t n = 0;
  for (int64_t t : {int64_t{5'000'000}, int64_t{40'000'000}}) {
    const int64_t t0 = test::monotonic_ns();
    EXPECT_EQ(b->receive_batch(out, n, t), BusStatus::Timeout);
    EXPECT_EQ(n, 0u);
    EXPECT_GE(test::monotonic_ns() - t0, t);
  }
  const can_filter only_200[] = {{0x200, CAN_SFF_MASK}};
  b->set_filters(only_200);
  std::thread th([&] {
    for (int i = 0; i < 3; ++i) a->send(make_frame(0x100, {}));
    const char junk[5] = {1, 2, 3, 4, 5};
    raw_send_to(b->socket_path(), junk, sizeof junk);
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    a->send(make_frame(0x200, {2}));
  });
  for (int64_t t : {int64_t{3'000'000'000}}) {
    EXPECT_EQ(b->receive_batch(out, n, t), BusStatus::Timeout);
    ASSERT_EQ(n, 1u);
    EXPECT_EQ(out[0].frame.can_id, 0x200u);
  }
  th.join();
  EXPECT_EQ(b->counters().rx_filtered, 3u);
  EXPECT_EQ(b->counters().rx_malformed, 1u);
  // Unlimited wait, ended by a frame.
  std::thread th2([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    a->send(make_frame(0x200, {3}));
  });
  EXPECT_EQ(b->receive_batch(out, n, -1), BusStatus::Timeout);
  ASSERT_EQ(n, 1u);
  EXPECT_EQ(out[0].frame.data[0], 3);
  th2.join();
}

TEST(BusBatch, ABatchToAFullPeerDropsFrameByFrameForThatPeerOnlyAndNeverBlocks) {
  test::TempBusDir d;
  auto a = open_unix(d, "b6"), slow = open_unix(d, "b6"), fast = open_unix(d, "b6");
  const auto cap = static_cast<uint32_t>(test::unix_dgram_queue_capacity());
  const uint32_t per_batch = 5, batches = cap / per_batch + 3;
  RxFrame rx{};
  uint32_t seq = 0;
  for (uint32_t k = 0; k < batches; ++k) {
    std::vector<::can_frame> v;
    for (uint32_t i = 0; i < per_batch; ++i) v.push_back(test::seq_frame(0x10, seq++));
    std::vector<BusStatus> st(per_batch);
    EXPECT_EQ(a->send_batch(v, st), 0u);  // a peer's full queue is not a failed send
    for (uint32_t i = 0; i < per_batch; ++i) {
      ASSERT_EQ(fast->receive(rx, 1'000'000'000), BusStatus::Ok);
      EXPECT_EQ(test::seq_of(rx.frame), seq - per_batch + i);
    }
  }
  // More than the queue holds (max_dgram_qlen + 1, or fewer when its memory limit comes
  // first): the slow peer keeps the first ones, in order, and every other frame is a counted drop.
  uint32_t got = 0;
  while (slow->receive(rx, 0) == BusStatus::Ok) EXPECT_EQ(test::seq_of(rx.frame), got++);
  EXPECT_GT(got, 0u);
  EXPECT_LE(got, cap);
  EXPECT_LT(got, seq);
  EXPECT_EQ(a->counters().tx_peer_dropped, seq - got);
  EXPECT_EQ(a->counters().tx_frames, seq);
}

TEST(BusBatch, ADeadPeerInABatchIsPrunedAndTheOthersStillGetEveryFrame) {
  test::TempBusDir d;
  auto a = open_unix(d, "b7"), b = open_unix(d, "b7");
  const std::string path = a->bus_directory() + "/88888-0-0000cafe.sock";
  const int fd = raw_socket_at(path);
  ASSERT_GE(fd, 0);
  EXPECT_EQ(a->peer_count(), 2u);
  ::close(fd);  // dies, the file stays
  const auto frames = seq_frames(0x20, 4);
  std::array<BusStatus, 4> st{};
  EXPECT_EQ(a->send_batch(frames, st), 0u);
  RxFrame rx{};
  for (uint32_t i = 0; i < 4; ++i) {
    ASSERT_EQ(b->receive(rx, 1'000'000'000), BusStatus::Ok);
    EXPECT_EQ(test::seq_of(rx.frame), i);
  }
  EXPECT_EQ(a->counters().peers_pruned, 1u);
  EXPECT_EQ(a->peer_count(), 1u);
}

TEST(BusBatch, TheDefaultLoopsOfOtherBackendsKeepTheSameContract) {
  auto ra = open_bus("mem:batch-default"), rb = open_bus("mem:batch-default");
  ASSERT_TRUE(ra.bus && rb.bus);
  auto bad = make_frame(0x5, {});
  bad.can_dlc = 9;
  const std::array<::can_frame, 4> frames{make_frame(0x1, {}), bad, make_frame(0x2, {}), make_frame(0x3, {})};
  std::array<BusStatus, 4> st{};
  EXPECT_EQ(ra.bus->send_batch(frames, st), 1u);
  EXPECT_EQ(st[1], BusStatus::Error);
  std::array<RxFrame, 2> out{};
  std::size_t n = 0;
  EXPECT_EQ(rb.bus->receive_batch(out, n, 0), BusStatus::Ok);
  ASSERT_EQ(n, 2u);
  EXPECT_EQ(out[1].frame.can_id, 0x2u);
  EXPECT_EQ(rb.bus->receive_batch(out, n, 0), BusStatus::Timeout);
  ASSERT_EQ(n, 1u);
  EXPECT_EQ(out[0].frame.can_id, 0x3u);
}

}  // namespace
}  // namespace tether::can
