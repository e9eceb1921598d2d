#include "can/bus/socketcan_bus.hpp"

#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <vector>

#include "can/bus/detail.hpp"

namespace tether::can {
namespace {

constexpr const char* kHint =
    "create it with scripts/setup-vcan.sh (or run in the vcan VM: scripts/vcan-vm.sh), "
    "or use the AF_UNIX bus instead: unix:NAME";
constexpr const char* kHintNoCan =
    "on a kernel with CAN, scripts/setup-vcan.sh creates vcan0; here run in the vcan VM "
    "(scripts/vcan-vm.sh) or use the AF_UNIX bus instead: unix:NAME";

class SocketCanBus final : public Bus {
 public:
  SocketCanBus(int fd, std::string ifname) : fd_(fd), ifname_(std::move(ifname)), rx_(fd) {}
  ~SocketCanBus() override {
    if (fd_ >= 0) ::close(fd_);
  }

  BusStatus send(const ::can_frame& f) override {
    try {
      return send_impl(f);
    } catch (...) {
      ++counters_.tx_errors;
      return BusStatus::Error;
    }
  }
  BusStatus receive(RxFrame& out, int64_t timeout_ns) override {
    try {
      return receive_impl(out, timeout_ns);
    } catch (...) {
      return BusStatus::Error;
    }
  }

  bool set_filters(std::span<const ::can_filter> filters) override {
    const ::can_filter all{0, 0};
    const void* p = filters.empty() ? static_cast<const void*>(&all) : static_cast<const void*>(filters.data());
    const std::size_t n = filters.empty() ? 1 : filters.size();
    if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, p, static_cast<socklen_t>(n * sizeof(::can_filter))) != 0) {
      try {
        last_error_ = ifname_ + ": CAN_RAW_FILTER failed: " + std::strerror(errno);
      } catch (...) {
      }
      return false;
    }
    return true;
  }

  int poll_fd() const override { return fd_; }
  const BusCounters& counters() const override { return counters_; }
  std::string_view name() const override { return ifname_; }

 private:
  BusStatus send_impl(const ::can_frame& f) {
    if (f.can_dlc > CAN_MAX_DLEN) {
      ++counters_.tx_invalid;
      last_error_ = "send: can_dlc > 8 rejected";
      return BusStatus::Error;
    }
    ::can_frame w = f;
    w.__pad = 0;
    w.__res0 = 0;
    ssize_t n;
    do {
      n = ::send(fd_, &w, sizeof w, MSG_DONTWAIT | MSG_NOSIGNAL);
    } while (n < 0 && errno == EINTR);
    if (n == static_cast<ssize_t>(sizeof w)) {
      ++counters_.tx_frames;
      return BusStatus::Ok;
    }
    const int e = n < 0 ? errno : EIO;
    if (e == ENOBUFS || e == EAGAIN || e == EWOULDBLOCK) {
      ++counters_.tx_queue_full;
      return BusStatus::TxQueueFull;
    }
    ++counters_.tx_errors;
    last_error_ = ifname_ + ": send failed: " + std::strerror(e) + (e == ENETDOWN ? " (interface is down)" : "");
    return BusStatus::Error;
  }

  BusStatus receive_impl(RxFrame& out, int64_t timeout_ns) {
    const int64_t deadline = timeout_ns > 0 ? detail::monotonic_ns() + timeout_ns : 0;
    for (;;) {
      detail::RecvBuffer<CANFD_MTU, CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(uint32_t)) + 64> b;
      const detail::RecvResult r = detail::recv_one(rx_, b, timeout_ns, deadline);
      if (r.status == detail::RecvStatus::Timeout) return BusStatus::Timeout;
      if (r.status == detail::RecvStatus::Failed) {
        const int e = r.error;
        last_error_ = ifname_ + ": recvmsg: " + std::strerror(e);
        if (e == ENETDOWN) {
          // The interface went down: the kernel reports it once on the socket, which stays
          // bound and receives again once the interface is up. Transient, not an end.
          last_error_ += " (interface is down; frames resume when it is up again)";
          return BusStatus::Error;
        }
        return e == ENODEV ? BusStatus::Closed : BusStatus::Error;  // ENODEV: the interface is gone
      }
      msghdr& m = b.msg;
      out.timestamp_ns = 0;
      for (cmsghdr* c = CMSG_FIRSTHDR(&m); c; c = CMSG_NXTHDR(&m, c)) {
        if (c->cmsg_level != SOL_SOCKET) continue;
        if (c->cmsg_type == SO_TIMESTAMPNS) {
          timespec t;
          std::memcpy(&t, CMSG_DATA(c), sizeof t);
          out.timestamp_ns = detail::to_ns(t);
        } else if (c->cmsg_type == SO_RXQ_OVFL) {
          uint32_t drops;
          std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
          counters_.rx_dropped = drops;  // cumulative for this socket
        }
      }
      if (r.bytes != CAN_MTU) {
        ++counters_.rx_malformed;
        continue;
      }
      std::memcpy(&out.frame, b.data, sizeof out.frame);
      if (out.frame.can_dlc > CAN_MAX_DLEN) {
        ++counters_.rx_malformed;
        continue;
      }
      if (out.timestamp_ns == 0) out.timestamp_ns = detail::realtime_ns();
      if (out.frame.can_id & CAN_ERR_FLAG) {
        account_error_frame(out.frame, counters_);
        if (!receive_error_frames_) continue;
      }
      ++counters_.rx_frames;
      return BusStatus::Ok;
    }
  }

  int fd_;
  std::string ifname_;
  detail::TimedReceiver rx_;
  BusCounters counters_;
};

bool valid_ifname(std::string_view n) {
  if (n.empty() || n.size() >= IFNAMSIZ) return false;
  for (char ch : n)
    if (ch == '/' || ch == ':' || ch <= ' ' || ch > '~') return false;
  return true;
}

}  // namespace

OpenResult open_socketcan_bus(std::string_view ifname_view) {
  OpenResult r;
  try {
    const std::string ifname(ifname_view);
    if (!valid_ifname(ifname)) {
      r.error = "bad bus spec '" + ifname + "': not an interface name (1-15 printable characters), unix:NAME or mem:NAME";
      return r;
    }
    const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);  // blocking: see TimedReceiver
    if (fd < 0) {
      const int e = errno;
      if (e == EAFNOSUPPORT || e == EPROTONOSUPPORT || e == ESOCKTNOSUPPORT)
        r.error = "SocketCAN " + ifname + ": this kernel has no CAN support (socket(AF_CAN): " + std::strerror(e) +
                  "); " + kHintNoCan;
      else
        r.error = "SocketCAN " + ifname + ": socket(AF_CAN) failed: " + std::strerror(e);
      return r;
    }
    auto fail = [&](const std::string& msg) {
      ::close(fd);
      r.error = msg;
      return std::move(r);
    };
    const unsigned idx = ::if_nametoindex(ifname.c_str());
    if (idx == 0) return fail("SocketCAN: no interface '" + ifname + "' (" + std::strerror(errno) + "); " + kHint);
    const can_err_mask_t err_mask = CAN_ERR_MASK;
    const int zero = 0, one = 1;
    if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) != 0 ||
        ::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &zero, sizeof zero) != 0 ||
        ::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) != 0 ||
        ::setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) != 0)
      return fail("SocketCAN " + ifname + ": setsockopt failed: " + std::strerror(errno));
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = static_cast<int>(idx);
    if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
      const int e = errno;
      return fail("SocketCAN: cannot bind to '" + ifname + "' (" + std::strerror(e) + ")" +
                  (e == ENODEV ? ": not a CAN interface; " + std::string(kHint) : std::string()));
    }
    r.bus = std::make_unique<SocketCanBus>(fd, ifname);
  } catch (...) {
    r.bus.reset();
    r.error = "SocketCAN: out of memory";
  }
  return r;
}

}  // namespace tether::can
