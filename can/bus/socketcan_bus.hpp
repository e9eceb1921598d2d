#pragma once
// SocketCAN CAN_RAW backend for any CAN interface (vcan0, can0, ...).
//
//  * CAN_RAW socket bound to the interface; send() uses MSG_DONTWAIT (never blocks),
//    receive() waits with detail::TimedReceiver (blocking recvmsg under SO_RCVTIMEO / ppoll).
//  * Receive timestamps: kernel SO_TIMESTAMPNS (CLOCK_REALTIME).
//  * Error frames subscribed with CAN_RAW_ERR_FILTER = CAN_ERR_MASK: always counted and folded
//    into controller_state() (bus-off, error-passive, warning, controller problems), returned
//    by receive() only after set_receive_error_frames(true).
//  * Kernel receive-queue overflows are read from SO_RXQ_OVFL into rx_dropped.
//  * A full transmit queue (ENOBUFS / EAGAIN) is BusStatus::TxQueueFull, counted.
//  * CAN_RAW_RECV_OWN_MSGS is off: our own frames never come back to us (vcan and real
//    controllers still deliver them to the other sockets on the interface).
//  * An interface that goes down (ENETDOWN, e.g. `ip link set vcan0 down`) is BusStatus::Error,
//    transient: receive() reports it once and the socket receives again when the interface is
//    up; sends fail (Error) while it is down. An interface that disappears (ENODEV) is Closed.
//  * A kernel without CAN, or a missing interface, gives a one-line error naming
//    scripts/setup-vcan.sh and the unix:NAME fallback.
#include <string_view>

#include "can/bus/bus.hpp"

namespace tether::can {
OpenResult open_socketcan_bus(std::string_view ifname);
}
