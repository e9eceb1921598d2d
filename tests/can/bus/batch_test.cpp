// Bus::send_batch / receive_batch: the unix bus (one batch datagram per peer and burst, recvmmsg)
// against the one-frame calls it must behave like, the batch datagram's layout and its checks,
// and the default loops of the other backends (mem:).
#include <poll.h>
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
#include "tests/can/bus/unix_test_util.hpp"

namespace tether::can {
namespace {

using test::make_frame;
using test::open_unix;
using test::raw_send_to;
using test::raw_socket_at;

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

TEST(BusBatch, AUnixBatchIsOneDatagramWithTheDocumentedLayout) {
  test::TempBusDir d;
  auto a = open_unix(d, "b2");
  const int raw = raw_socket_at(a->bus_directory() + "/listener.sock");
  ASSERT_GE(raw, 0);
  a->refresh_peers();
  std::array<::can_frame, 3> frames{make_frame(0x1, {1}), make_frame(0x2, {2, 2}),
                                    make_frame(0x1ABCDEF | CAN_EFF_FLAG, {})};
  frames[0].__pad = 0x55;  // reserved bytes are zeroed on the wire
  std::array<BusStatus, 3> st{};
  ASSERT_EQ(a->send_batch(frames, st), 0u);
  unsigned char buf[1024];
  ASSERT_EQ(::recv(raw, buf, sizeof buf, MSG_DONTWAIT), static_cast<ssize_t>(8 + 3 * 16));
  EXPECT_EQ(::recv(raw, buf + 512, 16, MSG_DONTWAIT), -1);  // one datagram for the burst
  uint32_t magic = 0;
  uint16_t count = 0, reserved = 1;
  std::memcpy(&magic, buf, 4);
  std::memcpy(&count, buf + 4, 2);
  std::memcpy(&reserved, buf + 6, 2);
  EXPECT_EQ(std::memcmp(buf, "TCB1", 4), 0);
  EXPECT_EQ(magic, kUnixBusBatchMagic);
  EXPECT_EQ(count, 3u);
  EXPECT_EQ(reserved, 0u);
  frames[0].__pad = 0;
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(std::memcmp(buf + 8 + 16 * i, &frames[i], 16), 0) << i;
  // A batch with one valid frame is an ordinary 16-byte datagram.
  auto bad = make_frame(0x9, {});
  bad.can_dlc = 9;
  const std::array<::can_frame, 2> one_valid{bad, make_frame(0x7, {7})};
  std::array<BusStatus, 2> st2{};
  EXPECT_EQ(a->send_batch(one_valid, st2), 1u);
  ASSERT_EQ(::recv(raw, buf, sizeof buf, MSG_DONTWAIT), 16);
  EXPECT_EQ(std::memcmp(buf, &one_valid[1], 16), 0);
  ::close(raw);
}

TEST(BusBatch, MoreFramesThanOneDatagramHoldsAreSplitInOrder) {
  test::TempBusDir d;
  auto a = open_unix(d, "b2s"), b = open_unix(d, "b2s");
  const uint32_t n = 2 * kUnixBusMaxFramesPerDatagram + 1;
  const auto frames = seq_frames(0x40, n);
  std::vector<BusStatus> st(n);
  EXPECT_EQ(a->send_batch(frames, st), 0u);
  std::vector<RxFrame> out(n + 5);
  std::size_t got = 0;
  EXPECT_EQ(b->receive_batch(out, got, 1'000'000'000), BusStatus::Timeout);
  ASSERT_EQ(got, n);
  for (uint32_t i = 0; i < n; ++i) EXPECT_EQ(test::seq_of(out[i].frame), i);
  EXPECT_EQ(b->counters().rx_frames, n);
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

TEST(BusBatch, ABatchToAFullPeerIsKeptForThatPeerOnlyAndNeverBlocks) {
  test::TempBusDir d;
  auto a = open_unix(d, "b6"), slow = open_unix(d, "b6"), fast = open_unix(d, "b6");
  const auto cap = static_cast<uint32_t>(test::unix_dgram_queue_capacity());  // datagrams
  const uint32_t per_batch = 5, batches = cap + 3;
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
  // More datagrams than the queue holds (max_dgram_qlen + 1, or fewer when a memory limit comes
  // first): the slow peer has the first whole bursts, in order; the rest is kept for it alone.
  uint32_t got = 0;
  while (slow->receive(rx, 0) == BusStatus::Ok) EXPECT_EQ(test::seq_of(rx.frame), got++);
  EXPECT_GT(got, 0u);
  EXPECT_EQ(got % per_batch, 0u);
  EXPECT_LE(got, cap * per_batch);
  EXPECT_LT(got, seq);
  EXPECT_EQ(a->counters().tx_peer_dropped, 0u);
  EXPECT_EQ(a->counters().tx_retained, seq - got);
  EXPECT_EQ(a->retained(), seq - got);
  EXPECT_EQ(a->counters().tx_frames, seq);
  // The slow peer reads again: the next call re-sends what it refused, in order, before newer
  // frames; the fast peer gets only the newer frame (it refused nothing).
  const auto newer = test::seq_frame(0x10, seq);
  EXPECT_EQ(a->send(newer), BusStatus::Ok);
  while (got < seq + 1) {
    a->flush_retained();  // a no-op once everything went
    if (slow->receive(rx, 200'000'000) != BusStatus::Ok) break;
    EXPECT_EQ(test::seq_of(rx.frame), got++);
  }
  EXPECT_EQ(got, seq + 1);
  ASSERT_EQ(fast->receive(rx, 1'000'000'000), BusStatus::Ok);
  EXPECT_EQ(test::seq_of(rx.frame), seq);
  EXPECT_EQ(fast->receive(rx, 0), BusStatus::Timeout);
  EXPECT_EQ(a->retained(), 0u);
  EXPECT_EQ(a->counters().tx_resent, a->counters().tx_retained);
  EXPECT_EQ(a->counters().tx_peer_dropped, 0u);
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


// ---- the batch datagram's checks ----------------------------------------------------------

std::vector<unsigned char> packed(std::span<const ::can_frame> frames) {
  std::vector<unsigned char> v(kUnixBusMaxDatagramBytes);
  v.resize(pack_unix_batch(frames, v.data()));
  return v;
}

TEST(UnixDatagram, PackThenParseGivesTheFramesBackInOrder) {
  const auto frames = seq_frames(0x77, 5);
  const auto w = packed(frames);
  ASSERT_EQ(w.size(), 8u + 5 * 16);
  std::vector<::can_frame> back;
  const UnixDatagramCheck c =
      parse_unix_datagram(w.data(), w.size(), false, [&](const ::can_frame& f) { back.push_back(f); });
  EXPECT_TRUE(c.datagram_ok);
  EXPECT_EQ(c.frames, 5u);
  EXPECT_EQ(c.malformed, 0u);
  ASSERT_EQ(back.size(), 5u);
  for (uint32_t i = 0; i < 5; ++i) EXPECT_TRUE(test::same_frame(back[i], frames[i]));
  // Out of range counts are programmer errors: nothing written.
  unsigned char buf[kUnixBusMaxDatagramBytes + 64];
  EXPECT_EQ(pack_unix_batch(std::span<const ::can_frame>(frames.data(), 1), buf), 0u);
  const auto many = seq_frames(0x77, kUnixBusMaxFramesPerDatagram + 1);
  EXPECT_EQ(pack_unix_batch(many, buf), 0u);
}

TEST(UnixDatagram, ABadHeaderOrLengthRejectsTheWholeDatagramOnce) {
  const auto frames = seq_frames(0x10, 3);
  const auto good = packed(frames);
  auto count_of = [](const std::vector<unsigned char>& w, bool trunc = false) {
    std::size_t delivered = 0;
    const UnixDatagramCheck c = parse_unix_datagram(w.data(), w.size(), trunc, [&](const ::can_frame&) { ++delivered; });
    EXPECT_EQ(delivered, c.frames);
    return c;
  };
  std::vector<std::vector<unsigned char>> bad;
  auto magic = good; magic[0] ^= 1; bad.push_back(magic);
  auto reserved = good; reserved[7] = 1; bad.push_back(reserved);
  auto one = good; one[4] = 1; one[5] = 0; bad.push_back(one);       // count 1: never packed
  auto zero = good; zero[4] = 0; zero[5] = 0; bad.push_back(zero);
  auto more = good; more[4] = 4; bad.push_back(more);                // count says 4, 3 are there
  auto huge = good; huge[4] = 0xFF; huge[5] = 0xFF; bad.push_back(huge);
  auto shorter = good; shorter.pop_back(); bad.push_back(shorter);
  auto longer = good; longer.push_back(0); bad.push_back(longer);
  bad.push_back(std::vector<unsigned char>(good.begin(), good.begin() + 7));  // shorter than a header
  bad.push_back({});
  for (std::size_t i = 0; i < bad.size(); ++i) {
    const UnixDatagramCheck c = count_of(bad[i]);
    EXPECT_FALSE(c.datagram_ok) << i;
    EXPECT_EQ(c.frames, 0u) << i;
    EXPECT_EQ(c.malformed, 1u) << i;
  }
  const UnixDatagramCheck t = count_of(good, true);  // truncated by the receiver
  EXPECT_FALSE(t.datagram_ok);
  EXPECT_EQ(t.malformed, 1u);
  EXPECT_TRUE(count_of(good).datagram_ok);
}

TEST(UnixDatagram, EveryEntryIsCheckedAndOnlyTheBadOnesAreSkipped) {
  const auto frames = seq_frames(0x10, 4);
  auto w = packed(frames);
  w[8 + 16 * 1 + 4] = 9;     // entry 1: can_dlc 9
  w[8 + 16 * 3 + 5] = 0x80;  // entry 3: __pad set
  std::vector<uint32_t> seqs;
  const UnixDatagramCheck c =
      parse_unix_datagram(w.data(), w.size(), false, [&](const ::can_frame& f) { seqs.push_back(test::seq_of(f)); });
  EXPECT_TRUE(c.datagram_ok);
  EXPECT_EQ(c.malformed, 2u);
  EXPECT_EQ(c.frames, 2u);
  EXPECT_EQ(seqs, (std::vector<uint32_t>{0, 2}));
  // A single-frame datagram (16 bytes) keeps its old check: can_dlc <= 8, nothing else.
  ::can_frame f = make_frame(0x5, {1});
  f.__res0 = 3;
  std::size_t n = 0;
  EXPECT_EQ(parse_unix_datagram(reinterpret_cast<const unsigned char*>(&f), 16, false, [&](const ::can_frame&) { ++n; }).frames, 1u);
  f.can_dlc = 9;
  EXPECT_EQ(parse_unix_datagram(reinterpret_cast<const unsigned char*>(&f), 16, false, [&](const ::can_frame&) { ++n; }).malformed, 1u);
  EXPECT_EQ(n, 1u);
}

TEST(UnixDatagram, AReceiverCountsBadBatchesAndEntriesAndDeliversTheRest) {
  test::TempBusDir d;
  auto a = open_unix(d, "pk");
  const auto frames = seq_frames(0x30, 3);
  auto w = packed(frames);
  auto bad_header = w;
  bad_header[6] = 1;
  ASSERT_TRUE(raw_send_to(a->socket_path(), bad_header.data(), bad_header.size()));
  w[8 + 16 * 0 + 4] = 15;  // entry 0 invalid
  ASSERT_TRUE(raw_send_to(a->socket_path(), w.data(), w.size()));
  std::vector<unsigned char> oversize(kUnixBusMaxDatagramBytes + 100, 0);
  ASSERT_TRUE(raw_send_to(a->socket_path(), oversize.data(), oversize.size()));
  const auto single = make_frame(0x31, {9});  // an old-style single-frame sender
  ASSERT_TRUE(raw_send_to(a->socket_path(), &single, sizeof single));
  std::array<RxFrame, 8> out{};
  std::size_t n = 0;
  EXPECT_EQ(a->receive_batch(out, n, 1'000'000'000), BusStatus::Timeout);
  ASSERT_EQ(n, 3u);
  EXPECT_EQ(test::seq_of(out[0].frame), 1u);
  EXPECT_EQ(test::seq_of(out[1].frame), 2u);
  EXPECT_TRUE(test::same_frame(out[2].frame, single));
  EXPECT_EQ(out[0].timestamp_ns, out[1].timestamp_ns);  // the datagram's
  EXPECT_EQ(a->counters().rx_malformed, 3u);  // the bad header, entry 0, the oversize datagram
  EXPECT_EQ(a->counters().rx_frames, 3u);
}

// The receive buffers live in the bus and are reused by every call: a truncated datagram, full
// and partly used calls in a row must not leak into the next call's datagrams.
TEST(UnixDatagram, ReceiveCallsInARowReuseTheirBuffersWithoutCarryingAnythingOver) {
  test::TempBusDir d;
  auto a = open_unix(d, "reuse");
  std::vector<unsigned char> oversize(kUnixBusMaxDatagramBytes + 100, 0);
  uint32_t sent = 0, delivered = 0;
  int64_t last_ts = 0;
  for (int round = 0; round < 4; ++round) {
    // round r: r + 1 good batch datagrams of two frames, the oversize one in the middle
    const int good = round + 1;
    for (int g = 0; g < good; ++g) {
      if (g == good / 2) {
        ASSERT_TRUE(raw_send_to(a->socket_path(), oversize.data(), oversize.size()));
      }
      const std::array<::can_frame, 2> pair{test::seq_frame(0x40, sent), test::seq_frame(0x40, sent + 1)};
      const auto w = packed(pair);
      ASSERT_TRUE(raw_send_to(a->socket_path(), w.data(), w.size()));
      sent += 2;
    }
    std::array<RxFrame, 64> out{};
    std::size_t n = 0;
    EXPECT_EQ(a->receive_batch(out, n, 1'000'000'000), BusStatus::Timeout) << round;
    ASSERT_EQ(n, static_cast<std::size_t>(2 * good)) << round;
    for (std::size_t i = 0; i < n; ++i) {
      EXPECT_EQ(test::seq_of(out[i].frame), delivered++) << round;
      EXPECT_GE(out[i].timestamp_ns, last_ts) << "a kernel timestamp per datagram";
      last_ts = out[i].timestamp_ns;
    }
  }
  EXPECT_EQ(a->counters().rx_malformed, 4u) << "one oversize datagram per round, nothing else";
  EXPECT_EQ(a->counters().rx_foreign_uid, 0u) << "every datagram kept its credentials";
  EXPECT_EQ(a->counters().rx_frames, sent);
  // A single frame afterwards, alone in the first slot.
  const auto single = make_frame(0x41, {7});
  ASSERT_TRUE(raw_send_to(a->socket_path(), &single, sizeof single));
  RxFrame one{};
  ASSERT_EQ(a->receive(one, 1'000'000'000), BusStatus::Ok);
  EXPECT_TRUE(test::same_frame(one.frame, single));
}

TEST(UnixDatagram, FramesLeftOfABatchWaitInTheNodeAndKeepPollFdReadable) {
  test::TempBusDir d;
  auto a = open_unix(d, "pend"), b = open_unix(d, "pend");
  const can_filter only_30[] = {{0x30, CAN_SFF_MASK}};
  b->set_filters(only_30);
  std::vector<::can_frame> frames = seq_frames(0x30, 6);
  frames[2].can_id = 0x31;  // filtered at b
  std::vector<BusStatus> st(frames.size());
  ASSERT_EQ(a->send_batch(frames, st), 0u);
  auto readable = [&] {
    pollfd p{b->poll_fd(), POLLIN, 0};
    return ::poll(&p, 1, 0) == 1 && (p.revents & POLLIN);
  };
  pollfd p{b->poll_fd(), POLLIN, 0};
  ASSERT_EQ(::poll(&p, 1, 1000), 1);
  RxFrame rx{};
  ASSERT_EQ(b->receive(rx, 0), BusStatus::Ok);  // one frame of the datagram; 4 wait
  EXPECT_EQ(test::seq_of(rx.frame), 0u);
  EXPECT_TRUE(readable());
  std::array<RxFrame, 2> two{};
  std::size_t n = 0;
  EXPECT_EQ(b->receive_batch(two, n, 0), BusStatus::Ok);  // full: more may be pending
  ASSERT_EQ(n, 2u);
  EXPECT_EQ(test::seq_of(two[0].frame), 1u);
  EXPECT_EQ(test::seq_of(two[1].frame), 3u);
  EXPECT_TRUE(readable());
  a->send(make_frame(0x30, {0xAA}));  // queued behind the waiting frames
  std::array<RxFrame, 8> rest{};
  EXPECT_EQ(b->receive_batch(rest, n, 1'000'000'000), BusStatus::Timeout);
  ASSERT_EQ(n, 3u);
  EXPECT_EQ(test::seq_of(rest[0].frame), 4u);
  EXPECT_EQ(test::seq_of(rest[1].frame), 5u);
  EXPECT_EQ(rest[2].frame.data[0], 0xAA);
  EXPECT_FALSE(readable());
  EXPECT_EQ(b->receive(rx, 0), BusStatus::Timeout);
  EXPECT_EQ(b->counters().rx_frames, 6u);
  EXPECT_EQ(b->counters().rx_filtered, 1u);
}

}  // namespace
}  // namespace tether::can
