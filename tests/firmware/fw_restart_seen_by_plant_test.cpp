// Interoperation of the controller's heartbeat (FwNode::send_heartbeat, as tether-fw sends it:
// BootUp, then Operational at once, then 1 Hz) with the plant's restart detection
// (PlantNode, controller_restarts_seen): a restarted controller starts its E2E alive counter
// afresh, so its BootUp frame can look repeated or out of sequence to the plant; the restart
// must be seen whatever counter the first controller had reached, even when it was killed
// within its first wall second (uptime 0 both times, the campaign's lockstep restart-fw).
#include <gtest/gtest.h>

#include <atomic>
#include <memory>
#include <string>

#include "can/bus/bus.hpp"
#include "firmware/fw_node.hpp"
#include "plant/plant_node.hpp"

namespace tether::fw {
namespace {

std::string unique_bus() {
  static std::atomic<int> n{0};
  return "mem:fwrestart" + std::to_string(n.fetch_add(1));
}

struct Pair {
  std::string name = unique_bus();
  std::unique_ptr<can::Bus> plant_bus, fw_bus;
  plant::PlantNode plant{Params{}, [] {
                           plant::NodeConfig c;
                           c.lockstep = true;
                           c.from_rad = -1.0;
                           return c;
                         }()};
  Pair() {
    auto a = can::open_bus(name);
    auto b = can::open_bus(name);
    EXPECT_TRUE(a.bus && b.bus) << a.error << b.error;
    plant_bus = std::move(a.bus);
    fw_bus = std::move(b.bus);
    plant.tick(0);
  }
  // Deliver everything on the plant's side of the bus to the PlantNode.
  void pump(int64_t now_ns) {
    can::RxFrame rx{};
    while (plant_bus->receive(rx, 0) == can::BusStatus::Ok) plant.on_frame(rx.frame, now_ns);
  }
};

// Sends the node's outbox on the controller's side of the bus, as tether-fw's pump does.
void flush(FwNode& fw, can::Bus& bus) {
  for (const ::can_frame& f : fw.outbox()) ASSERT_EQ(bus.send(f), can::BusStatus::Ok);
  fw.clear_outbox();
}

// tether-fw's heartbeat sequence: BootUp, Operational at once, then one per second.
void boot_and_beat(FwNode& fw, can::Bus& bus, int beats_after_boot, uint32_t uptime_s) {
  ASSERT_TRUE(fw.send_heartbeat(can::NodeState::BootUp, 0));
  flush(fw, bus);
  for (int i = 0; i < beats_after_boot; ++i) {
    ASSERT_TRUE(fw.send_heartbeat(can::NodeState::Operational, uptime_s));
    flush(fw, bus);
  }
}

TEST(FwRestartSeenByPlant, EveryAliveCounterPhaseOfTheKilledControllerIsSeen) {
  for (int beats = 1; beats <= 20; ++beats) {
    Pair p;
    {
      FwNode first(NodeConfig{}, 0);
      boot_and_beat(first, *p.fw_bus, beats, 0);  // killed within its first wall second
      p.pump(1);
    }
    ASSERT_EQ(p.plant.controller().restarts_seen, 0u) << beats;
    FwNode second(NodeConfig{}, 0);  // fresh E2E sender state
    boot_and_beat(second, *p.fw_bus, 2, 0);
    p.pump(2);
    EXPECT_EQ(p.plant.controller().restarts_seen, 1u) << "first controller sent " << beats + 1
                                                       << " heartbeats";
  }
}

TEST(FwRestartSeenByPlant, OperationalHeartbeatsOfOneControllerAreNoRestart) {
  Pair p;
  FwNode fw(NodeConfig{}, 0);
  ASSERT_TRUE(fw.send_heartbeat(can::NodeState::BootUp, 0));
  flush(fw, *p.fw_bus);
  for (uint32_t up = 0; up < 40; ++up) {
    ASSERT_TRUE(fw.send_heartbeat(can::NodeState::Operational, up));
    flush(fw, *p.fw_bus);
  }
  p.pump(1);
  EXPECT_EQ(p.plant.controller().restarts_seen, 0u);
  EXPECT_EQ(p.plant.controller().heartbeat_resyncs, 0u);
  EXPECT_EQ(p.plant.controller().uptime_s, 39u);
}

TEST(FwRestartSeenByPlant, UptimeGoingBackIsARestart) {
  Pair p;
  {
    FwNode first(NodeConfig{}, 0);
    boot_and_beat(first, *p.fw_bus, 3, 7);
    p.pump(1);
  }
  FwNode second(NodeConfig{}, 0);
  ASSERT_TRUE(second.send_heartbeat(can::NodeState::Operational, 0));  // BootUp frame lost
  flush(second, *p.fw_bus);
  p.pump(2);
  EXPECT_EQ(p.plant.controller().restarts_seen, 1u);
}

}  // namespace
}  // namespace tether::fw
