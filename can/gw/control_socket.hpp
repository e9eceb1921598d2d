// The gateway's control interface: an AF_UNIX datagram socket at a file path. A client sends
// one command per datagram (text, see handle_command() in impair.hpp) and gets one reply
// datagram back. The client binds an autobound abstract address so that replies can reach it.
//
// Contract (the socket is private to the user who runs the gateway):
//  - open(PATH) never removes what it cannot prove is a stale socket of this user: a PATH that
//    exists and is not a socket, is owned by another user, or has a listener (another gateway)
//    is refused with a one-line error. The socket file is created mode 0600 and removed by the
//    destructor only if it is still the file this server bound.
//  - Every request's sender is checked (SO_PASSCRED, SCM_CREDENTIALS): only the server's own
//    effective uid is served; others are dropped unanswered and counted (refused_peer()).
//  - A request longer than kMaxRequestBytes is refused as a whole (never truncated and run):
//    the sender gets an "err" reply; counted in refused_too_long().
//  - reply() answers the sender of the last request read, nobody else.
//  - control_request() connects its socket to PATH, so the only datagram it can receive is the
//    server's, and it checks that the reply's sender has the client's effective uid.
#pragma once

#include <sys/types.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace tether::can::gw {

inline constexpr size_t kMaxRequestBytes = 1024;

class ControlServer {
 public:
  ControlServer() = default;
  ~ControlServer();
  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;
  bool open(const std::string& path, std::string& err);
  int fd() const { return fd_; }
  // Reads one waiting, acceptable request (non-blocking); returns false if none is left.
  // Refused datagrams on the way are consumed (see the contract). reply() answers it.
  bool read_request(std::string& text);
  void reply(std::string_view text);
  uint64_t refused_peer() const { return refused_peer_; }
  uint64_t refused_too_long() const { return refused_too_long_; }

 private:
  void reply_to(const void* addr, unsigned len, std::string_view text);
  int fd_ = -1;
  std::string path_;
  dev_t dev_ = 0;
  ino_t ino_ = 0;
  char peer_[128] = {};
  unsigned peer_len_ = 0;
  uint64_t refused_peer_ = 0;
  uint64_t refused_too_long_ = 0;
};

// Sends one command and waits up to timeout_ms for the reply. Returns false with a one-line
// message in err when the socket is missing or nobody answers.
bool control_request(const std::string& path, std::string_view command, int timeout_ms,
                     std::string& reply, std::string& err);

}  // namespace tether::can::gw
