#pragma once
// Multi-process bus "unix:NAME" over AF_UNIX SOCK_DGRAM sockets (no IP, no broker).
//
// Design (vcan semantics without kernel CAN):
//  * Each node binds one datagram socket  <dir>/<NAME>/<pid>-<n>-<random>.sock , where <dir> is
//    $TETHER_BUS_DIR or /tmp/tether-bus. The directory listing is the member registry.
//  * send() writes the 16 bytes of struct can_frame (exactly, classic CAN) to every other
//    member through one connected, non-blocking socket per peer (MSG_DONTWAIT). A peer whose
//    queue is full (stopped, slow) gets EAGAIN: counted in tx_peer_dropped, never waited on.
//    A peer that died (ECONNREFUSED / ENOENT) is pruned: its socket file is removed and
//    peers_pruned counts it. A node never sends to itself, so it never sees its own frames.
//  * Membership: <dir>/<NAME>/.members is a shared 64-bit generation counter (mmap), bumped
//    by every join, clean leave and prune. send() compares it with one memory load (no system
//    call) and rescans the directory only when it changed (and at least once a second), so a
//    node whose open_bus() has returned receives the next frame any member sends.
//  * receive() reads one datagram; anything that is not exactly 16 bytes with can_dlc <= 8 is
//    counted in rx_malformed and skipped. Filters are applied on receive (rx_filtered).
//    Timestamps: the kernel's SO_TIMESTAMPNS of the datagram, i.e. CLOCK_REALTIME at the moment
//    it was queued to this node (like a SocketCAN receive timestamp).
//  * Kernel limit: a receiving socket holds at most net.unix.max_dgram_qlen + 1 datagrams
//    (default 10 + 1) before senders see EAGAIN. A node that falls more than ~11 frames behind
//    loses frames (counted at the senders); raise the sysctl for bursty traffic.
#include <sys/types.h>

#include <cstddef>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "can/bus/bus.hpp"
#include "can/bus/detail.hpp"

namespace tether::can {

struct UnixBusOptions {
  std::string directory;  // parent of the per-bus folders; empty -> $TETHER_BUS_DIR or /tmp/tether-bus
};

// Default parent directory (honours $TETHER_BUS_DIR).
std::string unix_bus_default_directory();

OpenResult open_unix_bus(std::string_view name, const UnixBusOptions& opt = {});

class UnixBus final : public Bus {
 public:
  ~UnixBus() override;
  UnixBus(const UnixBus&) = delete;
  UnixBus& operator=(const UnixBus&) = delete;

  BusStatus send(const ::can_frame& f) override;
  BusStatus receive(RxFrame& out, int64_t timeout_ns) override;
  bool set_filters(std::span<const ::can_filter> filters) override;
  int poll_fd() const override { return rx_fd_; }
  const BusCounters& counters() const override { return counters_; }
  std::string_view name() const override { return spec_; }

  // Unix-bus specific (tests, diagnostics).
  std::size_t peer_count();                       // after picking up membership changes
  const std::string& socket_path() const { return own_path_; }
  const std::string& bus_directory() const { return dir_; }
  void refresh_peers();                           // full rescan of the directory

 private:
  friend OpenResult open_unix_bus(std::string_view, const UnixBusOptions&);
  UnixBus() = default;
  BusStatus send_impl(const ::can_frame& f);
  BusStatus receive_impl(RxFrame& out, int64_t timeout_ns);
  void check_membership();
  void drop_peer(std::map<std::string, int>::iterator it, bool dead);

  std::string spec_, dir_, own_file_, own_path_;
  void bump_generation();
  int rx_fd_ = -1;
  detail::TimedReceiver rx_;
  uint64_t* generation_ = nullptr;  // shared, see .members
  uint64_t seen_generation_ = ~uint64_t{0};
  std::map<std::string, int> peers_;  // file name -> connected socket
  std::vector<::can_filter> filters_;
  BusCounters counters_;
  int64_t last_rescan_ns_ = 0;
};

}  // namespace tether::can
