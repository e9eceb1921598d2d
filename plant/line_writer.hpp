// Buffered text writer drained by a background thread: the loop appends lines (a short mutex
// hold and a string append, no system call); the thread writes and flushes every 100 ms and on
// close(). Used by tether-plant for the telemetry CSV and the candump bus log.
// write_errors() is final only after close(): the thread may still be writing before it.
// CandumpLineLog is the bus pump's frame log (can/bus/pump.hpp) over a LineWriter: one
// candump -l line per frame moved.
#pragma once

#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <string>
#include <string_view>
#include <utility>
#include <thread>

#include "can/bus/pump.hpp"

namespace tether::plant {

class LineWriter {
 public:
  LineWriter() = default;
  ~LineWriter() { close(); }
  LineWriter(const LineWriter&) = delete;
  LineWriter& operator=(const LineWriter&) = delete;

  // Opens (truncates) path; false with a one-line error when it cannot.
  bool open(const std::string& path, std::string& error);
  bool is_open() const { return file_ != nullptr; }
  void append(std::string_view text);
  // Drains everything, flushes, joins the thread, closes the file. Idempotent.
  void close();
  unsigned long long write_errors() const { return write_errors_; }
  const std::string& path() const { return path_; }

 private:
  void run();
  std::FILE* file_ = nullptr;
  std::string path_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::string pending_;
  bool stop_ = false;
  unsigned long long write_errors_ = 0;
  std::thread thread_;
};

// A can::FrameLog writing candump -l lines (can/bus/candump_log.hpp) through a LineWriter.
class CandumpLineLog final : public can::FrameLog {
 public:
  CandumpLineLog(LineWriter& out, std::string channel) : out_(out), channel_(std::move(channel)) {}
  void log(int64_t realtime_ns, const ::can_frame& f) override;

 private:
  LineWriter& out_;
  std::string channel_;
  std::string line_;  // reused
};

}  // namespace tether::plant
