#include "can/bus/candump_log.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace tether::can {
namespace {

constexpr char kHex[] = "0123456789ABCDEF";
constexpr std::size_t kMaxLine = 256;
constexpr std::size_t kFlushAt = 64 * 1024;

int hexval(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool is_space(char c) { return c == ' ' || c == '\t'; }

void put_hex(std::string& s, uint32_t v, int digits) {
  for (int i = digits - 1; i >= 0; --i) s.push_back(kHex[(v >> (4 * i)) & 0xF]);
}

}  // namespace

std::string format_candump_line(int64_t timestamp_ns, std::string_view channel, const ::can_frame& f) {
  std::string s;
  s.reserve(64);
  append_candump_line(s, timestamp_ns, channel, f);
  return s;
}

void append_candump_line(std::string& s, int64_t timestamp_ns, std::string_view channel, const ::can_frame& f) {
  const int64_t ts = timestamp_ns < 0 ? 0 : timestamp_ns;
  char tbuf[40];
  std::snprintf(tbuf, sizeof tbuf, "(%010lld.%06lld) ", static_cast<long long>(ts / 1'000'000'000),
                static_cast<long long>((ts % 1'000'000'000) / 1000));
  s += tbuf;
  s += channel;
  s.push_back(' ');
  if (f.can_id & CAN_ERR_FLAG) {
    put_hex(s, f.can_id & (CAN_ERR_MASK | CAN_ERR_FLAG), 8);
  } else if (f.can_id & CAN_EFF_FLAG) {
    put_hex(s, f.can_id & CAN_EFF_MASK, 8);
  } else {
    put_hex(s, f.can_id & CAN_SFF_MASK, 3);
  }
  s.push_back('#');
  const unsigned dlc = f.can_dlc > CAN_MAX_DLEN ? CAN_MAX_DLEN : f.can_dlc;
  if ((f.can_id & CAN_RTR_FLAG) && !(f.can_id & CAN_ERR_FLAG)) {
    s.push_back('R');
    if (dlc > 0) s.push_back(kHex[dlc]);
    return;
  }
  for (unsigned i = 0; i < dlc; ++i) put_hex(s, f.data[i], 2);
  if (dlc == CAN_MAX_DLEN && f.len8_dlc > CAN_MAX_DLEN && f.len8_dlc <= CAN_MAX_RAW_DLC) {
    s.push_back('_');
    s.push_back(kHex[f.len8_dlc]);
  }
}

bool parse_candump_line(std::string_view line, CandumpEntry& out, std::string& error) {
  try {
    while (!line.empty() && (line.back() == '\n' || line.back() == '\r' || is_space(line.back())))
      line.remove_suffix(1);
    std::size_t p = 0;
    while (p < line.size() && is_space(line[p])) ++p;
    if (line.size() > kMaxLine) {
      error = "line longer than 256 characters";
      return false;
    }
    if (p >= line.size() || line[p] != '(') {
      error = "expected '(' and a timestamp at the start of the line";
      return false;
    }
    ++p;
    int64_t sec = 0;
    std::size_t nd = 0;
    while (p < line.size() && line[p] >= '0' && line[p] <= '9') {
      if (++nd > 12) {
        error = "timestamp seconds out of range";
        return false;
      }
      sec = sec * 10 + (line[p++] - '0');
    }
    if (nd == 0 || p >= line.size() || line[p] != '.') {
      error = "bad timestamp: expected (SECONDS.MICROSECONDS)";
      return false;
    }
    ++p;
    int64_t frac = 0;
    std::size_t nf = 0;
    while (p < line.size() && line[p] >= '0' && line[p] <= '9') {
      if (++nf > 9) {
        error = "bad timestamp: more than 9 fraction digits";
        return false;
      }
      frac = frac * 10 + (line[p++] - '0');
    }
    if (nf == 0 || p >= line.size() || line[p] != ')') {
      error = "bad timestamp: expected (SECONDS.MICROSECONDS)";
      return false;
    }
    for (std::size_t i = nf; i < 9; ++i) frac *= 10;
    ++p;
    if (p >= line.size() || !is_space(line[p])) {
      error = "expected a space after the timestamp";
      return false;
    }
    while (p < line.size() && is_space(line[p])) ++p;
    const std::size_t c0 = p;
    while (p < line.size() && !is_space(line[p])) ++p;
    if (p == c0 || p >= line.size()) {
      error = "expected an interface name and a frame after the timestamp";
      return false;
    }
    if (p - c0 > 15) {
      error = "interface name longer than 15 characters";
      return false;
    }
    std::string_view channel = line.substr(c0, p - c0);
    while (p < line.size() && is_space(line[p])) ++p;
    const std::size_t f0 = p;
    while (p < line.size() && !is_space(line[p])) ++p;
    std::string_view ft = line.substr(f0, p - f0);
    while (p < line.size() && is_space(line[p])) ++p;
    if (p < line.size()) {
      std::string_view rest = line.substr(p);
      if (rest != "R" && rest != "T") {
        error = "unexpected text after the frame: '" + std::string(rest.substr(0, 20)) + "'";
        return false;
      }
    }
    const std::size_t hash = ft.find('#');
    if (hash == std::string_view::npos) {
      error = "frame '" + std::string(ft.substr(0, 24)) + "' has no '#'";
      return false;
    }
    std::string_view id_txt = ft.substr(0, hash);
    std::string_view data_txt = ft.substr(hash + 1);
    if (id_txt.size() != 3 && id_txt.size() != 8) {
      error = "identifier '" + std::string(id_txt.substr(0, 12)) + "' must have 3 (11-bit) or 8 (29-bit) hex digits";
      return false;
    }
    uint32_t id = 0;
    for (char ch : id_txt) {
      const int v = hexval(ch);
      if (v < 0) {
        error = "identifier '" + std::string(id_txt) + "' is not hexadecimal";
        return false;
      }
      id = (id << 4) | static_cast<uint32_t>(v);
    }
    ::can_frame f{};
    if (id_txt.size() == 3) {
      if (id > CAN_SFF_MASK) {
        error = "11-bit identifier " + std::string(id_txt) + " is above 7FF";
        return false;
      }
      f.can_id = id;
    } else {
      if (id > (CAN_EFF_MASK | CAN_ERR_FLAG)) {
        error = "29-bit identifier " + std::string(id_txt) + " is above 1FFFFFFF (or 3FFFFFFF for error frames)";
        return false;
      }
      f.can_id = (id & CAN_ERR_FLAG) ? id : (id | CAN_EFF_FLAG);  // as can-utils parse_canframe()
    }
    if (!data_txt.empty() && data_txt[0] == '#') {
      error = "CAN FD frame (##): only classic CAN is supported";
      return false;
    }
    if (!data_txt.empty() && (data_txt[0] == 'R' || data_txt[0] == 'r')) {
      if (f.can_id & CAN_ERR_FLAG) {
        error = "error frame cannot be a remote frame";
        return false;
      }
      f.can_id |= CAN_RTR_FLAG;
      if (data_txt.size() == 2 && data_txt[1] >= '0' && data_txt[1] <= '8') {
        f.can_dlc = static_cast<uint8_t>(data_txt[1] - '0');
      } else if (data_txt.size() != 1) {
        error = "remote frame must be '#R' or '#R<dlc 0-8>'";
        return false;
      }
    } else {
      std::size_t i = 0;
      unsigned n = 0;
      while (i < data_txt.size()) {
        if (data_txt[i] == '.') {
          ++i;
          continue;
        }
        if (data_txt[i] == '_') break;
        if (i + 1 >= data_txt.size()) {
          error = "odd number of hex digits in the data";
          return false;
        }
        const int hi = hexval(data_txt[i]), lo = hexval(data_txt[i + 1]);
        if (hi < 0 || lo < 0) {
          error = "data '" + std::string(data_txt.substr(0, 20)) + "' is not hexadecimal";
          return false;
        }
        if (n >= CAN_MAX_DLEN) {
          error = "more than 8 data bytes (classic CAN)";
          return false;
        }
        f.data[n++] = static_cast<uint8_t>(hi * 16 + lo);
        i += 2;
      }
      f.can_dlc = static_cast<uint8_t>(n);
      if (i < data_txt.size()) {  // "_X": raw DLC 9..F after 8 bytes
        const int v = data_txt.size() == i + 2 ? hexval(data_txt[i + 1]) : -1;
        if (n != CAN_MAX_DLEN || v <= CAN_MAX_DLEN) {
          error = "bad raw DLC suffix (expects 8 data bytes then _9.._F)";
          return false;
        }
        f.len8_dlc = static_cast<uint8_t>(v);
      }
    }
    out.timestamp_ns = sec * 1'000'000'000 + frac;
    out.channel.assign(channel);
    out.frame = f;
    return true;
  } catch (...) {
    error = "out of memory";
    return false;
  }
}

std::string candump_channel_name(std::string_view bus_name) {
  std::string s;
  for (char ch : bus_name) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9');
    if (ok && s.size() < 15) s.push_back(ch);
  }
  if (s.empty()) s = "can";
  return s;
}

CandumpLog parse_candump_text(std::string_view text) {
  CandumpLog log;
  try {
    std::size_t pos = 0;
    std::string err;
    while (pos < text.size()) {
      std::size_t nl = text.find('\n', pos);
      if (nl == std::string_view::npos) nl = text.size();
      std::string_view line = text.substr(pos, nl - pos);
      pos = nl + 1;
      ++log.lines;
      bool blank = true;
      for (char ch : line)
        if (!is_space(ch) && ch != '\r') blank = false;
      if (blank) continue;
      CandumpEntry e;
      if (parse_candump_line(line, e, err)) {
        log.entries.push_back(std::move(e));
      } else {
        ++log.error_count;
        if (log.errors.size() < kCandumpMaxErrorsKept) log.errors.push_back({log.lines, err});
      }
    }
  } catch (...) {
    log.io_ok = false;
    log.io_error = "out of memory while parsing the log";
  }
  return log;
}

CandumpLog read_candump_log(const std::string& path) {
  CandumpLog log;
  try {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
      log.io_ok = false;
      log.io_error = "cannot open '" + path + "': " + std::strerror(errno);
      return log;
    }
    std::string text;
    char buf[65536];
    for (;;) {
      const ssize_t n = ::read(fd, buf, sizeof buf);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) {
        log.io_ok = false;
        log.io_error = "cannot read '" + path + "': " + std::strerror(errno);
        ::close(fd);
        return log;
      }
      if (n == 0) break;
      text.append(buf, static_cast<std::size_t>(n));
    }
    ::close(fd);
    return parse_candump_text(text);
  } catch (...) {
    log = CandumpLog{};
    log.io_ok = false;
    log.io_error = "out of memory while reading '" + path + "'";
  }
  return log;
}

CandumpWriter::~CandumpWriter() { close(); }

bool CandumpWriter::open(const std::string& path, bool append) {
  close();
  try {
    failed_ = false;
    error_.clear();
    path_ = path;
    fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC | (append ? O_APPEND : O_TRUNC), 0644);
    if (fd_ < 0) {
      failed_ = true;
      error_ = "cannot open '" + path + "' for writing: " + std::strerror(errno);
      return false;
    }
    buf_.reserve(kFlushAt + 128);
    return true;
  } catch (...) {
    failed_ = true;
    return false;
  }
}

void CandumpWriter::write(int64_t timestamp_ns, std::string_view channel, const ::can_frame& f) {
  if (fd_ < 0 || failed_) {
    ++dropped_;
    return;
  }
  try {
    append_candump_line(buf_, timestamp_ns, channel, f);
    buf_.push_back('\n');
    ++lines_;
  } catch (...) {
    ++dropped_;
    return;
  }
  if (buf_.size() >= kFlushAt) flush();
}

bool CandumpWriter::flush() {
  if (fd_ < 0) return !failed_;
  std::size_t off = 0;
  while (off < buf_.size()) {
    const ssize_t n = ::write(fd_, buf_.data() + off, buf_.size() - off);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      failed_ = true;
      try {
        error_ = "write to '" + path_ + "' failed: " + std::strerror(errno);
      } catch (...) {
      }
      break;
    }
    off += static_cast<std::size_t>(n);
  }
  buf_.clear();
  return !failed_;
}

bool CandumpWriter::close() {
  if (fd_ < 0) return !failed_;
  flush();
  if (::close(fd_) != 0 && !failed_) {
    failed_ = true;
    try {
      error_ = "close '" + path_ + "' failed: " + std::strerror(errno);
    } catch (...) {
    }
  }
  fd_ = -1;
  return !failed_;
}

}  // namespace tether::can
