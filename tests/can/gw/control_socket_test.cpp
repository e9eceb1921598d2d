#include "can/gw/control_socket.hpp"

#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>

namespace tether::can::gw {
namespace {

std::string temp_dir() {
  char tmpl[] = "/tmp/tether-ctl-test-XXXXXX";
  const char* d = ::mkdtemp(tmpl);
  EXPECT_NE(d, nullptr);
  return d ? d : "/tmp";
}

bool exists(const std::string& p) {
  struct stat st{};
  return ::lstat(p.c_str(), &st) == 0;
}

// Serves requests on a thread: every request is answered "ok <request size>".
struct Server {
  ControlServer s;
  std::atomic<bool> stop{false};
  std::thread t;
  void start() {
    t = std::thread([this] {
      std::string req;
      while (!stop) {
        while (s.read_request(req)) s.reply("ok " + std::to_string(req.size()));
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    });
  }
  ~Server() {
    stop = true;
    if (t.joinable()) t.join();
  }
};

TEST(ControlSocket, RefusesToRemoveAFileThatIsNotASocket) {
  const std::string d = temp_dir();
  const std::string p = d + "/precious.txt";
  std::ofstream(p) << "keep me\n";
  ControlServer s;
  std::string err;
  EXPECT_FALSE(s.open(p, err));
  EXPECT_NE(err.find("not a socket"), std::string::npos) << err;
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "keep me");
}

TEST(ControlSocket, RefusesASocketWithAListenerAndReplacesAStaleOne) {
  const std::string d = temp_dir();
  const std::string p = d + "/gw.sock";
  {
    ControlServer first;
    std::string err;
    ASSERT_TRUE(first.open(p, err)) << err;
    ControlServer second;
    EXPECT_FALSE(second.open(p, err));
    EXPECT_NE(err.find("in use"), std::string::npos) << err;
    EXPECT_TRUE(exists(p));
  }
  // A stale socket file (its owner gone without removing it): taken over.
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strcpy(a.sun_path, p.c_str());
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ::close(fd);
  ASSERT_TRUE(exists(p));
  ControlServer again;
  std::string err;
  EXPECT_TRUE(again.open(p, err)) << err;
  struct stat st{};
  ASSERT_EQ(::lstat(p.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
}

TEST(ControlSocket, OverlongRequestIsRefusedNotTruncatedAndRun) {
  const std::string d = temp_dir();
  const std::string p = d + "/gw.sock";
  Server srv;
  std::string err;
  ASSERT_TRUE(srv.s.open(p, err)) << err;
  srv.start();
  std::string reply;
  ASSERT_TRUE(control_request(p, std::string(1024, 'x'), 2000, reply, err)) << err;
  EXPECT_EQ(reply, "ok 1024");
  ASSERT_TRUE(control_request(p, "clear" + std::string(2000, ' '), 2000, reply, err)) << err;
  EXPECT_EQ(reply.rfind("err", 0), 0u) << reply;
  EXPECT_EQ(srv.s.refused_too_long(), 1u);
}

TEST(ControlSocket, RequestFromAnotherUserIsDroppedUnanswered) {
  if (::geteuid() != 0) GTEST_FAIL() << "cannot run: needs root to send as another uid";
  const std::string d = temp_dir();
  ::chmod(d.c_str(), 0777);
  const std::string p = d + "/gw.sock";
  Server srv;
  std::string err;
  ASSERT_TRUE(srv.s.open(p, err)) << err;
  ::chmod(p.c_str(), 0666);  // even if the file mode let it through, the peer check stops it
  srv.start();
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    if (::setuid(65534) != 0) ::_exit(3);
    std::string rep, e;
    const bool answered = control_request(p, "stats", 500, rep, e);
    ::_exit(answered ? 1 : 0);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "the other user's request was answered";
  EXPECT_EQ(srv.s.refused_peer(), 1u);
  std::string reply;
  EXPECT_TRUE(control_request(p, "stats", 2000, reply, err)) << err;  // the owner still is served
}

TEST(ControlSocket, ClientIgnoresDatagramsFromAnyoneButTheServer) {
  const std::string d = temp_dir();
  const std::string p = d + "/gw.sock";
  // A "server" that never answers: only an intruder sending to every abstract address could.
  ControlServer silent;
  std::string err;
  ASSERT_TRUE(silent.open(p, err)) << err;
  std::atomic<bool> done{false};
  std::thread intruder([&] {
    // Learn the client's autobound address from the request it sends, then answer first.
    std::string req;
    while (!done && !silent.read_request(req)) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    if (done) return;
    // Re-send "ok forged" from a different socket to the client's address: reply() uses the
    // server socket, so emulate an outsider with a fresh socket and the same peer address.
    const int fd = ::socket(AF_UNIX, SOCK_DGRAM, 0);
    sockaddr_un self{};
    ::socklen_t len = sizeof self;
    (void)len;
    // The peer address is private to ControlServer; read it through /proc is not portable, so
    // the intruder sends to every abstract unix address listed in /proc/net/unix.
    std::ifstream net("/proc/net/unix");
    std::string line;
    while (std::getline(net, line)) {
      const auto at = line.find(" @");
      if (at == std::string::npos) continue;
      const std::string name = line.substr(at + 2);
      sockaddr_un to{};
      to.sun_family = AF_UNIX;
      if (name.size() + 1 > sizeof to.sun_path) continue;
      std::memcpy(to.sun_path + 1, name.data(), name.size());
      (void)::sendto(fd, "ok forged", 9, MSG_DONTWAIT, reinterpret_cast<sockaddr*>(&to),
                     static_cast<socklen_t>(sizeof(sa_family_t) + 1 + name.size()));
    }
    ::close(fd);
  });
  std::string reply;
  const bool got = control_request(p, "stats", 500, reply, err);
  done = true;
  intruder.join();
  EXPECT_FALSE(got) << "took '" << reply << "' from an intruder as the reply";
}

}  // namespace
}  // namespace tether::can::gw
