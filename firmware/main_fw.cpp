// tether-fw: parse the command line, install SIGINT/SIGTERM, run (firmware/fw_app.hpp).
#include <atomic>
#include <cstdio>

#include "firmware/fw_app.hpp"

int main(int argc, char** argv) {
  tether::fw::FwOptions opts;
  const tether::fw::ParseResult pr = tether::fw::parse_fw_args(argc, argv, opts);
  if (!pr.run) {
    std::fprintf(pr.exit_code == 0 ? stdout : stderr, "%s\n", pr.message.c_str());
    return pr.exit_code;
  }
  static std::atomic<bool> stop{false};
  tether::fw::install_stop_signals(&stop);
  return tether::fw::run_fw(opts, stop);
}
