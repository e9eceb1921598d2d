#include "common/cli_error.hpp"

#include <cstdio>
#include <iostream>

namespace tether::cli {

std::string one_line(std::string_view in) {
  std::string s(in);
  for (char& ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    if (ch == '\n' || ch == '\r' || ch == '\t') {
      ch = ' ';
    } else if (u < 0x20 || u == 0x7f) {
      ch = '?';
    }
  }
  while (!s.empty() && s.back() == ' ') s.pop_back();
  constexpr std::size_t kMax = 400;
  if (s.size() > kMax) s = s.substr(0, kMax) + "...";
  return s;
}

void print_error(std::string_view program, std::string_view message) {
  std::fflush(stdout);
  const std::string line = std::string(program) + ": error: " + one_line(message) + "\n";
  std::fputs(line.c_str(), stderr);
  std::fflush(stderr);
}

int usage_error(std::string_view program, std::string_view message) {
  print_error(program, message);
  return kExitUsage;
}

int parse_or_exit_code(CLI::App& app, int argc, const char* const* argv, std::string_view program) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e, std::cout, std::cerr);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e, std::cout, std::cerr);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e, std::cout, std::cerr);
  } catch (const CLI::ParseError& e) {
    return usage_error(program, std::string(e.what()) + " (see " + std::string(program) + " --help)");
  }
  return -1;
}

}  // namespace tether::cli
