// Prints frames made by the C++ encoder for the DBC cross-check (dbc_crosscheck.py):
//   <id hex> <data hex> <signal>=<value decoded by the C++ codec> ...
// Values: each frame at its signals' minimum, maximum and 20 seeded random points.
#include <cstdio>
#include <random>
#include <vector>

#include "can/codec/signal_codec.hpp"

int main() {
  using namespace tether::can;
  std::mt19937_64 rng(42);
  for (const FrameSpec& f : kCatalogue) {
    E2ESenderState tx;
    for (int k = 0; k < 22; ++k) {
      std::vector<double> v;
      for (const SignalSpec& s : f.signals)
        v.push_back(k == 0 ? s.min : k == 1 ? s.max : std::uniform_real_distribution<double>(s.min, s.max)(rng));
      ::can_frame fr{};
      if (pack_frame(f, v, tx, fr) != EncodeStatus::Ok) return 1;
      E2EReceiverState rx;
      std::vector<double> out(v.size());
      if (!accepted(unpack_frame(f, fr, rx, out))) return 1;
      std::printf("%03X ", static_cast<unsigned>(fr.can_id));
      for (int i = 0; i < fr.len; ++i) std::printf("%02X", fr.data[i]);
      for (std::size_t i = 0; i < out.size(); ++i)
        std::printf(" %.*s=%.17g", static_cast<int>(f.signals[i].name.size()), f.signals[i].name.data(), out[i]);
      std::printf("\n");
    }
  }
  return 0;
}
