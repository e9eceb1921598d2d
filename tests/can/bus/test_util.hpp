#pragma once
// Small helpers for the bus tests.
#include <linux/can.h>
#include <time.h>

#include <cstdint>
#include <cstring>
#include <initializer_list>

#include "common/clock.hpp"

namespace tether::can::test {

inline ::can_frame make_frame(canid_t id, std::initializer_list<uint8_t> data) {
  ::can_frame f{};
  f.can_id = id;
  f.can_dlc = static_cast<uint8_t>(data.size());
  uint8_t i = 0;
  for (uint8_t b : data) f.data[i++] = b;
  return f;
}

inline ::can_frame seq_frame(canid_t id, uint32_t seq) {
  ::can_frame f{};
  f.can_id = id;
  f.can_dlc = 4;
  for (int i = 0; i < 4; ++i) f.data[i] = static_cast<uint8_t>(seq >> (8 * i));
  return f;
}
inline uint32_t seq_of(const ::can_frame& f) {
  uint32_t s = 0;
  for (int i = 0; i < 4; ++i) s |= uint32_t{f.data[i]} << (8 * i);
  return s;
}

inline bool same_frame(const ::can_frame& a, const ::can_frame& b) {
  return a.can_id == b.can_id && a.can_dlc == b.can_dlc && std::memcmp(a.data, b.data, a.can_dlc) == 0;
}

using tether::monotonic_ns;  // common/clock.hpp
using tether::realtime_ns;

}  // namespace tether::can::test

#include <stdlib.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace tether::can::test {

// A fresh parent folder for unix buses, removed at the end of the test.
struct TempBusDir {
  std::string path;
  TempBusDir() {
    char tmpl[] = "/tmp/tbus-XXXXXX";
    const char* p = ::mkdtemp(tmpl);
    path = p ? p : "";
  }
  ~TempBusDir() {
    std::error_code ec;
    if (!path.empty()) std::filesystem::remove_all(path, ec);
  }
  std::size_t socket_files(const std::string& bus) const {
    std::size_t n = 0;
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(path + "/" + bus, ec))
      if (e.path().extension() == ".sock") ++n;
    return n;
  }
};

// net.unix.max_dgram_qlen: a unix datagram socket holds qlen + 1 datagrams.
inline int unix_dgram_queue_capacity() {
  std::ifstream f("/proc/sys/net/unix/max_dgram_qlen");
  int q = 10;
  f >> q;
  return q + 1;
}

}  // namespace tether::can::test
