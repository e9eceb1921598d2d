// common/round_trip: the "%.17g" text of a double, which parses back to the same bits (the
// programs' fault specs, plant arguments and parameter files are written with it).
#include "common/round_trip.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

namespace tether {
namespace {

TEST(RoundTrip, IsPrintfsSeventeenDigitsNotTheShortestForm) {
  EXPECT_EQ(round_trip_text(0.1), "0.10000000000000001");
  EXPECT_EQ(round_trip_text(600.0), "600");
  EXPECT_EQ(round_trip_text(-82.82), "-82.819999999999993");
  EXPECT_EQ(round_trip_text(1e-7), "9.9999999999999995e-08");
  EXPECT_EQ(round_trip_text(0.0), "0");
  EXPECT_EQ(round_trip_text(-0.0), "-0");
}

TEST(RoundTrip, ParsesBackBitForBitAtTheExtremes) {
  for (double v : {0.1, -82.82, 1.0 / 3.0, 6.87e7, 1e-300, -std::numeric_limits<double>::max(),
                   std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::min(),
                   -1.0000000000000002}) {
    const std::string t = round_trip_text(v);
    const double back = std::strtod(t.c_str(), nullptr);
    EXPECT_EQ(std::memcmp(&back, &v, sizeof v), 0) << t;
  }
  EXPECT_EQ(round_trip_text(-std::numeric_limits<double>::max()), "-1.7976931348623157e+308");
  EXPECT_EQ(round_trip_text(std::numeric_limits<double>::denorm_min()), "4.9406564584124654e-324");
}

}  // namespace
}  // namespace tether
