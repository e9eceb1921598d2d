// Controller telemetry recording without I/O in the control loop: the loop pushes fixed-size
// rows into a lock-free single-producer/single-consumer ring (no allocation, no lock, no
// syscall); a writer thread drains it into the CSV file through a large stdio buffer.
//
// Contract:
//  - SpscRing<T, N>: one producer thread, one consumer thread; N a power of two; try_push fails
//    (returns false) when full, try_pop when empty. Acquire/release ordering on the indices.
//  - TelemetryWriter::push(): real time -> a full ring drops the row (counted in rows_dropped);
//    blocking mode (lockstep, where no deadline exists) -> waits for room, so no row is lost.
//  - close(): drains every queued row, flushes and closes the file; called on every exit path
//    (also by the destructor). Without write errors, rows_written + rows_dropped == rows pushed.
//  - Every failed fprintf/fwrite/fflush/fclose is counted in write_errors() (final after
//    close()); a row whose fwrite failed is not counted as written. stdio buffers, so a full
//    disk usually shows at a flush or the close: rows_written then counts rows that were
//    buffered but lost, and write_errors() > 0 says the file is incomplete.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <string>
#include <thread>

#include "firmware/controller.hpp"

namespace tether::fw {

template <class T, size_t N>
class SpscRing {
  static_assert(N >= 2 && (N & (N - 1)) == 0, "N must be a power of two");

 public:
  bool try_push(const T& v) {
    const size_t h = head_.load(std::memory_order_relaxed);
    if (h - tail_.load(std::memory_order_acquire) == N) return false;
    buf_[h & (N - 1)] = v;
    head_.store(h + 1, std::memory_order_release);
    return true;
  }
  bool try_pop(T& out) {
    const size_t t = tail_.load(std::memory_order_relaxed);
    if (head_.load(std::memory_order_acquire) == t) return false;
    out = buf_[t & (N - 1)];
    tail_.store(t + 1, std::memory_order_release);
    return true;
  }
  size_t size() const {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire);
  }
  static constexpr size_t capacity() { return N; }

 private:
  std::array<T, N> buf_{};
  alignas(64) std::atomic<size_t> head_{0};
  alignas(64) std::atomic<size_t> tail_{0};
};

// One CSV row: the controller's view of one cycle.
struct TelemetryRow {
  double t_s;                 // simulation time of the sample used (plant clock)
  double ctrl_time_s;         // controller's simulation clock
  uint32_t sample;            // sensor sample counter
  double theta_deg;
  double rate_rad_s;
  Mode mode;
  bool setpoint_valid;
  bool open_circuit;
  double res_u_cmd_ohm;
  double res_u_unclamped_ohm;
  Saturation saturation;
  uint16_t fault_flags;
  bool sample_used;
  uint32_t e2e_rejected;      // sensor frames rejected as corrupt by E2E this cycle
  uint32_t e2e_sequence;      // sensor frames rejected as repeated / out of sequence
  uint64_t e2e_rejected_total;
  uint64_t cycle_slips;
  int64_t exec_ns;            // execution time of the previous cycle
  // The estimator (ControllerOutput; 0 and state off while it is off) and the active law.
  can::EstimatorMode est_state;
  double theta_hat_deg;       // theta2 estimate, sensor bias removed
  double sigma_theta_deg;     // its 1-sigma
  double bias_hat_deg;        // estimated angle sensor bias
  double res_i_hat_ohm;       // estimated Res_i
  Law law;
};

// Header line of the CSV (column names, units in names). The estimator's columns (est_state:
// off / estimating / coasting / failed_safe, theta_hat_deg, sigma_theta_deg, bias_hat_deg,
// res_i_hat_ohm) and law (eq13 / mintime) follow the original ones.
const char* telemetry_csv_header();
// Formats one row (no newline) into buf; returns the length (snprintf semantics).
int format_telemetry_row(const TelemetryRow& r, char* buf, size_t size);

class TelemetryWriter {
 public:
  TelemetryWriter() = default;
  ~TelemetryWriter() { close(); }
  TelemetryWriter(const TelemetryWriter&) = delete;
  TelemetryWriter& operator=(const TelemetryWriter&) = delete;

  // Opens the file, writes the header and starts the writer thread. false + err on failure.
  bool open(const std::string& path, bool blocking, std::string& err);
  bool is_open() const { return file_ != nullptr; }
  void push(const TelemetryRow& r);
  void close();
  uint64_t rows_written() const { return written_.load(); }
  uint64_t rows_dropped() const { return dropped_; }
  uint64_t write_errors() const { return write_errors_.load(); }
  // strerror of the first write error ("" if none); read after close().
  const std::string& first_error() const { return first_error_; }

 private:
  void run();
  void count_error(int errno_value);  // writer thread, or open()/close() (thread not running)
  std::FILE* file_ = nullptr;
  bool blocking_ = false;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> written_{0};
  std::atomic<uint64_t> write_errors_{0};
  std::string first_error_;  // set by the first count_error() only
  uint64_t dropped_ = 0;
  std::thread thread_;
  SpscRing<TelemetryRow, 16384> ring_;
};

}  // namespace tether::fw
