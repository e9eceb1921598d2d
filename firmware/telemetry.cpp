#include "firmware/telemetry.hpp"

#include <cerrno>
#include <chrono>
#include <cstring>

#include "firmware/wire_map.hpp"

namespace tether::fw {

const char* telemetry_csv_header() {
  return "t_s,ctrl_time_s,sample,theta_deg,rate_rad_s,mode,setpoint_valid,open_circuit,"
         "res_u_cmd_ohm,res_u_unclamped_ohm,saturation,fault_flags,sample_used,e2e_rejected,e2e_sequence,"
         "e2e_rejected_total,cycle_slips,exec_us,est_state,theta_hat_deg,sigma_theta_deg,bias_hat_deg,res_i_hat_ohm,law";
}

int format_telemetry_row(const TelemetryRow& r, char* buf, size_t size) {
  const char* est = can::to_string(r.est_state);
  return std::snprintf(buf, size,
                       "%.3f,%.3f,%u,%.9f,%.12g,%s,%d,%d,%.6f,%.6g,%s,%u,%d,%u,%u,%llu,%llu,%.3f,%s,%.9f,%.9f,%.9f,%.6f,%s",
                       r.t_s, r.ctrl_time_s, r.sample, r.theta_deg, r.rate_rad_s, mode_name(r.mode),
                       r.setpoint_valid ? 1 : 0, r.open_circuit ? 1 : 0, r.res_u_cmd_ohm,
                       r.res_u_unclamped_ohm, saturation_name(r.saturation),
                       static_cast<unsigned>(r.fault_flags), r.sample_used ? 1 : 0, r.e2e_rejected, r.e2e_sequence,
                       static_cast<unsigned long long>(r.e2e_rejected_total),
                       static_cast<unsigned long long>(r.cycle_slips),
                       static_cast<double>(r.exec_ns) / 1e3, est != nullptr ? est : "unknown", r.theta_hat_deg,
                       r.sigma_theta_deg, r.bias_hat_deg, r.res_i_hat_ohm, to_string(r.law));
}

bool TelemetryWriter::open(const std::string& path, bool blocking, std::string& err) {
  close();
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr) {
    err = "cannot open CSV file '" + path + "': " + std::strerror(errno);
    return false;
  }
  std::setvbuf(file_, nullptr, _IOFBF, 1 << 20);
  write_errors_ = 0;
  first_error_.clear();
  errno = 0;
  if (std::fprintf(file_, "%s\n", telemetry_csv_header()) < 0) count_error(errno);
  blocking_ = blocking;
  stop_ = false;
  thread_ = std::thread([this] { run(); });
  return true;
}

void TelemetryWriter::push(const TelemetryRow& r) {
  if (file_ == nullptr) return;
  if (ring_.try_push(r)) return;
  if (!blocking_) {
    ++dropped_;
    return;
  }
  while (!ring_.try_push(r)) std::this_thread::yield();
}

void TelemetryWriter::run() {
  char line[512];
  TelemetryRow row{};
  for (;;) {
    bool any = false;
    while (ring_.try_pop(row)) {
      any = true;
      const int n = format_telemetry_row(row, line, sizeof line - 1);
      if (n > 0) {
        const size_t len = static_cast<size_t>(n) < sizeof line - 1 ? static_cast<size_t>(n)
                                                                     : sizeof line - 2;
        line[len] = '\n';
        errno = 0;
        if (std::fwrite(line, 1, len + 1, file_) != len + 1) {
          count_error(errno);
          continue;
        }
      }
      written_.fetch_add(1, std::memory_order_relaxed);
    }
    if (!any) {
      if (stop_.load(std::memory_order_acquire) && ring_.size() == 0) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  errno = 0;
  if (std::fflush(file_) != 0) count_error(errno);
}

void TelemetryWriter::count_error(int errno_value) {
  if (write_errors_.fetch_add(1) == 0) {
    first_error_ = errno_value != 0 ? std::strerror(errno_value) : "write error";
  }
}

void TelemetryWriter::close() {
  if (file_ == nullptr) return;
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
  errno = 0;
  if (std::fclose(file_) != 0) count_error(errno);
  file_ = nullptr;
}

}  // namespace tether::fw
