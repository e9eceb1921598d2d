// tether-cmd: operator commands and live status (firmware/cmd_app.hpp).
#include <atomic>
#include <cstdio>

#include "firmware/cmd_app.hpp"
#include "firmware/fw_app.hpp"

int main(int argc, char** argv) {
  static std::atomic<bool> stop{false};
  tether::fw::install_stop_signals(&stop);
  return tether::fw::run_cmd(argc, argv, stop, stdout, stderr);
}
