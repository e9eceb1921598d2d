#include "can/bus/unix_bus.hpp"

#include <dirent.h>
#include <poll.h>
#include <fcntl.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/inotify.h>
#include <sys/random.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <algorithm>
#include <set>

#include "can/bus/detail.hpp"

namespace tether::can {
namespace {

constexpr std::string_view kSuffix = ".sock";
constexpr int64_t kSafetyRescanNs = 1'000'000'000;    // without inotify: rescan at least this often
constexpr const char* kGenerationFile = ".members";  // shared membership generation token
constexpr const char* kSharedDefault = "/tmp/tether-bus-shared";

std::string errno_text(int e) { return std::strerror(e); }

std::string octal_mode(mode_t m) {
  char b[16];
  std::snprintf(b, sizeof b, "%04o", static_cast<unsigned>(m & 07777));
  return b;
}

// Why a folder (already opened without following links) may not hold this bus, or "".
std::string folder_problem(const struct stat& st, bool shared) {
  if (!S_ISDIR(st.st_mode)) return "is not a directory";
  const bool others_write = (st.st_mode & (S_IWGRP | S_IWOTH)) != 0;
  if (shared) {
    if (others_write && !(st.st_mode & S_ISVTX))
      return "is writable by group or others without the sticky bit (mode " + octal_mode(st.st_mode) +
             "): chmod +t it";
    return "";
  }
  if (st.st_uid != ::geteuid())
    return "is owned by uid " + std::to_string(st.st_uid) + ", not by this user (uid " +
           std::to_string(::geteuid()) + ")";
  if (others_write)
    return "is writable by group or others (mode " + octal_mode(st.st_mode) + "): chmod go-w it";
  return "";
}

// mkdir (0700, or 01777 on a shared bus) unless it exists, then open it without following a
// symbolic link and check it. `at`/`name` as for openat(); `shown` is the path for messages.
int open_folder(int at, const std::string& name, const std::string& shown, bool shared, std::string& err) {
  bool created = false;
  if (::mkdirat(at, name.c_str(), shared ? 01777 : 0700) == 0) {
    created = true;
  } else if (errno != EEXIST) {
    err = "cannot create '" + shown + "': " + errno_text(errno);
    return -1;
  }
  const int fd = ::openat(at, name.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    struct stat lst {};
    if (::fstatat(at, name.c_str(), &lst, AT_SYMLINK_NOFOLLOW) == 0 && S_ISLNK(lst.st_mode))
      err = "'" + shown + "' is a symbolic link: refused (a bus folder must be a real directory)";
    else if (e == ENOTDIR)
      err = "'" + shown + "' exists and is not a directory";
    else
      err = "cannot open '" + shown + "': " + errno_text(e);
    return -1;
  }
  if (created && shared) ::fchmod(fd, 01777);  // mkdir's mode went through the umask
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    err = "cannot stat '" + shown + "': " + errno_text(errno);
    ::close(fd);
    return -1;
  }
  const std::string why = folder_problem(st, shared);
  if (!why.empty()) {
    err = "'" + shown + "' " + why +
          (shared ? ": refused (see the shared bus risk in can/bus/unix_bus.hpp)"
                  : ": refused (a private bus folder must be this user's alone; see can/bus/unix_bus.hpp)");
    ::close(fd);
    return -1;
  }
  return fd;
}

// .members in the bus folder: created (0600, or 0666 shared) or opened, never through a link;
// a regular file with one link, on a private bus this user's and not writable by others.
int open_members(int dir_fd, const std::string& shown, bool shared, std::string& err) {
  const int flags = O_RDWR | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK;
  int fd = ::openat(dir_fd, kGenerationFile, flags | O_CREAT | O_EXCL, shared ? 0666 : 0600);
  const bool created = fd >= 0;
  if (fd < 0 && errno == EEXIST) fd = ::openat(dir_fd, kGenerationFile, flags);
  if (fd < 0) {
    err = errno == ELOOP ? "'" + shown + "' is a symbolic link: refused"
                         : "cannot open '" + shown + "': " + errno_text(errno);
    return -1;
  }
  if (created && shared) ::fchmod(fd, 0666);
  struct stat st {};
  std::string why;
  if (::fstat(fd, &st) != 0)
    why = "cannot be examined: " + errno_text(errno);
  else if (!S_ISREG(st.st_mode))
    why = "is not a regular file";
  else if (st.st_nlink != 1)
    why = "has " + std::to_string(st.st_nlink) + " hard links";
  else if (!shared && st.st_uid != ::geteuid())
    why = "is owned by uid " + std::to_string(st.st_uid) + ", not by this user";
  else if (!shared && (st.st_mode & (S_IWGRP | S_IWOTH)))
    why = "is writable by group or others (mode " + octal_mode(st.st_mode) + ")";
  if (!why.empty()) {
    err = "'" + shown + "' " + why + ": refused";
    ::close(fd);
    return -1;
  }
  return fd;
}

bool fill_addr(sockaddr_un& a, const std::string& path) {
  a = {};
  a.sun_family = AF_UNIX;
  if (path.size() >= sizeof a.sun_path) return false;
  std::memcpy(a.sun_path, path.data(), path.size());
  return true;
}

uint64_t random_u64() {
  uint64_t v = 0;
  if (::getrandom(&v, sizeof v, GRND_NONBLOCK) != static_cast<ssize_t>(sizeof v))
    v = static_cast<uint64_t>(detail::monotonic_ns()) * 0x9E3779B97F4A7C15ull ^ static_cast<uint64_t>(::getpid());
  return v;
}

bool ends_with(std::string_view s, std::string_view suf) {
  return s.size() >= suf.size() && s.substr(s.size() - suf.size()) == suf;
}

bool usable_runtime_dir(const char* x) {
  if (!x || x[0] != '/') return false;
  struct stat st {};
  return ::stat(x, &st) == 0 && S_ISDIR(st.st_mode) && st.st_uid == ::geteuid() &&
         (st.st_mode & (S_IWGRP | S_IWOTH)) == 0 && ::access(x, W_OK | X_OK) == 0;
}

constexpr std::size_t kRxData = kUnixBusMaxDatagramBytes + 16;  // longer ones are malformed
constexpr std::size_t kRxControl = CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(ucred)) + 64;

}  // namespace

struct UnixBus::RxSlots {
  struct Slot {
    alignas(::can_frame) unsigned char data[kRxData];
    alignas(cmsghdr) char control[kRxControl];
    iovec io;
  };
  Slot slot[kUnixBusRxBatch];
  mmsghdr mm[kUnixBusRxBatch];
  RxSlots() {
    for (std::size_t j = 0; j < kUnixBusRxBatch; ++j) {
      slot[j].io = iovec{slot[j].data, kRxData};
      mm[j] = mmsghdr{};
      mm[j].msg_hdr.msg_iov = &slot[j].io;
      mm[j].msg_hdr.msg_iovlen = 1;
      mm[j].msg_hdr.msg_control = slot[j].control;
      mm[j].msg_hdr.msg_controllen = kRxControl;
    }
  }
  // Before a call: what recvmmsg() wrote back into the first `used` headers (it shrinks
  // msg_controllen and sets msg_flags and msg_len; the iovecs it leaves alone).
  void rearm(std::size_t used) {
    for (std::size_t j = 0; j < used; ++j) {
      mm[j].msg_hdr.msg_controllen = kRxControl;
      mm[j].msg_hdr.msg_flags = 0;
      mm[j].msg_len = 0;
    }
  }
};

void UnixBus::RxSlotsDeleter::operator()(RxSlots* p) const { delete p; }

namespace {
// The kUnixBusBatchHeaderBytes header of both batch datagrams: magic, count, reserved (0).
void write_batch_header(unsigned char* out, uint32_t magic, std::size_t count) {
  const auto n = static_cast<uint16_t>(count);
  const uint16_t reserved = 0;
  std::memcpy(out, &magic, 4);
  std::memcpy(out + 4, &n, 2);
  std::memcpy(out + 6, &reserved, 2);
}
}  // namespace

std::size_t pack_unix_batch(std::span<const ::can_frame> frames, unsigned char* out) {
  if (frames.size() < 2 || frames.size() > kUnixBusMaxFramesPerDatagram) return 0;
  write_batch_header(out, kUnixBusBatchMagic, frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    ::can_frame w = frames[i];
    w.__pad = 0;
    w.__res0 = 0;
    std::memcpy(out + kUnixBusBatchHeaderBytes + kUnixBusFrameBytes * i, &w, sizeof w);
  }
  return kUnixBusBatchHeaderBytes + kUnixBusFrameBytes * frames.size();
}

std::size_t pack_unix_timed_batch(std::span<const TimedFrame> frames, unsigned char* out) {
  if (frames.empty() || frames.size() > kUnixBusMaxFramesPerDatagram) return 0;
  write_batch_header(out, kUnixBusTimedBatchMagic, frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    unsigned char* e = out + kUnixBusBatchHeaderBytes + kUnixBusTimedEntryBytes * i;
    ::can_frame w = frames[i].frame;
    w.__pad = 0;
    w.__res0 = 0;
    std::memcpy(e, &frames[i].time_ns, sizeof(int64_t));
    std::memcpy(e + sizeof(int64_t), &w, sizeof w);
  }
  return kUnixBusBatchHeaderBytes + kUnixBusTimedEntryBytes * frames.size();
}

std::string unix_bus_directory(bool shared) {
  const char* env = std::getenv("TETHER_BUS_DIR");
  if (env && *env) return env;
  if (shared) return kSharedDefault;
  const char* xdg = std::getenv("XDG_RUNTIME_DIR");
  if (usable_runtime_dir(xdg)) return std::string(xdg) + "/tether-bus";
  return "/tmp/tether-bus-" + std::to_string(::geteuid());
}

std::string unix_bus_default_directory() { return unix_bus_directory(false); }

OpenResult open_unix_bus(std::string_view name, const UnixBusOptions& opt) {
  OpenResult r;
  try {
    if (!valid_bus_name(name)) {
      r.error = "bad unix bus name '" + std::string(name) + "': use 1-64 characters of A-Z a-z 0-9 _ . -";
      return r;
    }
    std::string parent = opt.directory.empty() ? unix_bus_directory(opt.shared) : opt.directory;
    while (parent.size() > 1 && parent.back() == '/') parent.pop_back();  // "dir/" would follow a link
    std::unique_ptr<UnixBus> b(new UnixBus());
    b->spec_ = "unix:" + std::string(name) + (opt.shared ? "?shared" : "");
    b->dir_ = (parent == "/" ? "" : parent) + "/" + std::string(name);
    b->any_uid_ = opt.shared && opt.allowed_uids.empty();
    b->allowed_uids_ = {::getuid(), ::geteuid()};
    b->allowed_uids_.insert(b->allowed_uids_.end(), opt.allowed_uids.begin(), opt.allowed_uids.end());
    auto fail = [&](const std::string& why) {
      r.error = "unix bus " + b->spec_ + ": " + why;
      return std::move(r);
    };
    std::string err;
    const int parent_fd = open_folder(AT_FDCWD, parent, parent, opt.shared, err);
    if (parent_fd < 0) return fail(err);
    b->dir_fd_ = open_folder(parent_fd, std::string(name), b->dir_, opt.shared, err);
    ::close(parent_fd);
    if (b->dir_fd_ < 0) return fail(err);
    static std::atomic<unsigned> counter{0};
    char file[64];
    std::snprintf(file, sizeof file, "%d-%u-%08x.sock", static_cast<int>(::getpid()), counter++,
                  static_cast<uint32_t>(random_u64()));
    b->own_file_ = file;
    b->own_path_ = b->dir_ + "/" + b->own_file_;
    sockaddr_un addr;
    if (!fill_addr(addr, b->own_path_))
      return fail("socket path too long (" + std::to_string(b->own_path_.size()) + " bytes, max " +
                  std::to_string(sizeof addr.sun_path - 1) + "): set TETHER_BUS_DIR to a shorter folder");
    b->rx_fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);  // blocking: see TimedReceiver
    b->rx_.reset(b->rx_fd_);
    if (b->rx_fd_ < 0) return fail("socket(AF_UNIX) failed: " + errno_text(errno));
    const int one = 1;
    if (::setsockopt(b->rx_fd_, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) != 0)
      return fail("SO_TIMESTAMPNS failed: " + errno_text(errno));
    if (::setsockopt(b->rx_fd_, SOL_SOCKET, SO_PASSCRED, &one, sizeof one) != 0)
      return fail("SO_PASSCRED failed: " + errno_text(errno));
    b->pending_.resize(kUnixBusRxBatch * kUnixBusMaxFramesPerDatagram);
    b->slots_.reset(new UnixBus::RxSlots());
    b->pending_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    b->epoll_fd_ = ::epoll_create1(EPOLL_CLOEXEC);
    if (b->pending_fd_ < 0 || b->epoll_fd_ < 0) return fail("eventfd/epoll_create1 failed: " + errno_text(errno));
    for (const int fd : {b->rx_fd_, b->pending_fd_}) {
      epoll_event ev{};
      ev.events = EPOLLIN;
      ev.data.fd = fd;
      if (::epoll_ctl(b->epoll_fd_, EPOLL_CTL_ADD, fd, &ev) != 0)
        return fail("epoll_ctl failed: " + errno_text(errno));
    }
    // Before the first scan: every member created or removed after it is an event.
    b->watch_folder();
    b->gen_fd_ = open_members(b->dir_fd_, b->dir_ + "/" + kGenerationFile, opt.shared, err);
    if (b->gen_fd_ < 0) return fail(err);
    uint64_t g = 0;
    if (!b->read_generation(g)) b->bump_generation();  // empty (new) or truncated: (re)written
    b->refresh_peers();                                // before bind: count the members
    if (b->peers_.size() >= kUnixBusMaxMembers)
      return fail("bus is full: " + std::to_string(b->peers_.size()) + " members, the limit is " +
                  std::to_string(kUnixBusMaxMembers));
    if (::bind(b->rx_fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0)
      return fail("bind '" + b->own_path_ + "' failed: " + errno_text(errno));
    b->bound_ = true;
    struct stat st {};
    if (::fstatat(b->dir_fd_, b->own_file_.c_str(), &st, AT_SYMLINK_NOFOLLOW) != 0 || !S_ISSOCK(st.st_mode))
      return fail("'" + b->own_path_ + "' is not in the checked folder after bind: refused");
    if (opt.shared && ::fchmodat(b->dir_fd_, b->own_file_.c_str(), 0666, AT_SYMLINK_NOFOLLOW) != 0)
      return fail("cannot make '" + b->own_path_ + "' reachable by other users: " + errno_text(errno));
    b->bump_generation();  // tell the members we joined
    const int64_t announced_ns = detail::monotonic_ns();
    b->refresh_peers();
    // Return only when every member's next send() re-reads .members (see check_membership).
    const timespec until = detail::to_timespec(announced_ns + kUnixBusMembershipCheckNs);
    while (::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &until, nullptr) == EINTR) {
    }
    r.bus = std::move(b);
  } catch (...) {
    r.bus.reset();
    r.error = "unix bus: out of memory";
  }
  return r;
}

UnixBus::~UnixBus() {
  for (auto& [file, p] : peers_) ::close(p.fd);
  if (rx_fd_ >= 0) ::close(rx_fd_);
  if (epoll_fd_ >= 0) ::close(epoll_fd_);
  if (pending_fd_ >= 0) ::close(pending_fd_);
  if (bound_ && ::unlinkat(dir_fd_, own_file_.c_str(), 0) == 0) bump_generation();
  if (gen_fd_ >= 0) ::close(gen_fd_);
  if (notify_fd_ >= 0) ::close(notify_fd_);
  if (dir_fd_ >= 0) ::close(dir_fd_);
}

void UnixBus::watch_folder() {
  notify_fd_ = ::inotify_init1(IN_NONBLOCK | IN_CLOEXEC);
  if (notify_fd_ < 0) return;  // e.g. fs.inotify.max_user_instances reached: the timed rescan
  char path[64];
  std::snprintf(path, sizeof path, "/proc/self/fd/%d", dir_fd_);  // the checked folder itself
  constexpr uint32_t kMask = IN_CREATE | IN_DELETE | IN_MOVED_FROM | IN_MOVED_TO | IN_MODIFY |
                             IN_DELETE_SELF | IN_MOVE_SELF | IN_ONLYDIR;
  if (::inotify_add_watch(notify_fd_, path, kMask) < 0) {
    ::close(notify_fd_);
    notify_fd_ = -1;
  }
}

bool UnixBus::folder_changed() {
  alignas(inotify_event) char buf[4096];
  bool changed = false;
  for (;;) {
    const ssize_t n = ::read(notify_fd_, buf, sizeof buf);
    if (n > 0) {
      changed = true;
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    return changed;  // EAGAIN: drained
  }
}

void UnixBus::refresh_peers() {
  try {
    last_rescan_ns_ = detail::monotonic_ns();
    ++rescans_;
    // A fresh open file description of the checked folder (a dup would share the offset).
    const int lfd = ::openat(dir_fd_, ".", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    DIR* d = lfd >= 0 ? ::fdopendir(lfd) : nullptr;
    if (!d) {
      last_error_ = "unix bus " + spec_ + ": cannot list '" + dir_ + "': " + errno_text(errno);
      if (lfd >= 0) ::close(lfd);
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
        ::close(it->second.fd);  // left cleanly (file removed)
        counters_.tx_peer_dropped += it->second.held.size();
        retained_total_ -= it->second.held.size();
        it = peers_.erase(it);
      }
    }
    for (auto it = over_limit_.begin(); it != over_limit_.end();)
      it = present.count(*it) ? std::next(it) : over_limit_.erase(it);
    // Before bind this node is not yet a member: it may see kUnixBusMaxMembers others.
    const std::size_t limit = bound_ ? kUnixBusMaxMembers - 1 : kUnixBusMaxMembers;
    for (const auto& n : present) {
      if (peers_.count(n)) continue;
      if (peers_.size() >= limit) {
        if (over_limit_.insert(n).second) ++counters_.peers_over_limit;
        continue;
      }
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
        if (e == ECONNREFUSED && ::unlinkat(dir_fd_, n.c_str(), 0) == 0) {  // a node that died
          bump_generation();
          ++counters_.peers_pruned;
        }
        continue;
      }
      over_limit_.erase(n);
      peers_[n].fd = fd;
    }
  } catch (...) {
    last_error_ = "unix bus: out of memory while refreshing peers";
  }
}

bool UnixBus::read_generation(uint64_t& g) {
  if (gen_fd_ < 0) return false;
  ssize_t n;
  do {
    n = ::pread(gen_fd_, &g, sizeof g, 0);
  } while (n < 0 && errno == EINTR);
  return n == static_cast<ssize_t>(sizeof g);
}

void UnixBus::bump_generation() {
  if (gen_fd_ < 0) return;
  const uint64_t v = random_u64();  // a fresh token: concurrent bumps cannot cancel out
  ssize_t n;
  do {
    n = ::pwrite(gen_fd_, &v, sizeof v, 0);
  } while (n < 0 && errno == EINTR);
  if (n != static_cast<ssize_t>(sizeof v))
    last_error_ = "unix bus " + spec_ + ": cannot write '" + dir_ + "/" + kGenerationFile + "'";
}

void UnixBus::check_membership(bool force) {
  // At most every kUnixBusMembershipCheckNs (a clock read otherwise): one read() of the folder's
  // inotify descriptor that finds it empty, or, without inotify, one pread of .members plus a
  // full rescan once a second. A directory scan only when the folder changed (a member joined
  // or left, .members was written or damaged). Correct because a joiner's open_unix_bus()
  // returns only kUnixBusMembershipCheckNs after its bind and bump: a send() that skips the
  // check checked less than that ago, i.e. after the join of every member whose open_unix_bus()
  // has returned. (A member that left is also found by the failing send.)
  const int64_t now = detail::monotonic_ns();
  const bool watched = notify_fd_ >= 0;
  if (!force && seen_valid_ && now - last_check_ns_ < kUnixBusMembershipCheckNs &&
      (watched || now - last_rescan_ns_ <= kSafetyRescanNs))
    return;
  last_check_ns_ = now;
  const bool changed = watched && folder_changed();
  if (watched && !force && seen_valid_ && !changed) return;
  uint64_t g = 0;
  if (!read_generation(g)) {  // truncated or unreadable: rewrite it and rescan
    bump_generation();
    seen_valid_ = false;
    refresh_peers();
    return;
  }
  if (!seen_valid_ || g != seen_generation_ || changed ||
      (!watched && detail::monotonic_ns() - last_rescan_ns_ > kSafetyRescanNs)) {
    seen_generation_ = g;
    seen_valid_ = true;
    refresh_peers();
  }
}

void UnixBus::drop_peer(PeerMap::iterator it, bool dead) {
  ::close(it->second.fd);
  counters_.tx_peer_dropped += it->second.held.size();
  retained_total_ -= it->second.held.size();
  if (dead && ::unlinkat(dir_fd_, it->first.c_str(), 0) == 0) {  // gone already: it left cleanly
    bump_generation();
    ++counters_.peers_pruned;
  }
  peers_.erase(it);
}

bool UnixBus::sender_allowed(uid_t uid) const {
  if (any_uid_) return true;
  for (uid_t u : allowed_uids_)
    if (u == uid) return true;
  return false;
}

std::size_t UnixBus::peer_count() {
  check_membership(true);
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

UnixBus::Tx UnixBus::send_datagram(PeerMap::iterator it, const unsigned char* wire, std::size_t len) {
  ssize_t n;
  do {
    n = ::send(it->second.fd, wire, len, MSG_DONTWAIT | MSG_NOSIGNAL);
  } while (n < 0 && errno == EINTR);
  if (n == static_cast<ssize_t>(len)) return Tx::Sent;
  const int e = n < 0 ? errno : EMSGSIZE;
  if (e == EAGAIN || e == EWOULDBLOCK || e == ENOBUFS) return Tx::Full;
  if (e == ECONNREFUSED || e == ENOTCONN || e == ECONNRESET || e == EPIPE || e == ENOENT) return Tx::Dead;
  last_error_ = "unix bus " + std::string(spec_) + ": send to " + it->first + ": " + errno_text(e);
  return Tx::Failed;
}

void UnixBus::retain(Peer& p, const ::can_frame* frames, std::size_t m, int64_t& time_ns) {
  if (time_ns == 0) time_ns = detail::realtime_ns();  // once per send call
  for (std::size_t i = 0; i < m; ++i) {
    if (p.held.push(frames[i], time_ns)) {
      ++counters_.tx_retained;
      ++retained_total_;
    } else {
      ++counters_.tx_peer_dropped;  // that peer's retention is full: its loss, never waited on
    }
  }
}

bool UnixBus::flush_peer(PeerMap::iterator it) {
  Peer& p = it->second;
  TimedFrame chunk[kUnixBusMaxFramesPerDatagram];
  alignas(int64_t) unsigned char wire[kUnixBusMaxDatagramBytes];
  while (!p.held.empty()) {
    const std::size_t k = std::min(p.held.size(), kUnixBusMaxFramesPerDatagram);
    for (std::size_t i = 0; i < k; ++i) chunk[i] = p.held.at(i);
    const std::size_t len = pack_unix_timed_batch(std::span<const TimedFrame>(chunk, k), wire);
    const Tx r = send_datagram(it, wire, len);
    if (r == Tx::Full) return true;  // still refused: the rest waits for the next call
    if (r == Tx::Dead) {
      drop_peer(it, true);
      return false;
    }
    if (r == Tx::Sent) {
      counters_.tx_resent += k;
    } else {
      counters_.tx_peer_dropped += k;
    }
    p.held.pop(k);
    retained_total_ -= k;
  }
  return true;
}

std::size_t UnixBus::flush_retained() {
  if (retained_total_ == 0) return 0;
  try {
    for (auto it = peers_.begin(); it != peers_.end();) {
      auto next = std::next(it);
      flush_peer(it);
      it = next;
    }
  } catch (...) {
    ++counters_.tx_errors;
  }
  return retained_total_;
}

void UnixBus::deliver(const ::can_frame* frames, std::size_t m, const unsigned char* wire, std::size_t len) {
  check_membership();
  int64_t time_ns = 0;  // the realtime of this send, read only when a frame is retained
  for (auto it = peers_.begin(); it != peers_.end();) {
    auto next = std::next(it);
    if (!it->second.held.empty() && !flush_peer(it)) {
      it = next;
      continue;
    }
    if (!it->second.held.empty()) {  // older frames still wait: these go behind them
      retain(it->second, frames, m, time_ns);
      it = next;
      continue;
    }
    const Tx r = send_datagram(it, wire, len);
    if (r == Tx::Full) {
      retain(it->second, frames, m, time_ns);
    } else if (r == Tx::Dead) {
      drop_peer(it, true);
    } else if (r == Tx::Failed) {
      counters_.tx_peer_dropped += m;
    }
    it = next;
  }
  counters_.tx_frames += m;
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
  deliver(&w, 1, reinterpret_cast<const unsigned char*>(&w), sizeof w);
  return BusStatus::Ok;
}

std::size_t UnixBus::send_batch(std::span<const ::can_frame> frames, std::span<BusStatus> status) {
  try {
    return send_batch_impl(frames, status);
  } catch (...) {
    ++counters_.tx_errors;
    for (std::size_t i = 0; i < frames.size(); ++i) status[i] = BusStatus::Error;
    return frames.size();
  }
}

std::size_t UnixBus::send_batch_impl(std::span<const ::can_frame> frames, std::span<BusStatus> status) {
  if (rx_fd_ < 0) {
    for (std::size_t i = 0; i < frames.size(); ++i) status[i] = BusStatus::Closed;
    return frames.size();
  }
  std::size_t failed = 0;
  ::can_frame valid[kUnixBusMaxFramesPerDatagram];
  alignas(::can_frame) unsigned char wire[kUnixBusMaxDatagramBytes];
  std::size_t i = 0;
  while (i < frames.size()) {
    std::size_t m = 0;
    for (; i < frames.size() && m < kUnixBusMaxFramesPerDatagram; ++i) {
      if (frames[i].can_dlc > CAN_MAX_DLEN) {
        ++counters_.tx_invalid;
        last_error_ = "send: can_dlc > 8 rejected";
        status[i] = BusStatus::Error;
        ++failed;
        continue;
      }
      valid[m] = frames[i];
      valid[m].__pad = 0;
      valid[m].__res0 = 0;
      ++m;
      status[i] = BusStatus::Ok;
    }
    if (m == 0) continue;
    if (m == 1) {  // a single-frame datagram, as send() writes it
      send_impl(valid[0]);
      continue;
    }
    const std::size_t len = pack_unix_batch(std::span<const ::can_frame>(valid, m), wire);
    deliver(valid, m, wire, len);
  }
  return failed;
}

BusStatus UnixBus::receive(RxFrame& out, int64_t timeout_ns) {
  std::size_t n = 0;
  try {
    const BusStatus st = receive_batch_impl(std::span<RxFrame>(&out, 1), n, timeout_ns);
    return n == 1 ? BusStatus::Ok : st;
  } catch (...) {
    return BusStatus::Error;
  }
}

void UnixBus::set_pending_signal(bool on) {
  if (on == pending_signalled_) return;
  uint64_t v = 1;
  ssize_t r;
  do {
    r = on ? ::write(pending_fd_, &v, sizeof v) : ::read(pending_fd_, &v, sizeof v);
  } while (r < 0 && errno == EINTR);
  pending_signalled_ = on;
}

std::size_t UnixBus::take_pending(std::span<RxFrame> out, std::size_t n) {
  while (pending_count_ > 0 && n < out.size()) {
    out[n++] = pending_[pending_head_];
    pending_head_ = (pending_head_ + 1) % pending_.size();
    --pending_count_;
    ++counters_.rx_frames;
  }
  if (pending_count_ == 0) {
    pending_head_ = 0;
    set_pending_signal(false);
  }
  return n;
}

void UnixBus::accept_datagram(msghdr& m, std::size_t bytes, const unsigned char* data, std::span<RxFrame> out,
                              std::size_t& n) {
  bool have_creds = false;
  ucred creds{};
  int64_t timestamp_ns = 0;
  for (cmsghdr* c = CMSG_FIRSTHDR(&m); c; c = CMSG_NXTHDR(&m, c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (c->cmsg_type == SO_TIMESTAMPNS && c->cmsg_len >= CMSG_LEN(sizeof(timespec))) {
      timespec t;
      std::memcpy(&t, CMSG_DATA(c), sizeof t);
      timestamp_ns = detail::to_ns(t);
    } else if (c->cmsg_type == SCM_CREDENTIALS && c->cmsg_len >= CMSG_LEN(sizeof(ucred))) {
      std::memcpy(&creds, CMSG_DATA(c), sizeof creds);
      have_creds = true;
    }
  }
  if (!have_creds || !sender_allowed(creds.uid)) {  // checked before the bytes are looked at
    ++counters_.rx_foreign_uid;
    return;
  }
  if (timestamp_ns == 0) timestamp_ns = detail::realtime_ns();
  const UnixDatagramCheck chk = parse_unix_datagram(
      data, bytes, (m.msg_flags & MSG_TRUNC) != 0, [&](const ::can_frame& f, int64_t sent_ns) {
        const int64_t ts = sent_ns > 0 && sent_ns < timestamp_ns ? sent_ns : timestamp_ns;
        if (f.can_id & CAN_ERR_FLAG) {
          account_error_frame(f, counters_);
          if (!receive_error_frames_) return;
        } else if (!filters_match(filters_, f.can_id)) {
          ++counters_.rx_filtered;
          return;
        }
        if (n < out.size()) {
          out[n++] = RxFrame{f, ts};
          ++counters_.rx_frames;
        } else if (pending_count_ < pending_.size()) {
          pending_[(pending_head_ + pending_count_) % pending_.size()] = RxFrame{f, ts};
          ++pending_count_;
        } else {
          ++counters_.rx_dropped;  // cannot happen: receive_batch_impl bounds what it reads
        }
      });
  counters_.rx_malformed += chk.malformed;
  if (pending_count_ > 0) set_pending_signal(true);
}

BusStatus UnixBus::receive_batch(std::span<RxFrame> out, std::size_t& n, int64_t timeout_ns) {
  n = 0;
  try {
    return receive_batch_impl(out, n, timeout_ns);
  } catch (...) {
    return BusStatus::Error;
  }
}

BusStatus UnixBus::receive_batch_impl(std::span<RxFrame> out, std::size_t& n, int64_t timeout_ns) {
  if (rx_fd_ < 0) return BusStatus::Closed;
  if (retained_total_ > 0) {
    const int64_t now = detail::monotonic_ns();
    if (now - last_retry_ns_ >= kUnixBusRetryNs) {
      last_retry_ns_ = now;
      flush_retained();
    }
  }
  if (out.empty()) return BusStatus::Ok;
  n = take_pending(out, n);
  if (n == out.size()) return BusStatus::Ok;
  RxSlots& rs = *slots_;
  int64_t start_ns = timeout_ns > 0 ? detail::monotonic_ns() : -1;  // the first wait's "now"
  const int64_t deadline = timeout_ns > 0 ? start_ns + timeout_ns : 0;
  int64_t timeout = n > 0 ? 0 : timeout_ns;  // frames handed over already: wait no longer
  for (;;) {
    // The pending queue is empty here: it holds at most this call's kUnixBusRxBatch datagrams.
    const std::size_t want = std::min(kUnixBusRxBatch, out.size() - n);
    const int got = rx_.recv_many(rs.mm, static_cast<unsigned>(want), timeout, deadline, start_ns);
    start_ns = -1;  // a later wait (after filtered datagrams) reads the clock
    if (got < 0) {
      const int e = errno;
      rs.rearm(want);  // nothing received; whatever the kernel touched is reset
      if (e == EINTR) continue;
      if (e == EAGAIN || e == EWOULDBLOCK) return BusStatus::Timeout;
      last_error_ = "unix bus " + std::string(spec_) + ": recvmmsg: " + errno_text(e);
      return BusStatus::Error;
    }
    for (int j = 0; j < got; ++j) accept_datagram(rs.mm[j].msg_hdr, rs.mm[j].msg_len, rs.slot[j].data, out, n);
    rs.rearm(static_cast<std::size_t>(got));
    if (n == out.size()) return BusStatus::Ok;
    if (static_cast<std::size_t>(got) < want) {  // the queue was drained
      if (n > 0 || timeout == 0) return BusStatus::Timeout;
      continue;  // only filtered datagrams: they do not end the wait
    }
    if (n > 0) timeout = 0;  // take what is pending, wait no longer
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
