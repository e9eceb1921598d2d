#include "can/codec/dbc.hpp"

#include <charconv>
#include <cstdio>
#include <string_view>
#include <utility>
#include <vector>

#include "can/codec/catalogue.hpp"
#include "can/codec/e2e.hpp"
#include "can/codec/messages.hpp"
#include "can/codec/signal_codec.hpp"

namespace tether::can {
namespace {

std::string num(double v) {
  char buf[64];
  // shortest round-trip form; plain decimals where that is reasonable (DBC readers vary on exponents)
  const double a = v < 0 ? -v : v;
  const bool fixed = a == 0 || (a >= 1e-12 && a < 1e16);
  auto r = fixed ? std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed)
                 : std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}
std::string num(uint64_t v) { return std::to_string(v); }

std::string receivers(uint8_t mask) {
  std::string out;
  for (Node n : kAllNodes) {
    if (!(mask & node_bit(n))) continue;
    if (!out.empty()) out += ',';
    out += node_name(n);
  }
  return out.empty() ? "Vector__XXX" : out;
}

// Receivers of a frame, without its sender.
uint8_t rx_of(const FrameSpec& f) { return static_cast<uint8_t>(f.receivers & ~node_bit(f.sender)); }

struct ValueName { uint64_t value; std::string_view name; };
struct ValueTable { std::string_view signal; std::vector<ValueName> values; };

// Value descriptions of the wire enumerations, named as messages.hpp prints them (to_string,
// kFaultKinds); the NMT states keep their CANopen names.
std::vector<ValueName> mode_names() {
  std::vector<ValueName> v;
  for (ControllerMode m : {ControllerMode::Boot, ControllerMode::Standby, ControllerMode::Hold, ControllerMode::Maneuver,
                           ControllerMode::Safe})
    v.push_back({static_cast<uint64_t>(m), to_string(m)});
  return v;
}
std::vector<ValueTable> value_tables() {
  std::vector<ValueName> saturation;
  for (SaturationCode c : {SaturationCode::None, SaturationCode::Low, SaturationCode::High, SaturationCode::OpenCircuit})
    saturation.push_back({static_cast<uint64_t>(c), to_string(c)});
  std::vector<ValueName> fault_kind;
  for (const FaultKindInfo& i : kFaultKinds) fault_kind.push_back({static_cast<uint64_t>(i.kind), i.name});
  return {
      {"mode", mode_names()},
      {"mode_request", mode_names()},
      {"saturation", std::move(saturation)},
      {"fault_kind", std::move(fault_kind)},
      {"state", {{0, "BootUp"}, {4, "Stopped"}, {5, "Operational"}, {127, "PreOperational"}}},
  };
}

// Appends every piece (GCC 12 warns falsely on chains of "literal" + std::string).
template <class... P> void put(std::string& out, const P&... pieces) { (out.append(std::string_view(pieces)), ...); }

void signal_line(std::string& out, std::string_view name, unsigned start, unsigned len, bool is_signed,
                 double factor, double offset, double min, double max, std::string_view unit, uint8_t rx) {
  put(out, " SG_ ", name, " : ", std::to_string(start), "|", std::to_string(len), "@1", is_signed ? "-" : "+");
  put(out, " (", num(factor), ",", num(offset), ") [", num(min), "|", num(max), "] \"", unit, "\" ", receivers(rx), "\n");
}

}  // namespace

std::string make_dbc() {
  std::string out;
  put(out, "VERSION \"tether-hil 1\"\n\n\n");
  put(out, "NS_ :\n\tNS_DESC_\n\tCM_\n\tBA_DEF_\n\tBA_\n\tVAL_\n\tBA_DEF_DEF_\n\tSIG_VALTYPE_\n\n");
  put(out, "BS_:\n\n", "BU_:");
  for (Node n : kAllNodes) put(out, " ", node_name(n));
  put(out, "\n\n\n");
  for (const FrameSpec& f : kCatalogue) {
    put(out, "BO_ ", num(uint64_t{f.can_id}), " ", f.name, ": ", std::to_string(f.dlc), " ", node_name(f.sender), "\n");
    if (f.e2e) {
      signal_line(out, "E2E_CRC", kCrcStartBit, kCrcBits, false, 1, 0, 0, 255, "", rx_of(f));
      signal_line(out, "E2E_Counter", kAliveStartBit, kAliveBits, false, 1, 0, 0, 15, "", rx_of(f));
    }
    for (const SignalSpec& s : f.signals)
      signal_line(out, s.name, s.start_bit, s.bit_length, s.kind == SignalKind::Signed, s.factor, s.offset,
                  s.min, s.max, s.unit, rx_of(f));
    put(out, "\n");
  }
  put(out, "\n");
  put(out, "CM_ \"tether-hil CAN protocol, generated from can/codec/catalogue.hpp by tether_dbc_gen; do not edit.\";\n");
  for (const FrameSpec& f : kCatalogue) {
    const std::string id = num(uint64_t{f.can_id});
    put(out, "CM_ BO_ ", id, " \"", f.comment);
    if (f.e2e) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "%04X", static_cast<unsigned>(f.data_id));
      put(out, "; E2E: CRC-8 SAE J1850 over data ID 0x", buf, " (low, high byte) + bytes 1..",
          std::to_string(f.dlc - 1));
    }
    put(out, "\";\n");
    if (f.e2e) {
      put(out, "CM_ SG_ ", id, " E2E_CRC \"CRC-8 SAE J1850 (poly 0x1D, init 0xFF, xor 0xFF)\";\n");
      put(out, "CM_ SG_ ", id, " E2E_Counter \"alive counter, +1 mod 16 per frame\";\n");
    }
    for (const SignalSpec& s : f.signals)
      if (!s.comment.empty()) put(out, "CM_ SG_ ", id, " ", s.name, " \"", s.comment, "\";\n");
  }
  put(out, "BA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 65535;\n");
  put(out, "BA_DEF_ BO_ \"GenMsgSendType\" STRING ;\n");
  put(out, "BA_DEF_DEF_ \"GenMsgCycleTime\" 0;\n");
  put(out, "BA_DEF_DEF_ \"GenMsgSendType\" \"\";\n");
  for (const FrameSpec& f : kCatalogue) {
    const std::string id = num(uint64_t{f.can_id});
    put(out, "BA_ \"GenMsgCycleTime\" BO_ ", id, " ", std::to_string(f.cycle_ms), ";\n");
    put(out, "BA_ \"GenMsgSendType\" BO_ ", id, " \"", f.cycle_ms ? "Cyclic" : "Event", "\";\n");
  }
  const std::vector<ValueTable> tables = value_tables();
  for (const FrameSpec& f : kCatalogue)
    for (const SignalSpec& s : f.signals)
      for (const ValueTable& vt : tables) {
        if (vt.signal != s.name) continue;
        put(out, "VAL_ ", num(uint64_t{f.can_id}), " ", s.name);
        for (const ValueName& v : vt.values) put(out, " ", num(v.value), " \"", v.name, "\"");
        put(out, " ;\n");
      }
  for (const FrameSpec& f : kCatalogue)
    for (const SignalSpec& s : f.signals)
      if (s.kind == SignalKind::Float32) put(out, "SIG_VALTYPE_ ", num(uint64_t{f.can_id}), " ", s.name, " : 1;\n");
  return out;
}

std::string make_frame_table_markdown() {
  std::string out;
  put(out, "| id | frame | sender -> receivers | period | E2E data ID | signals (start\\|bits, type, step, range, unit) |\n");
  put(out, "| --- | --- | --- | --- | --- | --- |\n");
  for (const FrameSpec& f : kCatalogue) {
    char id[16], did[16];
    std::snprintf(id, sizeof id, "0x%03X", static_cast<unsigned>(f.can_id));
    std::snprintf(did, sizeof did, "0x%04X", static_cast<unsigned>(f.data_id));
    std::string rx = receivers(rx_of(f));
    for (char& c : rx)
      if (c == ',') c = ' ';
    put(out, "| ", id, " | ", f.name, " | ", node_name(f.sender), " -> ", rx, " | ",
        f.cycle_ms ? std::to_string(f.cycle_ms) + " ms" : std::string("event"), " | ", f.e2e ? did : "-", " | ");
    bool first = true;
    for (const SignalSpec& s : f.signals) {
      if (!first) put(out, "<br>");
      first = false;
      const char* type = s.kind == SignalKind::Signed ? "s" : s.kind == SignalKind::Float32 ? "f" : "u";
      put(out, "`", s.name, "` ", std::to_string(s.start_bit), "\\|", std::to_string(s.bit_length), " ", type,
          std::to_string(s.bit_length));
      if (s.kind != SignalKind::Float32) put(out, " x", num(s.factor));
      if (s.offset != 0) put(out, " +", num(s.offset));
      put(out, " [", num(s.min), ", ", num(s.max), "]");
      if (!s.unit.empty()) put(out, " ", s.unit);
    }
    put(out, " |\n");
  }
  return out;
}

}  // namespace tether::can
