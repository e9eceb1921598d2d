#include "common/json.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

namespace tether {
namespace {

TEST(Json, KeysKeepInsertionOrderOnOneLine) {
  Json j;
  j["zeta"] = 1;
  j["alpha"] = "a";
  j["nested"] = {{"b", true}, {"a", nullptr}};
  EXPECT_EQ(json_line(j), R"({"zeta":1,"alpha":"a","nested":{"b":true,"a":null}})");
}

TEST(Json, NonFiniteNumbersBecomeNull) {
  Json j;
  j["nan"] = std::nan("");
  j["inf"] = INFINITY;
  j["x"] = 14.54;
  EXPECT_EQ(json_line(j), R"({"nan":null,"inf":null,"x":14.54})");
}

TEST(Json, NumbersKeepEveryDigitAndIntegersStayIntegers) {
  Json j;
  j["x"] = -165.940001973;
  j["y"] = 1.7e-4;
  j["third"] = 1.0 / 3.0;
  j["steps"] = 90000L;
  const Json back = Json::parse(json_line(j));
  EXPECT_EQ(back["x"].get<double>(), -165.940001973);
  EXPECT_EQ(back["y"].get<double>(), 1.7e-4);
  EXPECT_EQ(back["third"].get<double>(), 1.0 / 3.0);
  EXPECT_NE(json_line(j).find("\"steps\":90000}"), std::string::npos) << json_line(j);
}

TEST(Json, ControlCharactersAreEscapedAndInvalidUtf8Replaced) {
  Json j;
  j["s"] = std::string("a\"b\n\x01") + "\xff";
  const std::string line = json_line(j);
  EXPECT_EQ(line.find('\n'), std::string::npos);
  EXPECT_NE(line.find("\\u0001"), std::string::npos);
  EXPECT_NE(line.find("\\\""), std::string::npos);
  EXPECT_EQ(Json::parse(line)["s"].get<std::string>().substr(0, 3), "a\"b");
}

TEST(Json, WriteJsonLineReportsAFullDevice) {
  std::FILE* f = std::fopen("/dev/full", "w");
  ASSERT_NE(f, nullptr);
  EXPECT_FALSE(write_json_line(f, Json{{"a", 1}}));
  std::fclose(f);
}

TEST(Json, WriteJsonFileFailsWithAReason) {
  std::string err;
  EXPECT_FALSE(write_json_file("/nonexistent-dir/x.json", Json{{"a", 1}}, err));
  EXPECT_NE(err.find("/nonexistent-dir/x.json"), std::string::npos);
  err.clear();
  EXPECT_FALSE(write_json_file("/dev/full", Json{{"a", 1}}, err));
  EXPECT_FALSE(err.empty());
}

TEST(Json, WriteJsonFileRoundTrips) {
  const std::string path = ::testing::TempDir() + "json_test_roundtrip.json";
  std::string err;
  ASSERT_TRUE(write_json_file(path, Json{{"settle_time_h", 14.54}, {"ok", true}}, err)) << err;
  std::FILE* f = std::fopen(path.c_str(), "r");
  ASSERT_NE(f, nullptr);
  char buf[256] = {};
  const size_t n = std::fread(buf, 1, sizeof buf - 1, f);
  std::fclose(f);
  std::remove(path.c_str());
  const Json back = Json::parse(std::string(buf, n));
  EXPECT_DOUBLE_EQ(back["settle_time_h"].get<double>(), 14.54);
  EXPECT_TRUE(back["ok"].get<bool>());
}

}  // namespace
}  // namespace tether
