#include "plant/line_writer.hpp"

#include <cerrno>
#include <chrono>
#include <cstring>

#include "can/bus/candump_log.hpp"

namespace tether::plant {

bool LineWriter::open(const std::string& path, std::string& error) {
  close();
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr) {
    error = "cannot open " + path + ": " + std::strerror(errno);
    return false;
  }
  path_ = path;
  stop_ = false;
  thread_ = std::thread([this] { run(); });
  return true;
}

void LineWriter::append(std::string_view text) {
  if (file_ == nullptr) return;
  std::lock_guard<std::mutex> lock(mu_);
  pending_.append(text);
}

void LineWriter::run() {
  std::string batch;
  for (;;) {
    bool stopping = false;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait_for(lock, std::chrono::milliseconds(100), [this] { return stop_; });
      batch.swap(pending_);
      stopping = stop_;
    }
    if (!batch.empty()) {
      if (std::fwrite(batch.data(), 1, batch.size(), file_) != batch.size()) ++write_errors_;
      batch.clear();
    }
    if (std::fflush(file_) != 0) ++write_errors_;
    if (stopping) {
      std::lock_guard<std::mutex> lock(mu_);
      if (pending_.empty()) return;
    }
  }
}

void LineWriter::close() {
  if (file_ == nullptr) return;
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (std::fclose(file_) != 0) ++write_errors_;
  file_ = nullptr;
}

void CandumpLineLog::log(int64_t realtime_ns, const ::can_frame& f) {
  line_.clear();
  can::append_candump_line(line_, realtime_ns, channel_, f);
  line_.push_back('\n');
  out_.append(line_);
}

}  // namespace tether::plant
