// Per-identifier impairments of a two-port CAN gateway: the pure logic behind tether-gw.
//
// Contract:
//  - Nothing here reads a clock or touches a socket. Every call takes the current time
//    `now_ns` (any monotonic origin); a frame submitted at now_ns with delay d becomes due at
//    now_ns + d and is returned by pop_due(t) once t >= its due time. Randomness comes from a
//    seeded xoshiro256** generator, so the same seed and the same calls give the same output.
//  - Frames travel in one of two directions: AtoB (bus A -> bus B) and BtoA.
//  - A frame that is submitted passes, in order: the link cut of its direction (dropped and
//    counted while cut), the drop rules, the flip rules (bits flipped in a copy of the payload),
//    the duplicate rules, the delay rules (fixed + uniform jitter in [-jitter, +jitter],
//    clamped at 0), the reorder rules (held back and released right after the next frame of
//    the same direction, or after hold_ms), then the bounded output queue (overflow counted).
//  - Each rule matches frames by identifier: (can_id & CAN_EFF_MASK & mask) == (id & mask),
//    and optionally by direction; `limit` > 0 stops a rule after that many applications.
//  - Cutting a direction also discards the frames of that direction still in the queue: a
//    cut link loses what is in flight.
#pragma once

#include <linux/can.h>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace tether::can::gw {

enum class Dir : uint8_t { AtoB = 0, BtoA = 1 };
enum class DirSel : uint8_t { Both, AtoB, BtoA };
enum class Kind : uint8_t { Drop, Delay, Duplicate, Reorder, Flip };

std::string_view kind_name(Kind k);
std::string_view dir_name(DirSel d);
bool dir_selected(DirSel sel, Dir d);

struct IdMatch {
  uint32_t id = 0;
  uint32_t mask = CAN_EFF_MASK;  // 0 matches every identifier
  bool matches(const ::can_frame& f) const {
    return ((f.can_id & CAN_EFF_MASK) & mask) == (id & mask);
  }
};

struct Rule {
  Kind kind = Kind::Drop;
  IdMatch match;
  DirSel dir = DirSel::Both;
  double probability = 1.0;   // chance that the rule applies to a matching frame
  int64_t delay_ns = 0;       // Delay: fixed part
  int64_t jitter_ns = 0;      // Delay: +- uniform jitter
  uint32_t copies = 1;        // Duplicate: extra copies of the frame
  int64_t gap_ns = 0;         // Duplicate: spacing between copies
  int byte_index = -1;        // Flip: payload byte (-1: a random byte below the frame's dlc)
  uint8_t bit_mask = 0;       // Flip: bits to flip in that byte (0: `bits` random bits)
  uint32_t bits = 1;          // Flip: number of random bits when bit_mask == 0
  int64_t hold_ns = 100'000'000;  // Reorder: longest hold when no other frame comes
  uint64_t limit = 0;         // 0: unlimited; else applications before the rule goes inert
  double from_s = -1;         // active only once the observed simulation time >= from_s (< 0: always)
  double to_s = -1;           // ... and while it is < to_s (< 0: no end)
};

// A frame to send when the observed simulation time first reaches at_s (deterministic fault
// injection in lockstep: the frame is queued right after the sensor sample at_s passes).
struct Scheduled {
  double at_s = 0;
  Dir dir = Dir::AtoB;
  ::can_frame frame{};
};
// Parses "AT_S ab|ba FRAME" with FRAME in cansend syntax (123#DEADBEEF).
bool parse_scheduled(std::string_view text, Scheduled& out, std::string& err);

// Numbers (identifiers, masks, handles, counts) are decimal, or hexadecimal after 0x; a leading
// 0 is decimal, never octal ("del 010" is rule 10).
// Parses "KIND key=value ..." (see docs/faults.md), e.g. "drop id=0x101 p=0.25 dir=ab",
// "delay id=0x101 ms=20 jitter_ms=5", "dup id=0x101 copies=2", "reorder id=0x101 p=0.5",
// "flip id=0x101 byte=3 mask=0x01". Returns false with a one-line message in err on any
// unknown kind or key, bad number or out-of-range value.
bool parse_rule(std::string_view text, Rule& out, std::string& err);
std::string format_rule(const Rule& r);
bool parse_dir(std::string_view s, DirSel& out);

// xoshiro256** seeded by splitmix64: small, fast, identical on every platform.
class Rng {
 public:
  explicit Rng(uint64_t seed);
  uint64_t next();
  double uniform01();                 // [0, 1)
  uint64_t below(uint64_t n);         // [0, n), n > 0
 private:
  uint64_t s_[4];
};

struct GwCounters {
  uint64_t rx[2] = {0, 0};            // submitted, per direction
  uint64_t fwd[2] = {0, 0};           // returned by pop_due, per direction
  uint64_t dropped_rule = 0;
  uint64_t dropped_cut = 0;           // while cut, including queued frames discarded by a cut
  uint64_t duplicated = 0;            // extra copies made
  uint64_t delayed = 0;
  uint64_t reordered = 0;
  uint64_t flipped = 0;
  uint64_t queue_overflow = 0;
  uint64_t scheduled_sent = 0;
};

struct RuleEntry {
  int handle;
  Rule rule;
  uint64_t matched = 0;
  uint64_t applied = 0;
};

struct OutFrame {
  Dir dir;
  ::can_frame frame;
};

class Impairer {
 public:
  explicit Impairer(uint64_t seed, size_t max_queue = 4096);

  static constexpr size_t kMaxRules = 256;      // add_rule beyond: refused
  static constexpr size_t kMaxScheduled = 1024; // schedule beyond: refused
  int add_rule(const Rule& r);        // a handle > 0; 0 (nothing added) when kMaxRules are held
  bool remove_rule(int handle);
  void clear_rules();
  const std::vector<RuleEntry>& rules() const { return rules_; }

  void set_cut(DirSel d, bool cut, int64_t now_ns);
  bool is_cut(Dir d) const { return cut_[static_cast<int>(d)]; }

  void submit(const ::can_frame& f, Dir d, int64_t now_ns);
  // Simulation time seen on the bus (the gateway decodes SensorTime frames). Rules with a
  // from_s/to_s window follow it; scheduled frames whose at_s <= t are queued at now_ns.
  void observe_sim_time(double t_s, int64_t now_ns);
  double sim_time_s() const { return sim_t_; }
  // False (nothing added) when kMaxScheduled frames are pending.
  bool schedule(const Scheduled& s) {
    if (scheduled_.size() >= kMaxScheduled) return false;
    scheduled_.push_back(s);
    return true;
  }
  size_t scheduled_pending() const { return scheduled_.size(); }
  // Appends the frames due at now_ns to out, earliest first (submission order for ties).
  size_t pop_due(int64_t now_ns, std::vector<OutFrame>& out);
  std::optional<int64_t> next_due_ns() const;
  size_t queued() const { return heap_.size() + (held_[0] ? 1u : 0u) + (held_[1] ? 1u : 0u); }

  const GwCounters& counters() const { return c_; }
  std::string counters_line() const;  // "rx_ab=.. rx_ba=.. fwd_ab=.. ..." on one line

 private:
  struct Queued {
    int64_t due_ns;
    uint64_t seq;
    OutFrame out;
  };
  struct Held {
    int64_t deadline_ns;
    OutFrame out;
  };
  bool fires(RuleEntry& e, const ::can_frame& f, Dir d);
  void enqueue(const OutFrame& o, int64_t due_ns);
  void release_held(Dir d, int64_t due_ns);

  Rng rng_;
  size_t max_queue_;
  int next_handle_ = 1;
  uint64_t seq_ = 0;
  bool cut_[2] = {false, false};
  double sim_t_ = -1;
  std::vector<Scheduled> scheduled_;
  std::vector<RuleEntry> rules_;
  std::vector<Queued> heap_;
  std::optional<Held> held_[2];
  GwCounters c_;
};

// The control interface: one text command in, one text reply out (first word "ok" or "err").
//   add RULE           -> "ok handle=N"   (refused beyond Impairer::kMaxRules rules)
//   del N | clear      -> "ok"
//   cut [ab|ba|both]   -> "ok"     (default both)
//   restore [ab|ba|both]
//   stats              -> "ok rx_ab=... queued=N cut_ab=0 cut_ba=0"
//   rules              -> "ok N rules; #1 drop id=0x101 ... matched=M applied=K; ..."
//   at AT_S ab|ba FRAME -> "ok"   (scheduled send, see Scheduled)
std::string handle_command(Impairer& imp, std::string_view line, int64_t now_ns);

}  // namespace tether::can::gw
