// mc::spawn_child, how tether-mc starts its rig processes: a child dies with the process that
// started it (SIGKILL of the parent, as when a ctest or a campaign is killed), and a program
// that cannot be executed is a failed start, not a running child.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <string>
#include <thread>

#include "mc/app.hpp"

namespace tether::mc {
namespace {

// Running: /proc/<pid> exists and is neither a zombie nor dead (an orphan reparented to a
// reaper that has not reaped it yet counts as gone).
bool running(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(f, line)) return false;
  const auto close = line.rfind(')');
  if (close == std::string::npos || close + 2 >= line.size()) return false;
  const char state = line[close + 2];
  return state != 'Z' && state != 'X';
}

TEST(SpawnChild, AChildDiesWhenTheProcessThatStartedItIsKilled) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t parent = ::fork();
  ASSERT_GE(parent, 0);
  if (parent == 0) {  // the parent of the rig process: starts it, reports its pid, waits
    ::close(fds[0]);
    const int c = spawn_child({"/bin/sleep", "120"}, "/dev/null");
    if (::write(fds[1], &c, sizeof c) != static_cast<ssize_t>(sizeof c)) ::_exit(1);
    for (;;) ::pause();
  }
  ::close(fds[1]);
  int child = -1;
  ASSERT_EQ(::read(fds[0], &child, sizeof child), static_cast<ssize_t>(sizeof child));
  ::close(fds[0]);
  ASSERT_GT(child, 0) << "/bin/sleep did not start";
  EXPECT_TRUE(running(child));
  ASSERT_EQ(::kill(parent, SIGKILL), 0);
  int st = 0;
  ASSERT_EQ(::waitpid(parent, &st, 0), parent);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (running(child) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const bool orphan_left = running(child);
  if (orphan_left) ::kill(child, SIGKILL);
  EXPECT_FALSE(orphan_left) << "the child outlived its killed parent";
}

TEST(SpawnChild, AProgramThatCannotBeExecutedIsAFailedStart) {
  EXPECT_EQ(spawn_child({"/nonexistent/tether-nothing"}, "/dev/null"), -1);
  EXPECT_EQ(spawn_child({}, "/dev/null"), -1);
}

TEST(SpawnChild, TheChildWritesItsOutputToTheLogAndItsExitStatusIsSeen) {
  const std::string log = ::testing::TempDir() + "spawn_child_test.log";
  const int pid = spawn_child({"/bin/sh", "-c", "echo out; echo err >&2; exit 3"}, log);
  ASSERT_GT(pid, 0);
  int st = 0;
  ASSERT_EQ(::waitpid(pid, &st, 0), pid);
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 3);
  std::ifstream f(log);
  std::string a, b;
  std::getline(f, a);
  std::getline(f, b);
  EXPECT_EQ(a, "out");
  EXPECT_EQ(b, "err");
}

}  // namespace
}  // namespace tether::mc
