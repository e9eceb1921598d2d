// SocketCAN backend over a real vcan0 (ctest LABEL vcan; run natively where vcan0 exists, or
// inside the qemu VM by scripts/vcan-tests.sh). Without vcan0 every test FAILS with the reason.
// Kept short: under qemu TCG the VM is ~28x slower for CPU work.
#include <gtest/gtest.h>
#include <linux/can/error.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "can/bus/bus.hpp"
#include "can/bus/candump_log.hpp"
#include "tests/can/bus/test_util.hpp"

#ifndef TETHER_CANSEND
#define TETHER_CANSEND "cansend"
#endif
#ifndef TETHER_CANDUMP
#define TETHER_CANDUMP "candump"
#endif

namespace tether::can {
namespace {

using test::make_frame;
constexpr const char* kIf = "vcan0";
constexpr int64_t kSecond = 1'000'000'000;

class Vcan : public ::testing::Test {
 protected:
  void SetUp() override {
    const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (fd < 0)
      FAIL() << "this kernel has no CAN (socket(AF_CAN) failed): the vcan tests must run where vcan0 exists; "
                "use scripts/vcan-tests.sh (runs them in a qemu VM) or scripts/setup-vcan.sh";
    ::close(fd);
    if (::if_nametoindex(kIf) == 0)
      FAIL() << "vcan0 does not exist: create it with scripts/setup-vcan.sh, or run scripts/vcan-tests.sh";
    a_ = open_ok();
    b_ = open_ok();
  }
  std::unique_ptr<Bus> open_ok() {
    auto r = open_bus(kIf);
    EXPECT_TRUE(r.bus) << r.error;
    return std::move(r.bus);
  }
  // Reads until a frame with id arrives (other traffic on vcan0 is skipped).
  bool receive_id(Bus& bus, canid_t id, RxFrame& rx, int64_t timeout_ns = 2 * kSecond) {
    const int64_t end = test::monotonic_ns() + timeout_ns;
    while (test::monotonic_ns() < end)
      if (bus.receive(rx, end - test::monotonic_ns()) == BusStatus::Ok && rx.frame.can_id == id) return true;
    return false;
  }
  std::unique_ptr<Bus> a_, b_;
};

TEST_F(Vcan, FrameSentOnOneSocketIsReceivedOnTheOtherNotEchoedToTheSender) {
  ASSERT_TRUE(a_ && b_);
  const int64_t before = test::realtime_ns();
  const auto f = make_frame(0x321, {1, 2, 3, 4, 5, 6, 7, 8});
  ASSERT_EQ(a_->send(f), BusStatus::Ok);
  RxFrame rx{};
  ASSERT_TRUE(receive_id(*b_, 0x321, rx));
  EXPECT_TRUE(test::same_frame(rx.frame, f));
  EXPECT_GE(rx.timestamp_ns, before);  // kernel SO_TIMESTAMPNS, CLOCK_REALTIME
  EXPECT_LE(rx.timestamp_ns, test::realtime_ns());
  EXPECT_FALSE(receive_id(*a_, 0x321, rx, kSecond / 5));  // CAN_RAW_RECV_OWN_MSGS off
  EXPECT_EQ(a_->counters().tx_frames, 1u);
  EXPECT_EQ(a_->name(), "vcan0");
}

TEST_F(Vcan, TimestampsAreNonDecreasing) {
  ASSERT_TRUE(a_ && b_);
  for (uint32_t i = 0; i < 50; ++i) ASSERT_EQ(a_->send(test::seq_frame(0x10, i)), BusStatus::Ok);
  int64_t last = 0;
  RxFrame rx{};
  for (uint32_t i = 0; i < 50; ++i) {
    ASSERT_TRUE(receive_id(*b_, 0x10, rx));
    EXPECT_EQ(test::seq_of(rx.frame), i);
    EXPECT_GE(rx.timestamp_ns, last);
    last = rx.timestamp_ns;
  }
}

TEST_F(Vcan, KernelFiltersIncludingInvertedAndExtended) {
  ASSERT_TRUE(a_ && b_);
  const can_filter fl[] = {{0x100, 0x700}, {0x18DA00F1 | CAN_EFF_FLAG, CAN_EFF_FLAG | 0x1FFF00FF}};
  ASSERT_TRUE(b_->set_filters(fl));
  for (canid_t id : {0x200u, 0x150u, 0x18DA33F1u | CAN_EFF_FLAG, 0x18DA33F2u | CAN_EFF_FLAG, 0x1FFu})
    ASSERT_EQ(a_->send(make_frame(id, {0xAA})), BusStatus::Ok);
  RxFrame rx{};
  ASSERT_EQ(b_->receive(rx, 2 * kSecond), BusStatus::Ok);
  EXPECT_EQ(rx.frame.can_id, 0x150u);
  ASSERT_EQ(b_->receive(rx, 2 * kSecond), BusStatus::Ok);
  EXPECT_EQ(rx.frame.can_id, 0x18DA33F1u | CAN_EFF_FLAG);
  ASSERT_EQ(b_->receive(rx, 2 * kSecond), BusStatus::Ok);
  EXPECT_EQ(rx.frame.can_id, 0x1FFu);
  EXPECT_EQ(b_->receive(rx, kSecond / 5), BusStatus::Timeout);
  const can_filter inv[] = {{0x200 | CAN_INV_FILTER, CAN_SFF_MASK}};
  ASSERT_TRUE(b_->set_filters(inv));
  a_->send(make_frame(0x200, {}));
  a_->send(make_frame(0x201, {}));
  ASSERT_EQ(b_->receive(rx, 2 * kSecond), BusStatus::Ok);
  EXPECT_EQ(rx.frame.can_id, 0x201u);
}

TEST_F(Vcan, ErrorFramesAreSubscribedCountedAndSurfaced) {
  ASSERT_TRUE(a_ && b_);
  const can_filter only_none[] = {{0x7FF, CAN_SFF_MASK}};
  ASSERT_TRUE(b_->set_filters(only_none));  // error frames bypass identifier filters
  ::can_frame passive{};
  passive.can_id = CAN_ERR_FLAG | CAN_ERR_CRTL;
  passive.can_dlc = CAN_ERR_DLC;
  passive.data[1] = CAN_ERR_CRTL_RX_PASSIVE;
  ASSERT_EQ(a_->send(passive), BusStatus::Ok);  // vcan loops injected error frames back
  RxFrame rx{};
  EXPECT_EQ(b_->receive(rx, kSecond / 2), BusStatus::Timeout);  // counted, not delivered
  EXPECT_EQ(b_->counters().error_frames, 1u);
  EXPECT_EQ(b_->counters().error_passive, 1u);
  EXPECT_EQ(b_->controller_state(), ControllerState::Passive);
  b_->set_receive_error_frames(true);
  ::can_frame busoff{};
  busoff.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  busoff.can_dlc = CAN_ERR_DLC;
  ASSERT_EQ(a_->send(busoff), BusStatus::Ok);
  ASSERT_EQ(b_->receive(rx, 2 * kSecond), BusStatus::Ok);
  EXPECT_EQ(rx.frame.can_id, CAN_ERR_FLAG | CAN_ERR_BUSOFF);
  EXPECT_EQ(b_->counters().bus_off, 1u);
  EXPECT_EQ(b_->controller_state(), ControllerState::BusOff);
}

TEST_F(Vcan, FloodIsTxQueueFullOrOkAndReceiverDropsAreCountedExactly) {
  ASSERT_TRUE(a_ && b_);
  constexpr uint32_t kFlood = 4000;  // far more than b's receive buffer holds
  uint64_t ok = 0, full = 0;
  for (uint32_t i = 0; i < kFlood; ++i) {
    const BusStatus s = a_->send(test::seq_frame(0x42, i));
    ASSERT_TRUE(s == BusStatus::Ok || s == BusStatus::TxQueueFull) << to_string(s) << " " << a_->last_error();
    (s == BusStatus::Ok ? ok : full)++;
  }
  EXPECT_EQ(a_->counters().tx_frames, ok);
  EXPECT_EQ(a_->counters().tx_queue_full, full);
  std::printf("flood: %llu sent, %llu TxQueueFull\n", static_cast<unsigned long long>(ok),
              static_cast<unsigned long long>(full));
  RxFrame rx{};
  uint64_t got = 0;
  while (b_->receive(rx, 0) == BusStatus::Ok) ++got;
  // One more frame carries the socket's cumulative drop count (SO_RXQ_OVFL).
  ASSERT_EQ(a_->send(make_frame(0x43, {})), BusStatus::Ok);
  ASSERT_TRUE(receive_id(*b_, 0x43, rx));
  EXPECT_GT(b_->counters().rx_dropped, 0u);
  EXPECT_EQ(got + b_->counters().rx_dropped, ok);
}

TEST_F(Vcan, CansendFramesAreReceivedByOurBus) {
  ASSERT_TRUE(b_);
  const std::string cansend = TETHER_CANSEND;
  ASSERT_EQ(std::system((cansend + " vcan0 123#DEADBEEF").c_str()), 0);
  ASSERT_EQ(std::system((cansend + " vcan0 1F334455#1122").c_str()), 0);
  ASSERT_EQ(std::system((cansend + " vcan0 456#R").c_str()), 0);
  RxFrame rx{};
  ASSERT_TRUE(receive_id(*b_, 0x123, rx));
  EXPECT_TRUE(test::same_frame(rx.frame, make_frame(0x123, {0xDE, 0xAD, 0xBE, 0xEF})));
  ASSERT_TRUE(receive_id(*b_, 0x1F334455 | CAN_EFF_FLAG, rx));
  EXPECT_TRUE(test::same_frame(rx.frame, make_frame(0x1F334455 | CAN_EFF_FLAG, {0x11, 0x22})));
  ASSERT_TRUE(receive_id(*b_, 0x456 | CAN_RTR_FLAG, rx));
}

TEST_F(Vcan, OurFramesAreLoggedByCandumpAndReadBackByOurLogReader) {
  ASSERT_TRUE(a_);
  const std::string cmd = std::string("stdbuf -oL ") + TETHER_CANDUMP + " -L -T 1000 vcan0 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr) << cmd;
  const int fd = ::fileno(p);
  std::string out;
  // Probe until candump shows it is listening, then send the frames under test.
  bool ready = false;
  for (int i = 0; i < 200 && !ready; ++i) {
    a_->send(make_frame(0x7F0, {0x55}));
    pollfd pf{fd, POLLIN, 0};
    if (::poll(&pf, 1, 20) == 1) {
      char buf[4096];
      const ssize_t n = ::read(fd, buf, sizeof buf);
      if (n <= 0) break;
      out.append(buf, static_cast<std::size_t>(n));
      ready = out.find("7F0#55") != std::string::npos;
    }
  }
  ASSERT_TRUE(ready) << "candump did not start: " << out;
  const ::can_frame sent[] = {make_frame(0x123, {0xDE, 0xAD, 0xBE, 0xEF}),
                              make_frame(0x1ABCDEF | CAN_EFF_FLAG, {1, 2, 3, 4, 5, 6, 7, 8}),
                              make_frame(0x124, {}), make_frame(0x125 | CAN_RTR_FLAG, {})};
  for (const auto& f : sent) ASSERT_EQ(a_->send(f), BusStatus::Ok);
  char buf[4096];
  for (;;) {  // candump exits 1 s after the last frame (-T 1000)
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n <= 0) break;
    out.append(buf, static_cast<std::size_t>(n));
  }
  ::pclose(p);
  const CandumpLog log = parse_candump_text(out);
  EXPECT_EQ(log.error_count, 0u) << out;
  std::vector<CandumpEntry> ours;
  for (const auto& e : log.entries)
    if (e.frame.can_id != 0x7F0) ours.push_back(e);
  ASSERT_EQ(ours.size(), 4u) << out;
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(ours[i].channel, "vcan0");
    EXPECT_EQ(ours[i].frame.can_id, sent[i].can_id) << i;
    EXPECT_TRUE(test::same_frame(ours[i].frame, sent[i])) << i;
  }
}

}  // namespace
}  // namespace tether::can
