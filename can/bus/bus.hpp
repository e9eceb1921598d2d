#pragma once
// tether::can::Bus -- the narrow transport interface between the codec and the wire.
//
// One string picks the bus everywhere (open_bus):
//   "vcan0", "can0", any other interface name  -> SocketCAN CAN_RAW on that interface
//   "unix:NAME"                                 -> multi-process AF_UNIX datagram bus (no IP),
//                                                  private to this user (see unix_bus.hpp)
//   "unix:NAME?shared"                          -> the same, shared by several local users: read
//                                                  the RISK in unix_bus.hpp first
//   "mem:NAME"                                  -> in-process bus (unit tests, offline simulator)
//
// Contracts common to every backend:
//  * Frames are classic CAN (struct can_frame, at most 8 data bytes). send() rejects a frame
//    with can_dlc > 8 (BusStatus::Error, counted in tx_invalid).
//  * A node never receives its own frames (CAN_RAW_RECV_OWN_MSGS off); every other node on the
//    same bus receives every frame it sends, as on vcan.
//  * send() never blocks. A full local transmit queue is BusStatus::TxQueueFull (counted);
//    on the unix bus a full queue of ONE receiving peer is never waited on and the send still
//    returns Ok: the frames are kept for that peer (bounded) and re-sent later with their
//    original times (unix_bus.hpp, "Retention"); what overflows is a drop (tx_peer_dropped).
//  * receive(out, timeout_ns): timeout_ns == 0 polls, > 0 waits at most that long, < 0 waits
//    without limit. Returns Ok, Timeout, Closed or Error. Frames not passing the filters are
//    discarded (rx_filtered, not rx_frames) and do not end the wait. A datagram that is not a
//    valid classic can_frame (wrong length, can_dlc > 8) is counted in rx_malformed, skipped
//    (the unix bus also carries several frames in one datagram: see unix_bus.hpp).
//  * Batches: send_batch(frames, status) sends frames in order, as send() would one by one, with
//    status[i] the result for frames[i] (status.size() >= frames.size()), and returns how many
//    were not Ok. receive_batch(out, n, timeout_ns) waits for the first frame as receive() does,
//    then takes the frames already pending without waiting, at most out.size(); n is the number
//    stored (out[0..n)). It returns Timeout when the queue was found empty (n may be > 0), Ok
//    when out is full (more may be pending), Closed or Error (the n frames before it are valid).
//    The defaults loop over send() / receive(); the unix bus sends a whole batch as one
//    datagram per peer and takes many datagrams with one recvmmsg() (a lockstep step then costs
//    one wake-up per direction, not one per frame). Neither allocates.
//  * poll_fd() is readable when a frame MAY be ready: a frame that is then filtered out makes
//    receive(out, 0) return Timeout. Use it with poll/epoll, then call receive(out, 0).
//  * RxFrame::timestamp_ns is CLOCK_REALTIME in ns (the clock candump logs use):
//      SocketCAN: kernel receive timestamp (SO_TIMESTAMPNS);
//      unix:      kernel enqueue timestamp of the datagram at the receiver (SO_TIMESTAMPNS),
//                 or for a frame a full receiver refused first, the time of that first send;
//      mem:       clock_gettime(CLOCK_REALTIME) when the frame was queued to the receiver.
//  * Filters have struct can_filter semantics (as CAN_RAW_FILTER): a frame passes if ANY filter
//    matches, where filter {id, mask} matches  (frame.can_id & mask) == (id & mask), and with
//    CAN_INV_FILTER set in id the match is inverted. An empty list receives every data frame.
//    Error frames (CAN_ERR_FLAG) bypass the identifier filters; see set_receive_error_frames().
//  * No exception crosses this interface: every member is noexcept in effect (errors are
//    status values, one-line messages in last_error()).
//  * A Bus object is used from one thread at a time (like a socket). Different Bus objects,
//    also several on the same "mem:NAME", may be used from different threads.
#include <linux/can.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

namespace tether::can {

struct RxFrame {
  ::can_frame frame;
  int64_t timestamp_ns;  // CLOCK_REALTIME, see above
};

enum class BusStatus : uint8_t { Ok, Timeout, TxQueueFull, Closed, Error };
const char* to_string(BusStatus s);

// CAN controller error state as last reported by error frames (SocketCAN); always Active on
// the unix and mem buses unless error frames are injected there.
enum class ControllerState : uint8_t { Active, Warning, Passive, BusOff };
const char* to_string(ControllerState s);

struct BusCounters {
  // The fields every backend fills.
  uint64_t tx_frames = 0;      // frames accepted by send() (Ok)
  uint64_t rx_frames = 0;      // frames returned by receive() (Ok), error frames included if delivered
  uint64_t tx_queue_full = 0;  // send() returned TxQueueFull
  uint64_t rx_dropped = 0;     // frames lost before we read them (kernel SO_RXQ_OVFL, mem queue full)
  uint64_t error_frames = 0;   // error frames seen (CAN_ERR_FLAG), delivered or not
  uint64_t bus_off = 0;        // error frames reporting bus-off (CAN_ERR_BUSOFF)
  uint64_t error_passive = 0;  // error frames reporting rx/tx error-passive
  // Additions.
  uint64_t error_warning = 0;        // rx/tx error-warning level reached
  uint64_t controller_problems = 0;  // CAN_ERR_CRTL (all kinds, incl. overflows)
  uint64_t bus_errors = 0;           // protocol / ack / transceiver / lost arbitration reports
  uint64_t tx_invalid = 0;           // send() of a frame with can_dlc > 8 (rejected)
  uint64_t tx_errors = 0;            // send() failed for another reason (BusStatus::Error)
  uint64_t tx_peer_dropped = 0;      // unix: a frame not delivered to one peer (its queue full)
  uint64_t peers_pruned = 0;         // unix: dead members' socket files this node removed
  uint64_t rx_malformed = 0;         // received datagrams that are not a valid 16-byte can_frame
                                     // or batch datagram, and invalid entries of a batch (unix)
  uint64_t rx_filtered = 0;          // frames discarded by the identifier filters (unix, mem;
                                     // SocketCAN filters in the kernel, uncounted)
  uint64_t rx_foreign_uid = 0;       // unix: datagrams dropped, sender uid not allowed (or unknown)
  uint64_t peers_over_limit = 0;     // unix: member sockets ignored, bus full (each file once)
  uint64_t tx_retained = 0;          // unix: frames a full peer refused, kept for it (Retention)
  uint64_t tx_resent = 0;            // unix: retained frames delivered later, with their times
};

class Bus {
 public:
  virtual ~Bus() = default;
  virtual BusStatus send(const ::can_frame& f) = 0;                    // non-blocking
  virtual BusStatus receive(RxFrame& out, int64_t timeout_ns) = 0;     // 0 = poll, <0 = forever
  virtual bool set_filters(std::span<const ::can_filter> filters) = 0; // empty = receive all
  virtual int poll_fd() const = 0;                                     // POLLIN when a frame may be ready
  virtual const BusCounters& counters() const = 0;
  virtual std::string_view name() const = 0;                           // the spec it was opened with
  virtual std::size_t send_batch(std::span<const ::can_frame> frames, std::span<BusStatus> status);
  virtual BusStatus receive_batch(std::span<RxFrame> out, std::size_t& n, int64_t timeout_ns);

  // Additions.
  // Deliver error frames (can_id has CAN_ERR_FLAG) from receive(). Default false: they are
  // only counted and folded into controller_state(). Loggers turn this on.
  virtual void set_receive_error_frames(bool on) { receive_error_frames_ = on; }
  bool receive_error_frames() const { return receive_error_frames_; }
  virtual ControllerState controller_state() const { return state_; }
  // One line describing the last Error/Closed status (empty if none yet).
  std::string_view last_error() const { return last_error_; }
  // Frames kept for peers whose queue was full, not yet delivered (unix bus, "Retention" in
  // unix_bus.hpp; 0 elsewhere), and one attempt to deliver them now (never blocks; returns
  // what is still kept). A node whose loop may sleep while frames are kept (a gateway) calls
  // flush_tx() on every pass and wakes at least every millisecond while tx_kept() > 0.
  virtual std::size_t tx_kept() const { return 0; }
  virtual std::size_t flush_tx() { return 0; }

 protected:
  // Update counters/state from an error frame. Shared by all backends.
  void account_error_frame(const ::can_frame& f, BusCounters& c);
  bool receive_error_frames_ = false;
  ControllerState state_ = ControllerState::Active;
  std::string last_error_;
};

struct OpenResult {
  std::unique_ptr<Bus> bus;
  std::string error;  // one line, empty on success
};
// "vcan0"/"can0"/<ifname> -> SocketCAN, "unix:NAME", "unix:NAME?shared", "mem:NAME". Never throws.
OpenResult open_bus(std::string_view spec);

// struct can_filter matching exactly as CAN_RAW_FILTER does for data frames (see above).
bool filter_matches(const ::can_filter& f, canid_t can_id);
bool filters_match(std::span<const ::can_filter> filters, canid_t can_id);  // empty -> true

// Validates NAME in "unix:NAME" / "mem:NAME": 1..64 characters of [A-Za-z0-9_.-], not "." or "..".
bool valid_bus_name(std::string_view name);

}  // namespace tether::can
