// Frame authentication in the manner of AUTOSAR SecOC (kProtectedFrames), for the frames that
// command the tether (ResistorSetpoint, SimStep, OperatorCommand, OperatorLaw, FaultInject) and the plant's
// frames the controller acts on (SensorAngle, SensorRate, SensorTime: the control law and the
// time checks; PlantElectrical, PlantActuator: the actuator check; ConfigDigest: the start-up
// comparison; HeartbeatPlant: liveness and restart detection).
//
// Why: the E2E CRC-8 and 4-bit alive counter (e2e.hpp) catch accidents, not attackers; the data
// IDs are public (can/tether.dbc), so anyone on the bus can send a CRC-valid frame with the
// counter it likes (counter+1 after each genuine setpoint makes the genuine one a repeat) or
// replay a recorded one. A MAC over the frame and a freshness value, with a key the attacker
// does not have, stops both.
//
// Carrier: a companion AUTHENTICATOR frame, sent by the same sender right after the protected
// frame, classic CAN, DLC 8, on its own identifier auth_can_id(P) (kAuthCanIds: P's identifier
// + 1 where that is free: 0x101, 0x121, 0x201, 0x203, 0x211, 0x501, 0x721; the sensor frames
// 0x110-0x112 use 0x113-0x115 and the plant telemetry 0x400/0x401 uses 0x402/0x403, just after
// their group; no catalogue frame uses any of them, checked below). Not CAN FD, because the
// whole rig is classic CAN 2.0A: the Bus API and BusPump carry can_frame, the codec rejects
// anything else (NotClassic), and the DBC, candump logs, tether-gw rules and fault tools are all
// 8-byte. A companion frame leaves every protected frame byte for byte as it is (E2E included),
// so a node without keys interoperates unchanged; the cost is one extra 8-byte frame per
// protected frame (per control cycle: the setpoint, the three sensor frames and the two
// telemetry frames; SimStep once per lockstep step; the digest and the plant's heartbeat once per
// wall second).
//
// Authenticator layout (bytes, little-endian):
//   0..3  freshness value, low 32 bits (the receiver reconstructs the other 32)
//   4..7  MAC: the first 4 bytes of AES-128-CMAC(key, M) (RFC 4493, OpenSSL libcrypto), with
//         M = data_id (2 bytes, low first) || the protected frame's dlc data bytes || the full
//         64-bit freshness value (8 bytes, low first)  -- AUTOSAR's DataID || PDU || FV.
// A 32-bit MAC: a forgery succeeds with probability 2^-32 per attempt (AUTOSAR allows 24..64).
//
// Freshness value (FV), 64 bits, per protected frame stream: the sender's wall clock in
// microseconds since the Unix epoch (the caller passes fv_clock_us, e.g. CLOCK_REALTIME), made
// strictly increasing per stream (max(clock, last + 1)). It never repeats across restarts as long
// as the wall clock does not go back by more than the restart took; a sender whose clock went
// back is rejected as stale until it passes its old values (fail-safe, counted). No state file
// needed, which suits the one-shot senders (tether-cmd, tether-fault).
// The receiver (its own fv_clock_us) takes the FV with the received low 32 bits nearest to its
// clock (so the clocks must agree within +-35 min: same host, or NTP), then accepts it only if
// it is newer than the newest FV it accepted for this stream AND not older than its clock minus
// max_age_us (this bounds replays after a receiver restart, which forgets the newest FV).
//
// Receive path (Verifier::on_frame): a protected frame is HELD (up to kHeldPerStream per
// stream) until an authenticator arrives; an authenticator is checked against the held frames,
// newest first, and the one it authenticates is released to the caller's decoder (E2E and
// range checks as before). So a frame an attacker slips in between a genuine frame and its
// authenticator is discarded, and the genuine one still goes through. Rejections are counted per
// reason (Reject) and never acted on: a rejected frame is simply not delivered.
//   BadMac          no held frame matches the authenticator's MAC (forged, tampered, wrong key)
//   StaleFreshness  FV not newer than the newest accepted, or older than max_age_us (replay)
//   MissingAuth     a held protected frame was dropped without an authenticator: superseded by
//                   the one an authenticator released, pushed out by newer frames, or held
//                   longer than max_hold_us
//   NoKey           a key file was given but has no key for this protected frame (fail closed)
//   UnpairedAuth    an authenticator with no held frame
// Without any key (no --key-file: KeySet::any() false) the Verifier passes every frame through
// unchanged (today's behaviour; the program warns) and drops authenticators (counted).
//
// Keys (load_key_file): AES-128 keys, symmetric, shared by the sender and the receivers of a
// frame: whoever has a frame's key can send it. The trust model: give a frame's key only to its
// sender and receivers.
//
// Not protected: the controller's status frames (ControllerStatus, ControllerResistance,
// ControllerLoop, ControllerEstimate 0x300-0x303) and heartbeat, which other nodes only display
// and count (no node acts on them, so a MAC nobody verifies would protect nothing).
//
// Pure: no clock, no I/O, except load_key_file(), which reads the key file, and
// wall_minus_monotonic_ns(), which reads the clocks (both for main()).
#pragma once

#include <linux/can.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "can/codec/catalogue.hpp"

struct evp_mac_ctx_st;  // OpenSSL's EVP_MAC_CTX

namespace tether::can::secoc {

inline constexpr std::size_t kKeyBytes = 16;
using Key = std::array<uint8_t, kKeyBytes>;
inline constexpr std::size_t kTagBytes = 16;
using Tag = std::array<uint8_t, kTagBytes>;

// AES-128-CMAC (RFC 4493) through OpenSSL's EVP_MAC. One key; not thread-safe (one per thread).
class Cmac {
 public:
  explicit Cmac(const Key& key);
  ~Cmac();
  Cmac(Cmac&& o) noexcept;
  Cmac& operator=(Cmac&& o) noexcept;
  Cmac(const Cmac&) = delete;
  Cmac& operator=(const Cmac&) = delete;
  bool ok() const { return ctx_ != nullptr; }  // false: OpenSSL refused the key (every tag fails)
  // The full 128-bit tag of `message`; false if OpenSSL failed (tag zeroed).
  bool tag(std::span<const uint8_t> message, Tag& out);

 private:
  evp_mac_ctx_st* ctx_ = nullptr;
};

// ---- which frames, which identifiers ---------------------------------------------------------
inline constexpr std::array<FrameId, 13> kProtectedFrames{
    FrameId::ResistorSetpoint, FrameId::SimStep,        FrameId::OperatorCommand, FrameId::FaultInject,
    FrameId::SensorAngle,      FrameId::SensorRate,     FrameId::SensorTime,      FrameId::PlantElectrical,
    FrameId::PlantActuator,    FrameId::ConfigDigest,   FrameId::HeartbeatPlant,  FrameId::PlantThermal,
    FrameId::OperatorLaw};
inline constexpr std::size_t kProtectedCount = kProtectedFrames.size();
// The authenticator identifier of kProtectedFrames[i].
inline constexpr std::array<uint16_t, kProtectedCount> kAuthCanIds{0x101, 0x121, 0x201, 0x211, 0x113, 0x114,
                                                                   0x115, 0x402, 0x403, 0x501, 0x721,
                                                                   0x405, 0x203};
inline constexpr uint8_t kAuthDlc = 8;
inline constexpr std::size_t kFreshnessTxBytes = 4, kMacBytes = 4;

// Index of `id` in kProtectedFrames, or -1.
constexpr int protected_index(FrameId id) {
  for (std::size_t i = 0; i < kProtectedCount; ++i)
    if (kProtectedFrames[i] == id) return static_cast<int>(i);
  return -1;
}
// The authenticator identifier of protected frame `id` (0 for a frame that is not protected).
constexpr uint16_t auth_can_id(FrameId id) {
  const int i = protected_index(id);
  return i < 0 ? 0 : kAuthCanIds[static_cast<std::size_t>(i)];
}
// Index in kProtectedFrames of the frame whose authenticator uses `can_id`, or -1.
// (kAuthCanIds is indexed like kProtectedFrames: one pass over it, on every received frame.)
constexpr int auth_index(uint32_t can_id) {
  for (std::size_t i = 0; i < kProtectedCount; ++i)
    if (kAuthCanIds[i] == can_id) return static_cast<int>(i);
  return -1;
}
namespace detail {
// auth_index is the inverse of auth_can_id over the protected frames (distinct, each its own id).
constexpr bool auth_index_inverts_auth_can_id() {
  for (std::size_t i = 0; i < kProtectedCount; ++i) {
    if (protected_index(kProtectedFrames[i]) != static_cast<int>(i)) return false;
    if (auth_index(auth_can_id(kProtectedFrames[i])) != static_cast<int>(i)) return false;
  }
  return true;
}
}  // namespace detail
static_assert(detail::auth_index_inverts_auth_can_id(), "kProtectedFrames / kAuthCanIds: one distinct id each");
namespace detail {
constexpr bool auth_ids_free() {
  for (std::size_t i = 0; i < kProtectedCount; ++i) {
    const uint16_t a = kAuthCanIds[i];
    if (find_frame(a) != nullptr || a > 0x7FF || a < 0x100) return false;
    for (std::size_t j = 0; j < i; ++j)
      if (kAuthCanIds[j] == a || kProtectedFrames[j] == kProtectedFrames[i]) return false;
    // the authenticator ranks just below its frame (a higher identifier)
    if (a <= frame_spec(kProtectedFrames[i]).can_id) return false;
  }
  return true;
}
}  // namespace detail
static_assert(detail::auth_ids_free(), "an authenticator identifier collides with a catalogue frame or another authenticator");

// ---- keys ------------------------------------------------------------------------------------
struct KeySet {
  std::array<std::optional<Key>, kProtectedCount> keys{};  // by protected_index
  bool any() const;
  const std::optional<Key>& key(FrameId id) const;
};

// Key file: text, one entry a line: NAME HEX, NAME a protected frame's catalogue name
// (ResistorSetpoint, SimStep, OperatorCommand, FaultInject, SensorAngle, SensorRate, SensorTime,
// PlantElectrical, PlantActuator, ConfigDigest, HeartbeatPlant, PlantThermal, OperatorLaw) or "*" (every protected frame
// without a line of its own), HEX 32 hex digits (the AES-128 key). '#' starts a comment; blank
// lines are ignored. The file must be a regular file (a symlink is not followed), owned by the
// effective user and without any group or other permission (mode 0600 or 0400). On any problem:
// false and one line in `error` (e.g. "key file k.txt: mode 0644, must be 0600 (no group or
// other access)"), `out` untouched.
bool load_key_file(const std::string& path, KeySet& out, std::string& error);
// The same checks on text already read (tests, and what load_key_file uses after the mode check).
bool parse_keys(std::string_view text, KeySet& out, std::string& error);

// MAC input M (see the header comment) for protected frame `f` of catalogue frame `spec`.
// Returns the number of bytes written into `out` (2 + dlc + 8 <= 18).
std::size_t mac_input(const FrameSpec& spec, const ::can_frame& f, uint64_t freshness,
                      std::array<uint8_t, 18>& out);

// ---- sender ----------------------------------------------------------------------------------
class Signer {
 public:
  explicit Signer(const KeySet& keys);
  bool enabled() const { return enabled_; }  // any key
  bool signs(FrameId id) const;
  // The authenticator of protected frame `f` (already encoded, E2E included) into `auth`.
  // fv_clock_us: the caller's freshness clock (microseconds since the Unix epoch); the FV used is
  // max(fv_clock_us, last FV of this stream + 1). False, `auth` untouched, when f is not a
  // protected frame or there is no key for it.
  bool sign(const ::can_frame& f, uint64_t fv_clock_us, ::can_frame& auth);
  uint64_t last_freshness(FrameId id) const;
  uint64_t signed_frames() const { return signed_; }

 private:
  std::array<std::optional<Cmac>, kProtectedCount> mac_{};
  std::array<uint64_t, kProtectedCount> last_fv_{};
  bool enabled_ = false;
  uint64_t signed_ = 0;
};

// ---- receiver --------------------------------------------------------------------------------
enum class Reject : uint8_t { BadMac, StaleFreshness, MissingAuth, NoKey, UnpairedAuth, Count };
inline constexpr std::size_t kRejectCount = static_cast<std::size_t>(Reject::Count);
std::string_view to_string(Reject r);  // "bad_mac", "stale_freshness", "missing_auth", "no_key", "unpaired_auth"

struct VerifierConfig {
  uint64_t max_age_us = 5'000'000;   // an FV older than the receiver's clock minus this is stale
  uint64_t max_hold_us = 500'000;    // a protected frame waits this long for its authenticator
};

struct VerifierCounters {
  std::array<uint64_t, kRejectCount> rejected{};                             // by reason
  std::array<std::array<uint64_t, kRejectCount>, kProtectedCount> rejected_by_frame{};
  std::array<uint64_t, kProtectedCount> verified_by_frame{};
  uint64_t passed = 0;         // frames passed through (not protected, or no keys at all)
  uint64_t auth_ignored = 0;   // authenticators dropped: no key at all, or a frame not verified here
  uint64_t count(Reject r) const { return rejected[static_cast<std::size_t>(r)]; }
  uint64_t rejected_total() const;
  uint64_t verified_total() const;
};

class Verifier {
 public:
  static constexpr std::size_t kHeldPerStream = 4;

  // Verifies the protected frames in `verified` (the ones this node consumes); other protected
  // frames pass through unchecked (not this node's business) and their authenticators are
  // dropped (auth_ignored).
  explicit Verifier(const KeySet& keys, std::span<const FrameId> verified = kProtectedFrames,
                    VerifierConfig cfg = {});
  bool enabled() const { return enabled_; }  // any key: verifying; else pass-through
  bool verifies(FrameId id) const;

  // Feeds one received frame; returns the frame the caller should decode now, or nullptr:
  //   not protected (and not an authenticator), or pass-through mode   -> &f
  //   protected frame                                                 -> nullptr (held)
  //   authenticator that verifies a held frame                        -> that frame (valid until
  //                                                                       the next call)
  //   anything rejected                                               -> nullptr (counted)
  // fv_clock_us: the receiver's freshness clock (same base as the senders'). Held frames older
  // than max_hold_us are dropped (MissingAuth) on every call.
  const ::can_frame* on_frame(const ::can_frame& f, uint64_t fv_clock_us);
  // Drops held frames older than max_hold_us (MissingAuth); on_frame() does this too.
  void expire(uint64_t fv_clock_us);

  uint64_t newest_freshness(FrameId id) const;
  const VerifierCounters& counters() const { return c_; }

 private:
  struct Held {
    ::can_frame frame{};
    uint64_t since_us = 0;
  };
  struct Stream {
    bool verify = false;
    std::optional<Cmac> mac;
    std::array<Held, kHeldPerStream> held{};  // oldest first
    std::size_t n_held = 0;
    bool have_fv = false;
    uint64_t newest_fv = 0;
  };
  void reject(std::size_t stream, Reject r);
  void drop_held(Stream& s, std::size_t stream, std::size_t n);  // drops the n oldest
  const ::can_frame* on_auth(std::size_t stream, const ::can_frame& f, uint64_t fv_clock_us);

  VerifierConfig cfg_;
  bool enabled_ = false;
  std::array<Stream, kProtectedCount> s_{};
  ::can_frame released_{};
  VerifierCounters c_{};
};

// The FV with low 32 bits `low` nearest to `reference` (both in the same unit).
uint64_t reconstruct_freshness(uint32_t low, uint64_t reference);

// The freshness clock of a node whose now_ns is CLOCK_MONOTONIC: now_ns + offset_ns in us, with
// offset_ns = wall_minus_monotonic_ns() read once by main() at start (0 or less: clamped to 0).
constexpr uint64_t freshness_clock_us(int64_t now_ns, int64_t offset_ns) {
  const int64_t t = now_ns + offset_ns;
  return t <= 0 ? 0 : static_cast<uint64_t>(t) / 1000u;
}
// CLOCK_REALTIME - CLOCK_MONOTONIC, ns (reads both clocks: for main(), not for node code).
int64_t wall_minus_monotonic_ns();

}  // namespace tether::can::secoc
