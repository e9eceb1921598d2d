#include "can/bus/unix_bus.hpp"

#include <dirent.h>
#include <poll.h>
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/random.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <set>

#include "can/bus/detail.hpp"

namespace tether::can {
namespace {

constexpr std::string_view kSuffix = ".sock";
constexpr int64_t kSafetyRescanNs = 1'000'000'000;    // rescan at least this often
constexpr const char* kGenerationFile = ".members";  // shared membership generation counter

std::string errno_text(int e) { return std::strerror(e); }

bool make_dir(const std::string& p, std::string& err) {
  if (::mkdir(p.c_str(), 0777) == 0 || errno == EEXIST) {
    struct stat st {};
    if (::stat(p.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) return true;
    err = "'" + p + "' exists and is not a directory";
    return false;
  }
  err = "cannot create '" + p + "': " + errno_text(errno);
  return false;
}

bool fill_addr(sockaddr_un& a, const std::string& path) {
  a = {};
  a.sun_family = AF_UNIX;
  if (path.size() >= sizeof a.sun_path) return false;
  std::memcpy(a.sun_path, path.data(), path.size());
  return true;
}

uint32_t random_u32() {
  uint32_t v = 0;
  if (::getrandom(&v, sizeof v, GRND_NONBLOCK) != static_cast<ssize_t>(sizeof v))
    v = static_cast<uint32_t>(detail::monotonic_ns()) ^ static_cast<uint32_t>(::getpid());
  return v;
}

bool ends_with(std::string_view s, std::string_view suf) {
  return s.size() >= suf.size() && s.substr(s.size() - suf.size()) == suf;
}

}  // namespace

std::string unix_bus_default_directory() {
  const char* env = std::getenv("TETHER_BUS_DIR");
  if (env && *env) return env;
  return "/tmp/tether-bus";
}

OpenResult open_unix_bus(std::string_view name, const UnixBusOptions& opt) {
  OpenResult r;
  try {
    if (!valid_bus_name(name)) {
      r.error = "bad unix bus name '" + std::string(name) + "': use 1-64 characters of A-Z a-z 0-9 _ . -";
      return r;
    }
    const std::string parent = opt.directory.empty() ? unix_bus_default_directory() : opt.directory;
    std::unique_ptr<UnixBus> b(new UnixBus());
    b->spec_ = "unix:" + std::string(name);
    b->dir_ = parent + "/" + std::string(name);
    std::string err;
    if (!make_dir(parent, err) || !make_dir(b->dir_, err)) {
      r.error = "unix bus " + b->spec_ + ": " + err;
      return r;
    }
    static std::atomic<unsigned> counter{0};
    char file[64];
    std::snprintf(file, sizeof file, "%d-%u-%08x.sock", static_cast<int>(::getpid()), counter++, random_u32());
    b->own_file_ = file;
    b->own_path_ = b->dir_ + "/" + b->own_file_;
    sockaddr_un addr;
    if (!fill_addr(addr, b->own_path_)) {
      r.error = "unix bus " + b->spec_ + ": socket path too long (" + std::to_string(b->own_path_.size()) +
                " bytes, max " + std::to_string(sizeof addr.sun_path - 1) + "): set TETHER_BUS_DIR to a shorter folder";
      return r;
    }
    b->rx_fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);  // blocking: see TimedReceiver
    b->rx_.reset(b->rx_fd_);
    if (b->rx_fd_ < 0) {
      r.error = "unix bus " + b->spec_ + ": socket(AF_UNIX) failed: " + errno_text(errno);
      return r;
    }
    const int one = 1;
    if (::setsockopt(b->rx_fd_, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) != 0) {
      r.error = "unix bus " + b->spec_ + ": SO_TIMESTAMPNS failed: " + errno_text(errno);
      return r;
    }
    {
      const std::string gpath = b->dir_ + "/" + kGenerationFile;
      const int gfd = ::open(gpath.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
      if (gfd < 0 || ::ftruncate(gfd, 64) != 0) {
        r.error = "unix bus " + b->spec_ + ": cannot create '" + gpath + "': " + errno_text(errno);
        if (gfd >= 0) ::close(gfd);
        return r;
      }
      void* m = ::mmap(nullptr, 64, PROT_READ | PROT_WRITE, MAP_SHARED, gfd, 0);
      ::close(gfd);
      if (m == MAP_FAILED) {
        r.error = "unix bus " + b->spec_ + ": cannot map '" + gpath + "': " + errno_text(errno);
        return r;
      }
      b->generation_ = static_cast<uint64_t*>(m);
    }
    if (::bind(b->rx_fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
      r.error = "unix bus " + b->spec_ + ": bind '" + b->own_path_ + "' failed: " + errno_text(errno);
      b->own_path_.clear();  // not ours: do not unlink in the destructor
      return r;
    }
    b->bump_generation();  // tell the members we joined
    b->refresh_peers();
    r.bus = std::move(b);
  } catch (...) {
    r.bus.reset();
    r.error = "unix bus: out of memory";
  }
  return r;
}

UnixBus::~UnixBus() {
  for (auto& [file, fd] : peers_) ::close(fd);
  if (rx_fd_ >= 0) ::close(rx_fd_);
  if (!own_path_.empty() && ::unlink(own_path_.c_str()) == 0) bump_generation();
  if (generation_) ::munmap(generation_, 64);
}

void UnixBus::refresh_peers() {
  try {
    last_rescan_ns_ = detail::monotonic_ns();
    DIR* d = ::opendir(dir_.c_str());
    if (!d) {
      last_error_ = "unix bus " + spec_ + ": cannot list '" + dir_ + "': " + errno_text(errno);
      return;
    }
    std::set<std::string> present;
    while (dirent* e = ::readdir(d)) {
      std::string_view n = e->d_name;
      if (!ends_with(n, kSuffix) || n == own_file_) continue;
      present.emplace(n);
    }
    ::closedir(d);
    for (auto it = peers_.begin(); it != peers_.end();) {
      if (present.count(it->first)) {
        ++it;
      } else {
        ::close(it->second);  // left cleanly (file removed)
        it = peers_.erase(it);
      }
    }
    for (const auto& n : present) {
      if (peers_.count(n)) continue;
      const std::string path = dir_ + "/" + n;
      sockaddr_un a;
      if (!fill_addr(a, path)) continue;
      const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
      if (fd < 0) {
        last_error_ = "unix bus " + spec_ + ": socket failed: " + errno_text(errno);
        continue;
      }
      if (::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
        const int e = errno;
        ::close(fd);
        if (e == ECONNREFUSED) {  // stale file of a node that died
          if (::unlink(path.c_str()) == 0) bump_generation();
          ++counters_.peers_pruned;
        }
        continue;
      }
      peers_.emplace(n, fd);
    }
  } catch (...) {
    last_error_ = "unix bus: out of memory while refreshing peers";
  }
}

void UnixBus::bump_generation() {
  if (generation_) __atomic_add_fetch(generation_, 1, __ATOMIC_ACQ_REL);
}

void UnixBus::check_membership() {
  // One shared-memory load per send; a directory scan only when a member joined or left.
  const uint64_t g = generation_ ? __atomic_load_n(generation_, __ATOMIC_ACQUIRE) : 0;
  if (g != seen_generation_ || detail::monotonic_ns() - last_rescan_ns_ > kSafetyRescanNs) {
    seen_generation_ = g;
    refresh_peers();
  }
}

void UnixBus::drop_peer(std::map<std::string, int>::iterator it, bool dead) {
  ::close(it->second);
  if (dead) {
    if (::unlink((dir_ + "/" + it->first).c_str()) == 0) bump_generation();
    ++counters_.peers_pruned;
  }
  peers_.erase(it);
}

std::size_t UnixBus::peer_count() {
  check_membership();
  return peers_.size();
}

BusStatus UnixBus::send(const ::can_frame& f) {
  try {
    return send_impl(f);
  } catch (...) {
    ++counters_.tx_errors;
    return BusStatus::Error;
  }
}

BusStatus UnixBus::send_impl(const ::can_frame& f) {
  if (rx_fd_ < 0) return BusStatus::Closed;
  if (f.can_dlc > CAN_MAX_DLEN) {
    ++counters_.tx_invalid;
    last_error_ = "send: can_dlc > 8 rejected";
    return BusStatus::Error;
  }
  ::can_frame w = f;  // the 16 wire bytes: struct can_frame with its reserved bytes zeroed
  w.__pad = 0;
  w.__res0 = 0;
  check_membership();
  for (auto it = peers_.begin(); it != peers_.end();) {
    ssize_t n;
    do {
      n = ::send(it->second, &w, sizeof w, MSG_DONTWAIT | MSG_NOSIGNAL);
    } while (n < 0 && errno == EINTR);
    if (n == static_cast<ssize_t>(sizeof w)) {
      ++it;
      continue;
    }
    const int e = n < 0 ? errno : EMSGSIZE;
    if (e == EAGAIN || e == EWOULDBLOCK || e == ENOBUFS) {
      ++counters_.tx_peer_dropped;  // that peer is slow or stopped: its loss, never waited on
      ++it;
    } else if (e == ECONNREFUSED || e == ENOTCONN || e == ECONNRESET || e == EPIPE || e == ENOENT) {
      auto next = std::next(it);
      drop_peer(it, true);
      it = next;
    } else {
      ++counters_.tx_peer_dropped;
      last_error_ = "unix bus " + std::string(spec_) + ": send to " + it->first + ": " + errno_text(e);
      ++it;
    }
  }
  ++counters_.tx_frames;
  return BusStatus::Ok;
}

BusStatus UnixBus::receive(RxFrame& out, int64_t timeout_ns) {
  try {
    return receive_impl(out, timeout_ns);
  } catch (...) {
    return BusStatus::Error;
  }
}

BusStatus UnixBus::receive_impl(RxFrame& out, int64_t timeout_ns) {
  if (rx_fd_ < 0) return BusStatus::Closed;
  const int64_t deadline = timeout_ns > 0 ? detail::monotonic_ns() + timeout_ns : 0;
  for (;;) {
    detail::RecvBuffer<sizeof(::can_frame) + 16, CMSG_SPACE(sizeof(timespec)) + 64> b;
    const detail::RecvResult r = detail::recv_one(rx_, b, timeout_ns, deadline);
    if (r.status == detail::RecvStatus::Timeout) return BusStatus::Timeout;
    if (r.status == detail::RecvStatus::Failed) {
      last_error_ = "unix bus " + std::string(spec_) + ": recvmsg: " + errno_text(r.error);
      return BusStatus::Error;
    }
    msghdr& m = b.msg;
    if (r.bytes != sizeof(::can_frame) || (m.msg_flags & MSG_TRUNC)) {
      ++counters_.rx_malformed;
      continue;
    }
    std::memcpy(&out.frame, b.data, sizeof out.frame);
    if (out.frame.can_dlc > CAN_MAX_DLEN) {
      ++counters_.rx_malformed;
      continue;
    }
    out.timestamp_ns = 0;
    for (cmsghdr* c = CMSG_FIRSTHDR(&m); c; c = CMSG_NXTHDR(&m, c)) {
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_TIMESTAMPNS) {
        timespec t;
        std::memcpy(&t, CMSG_DATA(c), sizeof t);
        out.timestamp_ns = detail::to_ns(t);
      }
    }
    if (out.timestamp_ns == 0) out.timestamp_ns = detail::realtime_ns();
    if (out.frame.can_id & CAN_ERR_FLAG) {
      account_error_frame(out.frame, counters_);
      if (!receive_error_frames_) continue;
    } else if (!filters_match(filters_, out.frame.can_id)) {
      ++counters_.rx_filtered;
      continue;
    }
    ++counters_.rx_frames;
    return BusStatus::Ok;
  }
}

bool UnixBus::set_filters(std::span<const ::can_filter> filters) {
  try {
    filters_.assign(filters.begin(), filters.end());
    return true;
  } catch (...) {
    return false;
  }
}

}  // namespace tether::can
