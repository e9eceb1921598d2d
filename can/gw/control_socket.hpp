// The gateway's control interface: an AF_UNIX datagram socket at a file path. A client sends
// one command per datagram (text, see handle_command() in impair.hpp) and gets one reply
// datagram back. The client binds an autobound abstract address so that replies can reach it.
#pragma once

#include <string>
#include <string_view>

namespace tether::can::gw {

class ControlServer {
 public:
  ControlServer() = default;
  ~ControlServer();
  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;
  bool open(const std::string& path, std::string& err);  // removes a stale socket file first
  int fd() const { return fd_; }
  // Reads one waiting request (non-blocking); returns false if none. reply() answers it.
  bool read_request(std::string& text);
  void reply(std::string_view text);

 private:
  int fd_ = -1;
  std::string path_;
  char peer_[128] = {};
  unsigned peer_len_ = 0;
};

// Sends one command and waits up to timeout_ms for the reply. Returns false with a one-line
// message in err when the socket is missing or nobody answers.
bool control_request(const std::string& path, std::string_view command, int timeout_ms,
                     std::string& reply, std::string& err);

}  // namespace tether::can::gw
