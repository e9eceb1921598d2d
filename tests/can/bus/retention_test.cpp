// Retention on the unix bus: the pure RetainQueue, the timed batch datagram (pack / parse), and a
// peer that stops reading and then resumes: every frame arrives, in order, each with the time it
// was sent (not the time it was finally delivered); what overflows the retention is counted.
#include <time.h>

#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <vector>

#include "can/bus/retain_queue.hpp"
#include "can/bus/unix_bus.hpp"
#include "common/clock.hpp"
#include "tests/can/bus/unix_test_util.hpp"

namespace tether::can {
namespace {

using test::open_unix;
using test::raw_send_to;

using tether::realtime_ns;  // common/clock.hpp

TEST(RetainQueue, KeepsFramesInOrderAcrossTheRingsWrapAndRefusesWhenFull) {
  RetainQueue q(4);
  EXPECT_TRUE(q.empty());
  for (uint32_t i = 0; i < 4; ++i) EXPECT_TRUE(q.push(test::seq_frame(0x1, i), 100 + i));
  EXPECT_FALSE(q.push(test::seq_frame(0x1, 99), 999));  // full: the newest is the one refused
  EXPECT_EQ(q.size(), 4u);
  q.pop(3);
  ASSERT_EQ(q.size(), 1u);
  EXPECT_EQ(test::seq_of(q.at(0).frame), 3u);
  for (uint32_t i = 4; i < 7; ++i) EXPECT_TRUE(q.push(test::seq_frame(0x1, i), 100 + i));  // wraps
  ASSERT_EQ(q.size(), 4u);
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(test::seq_of(q.at(k).frame), 3u + k);
    EXPECT_EQ(q.at(k).time_ns, static_cast<int64_t>(103 + k));
  }
  q.pop(10);  // more than held: empties it
  EXPECT_TRUE(q.empty());
  EXPECT_TRUE(q.push(test::seq_frame(0x1, 7), 107));
  EXPECT_EQ(test::seq_of(q.at(0).frame), 7u);
  EXPECT_EQ(q.capacity(), 4u);
}

std::vector<TimedFrame> timed_frames(uint32_t n, int64_t t0) {
  std::vector<TimedFrame> v;
  for (uint32_t i = 0; i < n; ++i) v.push_back(TimedFrame{t0 + 1000 * i, test::seq_frame(0x42, i)});
  return v;
}

std::vector<unsigned char> packed_timed(std::span<const TimedFrame> frames) {
  std::vector<unsigned char> w(kUnixBusMaxDatagramBytes);
  w.resize(pack_unix_timed_batch(frames, w.data()));
  return w;
}

TEST(UnixTimedBatch, PackThenParseGivesEveryFrameBackWithItsOwnTime) {
  for (uint32_t n : {1u, 2u, static_cast<uint32_t>(kUnixBusMaxFramesPerDatagram)}) {
    const auto frames = timed_frames(n, 5'000'000);
    const auto w = packed_timed(frames);
    ASSERT_EQ(w.size(), kUnixBusBatchHeaderBytes + kUnixBusTimedEntryBytes * n);
    std::vector<TimedFrame> back;
    const UnixDatagramCheck c = parse_unix_datagram(
        w.data(), w.size(), false, [&](const ::can_frame& f, int64_t t) { back.push_back(TimedFrame{t, f}); });
    EXPECT_TRUE(c.datagram_ok);
    EXPECT_EQ(c.frames, n);
    EXPECT_EQ(c.malformed, 0u);
    ASSERT_EQ(back.size(), n);
    for (uint32_t i = 0; i < n; ++i) {
      EXPECT_TRUE(test::same_frame(back[i].frame, frames[i].frame));
      EXPECT_EQ(back[i].time_ns, frames[i].time_ns);
    }
  }
  // A one-argument callback gets the frames alone; untimed datagrams report time 0.
  const auto w = packed_timed(timed_frames(3, 7));
  std::size_t seen = 0;
  EXPECT_EQ(parse_unix_datagram(w.data(), w.size(), false, [&](const ::can_frame&) { ++seen; }).frames, 3u);
  EXPECT_EQ(seen, 3u);
  const ::can_frame single = test::seq_frame(0x7, 1);
  int64_t t_single = -1;
  parse_unix_datagram(reinterpret_cast<const unsigned char*>(&single), sizeof single, false,
                      [&](const ::can_frame&, int64_t t) { t_single = t; });
  EXPECT_EQ(t_single, 0);
  unsigned char out[kUnixBusMaxDatagramBytes];
  EXPECT_EQ(pack_unix_timed_batch({}, out), 0u);
  EXPECT_EQ(pack_unix_timed_batch(timed_frames(kUnixBusMaxFramesPerDatagram + 1, 1), out), 0u);
}

TEST(UnixTimedBatch, ABadHeaderOrLengthIsOneMalformedDatagramAndBadEntriesAreSkipped) {
  const auto good = packed_timed(timed_frames(3, 1'000));
  auto count_of = [](std::vector<unsigned char> w, bool trunc = false) {
    std::size_t delivered = 0;
    const UnixDatagramCheck c =
        parse_unix_datagram(w.data(), w.size(), trunc, [&](const ::can_frame&, int64_t) { ++delivered; });
    EXPECT_EQ(delivered, c.frames);
    return c;
  };
  auto expect_rejected = [&](std::vector<unsigned char> w, bool trunc = false) {
    const UnixDatagramCheck c = count_of(std::move(w), trunc);
    EXPECT_FALSE(c.datagram_ok);
    EXPECT_EQ(c.frames, 0u);
    EXPECT_EQ(c.malformed, 1u);
  };
  expect_rejected(good, true);  // truncated
  auto w = good;
  w.pop_back();
  expect_rejected(w);  // one byte short
  w = good;
  w.push_back(0);
  expect_rejected(w);  // one byte long
  w = good;
  w[6] = 1;
  expect_rejected(w);  // reserved
  w = good;
  w[4] = 0;
  w[5] = 0;
  expect_rejected(std::vector<unsigned char>(w.begin(), w.begin() + 8));  // count 0
  w = good;
  w[4] = 2;  // count 2, length of 3
  expect_rejected(w);
  w = good;
  const uint16_t too_many = kUnixBusMaxFramesPerDatagram + 1;
  std::memcpy(&w[4], &too_many, 2);
  w.resize(kUnixBusBatchHeaderBytes + kUnixBusTimedEntryBytes * too_many, 0);
  expect_rejected(w);
  // Entry checks: time <= 0, can_dlc > 8, reserved byte set; the others are delivered.
  w = good;
  const int64_t zero = 0;
  std::memcpy(&w[8 + 24 * 0], &zero, 8);  // entry 0: no time
  w[8 + 24 * 1 + 8 + 4] = 9;              // entry 1: can_dlc 9
  UnixDatagramCheck c = count_of(w);
  EXPECT_TRUE(c.datagram_ok);
  EXPECT_EQ(c.frames, 1u);
  EXPECT_EQ(c.malformed, 2u);
  w = good;
  const int64_t negative = -5;
  std::memcpy(&w[8 + 24 * 2], &negative, 8);
  w[8 + 24 * 0 + 8 + 5] = 1;  // entry 0: __pad
  c = count_of(w);
  EXPECT_EQ(c.frames, 1u);
  EXPECT_EQ(c.malformed, 2u);
}

TEST(UnixTimedBatch, AReceiverDeliversTimedEntriesWithTheirTimesNeverLaterThanArrival) {
  test::TempBusDir d;
  auto a = open_unix(d, "timed");
  const int64_t t0 = realtime_ns() - 3'000'000'000;  // sent 3 s ago
  std::vector<TimedFrame> frames = timed_frames(2, t0);
  frames.push_back(TimedFrame{realtime_ns() + 60'000'000'000, test::seq_frame(0x42, 2)});  // future
  const auto w = packed_timed(frames);
  const int64_t before = realtime_ns();
  ASSERT_TRUE(raw_send_to(a->socket_path(), w.data(), w.size()));
  std::array<RxFrame, 4> out{};
  std::size_t n = 0;
  a->receive_batch(out, n, 1'000'000'000);
  const int64_t after = realtime_ns();
  ASSERT_EQ(n, 3u);
  EXPECT_EQ(out[0].timestamp_ns, t0);
  EXPECT_EQ(out[1].timestamp_ns, t0 + 1000);
  EXPECT_GE(out[2].timestamp_ns, before);  // a time after arrival: the arrival's
  EXPECT_LE(out[2].timestamp_ns, after);
  EXPECT_EQ(a->counters().rx_malformed, 0u);
}

// The receiver is a member that stops reading (as a SIGSTOPped process does), then resumes.
TEST(UnixBusRetention, APeerThatStopsReadingGetsEveryFrameInOrderWithItsSendTimeWhenItResumes) {
  test::TempBusDir d;
  auto a = open_unix(d, "ret"), b = open_unix(d, "ret");
  const auto cap = static_cast<uint32_t>(test::unix_dgram_queue_capacity());
  const uint32_t total = 2 * cap + 100;  // well past what the kernel holds
  std::vector<int64_t> sent_before(total), sent_after(total);
  for (uint32_t i = 0; i < total; ++i) {
    sent_before[i] = realtime_ns();
    if (i % 3 == 0 || i + 1 == total) {
      ASSERT_EQ(a->send(test::seq_frame(0x55, i)), BusStatus::Ok);
    } else {  // batches of two, as a controller's cycle sends them
      const std::array<::can_frame, 2> two{test::seq_frame(0x55, i), test::seq_frame(0x55, i + 1)};
      std::array<BusStatus, 2> st{};
      ASSERT_EQ(a->send_batch(two, st), 0u);
      sent_before[i + 1] = sent_before[i];
      sent_after[i] = sent_after[i + 1] = realtime_ns();
      ++i;
      continue;
    }
    sent_after[i] = realtime_ns();
  }
  EXPECT_GT(a->retained(), 0u);
  EXPECT_EQ(a->counters().tx_peer_dropped, 0u);
  const timespec pause{0, 100'000'000};
  nanosleep(&pause, nullptr);  // 100 ms: a delivery time would now differ from the send time
  const int64_t resumed = realtime_ns();
  uint32_t got = 0, late = 0;
  RxFrame rx{};
  while (got < total) {
    a->flush_retained();  // the sender's next bus call
    if (b->receive(rx, 500'000'000) != BusStatus::Ok) break;
    const uint32_t s = test::seq_of(rx.frame);
    ASSERT_EQ(s, got) << "out of order";
    EXPECT_GE(rx.timestamp_ns, sent_before[s]) << s;
    EXPECT_LE(rx.timestamp_ns, sent_after[s]) << s;
    if (rx.timestamp_ns < resumed) ++late;
    ++got;
  }
  EXPECT_EQ(got, total);
  EXPECT_EQ(late, total);
  EXPECT_EQ(a->retained(), 0u);
  EXPECT_GT(a->counters().tx_resent, 0u);
  EXPECT_EQ(a->counters().tx_resent, a->counters().tx_retained);
  EXPECT_EQ(a->counters().tx_peer_dropped, 0u);
  EXPECT_EQ(b->counters().rx_malformed, 0u);
}

TEST(UnixBusRetention, WhatOverflowsTheRetentionIsDroppedNewestFirstAndCounted) {
  test::TempBusDir d;
  auto a = open_unix(d, "ovf"), b = open_unix(d, "ovf");
  const uint32_t total = static_cast<uint32_t>(test::unix_dgram_queue_capacity() + kUnixBusRetainFrames + 300);
  for (uint32_t i = 0; i < total; ++i) ASSERT_EQ(a->send(test::seq_frame(0x66, i)), BusStatus::Ok);
  EXPECT_EQ(a->counters().tx_retained, kUnixBusRetainFrames);
  EXPECT_EQ(a->retained(), kUnixBusRetainFrames);
  const uint64_t dropped = a->counters().tx_peer_dropped;
  EXPECT_GE(dropped, 300u);
  uint32_t got = 0;
  RxFrame rx{};
  for (;;) {
    a->flush_retained();
    if (b->receive(rx, 200'000'000) != BusStatus::Ok) break;
    ASSERT_EQ(test::seq_of(rx.frame), got) << "the oldest frames are the ones kept, in order";
    ++got;
  }
  EXPECT_EQ(got + dropped, total);
  EXPECT_EQ(a->counters().tx_resent, kUnixBusRetainFrames);
  EXPECT_EQ(a->counters().tx_frames, total);
}

TEST(UnixBusRetention, TheRetainedFramesOfAPeerThatDiesAreCountedAsDropped) {
  test::TempBusDir d;
  auto a = open_unix(d, "dead");
  auto b = open_unix(d, "dead");
  const auto cap = static_cast<uint32_t>(test::unix_dgram_queue_capacity());
  for (uint32_t i = 0; i < cap + 50; ++i) ASSERT_EQ(a->send(test::seq_frame(0x67, i)), BusStatus::Ok);
  const std::size_t held = a->retained();
  ASSERT_GT(held, 0u);
  b.reset();  // leaves cleanly: its socket file is removed
  EXPECT_EQ(a->peer_count(), 0u);
  EXPECT_EQ(a->retained(), 0u);
  EXPECT_EQ(a->counters().tx_peer_dropped, held);
  EXPECT_EQ(a->flush_retained(), 0u);
}

}  // namespace
}  // namespace tether::can
