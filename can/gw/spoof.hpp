// Forged frames for fault injection: an E2E-protected frame (catalogue.hpp / e2e.hpp layout:
// byte 0 CRC, bits 8..11 alive counter) rewritten with another alive counter and/or a CRC
// computed over another data ID, as a misbehaving or masquerading node would send it.
//   counter_delta  added to the alive counter (mod 16): 0 -> receiver sees REPEATED,
//                  > max_delta_counter (3) -> WRONG_SEQUENCE
//   data_id        the CRC is computed over this data ID; a data ID that is not the frame's own
//                  -> receiver sees WRONG_CRC (a frame of another message in this slot)
// Pure; frames shorter than 2 bytes are returned unchanged (false).
#pragma once

#include <linux/can.h>

#include <cstdint>

namespace tether::can::gw {

bool rewrite_e2e(::can_frame& f, int counter_delta, uint16_t data_id);

// The catalogue's data ID of an identifier; false when the id is not an E2E frame.
bool catalogue_data_id(uint32_t can_id, uint16_t& data_id);

// Payload forgeries, as a masquerading node commanding values of its own: the frame is decoded,
// one field replaced and the frame encoded again with its own alive counter and a CRC over its
// own data ID (combine with rewrite_e2e for the counter, e.g. +1 after each genuine frame).
//   forge_setpoint     a ResistorSetpoint (0x100) commanding res_u_ohm, or an open circuit;
//                      its sample counter is kept
//   forge_sensor_time  a SensorTime (0x112) saying sim_time_s, for the sample samples_ahead
//                      after it (sample counter + samples_ahead): sent before the genuine one,
//                      it completes that sample
// False, f unchanged, when f is not that frame, does not decode, or the value is out of the
// signal's range.
bool forge_setpoint(::can_frame& f, bool open_circuit, double res_u_ohm);
bool forge_sensor_time(::can_frame& f, double sim_time_s, int samples_ahead);

}  // namespace tether::can::gw
