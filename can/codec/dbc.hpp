// DBC (Vector CAN database) text generated from the frame catalogue. can/tether.dbc is this
// text, committed; the test `can_codec_dbc_up_to_date` fails when they differ.
// Regenerate: build/can/codec/tether_dbc_gen --output can/tether.dbc
#pragma once

#include <string>

namespace tether::can {

// E2E fields appear as two extra signals per protected frame: E2E_CRC (0|8) and E2E_Counter (8|4).
std::string make_dbc();

// The frame table as Markdown (for README/docs): id, name, sender -> receivers, period, data ID,
// and per signal: bits, type, resolution, range, unit. `tether_dbc_gen --markdown`.
std::string make_frame_table_markdown();

}  // namespace tether::can
