#pragma once
// tether::can::RetainQueue -- the frames a full peer refused, kept in order with the time each was
// first sent, until that peer takes datagrams again (the unix bus, can/bus/unix_bus.hpp,
// "Retention").
//
// Contract:
//  * A bounded FIFO ring of {time_ns, can_frame}; its capacity is fixed at construction (one
//    allocation then, none afterwards). push() appends at the back and returns false, storing
//    nothing, when the queue is full (the caller counts that frame as dropped: newer frames are
//    the ones lost, the oldest are kept, as a full receiver queue does it).
//  * at(i) is the i-th oldest entry (0 = front), pop(n) removes the n oldest (n <= size()).
//  * Pure: no clock, no I/O, no exception after construction.
#include <linux/can.h>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace tether::can {

struct TimedFrame {
  int64_t time_ns = 0;  // CLOCK_REALTIME when the frame was first sent
  ::can_frame frame{};
};

class RetainQueue {
 public:
  explicit RetainQueue(std::size_t capacity) : ring_(capacity) {}

  bool push(const ::can_frame& f, int64_t time_ns) {
    if (count_ == ring_.size()) return false;
    TimedFrame& e = ring_[(head_ + count_) % ring_.size()];
    e.time_ns = time_ns;
    e.frame = f;
    ++count_;
    return true;
  }
  const TimedFrame& at(std::size_t i) const { return ring_[(head_ + i) % ring_.size()]; }
  void pop(std::size_t n) {
    if (n > count_) n = count_;
    head_ = count_ == n ? 0 : (head_ + n) % ring_.size();
    count_ -= n;
  }
  void clear() { head_ = count_ = 0; }
  std::size_t size() const { return count_; }
  bool empty() const { return count_ == 0; }
  std::size_t capacity() const { return ring_.size(); }

 private:
  std::vector<TimedFrame> ring_;
  std::size_t head_ = 0, count_ = 0;
};

}  // namespace tether::can
