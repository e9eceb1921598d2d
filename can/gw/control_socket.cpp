#include "can/gw/control_socket.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <vector>

namespace tether::can::gw {

namespace {
bool make_addr(const std::string& path, sockaddr_un& a, std::string& err) {
  std::memset(&a, 0, sizeof a);
  a.sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof a.sun_path) {
    err = "control socket path '" + path + "' is empty or longer than 107 characters";
    return false;
  }
  std::memcpy(a.sun_path, path.data(), path.size());
  return true;
}

// Removes PATH only when it is provably a stale socket of this user; true when PATH is free.
bool clear_stale_socket(const std::string& path, const sockaddr_un& a, std::string& err) {
  struct stat st{};
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return true;
    err = "control socket " + path + ": " + std::strerror(errno);
    return false;
  }
  if (!S_ISSOCK(st.st_mode)) {
    err = "control socket path " + path + " exists and is not a socket: refusing to remove it";
    return false;
  }
  if (st.st_uid != ::geteuid()) {
    err = "control socket " + path + " belongs to uid " + std::to_string(st.st_uid) + ": refusing to remove it";
    return false;
  }
  const int probe = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (probe < 0) {
    err = std::string("control socket: ") + std::strerror(errno);
    return false;
  }
  const int rc = ::connect(probe, reinterpret_cast<const sockaddr*>(&a), sizeof a);
  const int e = errno;
  ::close(probe);
  if (rc == 0) {
    err = "control socket " + path + " is in use (another tether-gw?): refusing to take it over";
    return false;
  }
  if (e != ECONNREFUSED) {
    err = "control socket " + path + ": cannot tell whether it is stale: " + std::strerror(e);
    return false;
  }
  if (::unlink(path.c_str()) != 0 && errno != ENOENT) {
    err = "cannot remove stale control socket " + path + ": " + std::strerror(errno);
    return false;
  }
  return true;
}

// The sender's credentials of a datagram received with SO_PASSCRED; false when none came.
bool sender_uid(msghdr& m, uid_t& uid) {
  for (cmsghdr* c = CMSG_FIRSTHDR(&m); c != nullptr; c = CMSG_NXTHDR(&m, c)) {
    if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_CREDENTIALS &&
        c->cmsg_len >= CMSG_LEN(sizeof(ucred))) {
      ucred cr{};
      std::memcpy(&cr, CMSG_DATA(c), sizeof cr);
      uid = cr.uid;
      return true;
    }
  }
  return false;
}

bool enable_passcred(int fd) {
  const int one = 1;
  return ::setsockopt(fd, SOL_SOCKET, SO_PASSCRED, &one, sizeof one) == 0;
}
}  // namespace

ControlServer::~ControlServer() {
  if (fd_ >= 0) {
    ::close(fd_);
    struct stat st{};
    if (::lstat(path_.c_str(), &st) == 0 && S_ISSOCK(st.st_mode) && st.st_dev == dev_ && st.st_ino == ino_)
      ::unlink(path_.c_str());
  }
}

bool ControlServer::open(const std::string& path, std::string& err) {
  sockaddr_un a{};
  if (!make_addr(path, a, err)) return false;
  if (!clear_stale_socket(path, a, err)) return false;
  fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    err = std::string("control socket: ") + std::strerror(errno);
    return false;
  }
  if (!enable_passcred(fd_)) {
    err = std::string("control socket SO_PASSCRED: ") + std::strerror(errno);
    ::close(fd_);
    fd_ = -1;
    return false;
  }
  const mode_t old_mask = ::umask(0177);  // the socket file: 0600
  const int rc = ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
  const int e = errno;
  ::umask(old_mask);
  struct stat st{};
  if (rc != 0 || ::lstat(path.c_str(), &st) != 0) {
    err = "cannot bind control socket " + path + ": " + std::strerror(rc != 0 ? e : errno);
    ::close(fd_);
    fd_ = -1;
    return false;
  }
  path_ = path;
  dev_ = st.st_dev;
  ino_ = st.st_ino;
  return true;
}

void ControlServer::reply_to(const void* addr, unsigned len, std::string_view text) {
  if (len <= sizeof(sa_family_t)) return;  // unbound client: cannot answer
  (void)::sendto(fd_, text.data(), text.size(), MSG_DONTWAIT, static_cast<const sockaddr*>(addr), len);
}

bool ControlServer::read_request(std::string& text) {
  if (fd_ < 0) return false;
  char buf[kMaxRequestBytes];
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(ucred))];
  for (;;) {
    sockaddr_un from{};
    iovec iov{buf, sizeof buf};
    msghdr m{};
    m.msg_name = &from;
    m.msg_namelen = sizeof from;
    m.msg_iov = &iov;
    m.msg_iovlen = 1;
    m.msg_control = control;
    m.msg_controllen = sizeof control;
    // MSG_TRUNC: the datagram's real length, so an over-long request is seen as one.
    const ssize_t n = ::recvmsg(fd_, &m, MSG_TRUNC | MSG_CMSG_CLOEXEC);
    if (n < 0) return false;
    uid_t uid = 0;
    if (!sender_uid(m, uid) || uid != ::geteuid()) {
      ++refused_peer_;
      continue;
    }
    const unsigned len = std::min<unsigned>(static_cast<unsigned>(m.msg_namelen), sizeof peer_);
    if (static_cast<size_t>(n) > kMaxRequestBytes) {
      ++refused_too_long_;
      reply_to(&from, len, "err request of " + std::to_string(n) + " bytes refused (at most " +
                               std::to_string(kMaxRequestBytes) + ")");
      continue;
    }
    text.assign(buf, static_cast<size_t>(n));
    peer_len_ = len;
    std::memcpy(peer_, &from, peer_len_);
    return true;
  }
}

void ControlServer::reply(std::string_view text) {
  if (fd_ < 0) return;
  reply_to(peer_, peer_len_, text);
}

bool control_request(const std::string& path, std::string_view command, int timeout_ms,
                     std::string& reply, std::string& err) {
  sockaddr_un a{};
  if (!make_addr(path, a, err)) return false;
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    err = std::string("socket: ") + std::strerror(errno);
    return false;
  }
  sockaddr_un self{};
  self.sun_family = AF_UNIX;
  bool ok = enable_passcred(fd);
  if (!ok) err = std::string("SO_PASSCRED: ") + std::strerror(errno);
  if (ok && ::bind(fd, reinterpret_cast<sockaddr*>(&self), sizeof(sa_family_t)) != 0) {  // autobind
    err = std::string("autobind: ") + std::strerror(errno);
    ok = false;
  }
  // Connected: the kernel delivers to this socket only datagrams from the socket at PATH.
  if (ok && (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
             ::send(fd, command.data(), command.size(), 0) < 0)) {
    err = "cannot reach gateway control socket " + path + ": " + std::strerror(errno) +
          " (is tether-gw running with --control " + path + "?)";
    ok = false;
  }
  if (ok) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) {
      err = "no reply from " + path + " within " + std::to_string(timeout_ms) + " ms";
      ok = false;
    } else {
      std::vector<char> buf(65536);
      alignas(cmsghdr) char control[CMSG_SPACE(sizeof(ucred))];
      iovec iov{buf.data(), buf.size()};
      msghdr m{};
      m.msg_iov = &iov;
      m.msg_iovlen = 1;
      m.msg_control = control;
      m.msg_controllen = sizeof control;
      const ssize_t n = ::recvmsg(fd, &m, MSG_CMSG_CLOEXEC);
      uid_t uid = 0;
      if (n < 0) {
        err = std::string("recv: ") + std::strerror(errno);
        ok = false;
      } else if (!sender_uid(m, uid) || uid != ::geteuid()) {
        err = "reply from " + path + " came from another user: ignored";
        ok = false;
      } else {
        reply.assign(buf.data(), static_cast<size_t>(n));
      }
    }
  }
  ::close(fd);
  return ok;
}

}  // namespace tether::can::gw
