// Persistent operator state of tether-fw (--state-file): target, gains, law and the operator's
// mode, so that a restarted controller resumes the same maneuver with the same law. Eq. 13 is a state-feedback law, so
// resuming MANEUVER on the same target gives the same command for the same state: no jump in
// the commanded resistance across a restart (the plant holds the last setpoint meanwhile). A
// restart enters MANEUVER only through the controller's gate (firmware/controller.hpp), and a
// controller restarted during auto SAFE starts in auto SAFE again (auto_safe=1).
//
// File format (text, one key per line, nothing else allowed; every key but auto_safe and law
// required; auto_safe absent = 0 and law absent = eq13, as files written before they existed):
//   target_rad=<finite>
//   wn_rad_s=<finite>
//   zeta=<finite>
//   mode=hold|maneuver|standby|safe   (in auto SAFE: the mode it returns to)
//   auto_safe=0|1                     (1: the controller was in auto SAFE)
//   law=eq13|mintime                  (the law in MANEUVER; a restored mintime maneuver re-plans
//                                      from the state measured after the restart)
// Writes are atomic and durable: a new temporary file (unique name in the same directory,
// O_CREAT|O_EXCL|O_NOFOLLOW, mode 0600: never an existing file or a planted symlink) is written,
// fsync'ed and renamed over the old one, then the directory is fsync'ed; a reader sees the old
// or the new state, never a partial one.
// The control loop never writes: StateSaver::post() stores a snapshot lock-free (seqlock) and a
// background thread writes it (coalescing bursts). A failed write is retried with exponential
// backoff (kFirstRetryMs doubling up to kMaxRetryMs) until it succeeds or a newer state
// replaces it; every failed attempt is counted (failures()) and the last error kept.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

#include "firmware/controller.hpp"

namespace tether::fw {

struct PersistentState {
  double target_rad = 0;
  double wn_rad_s = 0;
  double zeta = 0;
  ModeRequest mode = ModeRequest::Standby;
  bool auto_safe = false;
  Law law = Law::Eq13;

  bool operator==(const PersistentState&) const = default;
};

// exists = false (and true returned) when there is no file; false + one-line err when the file
// exists but cannot be read or is malformed.
bool read_state_file(const std::string& path, PersistentState& out, bool& exists,
                     std::string& err);
bool write_state_file(const std::string& path, const PersistentState& s, std::string& err);
// What the controller would resume: operator mode (manual SAFE, else the mode it is in or
// will return to), whether it is in auto SAFE, target, gains and law.
PersistentState snapshot(const Controller& c);

class StateSaver {
 public:
  StateSaver() = default;
  ~StateSaver() { stop(); }
  StateSaver(const StateSaver&) = delete;
  StateSaver& operator=(const StateSaver&) = delete;

  static constexpr int kFirstRetryMs = 20;
  static constexpr int kMaxRetryMs = 5000;

  void start(const std::string& path);
  void post(const PersistentState& s);  // lock-free, no allocation; from the loop thread only
  // Writes the last posted state (one more attempt if it is not written yet), joins.
  void stop();
  uint64_t writes() const { return writes_.load(); }
  uint64_t failures() const { return failures_.load(); }  // failed attempts
  // The last posted state is not on disk (its writes failed so far); after stop(): it never was.
  bool unsaved() const { return unsaved_.load(); }
  std::string last_error() const;  // of the last failed attempt ("" if none)

 private:
  void run();
  bool take(PersistentState& out, uint64_t& seq);
  bool attempt(const PersistentState& s);
  std::string path_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> seq_{0};  // odd while post() writes
  std::atomic<double> target_{0}, wn_{0}, zeta_{0};
  std::atomic<uint8_t> mode_{0};
  std::atomic<bool> auto_safe_{false};
  std::atomic<uint8_t> law_{0};
  std::atomic<uint64_t> writes_{0}, failures_{0};
  std::atomic<bool> unsaved_{false};
  mutable std::mutex err_mu_;  // guards last_error_ (the writer thread sets it)
  std::string last_error_;
  uint64_t written_seq_ = 0;
};

}  // namespace tether::fw
