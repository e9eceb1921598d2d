// Runs a program with the calling thread's SCHED_OTHER (EEVDF) slice request set first
// (common/realtime.hpp, step 5): the program and every thread it starts inherit the slice.
// scripts/bench-rig.sh runs cyclictest through it in the SCHED_OTHER jitter blocks, so that the
// baseline waits the way tether-fw's loop thread does (tether-fw --slice-us, default 100).
//
// usage: rig_slice_exec SLICE_US PROGRAM [ARGS...]
//   SLICE_US 100..100000 (the kernel's range), or 0: the kernel's default (nothing is set).
//   When the kernel ignores or refuses the request: one warning line, and PROGRAM runs anyway.
//   A bad SLICE_US: one line "rig_slice_exec: error: ..." and exit 2; PROGRAM not found: exit 127.
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>

#include "common/cli_error.hpp"
#include "common/cli_number.hpp"
#include "common/realtime.hpp"

int main(int argc, char** argv) {
  constexpr const char* kProgram = "rig_slice_exec";
  if (argc < 3) return tether::cli::usage_error(kProgram, "usage: rig_slice_exec SLICE_US PROGRAM [ARGS...]");
  // SLICE_US alone goes through CLI11 (the programs' number checks); PROGRAM's arguments are its own.
  CLI::App app{"run PROGRAM with a SCHED_OTHER slice request", kProgram};
  uint64_t slice_us = 0;
  app.add_option("SLICE_US", slice_us, "slice, us (100..100000; 0: the kernel's default)")
      ->required()
      ->check(tether::cli::DecimalUnsigned());
  if (const int rc = tether::cli::parse_or_exit_code(app, 2, argv, kProgram); rc >= 0) return rc;
  if (const std::string why = tether::fair_slice_us_error(slice_us); !why.empty())
    return tether::cli::usage_error(kProgram, "SLICE_US: " + why);
  if (slice_us > 0) {
    tether::RealtimeRequest r;
    r.fair_slice_ns = static_cast<int64_t>(slice_us) * 1000;
    const tether::RealtimeResult res = tether::apply_realtime(r);
    if (!res.warning.empty()) std::fprintf(stderr, "%s: warning: %s\n", kProgram, res.warning.c_str());
  }
  execvp(argv[2], argv + 2);
  tether::cli::print_error(kProgram, std::string("cannot run '") + argv[2] + "': " + std::strerror(errno));
  return 127;
}
