// mem:NAME -- in-process bus semantics.
#include "can/bus/mem_bus.hpp"

#include <gtest/gtest.h>
#include <linux/can/error.h>
#include <poll.h>

#include <atomic>
#include <thread>
#include <vector>

#include "tests/can/bus/test_util.hpp"

namespace tether::can {
namespace {

using test::make_frame;

std::unique_ptr<Bus> open_ok(std::string_view spec) {
  auto r = open_bus(spec);
  EXPECT_TRUE(r.bus) << r.error;
  EXPECT_TRUE(r.error.empty());
  return std::move(r.bus);
}

TEST(MemBus, EveryOtherNodeReceivesAFrameButNotTheSender) {
  auto a = open_ok("mem:every"), b = open_ok("mem:every"), c = open_ok("mem:every");
  const auto f = make_frame(0x123, {0xDE, 0xAD, 0xBE, 0xEF});
  ASSERT_EQ(a->send(f), BusStatus::Ok);
  RxFrame rx{};
  ASSERT_EQ(b->receive(rx, 0), BusStatus::Ok);
  EXPECT_TRUE(test::same_frame(rx.frame, f));
  ASSERT_EQ(c->receive(rx, 0), BusStatus::Ok);
  EXPECT_TRUE(test::same_frame(rx.frame, f));
  EXPECT_EQ(a->receive(rx, 0), BusStatus::Timeout);
  EXPECT_EQ(b->receive(rx, 0), BusStatus::Timeout);
  EXPECT_EQ(a->counters().tx_frames, 1u);
  EXPECT_EQ(b->counters().rx_frames, 1u);
  EXPECT_EQ(a->name(), "mem:every");
}

TEST(MemBus, DifferentNamesAreDifferentBuses) {
  auto a = open_ok("mem:iso1"), b = open_ok("mem:iso2");
  ASSERT_EQ(a->send(make_frame(0x1, {1})), BusStatus::Ok);
  RxFrame rx{};
  EXPECT_EQ(b->receive(rx, 0), BusStatus::Timeout);
}

TEST(MemBus, FramesArriveInSendOrder) {
  auto a = open_ok("mem:order"), b = open_ok("mem:order");
  for (uint32_t i = 0; i < 100; ++i) ASSERT_EQ(a->send(test::seq_frame(0x10, i)), BusStatus::Ok);
  RxFrame rx{};
  for (uint32_t i = 0; i < 100; ++i) {
    ASSERT_EQ(b->receive(rx, 0), BusStatus::Ok);
    EXPECT_EQ(test::seq_of(rx.frame), i);
  }
}

TEST(MemBus, FiltersSelectFramesAtTheReceiverAndCountTheRest) {
  auto a = open_ok("mem:filt"), b = open_ok("mem:filt");
  const can_filter fl[] = {{0x100, 0x700}, {0x7E5 | CAN_INV_FILTER, CAN_SFF_MASK}};
  const can_filter only_1xx[] = {{0x100, 0x700}};
  ASSERT_TRUE(b->set_filters(only_1xx));
  for (canid_t id : {0x100u, 0x1FFu, 0x200u, 0x7E5u}) a->send(make_frame(id, {}));
  RxFrame rx{};
  ASSERT_EQ(b->receive(rx, 0), BusStatus::Ok);
  EXPECT_EQ(rx.frame.can_id, 0x100u);
  ASSERT_EQ(b->receive(rx, 0), BusStatus::Ok);
  EXPECT_EQ(rx.frame.can_id, 0x1FFu);
  EXPECT_EQ(b->receive(rx, 0), BusStatus::Timeout);
  EXPECT_EQ(b->counters().rx_filtered, 2u);
  ASSERT_TRUE(b->set_filters(fl));  // 1xx, or anything except 7E5
  for (canid_t id : {0x200u, 0x7E5u}) a->send(make_frame(id, {}));
  ASSERT_EQ(b->receive(rx, 0), BusStatus::Ok);
  EXPECT_EQ(rx.frame.can_id, 0x200u);
  EXPECT_EQ(b->receive(rx, 0), BusStatus::Timeout);
  ASSERT_TRUE(b->set_filters({}));  // empty: receive all again
  a->send(make_frame(0x7E5, {}));
  EXPECT_EQ(b->receive(rx, 0), BusStatus::Ok);
}

TEST(MemBus, FullReceiveQueueDropsAndCountsFrames) {
  auto a = open_ok("mem:bounded");
  auto rb = open_mem_bus("bounded", MemBusOptions{4});
  ASSERT_TRUE(rb.bus) << rb.error;
  for (uint32_t i = 0; i < 10; ++i) ASSERT_EQ(a->send(test::seq_frame(0x10, i)), BusStatus::Ok);
  RxFrame rx{};
  for (uint32_t i = 0; i < 4; ++i) {
    ASSERT_EQ(rb.bus->receive(rx, 0), BusStatus::Ok);
    EXPECT_EQ(test::seq_of(rx.frame), i);  // the oldest are kept, later ones dropped
  }
  EXPECT_EQ(rb.bus->receive(rx, 0), BusStatus::Timeout);
  EXPECT_EQ(rb.bus->counters().rx_dropped, 6u);
  EXPECT_EQ(a->counters().tx_frames, 10u);  // the sender is not blocked or failed by it
}

TEST(MemBus, PollFdIsReadableExactlyWhileFramesWait) {
  auto a = open_ok("mem:pollfd"), b = open_ok("mem:pollfd");
  pollfd p{b->poll_fd(), POLLIN, 0};
  ASSERT_EQ(::poll(&p, 1, 0), 0);
  a->send(make_frame(0x1, {1}));
  a->send(make_frame(0x2, {2}));
  ASSERT_EQ(::poll(&p, 1, 0), 1);
  RxFrame rx{};
  ASSERT_EQ(b->receive(rx, 0), BusStatus::Ok);
  ASSERT_EQ(::poll(&p, 1, 0), 1);  // one left
  ASSERT_EQ(b->receive(rx, 0), BusStatus::Ok);
  EXPECT_EQ(::poll(&p, 1, 0), 0);
}

TEST(MemBus, ReceiveWaitsForTheTimeoutThenReportsTimeout) {
  auto a = open_ok("mem:timeout");
  RxFrame rx{};
  const int64_t t0 = test::monotonic_ns();
  EXPECT_EQ(a->receive(rx, 20'000'000), BusStatus::Timeout);
  EXPECT_GE(test::monotonic_ns() - t0, 20'000'000);
}

TEST(MemBus, ReceiveWakesUpForAFrameSentFromAnotherThread) {
  auto a = open_ok("mem:wake"), b = open_ok("mem:wake");
  std::thread t([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    a->send(make_frame(0x55, {5}));
  });
  RxFrame rx{};
  EXPECT_EQ(b->receive(rx, 5'000'000'000), BusStatus::Ok);
  EXPECT_EQ(rx.frame.can_id, 0x55u);
  t.join();
}

TEST(MemBus, TimestampsAreRealtimeAndNonDecreasing) {
  auto a = open_ok("mem:ts"), b = open_ok("mem:ts");
  const int64_t before = test::realtime_ns();
  for (uint32_t i = 0; i < 50; ++i) a->send(test::seq_frame(0x10, i));
  int64_t last = 0;
  RxFrame rx{};
  for (int i = 0; i < 50; ++i) {
    ASSERT_EQ(b->receive(rx, 0), BusStatus::Ok);
    EXPECT_GE(rx.timestamp_ns, before);
    EXPECT_GE(rx.timestamp_ns, last);
    last = rx.timestamp_ns;
  }
  EXPECT_LE(last, test::realtime_ns());
}

TEST(MemBus, ConcurrentSendersLoseNothingAndKeepPerSenderOrder) {
  constexpr int kSenders = 4;
  constexpr uint32_t kFrames = 2000;
  // Room for every frame: this test is about locking, not about the bound.
  auto rx_bus = open_mem_bus("threads", MemBusOptions{kSenders * kFrames}).bus;
  ASSERT_TRUE(rx_bus);
  std::vector<std::unique_ptr<Bus>> tx;
  for (int i = 0; i < kSenders; ++i) tx.push_back(open_ok("mem:threads"));
  std::vector<std::thread> th;
  for (int i = 0; i < kSenders; ++i)
    th.emplace_back([&, i] {
      for (uint32_t s = 0; s < kFrames; ++s) tx[static_cast<std::size_t>(i)]->send(test::seq_frame(0x100u + static_cast<canid_t>(i), s));
    });
  std::vector<uint32_t> next(kSenders, 0);
  uint32_t got = 0;
  RxFrame rx{};
  while (got < kSenders * kFrames) {
    if (rx_bus->receive(rx, 2'000'000'000) != BusStatus::Ok) break;
    const auto k = rx.frame.can_id - 0x100;
    ASSERT_LT(k, static_cast<canid_t>(kSenders));
    ASSERT_EQ(test::seq_of(rx.frame), next[k]) << "sender " << k;
    ++next[k];
    ++got;
  }
  for (auto& t : th) t.join();
  EXPECT_EQ(got, kSenders * kFrames);
  EXPECT_EQ(rx_bus->counters().rx_dropped, 0u);
}

TEST(MemBus, InvalidDlcIsRejectedAndCounted) {
  auto a = open_ok("mem:dlc"), b = open_ok("mem:dlc");
  auto f = make_frame(0x1, {});
  f.can_dlc = 9;
  EXPECT_EQ(a->send(f), BusStatus::Error);
  EXPECT_EQ(a->counters().tx_invalid, 1u);
  EXPECT_FALSE(a->last_error().empty());
  RxFrame rx{};
  EXPECT_EQ(b->receive(rx, 0), BusStatus::Timeout);
}

TEST(MemBus, ErrorFramesAreCountedAndFoldedIntoStateButDeliveredOnlyOnRequest) {
  auto a = open_ok("mem:err"), b = open_ok("mem:err");
  const can_filter only_100[] = {{0x100, CAN_SFF_MASK}};
  b->set_filters(only_100);  // error frames bypass identifier filters
  ::can_frame passive{};
  passive.can_id = CAN_ERR_FLAG | CAN_ERR_CRTL;
  passive.can_dlc = CAN_ERR_DLC;
  passive.data[1] = CAN_ERR_CRTL_TX_PASSIVE;
  a->send(passive);
  RxFrame rx{};
  EXPECT_EQ(b->receive(rx, 0), BusStatus::Timeout);
  EXPECT_EQ(b->counters().error_frames, 1u);
  EXPECT_EQ(b->counters().error_passive, 1u);
  EXPECT_EQ(b->counters().controller_problems, 1u);
  EXPECT_EQ(b->controller_state(), ControllerState::Passive);
  b->set_receive_error_frames(true);
  ::can_frame busoff{};
  busoff.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  busoff.can_dlc = CAN_ERR_DLC;
  a->send(busoff);
  ASSERT_EQ(b->receive(rx, 0), BusStatus::Ok);
  EXPECT_EQ(rx.frame.can_id, CAN_ERR_FLAG | CAN_ERR_BUSOFF);
  EXPECT_EQ(b->counters().bus_off, 1u);
  EXPECT_EQ(b->controller_state(), ControllerState::BusOff);
  ::can_frame restarted{};
  restarted.can_id = CAN_ERR_FLAG | CAN_ERR_RESTARTED;
  restarted.can_dlc = CAN_ERR_DLC;
  a->send(restarted);
  ASSERT_EQ(b->receive(rx, 0), BusStatus::Ok);
  EXPECT_EQ(b->controller_state(), ControllerState::Active);
}

TEST(MemBus, BadNameOrCapacityGivesOneLineError) {
  auto r = open_bus("mem:bad/name");
  EXPECT_FALSE(r.bus);
  EXPECT_NE(r.error.find("NAME"), std::string::npos) << r.error;
  EXPECT_EQ(r.error.find('\n'), std::string::npos);
  auto z = open_mem_bus("zero", MemBusOptions{0});
  EXPECT_FALSE(z.bus);
  EXPECT_FALSE(z.error.empty());
}

}  // namespace
}  // namespace tether::can
