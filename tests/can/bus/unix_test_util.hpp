#pragma once
// The unix bus tests' shared fixture: a bus in a TempBusDir, raw AF_UNIX sockets beside it.
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <string>
#include <string_view>

#include "can/bus/unix_bus.hpp"
#include "tests/can/bus/test_util.hpp"

namespace tether::can::test {

inline std::unique_ptr<UnixBus> open_unix(const TempBusDir& d, std::string_view name) {
  auto r = open_unix_bus(name, UnixBusOptions{d.path});
  EXPECT_TRUE(r.bus) << r.error;
  return std::unique_ptr<UnixBus>(static_cast<UnixBus*>(r.bus.release()));
}

// A datagram socket bound at path (e.g. a fake member in a bus folder), or -1.
inline int raw_socket_at(const std::string& path) {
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

// One datagram of n bytes to the socket at path, from an unbound socket.
inline bool raw_send_to(const std::string& path, const void* p, std::size_t n) {
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
  const bool ok = ::sendto(fd, p, n, 0, reinterpret_cast<sockaddr*>(&a), sizeof a) == static_cast<ssize_t>(n);
  ::close(fd);
  return ok;
}

}  // namespace tether::can::test
