#include "can/bus/mem_bus.hpp"

#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <vector>

#include "can/bus/detail.hpp"

namespace tether::can {
namespace {

class MemBus;

struct Hub {
  std::mutex m;
  std::vector<MemBus*> members;
};

std::mutex g_registry_mutex;
std::map<std::string, std::weak_ptr<Hub>, std::less<>>& registry() {
  static std::map<std::string, std::weak_ptr<Hub>, std::less<>> r;
  return r;
}

std::shared_ptr<Hub> hub_for(std::string_view name) {
  std::lock_guard lk(g_registry_mutex);
  auto& r = registry();
  auto it = r.find(name);
  if (it != r.end()) {
    if (auto h = it->second.lock()) return h;
  }
  auto h = std::make_shared<Hub>();
  r[std::string(name)] = h;
  // Drop entries of hubs nobody uses any more.
  for (auto i = r.begin(); i != r.end();) i = i->second.expired() ? r.erase(i) : std::next(i);
  return h;
}

class MemBus final : public Bus {
 public:
  MemBus(std::shared_ptr<Hub> hub, std::string spec, std::size_t capacity, int efd)
      : hub_(std::move(hub)), spec_(std::move(spec)), capacity_(capacity), efd_(efd) {
    std::lock_guard lk(hub_->m);
    hub_->members.push_back(this);
  }
  ~MemBus() override {
    {
      std::lock_guard lk(hub_->m);
      auto& v = hub_->members;
      v.erase(std::remove(v.begin(), v.end(), this), v.end());
    }
    ::close(efd_);
  }

  BusStatus send(const ::can_frame& f) override {
    if (f.can_dlc > CAN_MAX_DLEN) {
      ++counters_.tx_invalid;
      last_error_ = "send: can_dlc > 8 rejected";
      return BusStatus::Error;
    }
    try {
      std::lock_guard lk(hub_->m);
      const int64_t ts = detail::realtime_ns();  // under the hub lock: queue order = time order
      for (MemBus* m : hub_->members)
        if (m != this) m->deliver(f, ts);
    } catch (...) {
      ++counters_.tx_errors;
      return BusStatus::Error;
    }
    ++counters_.tx_frames;
    return BusStatus::Ok;
  }

  BusStatus receive(RxFrame& out, int64_t timeout_ns) override {
    const int64_t deadline = timeout_ns > 0 ? detail::monotonic_ns() + timeout_ns : 0;
    for (;;) {
      bool got = false;
      {
        std::lock_guard lk(m_);
        if (!q_.empty()) {
          out = q_.front();
          q_.pop_front();
          got = true;
          if (q_.empty()) {
            uint64_t v;
            [[maybe_unused]] auto n = ::read(efd_, &v, sizeof v);
          }
        }
      }
      if (got) {
        if (out.frame.can_id & CAN_ERR_FLAG) {
          account_error_frame(out.frame, counters_);
          if (!receive_error_frames_) continue;
        }
        ++counters_.rx_frames;
        return BusStatus::Ok;
      }
      if (timeout_ns == 0) return BusStatus::Timeout;
      int wait_ms = -1;
      if (timeout_ns > 0) {
        const int64_t left = deadline - detail::monotonic_ns();
        if (left <= 0) return BusStatus::Timeout;
        wait_ms = static_cast<int>(std::min<int64_t>((left + 999'999) / 1'000'000, 1'000'000));
      }
      pollfd p{efd_, POLLIN, 0};
      const int rc = ::poll(&p, 1, wait_ms);
      if (rc < 0 && errno != EINTR) {
        last_error_ = std::string("mem bus poll: ") + std::strerror(errno);
        return BusStatus::Error;
      }
    }
  }

  bool set_filters(std::span<const ::can_filter> filters) override {
    try {
      std::vector<::can_filter> v(filters.begin(), filters.end());
      std::lock_guard lk(m_);
      filters_.swap(v);
      return true;
    } catch (...) {
      return false;
    }
  }

  int poll_fd() const override { return efd_; }

  const BusCounters& counters() const override {
    std::lock_guard lk(m_);
    counters_.rx_dropped = shared_dropped_;
    counters_.rx_filtered = shared_filtered_;
    return counters_;
  }

  std::string_view name() const override { return spec_; }

 private:
  // Called by a sender with the hub locked.
  void deliver(const ::can_frame& f, int64_t ts) {
    std::lock_guard lk(m_);
    if (!(f.can_id & CAN_ERR_FLAG) && !filters_match(filters_, f.can_id)) {
      ++shared_filtered_;
      return;
    }
    if (q_.size() >= capacity_) {
      ++shared_dropped_;
      return;
    }
    q_.push_back(RxFrame{f, ts});
    if (q_.size() == 1) {
      const uint64_t one = 1;
      [[maybe_unused]] auto n = ::write(efd_, &one, sizeof one);
    }
  }

  std::shared_ptr<Hub> hub_;
  std::string spec_;
  std::size_t capacity_;
  int efd_;
  mutable std::mutex m_;
  std::deque<RxFrame> q_;
  std::vector<::can_filter> filters_;
  uint64_t shared_dropped_ = 0;
  uint64_t shared_filtered_ = 0;
  mutable BusCounters counters_;
};

}  // namespace

OpenResult open_mem_bus(std::string_view name, const MemBusOptions& opt) {
  OpenResult r;
  try {
    if (!valid_bus_name(name)) {
      r.error = "bad mem bus name '" + std::string(name) + "': use 1-64 characters of A-Z a-z 0-9 _ . -";
      return r;
    }
    if (opt.queue_capacity == 0) {
      r.error = "mem bus: queue_capacity must be >= 1";
      return r;
    }
    const int efd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    if (efd < 0) {
      r.error = std::string("mem bus: eventfd failed: ") + std::strerror(errno);
      return r;
    }
    try {
      r.bus = std::make_unique<MemBus>(hub_for(name), "mem:" + std::string(name), opt.queue_capacity, efd);
    } catch (...) {
      ::close(efd);
      throw;
    }
  } catch (...) {
    r.bus.reset();
    r.error = "mem bus: out of memory";
  }
  return r;
}

}  // namespace tether::can
