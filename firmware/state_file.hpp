// Persistent operator state of tether-fw (--state-file): target, gains and the operator's mode,
// so that a restarted controller resumes the same maneuver. Eq. 13 is a state-feedback law, so
// resuming MANEUVER on the same target gives the same command for the same state: no jump in
// the commanded resistance across a restart (the plant holds the last setpoint meanwhile).
//
// File format (text, one key per line, all keys required, nothing else allowed):
//   target_rad=<finite>
//   wn_rad_s=<finite>
//   zeta=<finite>
//   mode=hold|maneuver|standby|safe
// Writes are atomic: a temporary file in the same directory is written, fsync'ed and renamed
// over the old one, so a reader sees the old or the new state, never a partial one.
// The control loop never writes: StateSaver::post() stores a snapshot lock-free (seqlock) and a
// background thread writes it (coalescing bursts).
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>

#include "firmware/controller.hpp"

namespace tether::fw {

struct PersistentState {
  double target_rad = 0;
  double wn_rad_s = 0;
  double zeta = 0;
  ModeRequest mode = ModeRequest::Standby;
};

// exists = false (and true returned) when there is no file; false + one-line err when the file
// exists but cannot be read or is malformed.
bool read_state_file(const std::string& path, PersistentState& out, bool& exists,
                     std::string& err);
bool write_state_file(const std::string& path, const PersistentState& s, std::string& err);
// What the controller would resume: operator mode (manual SAFE, else the mode it is in or
// will return to), target and gains.
PersistentState snapshot(const Controller& c);

class StateSaver {
 public:
  StateSaver() = default;
  ~StateSaver() { stop(); }
  StateSaver(const StateSaver&) = delete;
  StateSaver& operator=(const StateSaver&) = delete;

  void start(const std::string& path);
  void post(const PersistentState& s);  // lock-free, no allocation; from the loop thread only
  void stop();                          // writes the last posted state, joins
  uint64_t writes() const { return writes_.load(); }
  uint64_t failures() const { return failures_.load(); }

 private:
  void run();
  bool take(PersistentState& out, uint64_t& seq);
  std::string path_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> seq_{0};  // odd while post() writes
  std::atomic<double> target_{0}, wn_{0}, zeta_{0};
  std::atomic<uint8_t> mode_{0};
  std::atomic<uint64_t> writes_{0}, failures_{0};
  uint64_t written_seq_ = 0;
};

}  // namespace tether::fw
