// JsonWriter: valid JSON, escaping, non-finite numbers as null.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "sim/json.hpp"
#include "tests/sim/mini_json.hpp"

namespace tether::sim {
namespace {

TEST(JsonWriter, WritesNestedObjectsAndArrays) {
  JsonWriter j;
  j.begin_object().field("a", 1.5).field("b", true).key("c").begin_array().value(1.0).value(2.0);
  j.begin_array().end_array().end_array().key("d").begin_object().end_object().end_object();
  EXPECT_EQ(j.str(), R"({"a":1.5,"b":true,"c":[1,2,[]],"d":{}})");
  const auto v = testjson::parse(j.str());
  EXPECT_DOUBLE_EQ(v.at("a").num(), 1.5);
}

TEST(JsonWriter, NonFiniteNumbersBecomeNull) {
  JsonWriter j;
  j.begin_object().field("nan", std::nan("")).field("inf", std::numeric_limits<double>::infinity());
  j.field("neg_zero", -0.0).end_object();
  EXPECT_EQ(j.str(), R"({"nan":null,"inf":null,"neg_zero":0})");
}

TEST(JsonWriter, EscapesStrings) {
  JsonWriter j;
  j.begin_object().field("s", "a\"b\\c\nd\x01").end_object();
  EXPECT_EQ(j.str(), "{\"s\":\"a\\\"b\\\\c\\nd\\u0001\"}");
  EXPECT_EQ(testjson::parse(j.str()).at("s").s, "a\"b\\c\nd?");
}

TEST(JsonWriter, KeepsFullPrecisionForContractNumbers) {
  JsonWriter j;
  j.begin_object().field("x", -165.940001973).field("y", 1.7e-4).end_object();
  const auto v = testjson::parse(j.str());
  EXPECT_DOUBLE_EQ(v.at("x").num(), -165.940001973);
  EXPECT_DOUBLE_EQ(v.at("y").num(), 1.7e-4);
}

}  // namespace
}  // namespace tether::sim
