#include "can/codec/e2e.hpp"

#include <array>

namespace tether::can {
namespace {
constexpr std::array<uint8_t, 256> make_table() {
  std::array<uint8_t, 256> t{};
  for (unsigned i = 0; i < 256; ++i) {
    unsigned c = i;
    for (int b = 0; b < 8; ++b) c = (c & 0x80u) ? ((c << 1) ^ 0x1Du) : (c << 1);
    t[i] = static_cast<uint8_t>(c & 0xFFu);
  }
  return t;
}
constexpr auto kTable = make_table();
}  // namespace

uint8_t crc8_j1850_update(uint8_t crc_in, std::span<const uint8_t> bytes) {
  uint8_t crc = crc_in;
  for (uint8_t b : bytes) crc = kTable[static_cast<uint8_t>(crc ^ b)];
  return crc;
}

uint8_t crc8_sae_j1850(std::span<const uint8_t> bytes) {
  return static_cast<uint8_t>(crc8_j1850_update(0xFF, bytes) ^ 0xFFu);
}

uint8_t e2e_crc(uint16_t data_id, std::span<const uint8_t> data) {
  const std::array<uint8_t, 2> id{static_cast<uint8_t>(data_id & 0xFFu), static_cast<uint8_t>(data_id >> 8)};
  uint8_t crc = crc8_j1850_update(0xFF, id);
  if (data.size() > 1) crc = crc8_j1850_update(crc, data.subspan(1));
  return static_cast<uint8_t>(crc ^ 0xFFu);
}

std::string_view to_string(E2EStatus s) {
  switch (s) {
    case E2EStatus::Ok: return "OK";
    case E2EStatus::OkSomeLost: return "OK_SOME_LOST";
    case E2EStatus::Initial: return "INITIAL";
    case E2EStatus::Repeated: return "REPEATED";
    case E2EStatus::WrongSequence: return "WRONG_SEQUENCE";
    case E2EStatus::WrongCrc: return "WRONG_CRC";
    case E2EStatus::Timeout: return "TIMEOUT";
  }
  return "?";
}

void e2e_protect(const E2EConfig& cfg, E2ESenderState& tx, std::span<uint8_t> data) {
  if (data.size() < 2) return;  // programmer error guarded: catalogue frames are >= 2 bytes
  data[1] = static_cast<uint8_t>((data[1] & 0xF0u) | (tx.counter & 0x0Fu));
  data[0] = e2e_crc(cfg.data_id, data);
  tx.counter = static_cast<uint8_t>((tx.counter + 1u) & 0x0Fu);
}

E2EStatus e2e_check(const E2EConfig& cfg, E2EReceiverState& rx, std::span<const uint8_t> data) {
  if (data.size() < 2 || e2e_crc(cfg.data_id, data) != data[0]) return E2EStatus::WrongCrc;
  const uint8_t counter = static_cast<uint8_t>(data[1] & 0x0Fu);
  if (rx.wait_for_first) {
    rx.wait_for_first = false;
    rx.last_counter = counter;
    rx.lost_frames = 0;
    rx.candidate_run = 0;
    return E2EStatus::Initial;
  }
  const uint8_t delta = static_cast<uint8_t>((counter - rx.last_counter) & 0x0Fu);
  if (delta != 0 && delta <= cfg.max_delta_counter) {
    rx.last_counter = counter;
    rx.candidate_run = 0;
    rx.lost_frames = static_cast<uint8_t>(delta - 1u);
    return delta == 1 ? E2EStatus::Ok : E2EStatus::OkSomeLost;
  }
  // A frame that follows the candidate run extends it, even when its counter equals the old
  // reference (a sender restarted one below it); any other repeat is Repeated.
  const bool follows = rx.candidate_run > 0 && counter == ((rx.candidate_counter + 1u) & 0x0Fu);
  if (delta == 0 && !follows) return E2EStatus::Repeated;
  // Out of sequence: extend the candidate run if this frame follows it, else start a new one.
  rx.candidate_run = follows ? static_cast<uint8_t>(rx.candidate_run + 1u) : uint8_t{1};
  rx.candidate_counter = counter;
  const uint8_t needed = rx.resync_frames < 2 ? uint8_t{2} : rx.resync_frames;
  if (rx.candidate_run < needed) return E2EStatus::WrongSequence;
  rx.last_counter = counter;
  rx.lost_frames = 0;
  rx.candidate_run = 0;
  return E2EStatus::Initial;
}

}  // namespace tether::can
