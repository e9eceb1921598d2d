// struct can_filter semantics as the kernel's CAN_RAW_FILTER applies them (net/can/af_can.c).
#include <gtest/gtest.h>

#include <vector>

#include "can/bus/bus.hpp"

namespace tether::can {
namespace {

constexpr canid_t sff(canid_t id) { return id; }
constexpr canid_t eff(canid_t id) { return id | CAN_EFF_FLAG; }

TEST(CanFilter, ExactSffMaskMatchesOnlyThatIdentifierBitsButBothFormats) {
  const can_filter f{0x123, CAN_SFF_MASK};
  EXPECT_TRUE(filter_matches(f, sff(0x123)));
  EXPECT_FALSE(filter_matches(f, sff(0x124)));
  // Without CAN_EFF_FLAG in the mask the frame format is not compared (kernel behaviour).
  EXPECT_TRUE(filter_matches(f, eff(0x123)));
  EXPECT_TRUE(filter_matches(f, sff(0x123) | CAN_RTR_FLAG));
}

TEST(CanFilter, EffAndRtrFlagsInMaskSelectFormatAndDataFrames) {
  const can_filter f{0x123, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG};
  EXPECT_TRUE(filter_matches(f, sff(0x123)));
  EXPECT_FALSE(filter_matches(f, eff(0x123)));
  EXPECT_FALSE(filter_matches(f, sff(0x123) | CAN_RTR_FLAG));
}

TEST(CanFilter, EffFilterMatchesOnlyThatExtendedIdentifier) {
  const can_filter f{eff(0x1234567), CAN_EFF_FLAG | CAN_EFF_MASK};
  EXPECT_TRUE(filter_matches(f, eff(0x1234567)));
  EXPECT_FALSE(filter_matches(f, eff(0x1234568)));
  EXPECT_FALSE(filter_matches(f, sff(0x567)));
}

TEST(CanFilter, SffFilterWithFullEffMaskIsReducedToSffBitsAsInKernel) {
  // can_rcv_list_find(): EFF flag in mask but not in id -> mask &= SFF_MASK|EFF|RTR.
  const can_filter f{0x123, CAN_EFF_FLAG | CAN_EFF_MASK};
  EXPECT_TRUE(filter_matches(f, sff(0x123)));
  EXPECT_FALSE(filter_matches(f, eff(0x123)));
  EXPECT_FALSE(filter_matches(f, eff(0x10000123)));
}

TEST(CanFilter, InvertedFilterMatchesEverythingElse) {
  const can_filter f{0x123 | CAN_INV_FILTER, CAN_SFF_MASK};
  EXPECT_FALSE(filter_matches(f, sff(0x123)));
  EXPECT_TRUE(filter_matches(f, sff(0x124)));
  EXPECT_TRUE(filter_matches(f, sff(0x000)));
}

TEST(CanFilter, RangeMaskMatchesBlock) {
  const can_filter f{0x100, 0x700};
  for (canid_t id = 0; id <= CAN_SFF_MASK; ++id)
    EXPECT_EQ(filter_matches(f, sff(id)), id >= 0x100 && id <= 0x1FF) << std::hex << id;
}

TEST(CanFilter, ZeroMaskMatchesAllAndEmptyListReceivesAll) {
  EXPECT_TRUE(filter_matches(can_filter{0, 0}, sff(0x7FF)));
  EXPECT_TRUE(filter_matches(can_filter{0, 0}, eff(0x1FFFFFFF)));
  EXPECT_TRUE(filters_match({}, sff(0x42)));
}

TEST(CanFilter, ListPassesWhenAnyFilterMatches) {
  const std::vector<can_filter> v{{0x100, CAN_SFF_MASK}, {0x200, CAN_SFF_MASK}};
  EXPECT_TRUE(filters_match(v, 0x100));
  EXPECT_TRUE(filters_match(v, 0x200));
  EXPECT_FALSE(filters_match(v, 0x300));
}

TEST(CanFilter, ErrorFrameFilterNeverMatchesDataFrames) {
  const can_filter f{0, CAN_ERR_FLAG | CAN_ERR_MASK};
  EXPECT_FALSE(filter_matches(f, sff(0x123)));
}

TEST(CanBusName, ValidNamesAndRejects) {
  EXPECT_TRUE(valid_bus_name("rig"));
  EXPECT_TRUE(valid_bus_name("rig-1.a_b"));
  EXPECT_FALSE(valid_bus_name(""));
  EXPECT_FALSE(valid_bus_name("."));
  EXPECT_FALSE(valid_bus_name(".."));
  EXPECT_FALSE(valid_bus_name("a/b"));
  EXPECT_FALSE(valid_bus_name("a b"));
  EXPECT_FALSE(valid_bus_name(std::string(65, 'a')));
}

}  // namespace
}  // namespace tether::can
