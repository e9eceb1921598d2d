// open_bus(spec): bad specs and missing interfaces give a one-line error, never a crash.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>

#include "can/bus/bus.hpp"

namespace tether::can {
namespace {

void expect_one_line_error(const OpenResult& r, std::string_view spec) {
  EXPECT_FALSE(r.bus) << spec;
  EXPECT_FALSE(r.error.empty()) << spec;
  EXPECT_EQ(r.error.find('\n'), std::string::npos) << r.error;
}

TEST(OpenBus, BadSpecsGiveOneLineErrors) {
  for (std::string_view s : {"", "tcp:rig", "unix:", "mem:", "unix:a/b", "mem:..", "unix:a b",
                             "way-too-long-interface-name", "bad/if", "ctl\x01"}) {
    const OpenResult r = open_bus(s);
    expect_one_line_error(r, s);
  }
  EXPECT_NE(open_bus("tcp:rig").error.find("unknown kind"), std::string::npos);
  EXPECT_NE(open_bus("").error.find("empty"), std::string::npos);
}

TEST(OpenBus, SpecsPickTheBackend) {
  auto m = open_bus("mem:pick");
  ASSERT_TRUE(m.bus) << m.error;
  EXPECT_EQ(m.bus->name(), "mem:pick");
  auto u = open_bus("unix:tether-open-bus-test");
  ASSERT_TRUE(u.bus) << u.error;
  EXPECT_EQ(u.bus->name(), "unix:tether-open-bus-test");
}

bool kernel_has_can() {
  const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd >= 0) {
    ::close(fd);
    return true;
  }
  return false;
}

TEST(OpenBus, MissingInterfaceNamesSetupScriptAndUnixFallback) {
  const OpenResult r = open_bus("nosuchcan9");
  expect_one_line_error(r, "nosuchcan9");
  EXPECT_NE(r.error.find("scripts/setup-vcan.sh"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("unix:NAME"), std::string::npos) << r.error;
  if (kernel_has_can())
    EXPECT_NE(r.error.find("no interface 'nosuchcan9'"), std::string::npos) << r.error;
  else  // this project's machines: socket(AF_CAN) fails with EAFNOSUPPORT
    EXPECT_NE(r.error.find("no CAN support"), std::string::npos) << r.error;
}

TEST(OpenBus, NonCanInterfaceIsRefusedClearly) {
  const OpenResult r = open_bus("lo");
  expect_one_line_error(r, "lo");
  EXPECT_NE(r.error.find("unix:NAME"), std::string::npos) << r.error;
}

}  // namespace
}  // namespace tether::can
