#pragma once
// Multi-process bus "unix:NAME" over AF_UNIX SOCK_DGRAM sockets (no IP, no broker).
//
// Design (vcan semantics without kernel CAN):
//  * Each node binds one datagram socket  <dir>/<NAME>/<pid>-<n>-<random>.sock . The directory
//    listing is the member registry. <dir> (unix_bus_directory()):
//      $TETHER_BUS_DIR if set, else $XDG_RUNTIME_DIR/tether-bus if XDG_RUNTIME_DIR is usable (an
//      absolute path to a directory owned by this user, not writable by group or others), else
//      /tmp/tether-bus-<uid>. A shared bus (below) uses $TETHER_BUS_DIR or /tmp/tether-bus-shared.
//  * send() writes the 16 bytes of struct can_frame (exactly, classic CAN) to every other
//    member through one connected, non-blocking socket per peer (MSG_DONTWAIT). A peer whose
//    queue is full (stopped, slow) gets EAGAIN: counted in tx_peer_dropped, never waited on.
//    A peer that died (ECONNREFUSED / ENOENT) is pruned: its socket file is removed and
//    peers_pruned counts it. A node never sends to itself, so it never sees its own frames.
//  * Membership: <dir>/<NAME>/.members holds a 64-bit generation token, rewritten with a fresh
//    random value by every join, clean leave and prune. send() looks for changes at most once
//    per kUnixBusMembershipCheckNs: it drains an inotify descriptor on the bus folder (sockets
//    created or removed, .members written) with one non-blocking read(), and only when the
//    folder changed reads .members with pread() (no mmap: a truncated or replaced file can
//    never raise SIGBUS; a short or unreadable file is rewritten and counts as a change) and
//    rescans the directory. The send path does no periodic scan. Without inotify (e.g.
//    fs.inotify.max_user_instances reached) it preads .members at that rate instead and rescans
//    when the token changed and at least once a second, as before. open_unix_bus() returns
//    kUnixBusMembershipCheckNs after announcing the new member, so a node whose open_bus() has
//    returned receives the next frame any member sends. A send to a member that left in the
//    meantime fails and drops that peer (peers_pruned counts only files this node removed).
//  * send_batch() sends the whole batch to each peer as ONE datagram (a batch datagram, below;
//    up to kUnixBusMaxFramesPerDatagram frames, more are split): one send() per peer, one
//    wake-up of each receiver per burst. A batch of one valid frame is sent as a single-frame
//    datagram. receive_batch() takes up to kUnixBusRxBatch datagrams per recvmmsg().
//  * Retention (what a full peer refused). When a peer's queue is full (EAGAIN: the peer is
//    stopped or slow), the frames of the refused datagram are kept for THAT peer in its
//    RetainQueue (can/bus/retain_queue.hpp; kUnixBusRetainFrames frames per peer, allocated
//    when the peer is connected), each with its original time: CLOCK_REALTIME read at the
//    refused send, i.e. when the kernel would have stamped it at the receiver (for a forwarding
//    gateway: when it forwarded the frame, microseconds after its own receive timestamp, or
//    at the due time its delay rule gave the frame). Counted in tx_retained. While a peer has
//    retained frames, every newer frame for it is appended behind them (FIFO per sender and
//    peer). The queue is re-sent, oldest first, as timed batch datagrams (below; each entry
//    carries its original time) on the next send(), send_batch() or flush_retained() call,
//    and by receive() / receive_batch() at most once per kUnixBusRetryNs: until the peer
//    refuses again (the rest waits; no busy loop, never blocking). Delivered retained frames
//    are counted in tx_resent. A frame that finds the peer's RetainQueue full is dropped and
//    counted in tx_peer_dropped as before (the oldest are kept); so are the retained frames of
//    a peer that died or left.
//  * Datagrams on the wire (host byte order: they never leave the host):
//      single frame: exactly 16 bytes, struct can_frame (can_id u32, can_dlc u8, __pad u8,
//                    __res0 u8, len8_dlc u8, data[8]), reserved bytes zeroed by the sender;
//      batch:        8-byte header  magic u32 = kUnixBusBatchMagic, count u16 in
//                    [2, kUnixBusMaxFramesPerDatagram], reserved u16 = 0;
//                    then `count` entries of 16 bytes, each a struct can_frame as above.
//                    Its length must be exactly 8 + 16 * count (>= 40: never 16).
//      timed batch:  8-byte header  magic u32 = kUnixBusTimedBatchMagic, count u16 in
//                    [1, kUnixBusMaxFramesPerDatagram], reserved u16 = 0;
//                    then `count` entries of 24 bytes: time_ns i64 (CLOCK_REALTIME when the
//                    frame was first sent, > 0), then a struct can_frame as above.
//                    Its length must be exactly 8 + 24 * count (retained frames, see Retention).
//    A receiver accepts all three. A datagram of another length, a batch whose header or length
//    is wrong, or a truncated datagram is counted ONCE in rx_malformed and skipped whole; in a
//    valid batch every entry is checked on its own: can_dlc > 8, a non-zero __pad / __res0 or
//    (timed) a time_ns <= 0 is counted in rx_malformed and skipped, the other entries are
//    delivered in order, each with the datagram's timestamp, or for a timed entry its time_ns
//    (at most the datagram's timestamp: a later one, e.g. after a clock step, is delivered
//    with the datagram's). parse_unix_datagram() is that check, pure (tests, fuzzing).
//  * receive() hands over one frame: the rest of a batch datagram waits in the node (at most
//    kUnixBusRxBatch * kUnixBusMaxFramesPerDatagram frames, allocated once when the bus is
//    opened) and is handed over first by the next receive() / receive_batch(). poll_fd() is an
//    epoll descriptor that is readable while such frames wait, or the socket is readable.
//    Timestamps: the kernel's SO_TIMESTAMPNS of the datagram, i.e. CLOCK_REALTIME at the moment
//    it was queued to this node (like a SocketCAN receive timestamp).
//  * Kernel limits (measured on the rig host, Linux 6.x, net.unix.max_dgram_qlen = 512,
//    SO_SNDBUF = net.core.wmem_default = 212,992 B): a receiver that stops reading makes ONE
//    sender see EAGAIN after 278 datagrams of 16 or 40 bytes, 167 of 520 bytes, 93 of 776
//    bytes: each datagram queued at the receiver is charged (its skb truesize, ~766 B for a
//    single frame) to the SENDER's buffer until it is read, so one sender's buffer runs out
//    before the receiver's queue; two senders together fill the queue's max_dgram_qlen + 1 =
//    513 datagrams (278 + 235). Beyond that Retention (above) keeps kUnixBusRetainFrames
//    frames per peer.
//
// Trust model. A PRIVATE bus (the default) is one user's:
//  * <dir> and <dir>/<NAME> are created 0700 and opened without following symbolic links
//    (O_NOFOLLOW, also for .members); open_unix_bus() refuses (one-line error saying why) a
//    folder that is a symbolic link, is not owned by this user (effective uid) or is writable by
//    group or others, and a .members that is not a regular file of this user with one link and
//    no group/other write permission. Nobody else can then join, sniff, delete members or plant
//    files. (The folders ABOVE <dir> are trusted: point $TETHER_BUS_DIR only at a path whose
//    parents other users cannot rename, as /tmp with its sticky bit, or your home.)
//  * Every datagram carries the sender's credentials (SO_PASSCRED / SCM_CREDENTIALS, filled in
//    by the kernel): a frame whose sender uid is not this process's real or effective uid, nor
//    in UnixBusOptions::allowed_uids, is dropped before it is parsed and counted in
//    rx_foreign_uid. Root can always forge credentials; nothing here protects against root.
//  * At most kUnixBusMaxMembers sockets per bus, this node included: a join that would exceed it
//    is refused with an error; socket files beyond it found later are ignored (not connected)
//    and counted in peers_over_limit. This bounds the descriptors a bus can cost a node.
// A SHARED bus ("unix:NAME?shared", or UnixBusOptions::shared) is for several local users and is
// only ever chosen explicitly. RISK: every user who can reach its folder can join it, read every
// frame, send frames (accepted from any uid unless allowed_uids lists the accepted ones), fill
// members' queues and truncate or rewrite .members (which costs rescans, never a crash); the
// owner of a folder can delete members' sockets. Its folders are created 01777 (world-writable,
// sticky: members cannot delete or rename each other's files), .members 0666, sockets 0666; an
// existing folder that is writable by group or others must have the sticky bit, and symbolic
// links are still refused. To limit a shared bus to one group, create its parent folder with
// that group and mode 1770, and set TETHER_BUS_DIR to it.
#include <sys/types.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <span>
#include <set>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "can/bus/bus.hpp"
#include "can/bus/detail.hpp"
#include "can/bus/retain_queue.hpp"

namespace tether::can {

// Sockets per bus, this node included (see the trust model above).
inline constexpr std::size_t kUnixBusMaxMembers = 64;
// send() re-reads .members at most this often; open_unix_bus() waits this long after joining.
inline constexpr int64_t kUnixBusMembershipCheckNs = 1'000'000;
// Datagrams per recvmmsg() / sendmmsg() call.
inline constexpr std::size_t kUnixBusRxBatch = 32;
inline constexpr std::size_t kUnixBusTxBatch = 32;
// Batch datagrams (see the layout above).
inline constexpr uint32_t kUnixBusBatchMagic = 0x31424354;  // the bytes "TCB1" (little endian)
inline constexpr std::size_t kUnixBusBatchHeaderBytes = 8;
inline constexpr std::size_t kUnixBusFrameBytes = 16;
inline constexpr std::size_t kUnixBusMaxFramesPerDatagram = kUnixBusTxBatch;
// Timed batch datagrams (retained frames, each with its original time).
inline constexpr uint32_t kUnixBusTimedBatchMagic = 0x32424354;  // the bytes "TCB2" (little endian)
inline constexpr std::size_t kUnixBusTimedEntryBytes = 8 + kUnixBusFrameBytes;
inline constexpr std::size_t kUnixBusMaxDatagramBytes =
    kUnixBusBatchHeaderBytes + kUnixBusTimedEntryBytes * kUnixBusMaxFramesPerDatagram;
// Retention: frames kept per peer whose queue is full (about 5 s of a x1800 controller's
// traffic, ~900 frames/s), and how often receive() retries sending them.
inline constexpr std::size_t kUnixBusRetainFrames = 8192;
inline constexpr int64_t kUnixBusRetryNs = 1'000'000;

// Writes frames[0..n) (2 <= n <= kUnixBusMaxFramesPerDatagram, every can_dlc <= 8) as one batch
// datagram into out (at least kUnixBusMaxDatagramBytes); returns its length. The reserved bytes
// of each entry are written as 0. Programmer errors (n out of range) return 0.
std::size_t pack_unix_batch(std::span<const ::can_frame> frames, unsigned char* out);

// Writes frames[0..n) (1 <= n <= kUnixBusMaxFramesPerDatagram, every can_dlc <= 8) as one timed
// batch datagram into out (at least kUnixBusMaxDatagramBytes); returns its length (0: n out of
// range). Reserved bytes are written as 0.
std::size_t pack_unix_timed_batch(std::span<const TimedFrame> frames, unsigned char* out);

struct UnixDatagramCheck {
  bool datagram_ok = false;  // a single frame or a batch with a valid header and length
  std::size_t frames = 0;    // entries handed to on_frame (valid ones)
  std::size_t malformed = 0; // the datagram (1) or its invalid entries
};
// Checks and unpacks one received datagram (bytes, truncated: MSG_TRUNC was set). Calls
// on_frame(const can_frame&, int64_t time_ns) for every valid frame in order, time_ns the entry's
// time for a timed batch and 0 otherwise (the datagram's timestamp applies); on_frame may also
// take the frame alone. Pure: no I/O, no allocation.
template <class OnFrame>
UnixDatagramCheck parse_unix_datagram(const unsigned char* data, std::size_t bytes, bool truncated,
                                      OnFrame&& on_frame);

struct UnixBusOptions {
  std::string directory;  // parent of the per-bus folders; empty -> unix_bus_directory(shared)
  bool shared = false;    // a multi-user bus: see the RISK above
  // Sender uids accepted besides this process's own real and effective uid. On a shared bus an
  // empty list accepts every uid; on a private bus it accepts only the own uid.
  std::vector<uid_t> allowed_uids{};
};

// The parent directory open_unix_bus() uses when UnixBusOptions::directory is empty (reads
// $TETHER_BUS_DIR, $XDG_RUNTIME_DIR; does not create or check anything).
std::string unix_bus_directory(bool shared = false);
// Same as unix_bus_directory(false).
std::string unix_bus_default_directory();

OpenResult open_unix_bus(std::string_view name, const UnixBusOptions& opt = {});

class UnixBus final : public Bus {
 public:
  ~UnixBus() override;
  UnixBus(const UnixBus&) = delete;
  UnixBus& operator=(const UnixBus&) = delete;

  BusStatus send(const ::can_frame& f) override;
  BusStatus receive(RxFrame& out, int64_t timeout_ns) override;
  std::size_t send_batch(std::span<const ::can_frame> frames, std::span<BusStatus> status) override;
  BusStatus receive_batch(std::span<RxFrame> out, std::size_t& n, int64_t timeout_ns) override;
  bool set_filters(std::span<const ::can_filter> filters) override;
  int poll_fd() const override { return epoll_fd_; }
  const BusCounters& counters() const override { return counters_; }
  std::size_t tx_kept() const override { return retained_total_; }
  std::size_t flush_tx() override { return flush_retained(); }
  std::string_view name() const override { return spec_; }

  // Unix-bus specific (tests, diagnostics).
  std::size_t peer_count();                       // after re-reading .members (any change seen)
  const std::string& socket_path() const { return own_path_; }
  const std::string& bus_directory() const { return dir_; }
  void refresh_peers();                           // full rescan of the directory
  uint64_t rescans() const { return rescans_; }   // full rescans so far
  bool watches_folder() const { return notify_fd_ >= 0; }  // inotify in use
  // Re-sends what full peers refused (see Retention); returns the frames still retained.
  std::size_t flush_retained();
  std::size_t retained() const { return retained_total_; }  // frames held, all peers

 private:
  friend OpenResult open_unix_bus(std::string_view, const UnixBusOptions&);
  UnixBus() = default;
  BusStatus send_impl(const ::can_frame& f);
  std::size_t send_batch_impl(std::span<const ::can_frame> frames, std::span<BusStatus> status);
  BusStatus receive_batch_impl(std::span<RxFrame> out, std::size_t& n, int64_t timeout_ns);
  // One received datagram: its frames for the caller go to out[n++] while n < out.size(), the
  // rest to the pending queue; everything else is counted (foreign uid, malformed, filtered,
  // undelivered error frame).
  void accept_datagram(msghdr& m, std::size_t bytes, const unsigned char* data, std::span<RxFrame> out,
                       std::size_t& n);
  std::size_t take_pending(std::span<RxFrame> out, std::size_t n);  // returns the new n
  void set_pending_signal(bool on);
  void check_membership(bool force = false);  // force: ignore kUnixBusMembershipCheckNs
  void watch_folder();                        // notify_fd_ on the bus folder (or -1)
  bool folder_changed();                      // drains notify_fd_: any event since the last call
  struct Peer {
    int fd = -1;
    RetainQueue held{kUnixBusRetainFrames};
  };
  using PeerMap = std::map<std::string, Peer>;
  enum class Tx : uint8_t { Sent, Full, Dead, Failed };
  Tx send_datagram(PeerMap::iterator it, const unsigned char* wire, std::size_t len);
  // frames[0..m) to every peer: wire/len is their datagram (single or batch) when it is sent now.
  void deliver(const ::can_frame* frames, std::size_t m, const unsigned char* wire, std::size_t len);
  bool flush_peer(PeerMap::iterator it);  // false: the peer died (dropped, it is invalid)
  void retain(Peer& p, const ::can_frame* frames, std::size_t m, int64_t& time_ns);
  void drop_peer(PeerMap::iterator it, bool dead);
  void bump_generation();
  bool read_generation(uint64_t& g);  // false: .members short or unreadable (then rewritten)
  bool sender_allowed(uid_t uid) const;

  std::string spec_, dir_, own_file_, own_path_;
  int dir_fd_ = -1;  // the checked bus folder (O_DIRECTORY | O_NOFOLLOW)
  int gen_fd_ = -1;  // .members, read and written with pread / pwrite
  int notify_fd_ = -1;  // inotify on the bus folder (-1: not available, the timed rescan instead)
  int rx_fd_ = -1;
  int epoll_fd_ = -1;    // poll_fd(): rx_fd_ and pending_fd_
  int pending_fd_ = -1;  // eventfd, readable while pending_ holds frames
  bool pending_signalled_ = false;
  std::vector<RxFrame> pending_;  // frames of received batches not yet handed over (a ring)
  // recvmmsg() buffers, allocated and described once when the bus is opened (RxSlots in
  // unix_bus.cpp); before a call only the fields the kernel wrote back are reset.
  struct RxSlots;
  struct RxSlotsDeleter {
    void operator()(RxSlots* p) const;
  };
  std::unique_ptr<RxSlots, RxSlotsDeleter> slots_;
  std::size_t pending_head_ = 0, pending_count_ = 0;
  bool bound_ = false;
  detail::TimedReceiver rx_;
  uint64_t seen_generation_ = 0;
  bool seen_valid_ = false;
  bool any_uid_ = false;              // shared bus without allowed_uids
  std::vector<uid_t> allowed_uids_;   // own real and effective uid + UnixBusOptions::allowed_uids
  PeerMap peers_;                     // file name -> connected socket and retained frames
  std::size_t retained_total_ = 0;    // frames held in all peers' RetainQueues
  int64_t last_retry_ns_ = 0;         // receive()'s last flush_retained() (CLOCK_MONOTONIC)
  std::set<std::string> over_limit_;  // socket files ignored because the bus was full
  std::vector<::can_filter> filters_;
  BusCounters counters_;
  int64_t last_rescan_ns_ = 0;
  uint64_t rescans_ = 0;
  int64_t last_check_ns_ = 0;  // last read of .members (CLOCK_MONOTONIC)
};

template <class OnFrame>
UnixDatagramCheck parse_unix_datagram(const unsigned char* data, std::size_t bytes, bool truncated,
                                      OnFrame&& on_frame) {
  static_assert(sizeof(::can_frame) == kUnixBusFrameBytes);
  auto deliver = [&](const ::can_frame& fr, int64_t time_ns) {
    if constexpr (std::is_invocable_v<OnFrame&, const ::can_frame&, int64_t>) {
      on_frame(fr, time_ns);
    } else {
      (void)time_ns;
      on_frame(fr);
    }
  };
  UnixDatagramCheck r;
  ::can_frame f;
  if (!truncated && bytes == kUnixBusFrameBytes) {
    std::memcpy(&f, data, sizeof f);
    if (f.can_dlc > CAN_MAX_DLEN) {
      r.malformed = 1;
      return r;
    }
    r.datagram_ok = true;
    r.frames = 1;
    deliver(f, 0);
    return r;
  }
  uint32_t magic = 0;
  uint16_t count = 0, reserved = 0;
  if (truncated || bytes < kUnixBusBatchHeaderBytes) {
    r.malformed = 1;
    return r;
  }
  std::memcpy(&magic, data, 4);
  std::memcpy(&count, data + 4, 2);
  std::memcpy(&reserved, data + 6, 2);
  if (magic == kUnixBusTimedBatchMagic) {
    if (reserved != 0 || count < 1 || count > kUnixBusMaxFramesPerDatagram ||
        bytes != kUnixBusBatchHeaderBytes + kUnixBusTimedEntryBytes * count) {
      r.malformed = 1;
      return r;
    }
    r.datagram_ok = true;
    for (std::size_t i = 0; i < count; ++i) {
      const unsigned char* e = data + kUnixBusBatchHeaderBytes + kUnixBusTimedEntryBytes * i;
      int64_t time_ns = 0;
      std::memcpy(&time_ns, e, sizeof time_ns);
      std::memcpy(&f, e + sizeof time_ns, sizeof f);
      if (time_ns <= 0 || f.can_dlc > CAN_MAX_DLEN || f.__pad != 0 || f.__res0 != 0) {
        ++r.malformed;
        continue;
      }
      ++r.frames;
      deliver(f, time_ns);
    }
    return r;
  }
  if (magic != kUnixBusBatchMagic || reserved != 0 || count < 2 || count > kUnixBusMaxFramesPerDatagram ||
      bytes != kUnixBusBatchHeaderBytes + kUnixBusFrameBytes * count) {
    r.malformed = 1;
    return r;
  }
  r.datagram_ok = true;
  for (std::size_t i = 0; i < count; ++i) {
    std::memcpy(&f, data + kUnixBusBatchHeaderBytes + kUnixBusFrameBytes * i, sizeof f);
    if (f.can_dlc > CAN_MAX_DLEN || f.__pad != 0 || f.__res0 != 0) {
      ++r.malformed;
      continue;
    }
    ++r.frames;
    deliver(f, 0);
  }
  return r;
}

}  // namespace tether::can
