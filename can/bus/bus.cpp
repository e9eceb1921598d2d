#include "can/bus/bus.hpp"

#include <linux/can/error.h>

#include <cstdio>
#include <exception>

#include "can/bus/mem_bus.hpp"
#include "can/bus/socketcan_bus.hpp"
#include "can/bus/unix_bus.hpp"

namespace tether::can {

const char* to_string(BusStatus s) {
  switch (s) {
    case BusStatus::Ok: return "ok";
    case BusStatus::Timeout: return "timeout";
    case BusStatus::TxQueueFull: return "tx queue full";
    case BusStatus::Closed: return "closed";
    case BusStatus::Error: return "error";
  }
  return "?";
}

const char* to_string(ControllerState s) {
  switch (s) {
    case ControllerState::Active: return "error-active";
    case ControllerState::Warning: return "error-warning";
    case ControllerState::Passive: return "error-passive";
    case ControllerState::BusOff: return "bus-off";
  }
  return "?";
}

std::size_t Bus::send_batch(std::span<const ::can_frame> frames, std::span<BusStatus> status) {
  std::size_t failed = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    status[i] = send(frames[i]);
    if (status[i] != BusStatus::Ok) ++failed;
  }
  return failed;
}

BusStatus Bus::receive_batch(std::span<RxFrame> out, std::size_t& n, int64_t timeout_ns) {
  n = 0;
  int64_t timeout = timeout_ns;
  while (n < out.size()) {
    const BusStatus s = receive(out[n], timeout);
    if (s != BusStatus::Ok) return s;
    ++n;
    timeout = 0;
  }
  return BusStatus::Ok;
}

void Bus::account_error_frame(const ::can_frame& f, BusCounters& c) {
  ++c.error_frames;
  const canid_t cls = f.can_id & CAN_ERR_MASK;
  if (cls & CAN_ERR_BUSOFF) {
    ++c.bus_off;
    state_ = ControllerState::BusOff;
  }
  if (cls & CAN_ERR_RESTARTED) state_ = ControllerState::Active;
  if (cls & CAN_ERR_CRTL) {
    ++c.controller_problems;
    const uint8_t d1 = f.can_dlc > 1 ? f.data[1] : 0;
    if (d1 & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) {
      ++c.error_passive;
      if (state_ != ControllerState::BusOff) state_ = ControllerState::Passive;
    } else if (d1 & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) {
      ++c.error_warning;
      if (state_ == ControllerState::Active) state_ = ControllerState::Warning;
    }
    if (d1 & CAN_ERR_CRTL_ACTIVE) state_ = ControllerState::Active;
  }
  if (cls & (CAN_ERR_PROT | CAN_ERR_ACK | CAN_ERR_TRX | CAN_ERR_LOSTARB | CAN_ERR_BUSERROR))
    ++c.bus_errors;
}

bool filter_matches(const ::can_filter& f, canid_t can_id) {
  // Mirrors can_rcv_list_find()/can_rcv_filter() in the kernel's net/can/af_can.c.
  const bool inv = (f.can_id & CAN_INV_FILTER) != 0;
  canid_t mask = f.can_mask;
  if (mask & CAN_ERR_FLAG) return false;  // an error-frame filter never matches data frames
  if ((mask & CAN_EFF_FLAG) && !(f.can_id & CAN_EFF_FLAG))
    mask &= (CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG);
  const canid_t id = f.can_id & mask;
  const bool match = (can_id & mask) == id;
  return inv ? !match : match;
}

bool filters_match(std::span<const ::can_filter> filters, canid_t can_id) {
  if (filters.empty()) return true;
  for (const auto& f : filters)
    if (filter_matches(f, can_id)) return true;
  return false;
}

bool valid_bus_name(std::string_view name) {
  if (name.empty() || name.size() > 64 || name == "." || name == "..") return false;
  for (char ch : name) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
                    ch == '_' || ch == '.' || ch == '-';
    if (!ok) return false;
  }
  return true;
}

OpenResult open_bus(std::string_view spec) {
  OpenResult r;
  try {
    if (spec.empty()) {
      r.error = "bus spec is empty: use an interface name (vcan0, can0), unix:NAME or mem:NAME";
      return r;
    }
    const auto colon = spec.find(':');
    if (colon != std::string_view::npos) {
      const std::string_view kind = spec.substr(0, colon);
      std::string_view name = spec.substr(colon + 1);
      bool shared = false;
      if (const auto q = name.find('?'); q != std::string_view::npos && kind == "unix") {
        if (name.substr(q + 1) != "shared") {
          r.error = "bad bus spec '" + std::string(spec) + "': the only unix bus option is '?shared'";
          return r;
        }
        shared = true;
        name = name.substr(0, q);
      }
      if (kind != "unix" && kind != "mem") {
        r.error = "bad bus spec '" + std::string(spec) +
                  "': unknown kind '" + std::string(kind) + "' (use an interface name, unix:NAME or mem:NAME)";
        return r;
      }
      if (!valid_bus_name(name)) {
        r.error = "bad bus spec '" + std::string(spec) +
                  "': NAME must be 1-64 characters of A-Z a-z 0-9 _ . -";
        return r;
      }
      if (kind == "mem") return open_mem_bus(name);
      UnixBusOptions opt;
      opt.shared = shared;
      return open_unix_bus(name, opt);
    }
    return open_socketcan_bus(spec);
  } catch (const std::exception& e) {
    r.bus.reset();
    r.error = std::string("cannot open bus: ") + e.what();
  } catch (...) {
    r.bus.reset();
    r.error = "cannot open bus: unknown error";
  }
  return r;
}

}  // namespace tether::can
