#include "firmware/state_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "common/config.hpp"

namespace tether::fw {

bool read_state_file(const std::string& path, PersistentState& out, bool& exists,
                     std::string& err) {
  exists = false;
  std::ifstream in(path);
  if (!in) {
    if (errno == ENOENT) return true;
    err = "state file '" + path + "': " + std::strerror(errno);
    return false;
  }
  exists = true;
  PersistentState s;
  bool have[4] = {false, false, false, false};
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    const auto eq = line.find('=');
    const std::string where = "state file '" + path + "' line " + std::to_string(n);
    if (eq == std::string::npos) {
      err = where + ": expected key=value";
      return false;
    }
    const std::string key = line.substr(0, eq), value = line.substr(eq + 1);
    if (key == "mode") {
      if (!parse_mode_request(value.c_str(), s.mode)) {
        err = where + ": bad mode '" + value + "'";
        return false;
      }
      have[3] = true;
      continue;
    }
    double v = 0;
    if (!parse_finite_double(value, v)) {
      err = where + ": '" + value + "' is not a finite number";
      return false;
    }
    if (key == "target_rad") {
      s.target_rad = v;
      have[0] = true;
    } else if (key == "wn_rad_s") {
      s.wn_rad_s = v;
      have[1] = true;
    } else if (key == "zeta") {
      s.zeta = v;
      have[2] = true;
    } else {
      err = where + ": unknown key '" + key + "'";
      return false;
    }
  }
  if (!(have[0] && have[1] && have[2] && have[3])) {
    err = "state file '" + path + "': missing key (needs target_rad, wn_rad_s, zeta, mode)";
    return false;
  }
  out = s;
  return true;
}

bool write_state_file(const std::string& path, const PersistentState& s, std::string& err) {
  const std::string tmp = path + ".tmp";
  char buf[256];
  const int len = std::snprintf(buf, sizeof buf, "target_rad=%.17g\nwn_rad_s=%.17g\nzeta=%.17g\nmode=%s\n",
                                s.target_rad, s.wn_rad_s, s.zeta, to_string(s.mode));
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    err = "state file '" + tmp + "': " + std::strerror(errno);
    return false;
  }
  const bool ok = len > 0 && ::write(fd, buf, static_cast<size_t>(len)) == len && ::fsync(fd) == 0;
  ::close(fd);
  if (!ok || ::rename(tmp.c_str(), path.c_str()) != 0) {
    err = "state file '" + path + "': " + std::strerror(errno);
    ::unlink(tmp.c_str());
    return false;
  }
  return true;
}

PersistentState snapshot(const Controller& c) {
  PersistentState s;
  s.target_rad = c.target_rad();
  s.wn_rad_s = c.wn_rad_s();
  s.zeta = c.zeta();
  s.mode = c.operator_mode();
  return s;
}

void StateSaver::start(const std::string& path) {
  stop();
  path_ = path;
  stop_ = false;
  thread_ = std::thread([this] { run(); });
}

void StateSaver::post(const PersistentState& s) {
  const uint64_t q = seq_.load(std::memory_order_relaxed);
  seq_.store(q + 1, std::memory_order_relaxed);  // odd: writing
  std::atomic_thread_fence(std::memory_order_release);
  target_.store(s.target_rad, std::memory_order_relaxed);
  wn_.store(s.wn_rad_s, std::memory_order_relaxed);
  zeta_.store(s.zeta, std::memory_order_relaxed);
  mode_.store(static_cast<uint8_t>(s.mode), std::memory_order_relaxed);
  seq_.store(q + 2, std::memory_order_release);
}

bool StateSaver::take(PersistentState& out, uint64_t& seq) {
  for (int tries = 0; tries < 100; ++tries) {
    const uint64_t a = seq_.load(std::memory_order_acquire);
    if (a & 1u) continue;
    out.target_rad = target_.load(std::memory_order_relaxed);
    out.wn_rad_s = wn_.load(std::memory_order_relaxed);
    out.zeta = zeta_.load(std::memory_order_relaxed);
    out.mode = static_cast<ModeRequest>(mode_.load(std::memory_order_relaxed));
    std::atomic_thread_fence(std::memory_order_acquire);
    if (seq_.load(std::memory_order_relaxed) == a) {
      seq = a;
      return true;
    }
  }
  return false;
}

void StateSaver::run() {
  for (;;) {
    const bool last = stop_.load(std::memory_order_acquire);
    PersistentState s;
    uint64_t seq = 0;
    if (take(s, seq) && seq != 0 && seq != written_seq_) {
      std::string err;
      if (write_state_file(path_, s, err)) {
        writes_.fetch_add(1);
      } else {
        failures_.fetch_add(1);
      }
      written_seq_ = seq;
    }
    if (last) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

void StateSaver::stop() {
  if (!thread_.joinable()) return;
  stop_.store(true, std::memory_order_release);
  thread_.join();
}

}  // namespace tether::fw
