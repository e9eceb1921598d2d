#include "firmware/state_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include <spdlog/fmt/fmt.h>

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
    if (key == "auto_safe") {
      if (value != "0" && value != "1") {
        err = where + ": auto_safe must be 0 or 1, not '" + value + "'";
        return false;
      }
      s.auto_safe = value == "1";
      continue;
    }
    if (key == "law") {
      if (!parse_law(value.c_str(), s.law)) {
        err = where + ": law must be eq13 or mintime, not '" + value + "'";
        return false;
      }
      continue;
    }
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

namespace {

// The directory of path ("." for a bare name), for the fsync after the rename.
std::string directory_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

bool write_all(int fd, const std::string& text) {
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<size_t>(n);
  }
  return true;
}

std::atomic<uint64_t> g_temp_serial{0};

}  // namespace

bool write_state_file(const std::string& path, const PersistentState& s, std::string& err) {
  const std::string text = fmt::format("target_rad={:.17g}\nwn_rad_s={:.17g}\nzeta={:.17g}\nmode={}\nauto_safe={}\nlaw={}\n",
                                       s.target_rad, s.wn_rad_s, s.zeta, to_string(s.mode),
                                       s.auto_safe ? 1 : 0, to_string(s.law));
  // A new file of our own: never an existing file or a symlink someone planted.
  std::string tmp;
  int fd = -1;
  for (int tries = 0; tries < 100 && fd < 0; ++tries) {
    tmp = fmt::format("{}.tmp.{}.{}", path, ::getpid(), g_temp_serial.fetch_add(1));
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
    if (fd < 0 && errno != EEXIST) break;
  }
  if (fd < 0) {
    err = "state file '" + tmp + "': " + std::strerror(errno);
    return false;
  }
  const auto fail = [&](const char* what) {
    err = "state file '" + path + "': " + what + ": " + std::strerror(errno);
    ::unlink(tmp.c_str());
    return false;
  };
  if (!write_all(fd, text) || ::fsync(fd) != 0) {
    const int e = errno;
    ::close(fd);
    errno = e;
    return fail("write");
  }
  if (::close(fd) != 0) return fail("close");
  if (::rename(tmp.c_str(), path.c_str()) != 0) return fail("rename");
  // The rename is durable once the directory is.
  const std::string dir = directory_of(path);
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0 || ::fsync(dfd) != 0) {
    err = "state file '" + path + "': fsync of directory '" + dir + "': " + std::strerror(errno);
    if (dfd >= 0) ::close(dfd);
    return false;
  }
  ::close(dfd);
  return true;
}

PersistentState snapshot(const Controller& c) {
  PersistentState s;
  s.target_rad = c.target_rad();
  s.wn_rad_s = c.wn_rad_s();
  s.zeta = c.zeta();
  s.mode = c.operator_mode();
  s.auto_safe = c.auto_safe();
  s.law = c.law();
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
  auto_safe_.store(s.auto_safe, std::memory_order_relaxed);
  law_.store(static_cast<uint8_t>(s.law), std::memory_order_relaxed);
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
    out.auto_safe = auto_safe_.load(std::memory_order_relaxed);
    out.law = static_cast<Law>(law_.load(std::memory_order_relaxed));
    std::atomic_thread_fence(std::memory_order_acquire);
    if (seq_.load(std::memory_order_relaxed) == a) {
      seq = a;
      return true;
    }
  }
  return false;
}

bool StateSaver::attempt(const PersistentState& s) {
  std::string err;
  if (write_state_file(path_, s, err)) {
    writes_.fetch_add(1);
    unsaved_.store(false);
    return true;
  }
  failures_.fetch_add(1);
  unsaved_.store(true);
  const std::lock_guard<std::mutex> lock(err_mu_);
  last_error_ = err;
  return false;
}

std::string StateSaver::last_error() const {
  const std::lock_guard<std::mutex> lock(err_mu_);
  return last_error_;
}

void StateSaver::run() {
  constexpr int kSliceMs = 20;  // the coalescing period, and how often stop/new posts are seen
  int backoff_ms = 0;           // > 0 while the last attempt failed
  for (;;) {
    const bool last = stop_.load(std::memory_order_acquire);
    PersistentState s;
    uint64_t seq = 0;
    if (take(s, seq) && seq != 0 && seq != written_seq_) {
      if (attempt(s)) {
        written_seq_ = seq;
        backoff_ms = 0;
      } else {
        backoff_ms = backoff_ms == 0 ? kFirstRetryMs : std::min(2 * backoff_ms, kMaxRetryMs);
      }
    }
    if (last) break;
    // Wait one slice, or after a failure the backoff: cut short by stop() or a newer state.
    const uint64_t seen = seq_.load(std::memory_order_acquire);
    for (int waited = 0; waited < std::max(backoff_ms, kSliceMs); waited += kSliceMs) {
      std::this_thread::sleep_for(std::chrono::milliseconds(kSliceMs));
      if (stop_.load(std::memory_order_acquire)) break;
      if (backoff_ms > 0 && seq_.load(std::memory_order_acquire) != seen) break;
    }
  }
}

void StateSaver::stop() {
  if (!thread_.joinable()) return;
  stop_.store(true, std::memory_order_release);
  thread_.join();
}

}  // namespace tether::fw
