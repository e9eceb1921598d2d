// libFuzzer target: typed decoder of PlantThermal (harness and oracles in codec_fuzz.hpp).
// fuzz-link: tether_can_codec
#include "fuzz/codec_fuzz.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  return tether::can::fuzz::fuzz_typed_decoder<tether::can::PlantThermal>(data, size);
}
