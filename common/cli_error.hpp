// One error form for every program: a single line "tether-X: error: MESSAGE" on stderr.
//
// one_line() makes any message printable on one line (newlines and tabs become spaces, other
// control characters '?', at most 400 characters), so an error built from hostile input (a
// binary option value, a huge config line) still prints as one readable line.
// parse_or_exit_code() runs CLI11's parse and maps its outcome onto the programs' exit codes:
// --help prints and gives 0, a parse error prints "tether-X: error: ... (see tether-X --help)"
// and gives kExitUsage; -1 means "parsed, go on".
#pragma once

#include <CLI/CLI.hpp>

#include <string>
#include <string_view>

namespace tether::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitIo = 1;          // I/O or run-time failure
inline constexpr int kExitUsage = 2;       // bad command line, config or input
inline constexpr int kExitInfeasible = 3;  // a well-formed request with no answer

std::string one_line(std::string_view s);

// Prints "PROGRAM: error: MESSAGE\n" to stderr (flushed). PROGRAM is e.g. "tether-fw".
void print_error(std::string_view program, std::string_view message);

// Usage error helper: print_error(), then returns kExitUsage.
int usage_error(std::string_view program, std::string_view message);

int parse_or_exit_code(CLI::App& app, int argc, const char* const* argv, std::string_view program);

}  // namespace tether::cli
