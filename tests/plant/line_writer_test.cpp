// tether-plant's LineWriter (CSV and bus log drained by a background thread): every appended
// line reaches the file in order, close() is final, write errors are counted. Also run under
// ThreadSanitizer by scripts/test.sh (build-tsan/).
#include "plant/line_writer.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

namespace tether::plant {
namespace {

TEST(LineWriter, EveryAppendedLineReachesTheFileInOrder) {
  const std::string path = ::testing::TempDir() + "line_writer_order.txt";
  constexpr int kLines = 100'000;
  {
    LineWriter w;
    std::string err;
    ASSERT_TRUE(w.open(path, err)) << err;
    for (int i = 0; i < kLines; ++i) w.append(std::to_string(i) + "\n");
    w.close();
    w.close();  // idempotent
    EXPECT_EQ(w.write_errors(), 0u);
  }
  std::ifstream in(path);
  std::string line;
  int expect = 0;
  while (std::getline(in, line)) {
    ASSERT_EQ(line, std::to_string(expect));
    ++expect;
  }
  EXPECT_EQ(expect, kLines);
  std::remove(path.c_str());
}

TEST(LineWriter, WriteErrorsOnAFullDeviceAreCountedByClose) {
  LineWriter w;
  std::string err;
  ASSERT_TRUE(w.open("/dev/full", err)) << err;
  for (int i = 0; i < 1000; ++i) w.append("0123456789abcdef0123456789abcdef\n");
  w.close();
  EXPECT_GT(w.write_errors(), 0u);
}

TEST(LineWriter, UnopenablePathIsAOneLineError) {
  LineWriter w;
  std::string err;
  EXPECT_FALSE(w.open("/nonexistent-dir/x.csv", err));
  EXPECT_FALSE(err.empty());
  EXPECT_EQ(err.find('\n'), std::string::npos);
}

}  // namespace
}  // namespace tether::plant
