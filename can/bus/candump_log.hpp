#pragma once
// Bus logs in candump's "-l" format, one frame per line, written and read:
//
//   (1436509052.249713) vcan0 123#DEADBEEF        11-bit id: 3 hex digits, data as hex pairs
//   (1436509052.249720) vcan0 1F334455#1122       29-bit id: 8 hex digits (CAN_EFF_FLAG)
//   (1436509052.249730) vcan0 123#R               remote frame (RTR), "123#R4" with DLC 4
//   (1436509052.249740) vcan0 20000004#0004000000000000   error frame: 8 digits incl. CAN_ERR_FLAG
//
// Timestamps are seconds.microseconds (CLOCK_REALTIME, as candump -l writes them). This is the
// format canplayer replays, log2asc converts, and cantools' logreader ("cantools decode") reads.
// Classic CAN only: CAN FD lines ("123##1...") are rejected as parse errors.
// The reader also accepts '.' between data bytes (as cansend does), a "_X" raw-DLC suffix
// after 8 data bytes, 1-9 fraction digits in the timestamp, and a trailing " R" / " T"
// (candump -x). Every rejected line is counted and reported with its line number; blank lines
// are ignored. Nothing here throws.
#include <linux/can.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "can/bus/bus.hpp"

namespace tether::can {

struct CandumpEntry {
  int64_t timestamp_ns = 0;  // microsecond resolution when read from candump files
  std::string channel;       // interface name as written in the log
  ::can_frame frame{};
};

struct CandumpParseError {
  std::size_t line = 0;  // 1-based
  std::string message;   // one line
};

// One log line (no newline) for a frame. Negative timestamps are written as 0.
std::string format_candump_line(int64_t timestamp_ns, std::string_view channel, const ::can_frame& f);
// The same line appended to out (no allocation while out has room for it: about 40 bytes plus
// the channel name).
void append_candump_line(std::string& out, int64_t timestamp_ns, std::string_view channel, const ::can_frame& f);
// Parses one line (trailing "\r\n" allowed). false + reason on any malformed input.
bool parse_candump_line(std::string_view line, CandumpEntry& out, std::string& error);

// A channel name tools accept (cantools wants [A-Za-z0-9]+): the bus name without other
// characters, at most 15 characters: "vcan0" -> "vcan0", "unix:rig" -> "unixrig".
std::string candump_channel_name(std::string_view bus_name);

struct CandumpLog {
  std::vector<CandumpEntry> entries;
  std::vector<CandumpParseError> errors;  // the first max_errors_kept only
  std::size_t error_count = 0;            // all rejected lines
  std::size_t lines = 0;
  bool io_ok = true;
  std::string io_error;  // e.g. "cannot open 'x.log': No such file or directory"
};
inline constexpr std::size_t kCandumpMaxErrorsKept = 100;
CandumpLog parse_candump_text(std::string_view text);
CandumpLog read_candump_log(const std::string& path);

// Buffered writer. Data reach the file on flush(), when the buffer fills, on close() and in
// the destructor. After an I/O error failed() is true and error() says why; writes are then
// dropped and counted (dropped_lines()).
class CandumpWriter {
 public:
  CandumpWriter() = default;
  ~CandumpWriter();
  CandumpWriter(const CandumpWriter&) = delete;
  CandumpWriter& operator=(const CandumpWriter&) = delete;

  bool open(const std::string& path, bool append = false);
  bool is_open() const { return fd_ >= 0; }
  void write(int64_t timestamp_ns, std::string_view channel, const ::can_frame& f);
  void write(const RxFrame& rx, std::string_view channel) { write(rx.timestamp_ns, channel, rx.frame); }
  bool flush();
  bool close();
  bool failed() const { return failed_; }
  const std::string& error() const { return error_; }
  uint64_t lines_written() const { return lines_; }
  uint64_t dropped_lines() const { return dropped_; }

 private:
  int fd_ = -1;
  std::string path_, buf_, error_;
  bool failed_ = false;
  uint64_t lines_ = 0, dropped_ = 0;
};

}  // namespace tether::can
