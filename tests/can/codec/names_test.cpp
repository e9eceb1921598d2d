// The printed names of the wire enumerations (messages.hpp): one distinct name per value, the
// fault-kind table in kind order, and the DBC's value descriptions are those names.
#include <gtest/gtest.h>

#include <set>
#include <string>
#include <string_view>

#include "can/codec/dbc.hpp"
#include "can/codec/messages.hpp"

namespace tether::can {
namespace {

// Names of every raw value 0..limit-1 that is in the enumeration; fails on a repeated name.
template <class E> std::set<std::string> distinct_names(unsigned limit, unsigned expected_values) {
  std::set<std::string> names;
  unsigned named = 0;
  for (unsigned raw = 0; raw < limit; ++raw) {
    const char* n = to_string(static_cast<E>(raw));
    if (n == nullptr) continue;
    ++named;
    EXPECT_FALSE(std::string_view(n).empty()) << raw;
    EXPECT_TRUE(names.insert(n).second) << "name '" << n << "' given twice";
  }
  EXPECT_EQ(named, expected_values);
  return names;
}

TEST(WireNames, EveryControllerModeHasADistinctName) {
  const auto names = distinct_names<ControllerMode>(16, 5);  // more values than the 3-bit signal carries
  EXPECT_EQ(names, (std::set<std::string>{"boot", "standby", "hold", "maneuver", "safe"}));
  EXPECT_STREQ(to_string(ControllerMode::Boot), "boot");
  EXPECT_STREQ(to_string(ControllerMode::Safe), "safe");
  EXPECT_EQ(to_string(static_cast<ControllerMode>(5)), nullptr);  // a wire value passed through
}

TEST(WireNames, EverySaturationCodeHasADistinctName) {
  const auto names = distinct_names<SaturationCode>(4, 4);  // the signal carries 2 bits
  EXPECT_EQ(names, (std::set<std::string>{"none", "low", "high", "open_circuit"}));
}

TEST(WireNames, FaultKindTableIsInKindOrderWithDistinctNames) {
  std::set<std::string> names;
  std::size_t i = 0;
  for (const FaultKindInfo& k : kFaultKinds) {
    EXPECT_EQ(static_cast<std::size_t>(k.kind), i) << k.name;
    EXPECT_STREQ(to_string(k.kind), k.name);
    EXPECT_TRUE(names.insert(k.name).second) << "fault kind name '" << k.name << "' given twice";
    const std::string_view unit = k.unit;
    EXPECT_TRUE(unit == "rad" || unit == "rad/s" || unit == "ohm" || unit.empty()) << k.name << ": " << unit;
    EXPECT_FALSE(std::string_view(k.what).empty()) << k.name;
    ++i;
  }
  EXPECT_EQ(i, kFaultKindMax + 1u);
  EXPECT_EQ(to_string(static_cast<FaultKind>(kFaultKindMax + 1)), nullptr);
}

// Every lookup (by kind, by tether-fault's name, by wire byte, whether it takes a value) finds
// the table's own entry; nothing outside the table is found.
TEST(WireNames, FaultKindLookupsAllFindTheTablesEntry) {
  for (const FaultKindInfo& k : kFaultKinds) {
    EXPECT_EQ(fault_kind_info(k.kind), &k) << k.name;
    EXPECT_EQ(fault_kind_named(k.name), &k) << k.name;
    EXPECT_EQ(fault_kind_from_wire_byte(static_cast<uint8_t>(k.kind)), &k) << k.name;
    EXPECT_EQ(fault_takes_value(k.kind), !std::string_view(k.unit).empty()) << k.name;
    EXPECT_EQ(k.takes_value(), fault_takes_value(k.kind)) << k.name;
  }
  EXPECT_TRUE(fault_takes_value(FaultKind::SensorStuckAt));
  EXPECT_TRUE(fault_takes_value(FaultKind::ActuatorStuckAt));
  EXPECT_FALSE(fault_takes_value(FaultKind::SensorDropout));
  EXPECT_FALSE(fault_takes_value(FaultKind::All));
  for (const char* bad : {"", "Stuck", "stuck ", "res", "wobble"}) EXPECT_EQ(fault_kind_named(bad), nullptr) << bad;
  EXPECT_EQ(fault_kind_from_wire_byte(kFaultKindMax + 1), nullptr);
  EXPECT_EQ(fault_kind_from_wire_byte(255), nullptr);
  EXPECT_EQ(fault_kind_info(static_cast<FaultKind>(255)), nullptr);
  EXPECT_FALSE(fault_takes_value(static_cast<FaultKind>(255)));
}

TEST(WireNames, DbcValueDescriptionsAreThePrintedNames) {
  const std::string dbc = make_dbc();
  EXPECT_NE(dbc.find("VAL_ 768 mode 0 \"boot\" 1 \"standby\" 2 \"hold\" 3 \"maneuver\" 4 \"safe\" ;"), std::string::npos);
  EXPECT_NE(dbc.find("VAL_ 768 saturation 0 \"none\" 1 \"low\" 2 \"high\" 3 \"open_circuit\" ;"), std::string::npos);
  std::string faults = "VAL_ 528 fault_kind";
  for (const FaultKindInfo& k : kFaultKinds) {  // appended piece by piece (GCC 12 -Wrestrict)
    faults.append(" ").append(std::to_string(static_cast<unsigned>(k.kind))).append(" \"");
    faults.append(k.name).append("\"");
  }
  EXPECT_NE(dbc.find(faults + " ;"), std::string::npos) << faults;
}

}  // namespace
}  // namespace tether::can
