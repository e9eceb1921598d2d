// tether_dbc_gen: prints the DBC generated from the frame catalogue.
//   tether_dbc_gen                    DBC on stdout
//   tether_dbc_gen --output FILE      write FILE
//   tether_dbc_gen --check FILE       exit 1 (with a one-line reason) when FILE differs
//   tether_dbc_gen --markdown         the frame table as Markdown, for the README
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include "can/codec/dbc.hpp"

namespace {
constexpr const char* kUsage =
    "usage: tether_dbc_gen [--output FILE | --check FILE | --markdown | --help]\n"
    "  (no option)     print the DBC generated from the frame catalogue on stdout\n"
    "  --output FILE   write the DBC to FILE\n"
    "  --check FILE    exit 1 with a one-line reason when FILE differs from the catalogue\n"
    "  --markdown      print the frame table as Markdown\n"
    "  -h, --help      print this help and exit\n";
}  // namespace

int main(int argc, char** argv) {
  if (argc == 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h")) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  const std::string dbc = tether::can::make_dbc();
  if (argc == 1) {
    std::cout << dbc;
    return std::cout.good() ? 0 : 1;
  }
  if (argc == 2 && std::string(argv[1]) == "--markdown") {
    std::cout << tether::can::make_frame_table_markdown();
    return std::cout.good() ? 0 : 1;
  }
  if (argc == 3 && std::string(argv[1]) == "--output") {
    std::ofstream f(argv[2], std::ios::binary);
    f << dbc;
    f.close();
    if (!f) {
      std::fprintf(stderr, "tether_dbc_gen: cannot write %s\n", argv[2]);
      return 1;
    }
    return 0;
  }
  if (argc == 3 && std::string(argv[1]) == "--check") {
    std::ifstream f(argv[2], std::ios::binary);
    if (!f) {
      std::fprintf(stderr, "tether_dbc_gen: cannot read %s\n", argv[2]);
      return 1;
    }
    std::stringstream ss;
    ss << f.rdbuf();
    if (ss.str() != dbc) {
      std::fprintf(stderr,
                   "%s differs from the frame catalogue; regenerate it with: tether_dbc_gen --output %s "
                   "(cmake --build <build> --target tether_dbc_gen; <build>/can/codec/tether_dbc_gen --output %s)\n",
                   argv[2], argv[2], argv[2]);
      return 1;
    }
    std::printf("%s matches the frame catalogue\n", argv[2]);
    return 0;
  }
  std::fprintf(stderr, "tether_dbc_gen: error: bad arguments; usage: tether_dbc_gen [--output FILE | --check FILE | --markdown | --help]\n");
  return 2;
}
