#include "common/cli_error.hpp"

#include <gtest/gtest.h>

#include <string>

namespace tether::cli {
namespace {

TEST(CliError, OneLineReplacesControlCharactersAndBoundsLength) {
  EXPECT_EQ(one_line("a\nb\tc\x01"), "a b c?");
  const std::string big(1000, 'x');
  const std::string out = one_line(big);
  EXPECT_EQ(out.size(), 403u);
  EXPECT_EQ(out.substr(400), "...");
}

TEST(CliError, ParseErrorGivesUsageExitAndHelpGivesZero) {
  CLI::App app{"t", "tether-t"};
  double x = 0;
  app.add_option("--x", x);
  const char* bad[] = {"tether-t", "--nope"};
  ::testing::internal::CaptureStderr();
  EXPECT_EQ(parse_or_exit_code(app, 2, bad, "tether-t"), kExitUsage);
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(err.rfind("tether-t: error: ", 0), 0u) << err;
  EXPECT_EQ(err.find('\n'), err.size() - 1) << err;

  CLI::App app2{"t", "tether-t"};
  const char* help[] = {"tether-t", "--help"};
  ::testing::internal::CaptureStdout();
  EXPECT_EQ(parse_or_exit_code(app2, 2, help, "tether-t"), 0);
  (void)::testing::internal::GetCapturedStdout();

  CLI::App app3{"t", "tether-t"};
  app3.add_option("--x", x);
  const char* ok[] = {"tether-t", "--x", "2.5"};
  EXPECT_EQ(parse_or_exit_code(app3, 3, ok, "tether-t"), -1);
  EXPECT_EQ(x, 2.5);
}

}  // namespace
}  // namespace tether::cli
