#pragma once
// Internal helpers shared by the backends (not part of the interface).
#include <linux/can.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <time.h>

#include <cerrno>
#include <cstddef>
#include <cstdint>

#include "common/clock.hpp"

namespace tether::can::detail {

using tether::monotonic_ns;  // common/clock.hpp
using tether::realtime_ns;
using tether::to_ns;
using tether::to_timespec;

// A receive system call on a BLOCKING socket with a timeout, in as few system calls as possible
// (one helper, wait(), for both recvmsg() and recvmmsg(): the call is passed in and gets the
// flags to use):
//   timeout 0   -> call(MSG_DONTWAIT);
//   timeout < 0 -> call(block) under SO_RCVTIMEO 0 (= no limit);
//   long waits  -> call(block) under SO_RCVTIMEO set a safety margin below the time left
//                  (the kernel rounds it UP to whole jiffies, <= 10 ms), then ppoll() for the
//                  exact remainder; the SO_RCVTIMEO value is quantised and cached so a loop
//                  that keeps asking for similar timeouts pays no setsockopt();
//   short waits -> ppoll() + call(MSG_DONTWAIT).
// `block` is the flag of a waiting call: 0 for recvmsg(), MSG_WAITFORONE for recvmmsg() (wait
// for the first datagram, then take those already queued).
// now_ns: the caller's CLOCK_MONOTONIC reading from which it computed deadline_ns just before
// (saves a clock read per wait), or -1 to read the clock here.
// Returns the call's result; -1 with errno EAGAIN on timeout, EINTR passed through.
class TimedReceiver {
 public:
  explicit TimedReceiver(int fd = -1) : fd_(fd) {}
  void reset(int fd) {
    fd_ = fd;
    timeo_ns_ = -1;
  }
  template <class Call>
  auto wait(int64_t timeout_ns, int64_t deadline_ns, int block, Call&& call, int64_t now_ns = -1)
      -> decltype(call(0)) {
    if (timeout_ns == 0) return call(MSG_DONTWAIT);
    if (timeout_ns < 0) {
      if (!set_timeo(0)) return -1;
      return call(block);
    }
    int64_t left = deadline_ns - (now_ns >= 0 ? now_ns : monotonic_ns());
    if (left <= 0) return call(MSG_DONTWAIT);
    if (left >= kSlack + kQuantum) {
      const int64_t q = ((left - kSlack) / kQuantum) * kQuantum;
      if (!set_timeo(q)) return -1;
      const auto n = call(block);
      if (n >= 0 || (errno != EAGAIN && errno != EWOULDBLOCK)) return n;
      left = deadline_ns - monotonic_ns();
      if (left <= 0) {
        errno = EAGAIN;
        return -1;
      }
    }
    pollfd p{fd_, POLLIN, 0};
    const timespec ts = to_timespec(left);
    const int rc = ::ppoll(&p, 1, &ts, nullptr);
    if (rc < 0) return -1;
    if (rc == 0) {
      errno = EAGAIN;
      return -1;
    }
    return call(MSG_DONTWAIT);
  }
  // One datagram.
  ssize_t recv(msghdr& m, int64_t timeout_ns, int64_t deadline_ns) {
    return wait(timeout_ns, deadline_ns, 0, [&](int flags) { return ::recvmsg(fd_, &m, flags); });
  }
  // Up to vlen datagrams: waits (as recv() does) for the first, then takes those already queued.
  // Returns how many, or -1.
  int recv_many(mmsghdr* v, unsigned vlen, int64_t timeout_ns, int64_t deadline_ns, int64_t now_ns = -1) {
    return wait(timeout_ns, deadline_ns, MSG_WAITFORONE,
                [&](int flags) { return ::recvmmsg(fd_, v, vlen, flags, nullptr); }, now_ns);
  }

 private:
  static constexpr int64_t kSlack = 10'000'000;    // >= one jiffy at HZ 100
  static constexpr int64_t kQuantum = 10'000'000;  // SO_RCVTIMEO granularity we use
  bool set_timeo(int64_t ns) {
    if (ns == timeo_ns_) return true;
    timeval tv{};
    tv.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
    tv.tv_usec = static_cast<suseconds_t>((ns % 1'000'000'000) / 1000);
    if (::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv) != 0) return false;
    timeo_ns_ = ns;
    return true;
  }
  int fd_;
  int64_t timeo_ns_ = -1;
};

// The buffers of one recv_one() call: the datagram, its ancillary data (SO_TIMESTAMPNS, ...), and
// the msghdr that describes them. After a Datagram result, msg.msg_flags and CMSG_FIRSTHDR(&msg)
// are those of that datagram. Holds pointers into itself: a stack local, never copied.
template <std::size_t DataBytes, std::size_t ControlBytes>
struct RecvBuffer {
  alignas(::can_frame) unsigned char data[DataBytes];
  alignas(cmsghdr) char control[ControlBytes];
  iovec io;
  msghdr msg;
};

enum class RecvStatus { Datagram, Timeout, Failed };
struct RecvResult {
  RecvStatus status;
  std::size_t bytes;  // Datagram: bytes received (msg.msg_flags & MSG_TRUNC: it was longer)
  int error;          // Failed: recvmsg's errno (never EINTR, EAGAIN or EWOULDBLOCK); else 0
};

// One datagram through rx.recv() into b: the msghdr is built afresh for every attempt (recvmsg
// shrinks msg_controllen), EINTR is retried under the same timeout/deadline, EAGAIN/EWOULDBLOCK
// is Timeout, any other error is Failed with its errno.
template <std::size_t DataBytes, std::size_t ControlBytes>
RecvResult recv_one(TimedReceiver& rx, RecvBuffer<DataBytes, ControlBytes>& b, int64_t timeout_ns,
                    int64_t deadline_ns) {
  for (;;) {
    b.io = iovec{b.data, sizeof b.data};
    b.msg = msghdr{};
    b.msg.msg_iov = &b.io;
    b.msg.msg_iovlen = 1;
    b.msg.msg_control = b.control;
    b.msg.msg_controllen = sizeof b.control;
    const ssize_t n = rx.recv(b.msg, timeout_ns, deadline_ns);
    if (n >= 0) return {RecvStatus::Datagram, static_cast<std::size_t>(n), 0};
    const int e = errno;
    if (e == EAGAIN || e == EWOULDBLOCK) return {RecvStatus::Timeout, 0, 0};
    if (e != EINTR) return {RecvStatus::Failed, 0, e};
  }
}

}  // namespace tether::can::detail
