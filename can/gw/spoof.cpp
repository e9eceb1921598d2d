#include "can/gw/spoof.hpp"

#include <span>

#include "can/codec/catalogue.hpp"
#include "can/codec/e2e.hpp"
#include "can/codec/messages.hpp"

namespace tether::can::gw {

bool rewrite_e2e(::can_frame& f, int counter_delta, uint16_t data_id) {
  if (f.len < 2 || f.len > CAN_MAX_DLEN) return false;
  const int old = f.data[1] & 0x0F;
  const int counter = ((old + counter_delta) % 16 + 16) % 16;
  f.data[1] = static_cast<uint8_t>((f.data[1] & 0xF0) | counter);
  f.data[0] = e2e_crc(data_id, std::span<const uint8_t>(f.data, f.len));
  return true;
}

bool catalogue_data_id(uint32_t can_id, uint16_t& data_id) {
  const FrameSpec* s = find_frame(can_id & CAN_SFF_MASK);
  if (s == nullptr || !s->e2e || (can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG))) return false;
  data_id = s->data_id;
  return true;
}

namespace {
// Decodes f as M (a fresh receiver: any counter is a first frame), lets edit change it and
// encodes it again with f's own alive counter.
template <class M, class Edit>
bool forge(::can_frame& f, Edit&& edit) {
  E2EReceiverState rx;
  M m{};
  if (!accepted(decode(f, rx, m))) return false;
  edit(m);
  E2ESenderState tx;
  tx.counter = static_cast<uint8_t>(f.data[1] & 0x0F);
  ::can_frame out{};
  if (encode(m, tx, out) != EncodeStatus::Ok) return false;
  f = out;
  return true;
}
}  // namespace

bool forge_setpoint(::can_frame& f, bool open_circuit, double res_u_ohm) {
  return forge<ResistorSetpoint>(f, [&](ResistorSetpoint& m) {
    m.open_circuit = open_circuit;
    m.res_u_ohm = open_circuit ? 0.0 : res_u_ohm;
  });
}

bool forge_sensor_time(::can_frame& f, double sim_time_s, int samples_ahead) {
  return forge<SensorTime>(f, [&](SensorTime& m) {
    m.sim_time_s = sim_time_s;
    m.sample_counter = static_cast<uint16_t>(m.sample_counter + samples_ahead);
  });
}

}  // namespace tether::can::gw
