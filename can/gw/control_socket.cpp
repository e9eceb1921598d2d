#include "can/gw/control_socket.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <algorithm>
#include <cstring>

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
}  // namespace

ControlServer::~ControlServer() {
  if (fd_ >= 0) {
    ::close(fd_);
    ::unlink(path_.c_str());
  }
}

bool ControlServer::open(const std::string& path, std::string& err) {
  sockaddr_un a{};
  if (!make_addr(path, a, err)) return false;
  fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    err = std::string("control socket: ") + std::strerror(errno);
    return false;
  }
  ::unlink(path.c_str());
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    err = "cannot bind control socket " + path + ": " + std::strerror(errno);
    ::close(fd_);
    fd_ = -1;
    return false;
  }
  path_ = path;
  return true;
}

bool ControlServer::read_request(std::string& text) {
  if (fd_ < 0) return false;
  char buf[1024];
  sockaddr_un from{};
  socklen_t len = sizeof from;
  const ssize_t n = ::recvfrom(fd_, buf, sizeof buf, 0, reinterpret_cast<sockaddr*>(&from), &len);
  if (n < 0) return false;
  text.assign(buf, static_cast<size_t>(n));
  peer_len_ = std::min<unsigned>(static_cast<unsigned>(len), sizeof peer_);
  std::memcpy(peer_, &from, peer_len_);
  return true;
}

void ControlServer::reply(std::string_view text) {
  if (fd_ < 0 || peer_len_ <= sizeof(sa_family_t)) return;  // unbound client: cannot answer
  (void)::sendto(fd_, text.data(), text.size(), MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(peer_),
                 peer_len_);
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
  bool ok = ::bind(fd, reinterpret_cast<sockaddr*>(&self), sizeof(sa_family_t)) == 0;  // autobind
  if (!ok) err = std::string("autobind: ") + std::strerror(errno);
  if (ok && ::sendto(fd, command.data(), command.size(), 0, reinterpret_cast<sockaddr*>(&a), sizeof a) < 0) {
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
      char buf[65536];
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n < 0) {
        err = std::string("recv: ") + std::strerror(errno);
        ok = false;
      } else {
        reply.assign(buf, static_cast<size_t>(n));
      }
    }
  }
  ::close(fd);
  return ok;
}

}  // namespace tether::can::gw
