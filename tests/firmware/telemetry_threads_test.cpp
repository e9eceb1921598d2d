// The threaded parts of tether-fw's telemetry: the SPSC ring between the control loop and the
// writer thread, and TelemetryWriter end to end. Run in the release suite, and under
// ThreadSanitizer by scripts/test.sh (build-tsan/), where a data race fails the test.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>
#include <thread>

#include "firmware/telemetry.hpp"

namespace tether::fw {
namespace {

TEST(TelemetryThreads, RingHandsEveryValueAcrossThreadsInOrder) {
  static SpscRing<uint64_t, 64> ring;  // small: the producer meets a full ring often
  constexpr uint64_t kCount = 200'000;
  std::thread consumer([] {
    uint64_t expect = 0, v = 0;
    while (expect < kCount) {
      if (ring.try_pop(v)) {
        ASSERT_EQ(v, expect);
        ++expect;
      } else {
        std::this_thread::yield();
      }
    }
  });
  for (uint64_t i = 0; i < kCount;) {
    if (ring.try_push(i)) {
      ++i;
    } else {
      std::this_thread::yield();
    }
  }
  consumer.join();
  EXPECT_EQ(ring.size(), 0u);
}

TelemetryRow row(uint32_t k) {
  TelemetryRow r{};
  r.t_s = k;
  r.ctrl_time_s = k;
  r.sample = k;
  r.theta_deg = -82.82 + 1e-3 * k;
  r.mode = Mode::Maneuver;
  r.setpoint_valid = true;
  r.res_u_cmd_ohm = 100.0 + k;
  r.saturation = Saturation::None;
  return r;
}

TEST(TelemetryThreads, BlockingWriterLosesNoRowWhileTheLoopPushesFasterThanItWrites) {
  const std::string path = ::testing::TempDir() + "telemetry_threads_blocking.csv";
  constexpr uint32_t kRows = 60'000;  // more than the ring holds (16384)
  {
    TelemetryWriter w;
    std::string err;
    ASSERT_TRUE(w.open(path, /*blocking=*/true, err)) << err;
    for (uint32_t k = 0; k < kRows; ++k) w.push(row(k));
    w.close();
    EXPECT_EQ(w.rows_written(), kRows);
    EXPECT_EQ(w.rows_dropped(), 0u);
  }
  std::ifstream in(path);
  std::string line;
  uint32_t lines = 0;
  while (std::getline(in, line)) ++lines;
  EXPECT_EQ(lines, kRows + 1);  // header + one line per row
  std::remove(path.c_str());
}

TEST(TelemetryThreads, RealTimeWriterCountsEveryRowAsWrittenOrDropped) {
  const std::string path = ::testing::TempDir() + "telemetry_threads_rt.csv";
  constexpr uint32_t kRows = 50'000;
  TelemetryWriter w;
  std::string err;
  ASSERT_TRUE(w.open(path, /*blocking=*/false, err)) << err;
  for (uint32_t k = 0; k < kRows; ++k) w.push(row(k));
  w.close();
  EXPECT_EQ(w.rows_written() + w.rows_dropped(), kRows);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace tether::fw
