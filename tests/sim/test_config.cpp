// Config loading: TOML files and --set overrides over param_table(); every error class gives
// one line and leaves the Params untouched.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include "common/config.hpp"

namespace tether {
namespace {

namespace fs = std::filesystem;

bool same(const Params& a, const Params& b) {
  for (const auto& spec : param_table()) {
    if (spec.get(a) != spec.get(b)) return false;
  }
  return true;
}

void expect_one_line(const ConfigError& err) {
  EXPECT_FALSE(err.message.empty());
  EXPECT_EQ(err.message.find('\n'), std::string::npos) << err.message;
  for (char c : err.message) {
    const auto u = static_cast<unsigned char>(c);
    EXPECT_TRUE(u >= 0x20 && u != 0x7f) << "control character in: " << err.message;
  }
}

class TempFile {
 public:
  explicit TempFile(const std::string& text) {
    path_ = (fs::temp_directory_path() /
             ("tether_cfg_" + std::to_string(::getpid()) + "_" + std::to_string(counter_++) +
              ".toml"))
                .string();
    std::ofstream(path_) << text;
  }
  ~TempFile() { std::remove(path_.c_str()); }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  const std::string& path() const { return path_; }

 private:
  static inline int counter_ = 0;
  std::string path_;
};

TEST(ParseFiniteDouble, AcceptsDecimalNumbers) {
  double v = 0;
  ASSERT_TRUE(parse_finite_double("-14.08", v));
  EXPECT_DOUBLE_EQ(v, -14.08);
  ASSERT_TRUE(parse_finite_double(" 1.7e-4 ", v));
  EXPECT_DOUBLE_EQ(v, 1.7e-4);
  ASSERT_TRUE(parse_finite_double("+2", v));
  EXPECT_DOUBLE_EQ(v, 2.0);
  ASSERT_TRUE(parse_finite_double("5000", v));
  EXPECT_DOUBLE_EQ(v, 5000.0);
}

TEST(ParseFiniteDouble, RejectsJunkNanInfHexAndOverflow) {
  for (const char* bad : {"", " ", "abc", "1.0x", "1e", "nan", "NaN", "inf", "-inf", "0x10",
                          "1e999", "--1", "++1", "1,5", "1 2", "-", "."}) {
    double v = 42.0;
    EXPECT_FALSE(parse_finite_double(bad, v)) << "'" << bad << "'";
    EXPECT_EQ(v, 42.0) << "output must be untouched for '" << bad << "'";
  }
}

TEST(ParamSections, ListsEverySectionOnceInTableOrder) {
  const auto secs = param_sections();
  const std::vector<std::string_view> want{"orbit",  "tether",     "field",  "model", "actuator",
                                           "sensor", "controller", "safety", "plant",
                                           "estimator"};
  EXPECT_EQ(secs, want);
}

TEST(ApplySet, SetsEveryTableKeyToItsRangeEnds) {
  for (const auto& spec : param_table()) {
    for (double v : {spec.min, spec.max}) {
      Params p;
      ConfigError err;
      char buf[128];
      std::snprintf(buf, sizeof buf, "%s=%.17g", std::string(spec.key).c_str(), v);
      ASSERT_TRUE(apply_set(p, buf, err)) << buf << ": " << err.message;
      EXPECT_EQ(spec.get(p), v) << buf;
    }
  }
}

TEST(ApplySet, AllowsSpacesAroundEquals) {
  Params p;
  ConfigError err;
  ASSERT_TRUE(apply_set(p, "orbit.radius_m = 7.0e6", err)) << err.message;
  EXPECT_EQ(p.orbit.radius_m, 7.0e6);
}

struct BadSet {
  const char* assignment;
  const char* must_contain;
};

class ApplySetRejects : public ::testing::TestWithParam<BadSet> {};

TEST_P(ApplySetRejects, WithOneLineAndParamsUntouched) {
  Params p;
  const Params before = p;
  ConfigError err;
  EXPECT_FALSE(apply_set(p, GetParam().assignment, err));
  expect_one_line(err);
  EXPECT_NE(err.message.find(GetParam().must_contain), std::string::npos) << err.message;
  EXPECT_TRUE(same(p, before));
}

INSTANTIATE_TEST_SUITE_P(
    AllErrorClasses, ApplySetRejects,
    ::testing::Values(BadSet{"orbit.radius_m", "expected section.key=value"},
                      BadSet{"orbit.radius_m=", "missing value"},
                      BadSet{"orbit.radius=7e6", "unknown parameter 'orbit.radius'"},
                      BadSet{"orbit.radius=7e6", "did you mean orbit.radius_m"},
                      BadSet{"orbt.radius_m=7e6", "unknown section 'orbt'"},
                      BadSet{"radius_m=7e6", "not of the form section.key"},
                      BadSet{"tether.length_m=abc", "is not a finite number"},
                      BadSet{"tether.length_m=5km", "is not a finite number"},
                      BadSet{"tether.length_m=nan", "is not a finite number"},
                      BadSet{"tether.length_m=inf", "is not a finite number"},
                      BadSet{"tether.length_m=1e400", "is not a finite number"},
                      BadSet{"tether.length_m=-5", "out of range [10, 100000] m"},
                      BadSet{"orbit.eccentricity=0.9", "out of range"},
                      BadSet{"field.mu0_over_4pi_T_m_A=2e-7", "out of range"},
                      BadSet{"orbit.radius_m=7e6\nx", "is not a finite number"},
                      BadSet{"safety.stale_cycles=2.5", "safety.stale_cycles = 2.5 must be an integer"},
                      BadSet{"sensor.seed=1.5", "sensor.seed = 1.5 must be an integer"},
                      BadSet{"safety.recover_cycles=0", "out of range [1, 100000] cycles"}));

TEST(ApplySet, ErrorMessageNeverContainsControlCharacters) {
  Params p;
  ConfigError err;
  EXPECT_FALSE(apply_set(p, "orbit.radius_m=\x01\x02\n\r", err));
  for (char c : err.message) EXPECT_GE(static_cast<unsigned char>(c), 0x20) << err.message;
}

TEST(ApplyConfigText, AppliesSectionsIntegersAndFloats) {
  Params p;
  ConfigError err;
  ASSERT_TRUE(apply_config_text(p,
                                "[orbit]\nradius_m = 7.0e6\neccentricity = 0.01\n"
                                "[tether]\nlength_m = 10000   # integer\n"
                                "[controller]\nwn_rad_s = 1e-3\nzeta = 2\n",
                                "t.toml", err))
      << err.message;
  EXPECT_EQ(p.orbit.radius_m, 7.0e6);
  EXPECT_EQ(p.orbit.eccentricity, 0.01);
  EXPECT_EQ(p.tether.length_m, 10000.0);
  EXPECT_EQ(p.controller.wn_rad_s, 1e-3);
  EXPECT_EQ(p.controller.zeta, 2.0);
  EXPECT_EQ(p.tether.area_m2, Params{}.tether.area_m2) << "untouched keys keep defaults";
}

TEST(ApplyConfigText, IntegerParametersTakeWholeIntegersAndFloats) {
  Params p;
  ConfigError err;
  ASSERT_TRUE(apply_config_text(p, "[safety]\nstale_cycles = 7\nrecover_cycles = 12.0\n"
                                   "[sensor]\nseed = 4000000000\n",
                                "t.toml", err))
      << err.message;
  EXPECT_EQ(p.safety.stale_cycles, 7u);
  EXPECT_EQ(p.safety.recover_cycles, 12u);
  EXPECT_EQ(p.sensor.seed, 4.0e9);
}

TEST(ApplySet, IntegerParametersTakeWholeNumbersInAnyNotation) {
  Params p;
  ConfigError err;
  ASSERT_TRUE(apply_set(p, "safety.time_jump_cycles=4.0", err)) << err.message;
  ASSERT_TRUE(apply_set(p, "safety.jump_check_max_cycles=1e3", err)) << err.message;
  EXPECT_EQ(p.safety.time_jump_cycles, 4u);
  EXPECT_EQ(p.safety.jump_check_max_cycles, 1000u);
}

TEST(ApplyConfigText, EmptyFileChangesNothing) {
  Params p;
  ConfigError err;
  ASSERT_TRUE(apply_config_text(p, "# nothing\n", "t.toml", err)) << err.message;
  EXPECT_TRUE(same(p, Params{}));
}

struct BadToml {
  const char* text;
  const char* must_contain;
};

class ApplyConfigRejects : public ::testing::TestWithParam<BadToml> {};

TEST_P(ApplyConfigRejects, WithOneLineLocationAndParamsUntouched) {
  Params p;
  const Params before = p;
  ConfigError err;
  EXPECT_FALSE(apply_config_text(p, GetParam().text, "bad.toml", err));
  expect_one_line(err);
  EXPECT_EQ(err.message.rfind("bad.toml:", 0), 0U) << "names the file: " << err.message;
  EXPECT_NE(err.message.find(GetParam().must_contain), std::string::npos) << err.message;
  EXPECT_TRUE(same(p, before)) << "a rejected file must not half-apply";
}

INSTANTIATE_TEST_SUITE_P(
    AllErrorClasses, ApplyConfigRejects,
    ::testing::Values(
        BadToml{"[orbit\nradius_m = 1", "TOML syntax error"},
        BadToml{"[orbit]\nradius_m = \n", "TOML syntax error"},
        BadToml{"[orbit]\nradius_m = 7e6\nradius_m = 8e6\n", "TOML syntax error"},
        BadToml{"[orbit]\nradius_m = 7e6\n[orbit]\n", "TOML syntax error"},
        BadToml{"radius_m = 7e6\n", "outside any section"},
        BadToml{"[orbits]\nradius_m = 7e6\n", "unknown section [orbits]"},
        BadToml{"[\"or\\u0001bit\"]\nradius_m = 7e6\n", "unknown section [or?bit]"},
        BadToml{"[orbit]\n\"radius\\u001b_m\" = 7e6\n", "unknown parameter 'orbit.radius?_m'"},
        BadToml{"[orbit]\nradius = 7e6\n", "unknown parameter 'orbit.radius'"},
        BadToml{"[orbit]\nradius_m = \"7e6\"\n", "must be a number, got a string"},
        BadToml{"[orbit]\nradius_m = true\n", "must be a number, got a boolean"},
        BadToml{"[orbit]\nradius_m = [7e6]\n", "must be a number, got an array"},
        BadToml{"[orbit.sub]\nradius_m = 7e6\n", "unknown parameter 'orbit.sub'"},
        BadToml{"[orbit]\nradius_m = nan\n", "not finite"},
        BadToml{"[orbit]\nradius_m = inf\n", "not finite"},
        BadToml{"[orbit]\nradius_m = 1.0\n", "out of range"},
        BadToml{"[safety]\nstale_cycles = 2.5\n", "safety.stale_cycles = 2.5 must be an integer"},
        BadToml{"[safety]\nactuator_mismatch_cycles = 1e-3\n", "must be an integer"},
        // a good key before the bad one must not be applied either
        BadToml{"[tether]\nlength_m = 9000\n[orbit]\nradius_m = -1\n", "out of range"}));

TEST(ApplyConfigText, ErrorNamesLineOfBadValue) {
  Params p;
  ConfigError err;
  EXPECT_FALSE(apply_config_text(p, "[orbit]\n\n\nradius_m = 1.0\n", "f.toml", err));
  EXPECT_EQ(err.message.rfind("f.toml:4:", 0), 0U) << err.message;
}

TEST(ApplyConfigFile, ReadsARealFile) {
  TempFile f("[tether]\nlength_m = 20000.0\n");
  Params p;
  ConfigError err;
  ASSERT_TRUE(apply_config_file(p, f.path(), err)) << err.message;
  EXPECT_EQ(p.tether.length_m, 20000.0);
}

TEST(ApplyConfigFile, MissingFileIsAnError) {
  Params p;
  ConfigError err;
  EXPECT_FALSE(apply_config_file(p, "/nonexistent/dir/x.toml", err));
  expect_one_line(err);
  EXPECT_NE(err.message.find("cannot read config file"), std::string::npos) << err.message;
  EXPECT_NE(err.message.find("No such file"), std::string::npos) << err.message;
}

TEST(ApplyConfigFile, DirectoryIsAnError) {
  Params p;
  ConfigError err;
  EXPECT_FALSE(apply_config_file(p, fs::temp_directory_path().string(), err));
  expect_one_line(err);
}

TEST(ApplyConfigFile, BinaryGarbageIsAnErrorNotACrash) {
  TempFile f(std::string("\xff\xfe\x00\x01[orbit]\x80\n", 11));
  Params p;
  ConfigError err;
  EXPECT_FALSE(apply_config_file(p, f.path(), err));
  expect_one_line(err);
}

// Robustness: arbitrary text never throws, and a rejection is one line and changes nothing.
TEST(ConfigRobustness, RandomTextNeverThrowsAndRejectsCleanly) {
  std::uint32_t state = 12345;
  const auto next = [&] {
    state = state * 1664525U + 1013904223U;
    return state >> 24;
  };
  const std::string alphabet = "[]=.\"'#\n \t0123456789eE+-_abcdefghijklmnopqrstuvwxyz{},\x01\xff";
  int accepted = 0;
  for (int round = 0; round < 3000; ++round) {
    std::string text;
    const std::uint32_t len = next() % 60;
    if (round % 3 == 0) text = "[orbit]\nradius_m = ";  // bias some inputs towards valid ones
    for (std::uint32_t i = 0; i < len; ++i) text += alphabet[next() % alphabet.size()];
    Params p;
    ConfigError err;
    bool ok = false;
    EXPECT_NO_THROW(ok = apply_config_text(p, text, "r.toml", err));
    if (ok) {
      ++accepted;
      ConfigError verr;
      for (const auto& spec : param_table()) {
        EXPECT_TRUE(check_param_value(spec, spec.get(p), "x", verr)) << text;
      }
    } else {
      expect_one_line(err);
      EXPECT_TRUE(same(p, Params{})) << text;
    }
    Params q;
    ConfigError serr;
    EXPECT_NO_THROW(ok = apply_set(q, "orbit." + text, serr));
    if (!ok) {
      expect_one_line(serr);
      EXPECT_TRUE(same(q, Params{}));
    }
  }
  EXPECT_GT(accepted, 0) << "some random inputs are valid (e.g. comments, empty text)";
}

TEST(Validate, DefaultsAreValid) {
  ConfigError err;
  EXPECT_TRUE(validate(Params{}, err)) << err.message;
}

TEST(Validate, RejectsPerigeeInsideTheAtmosphere) {
  Params p;
  ConfigError err;
  ASSERT_TRUE(apply_set(p, "orbit.eccentricity=0.2", err));  // 7671 km * 0.8 = 6137 km
  EXPECT_FALSE(validate(p, err));
  expect_one_line(err);
  EXPECT_NE(err.message.find("perigee"), std::string::npos) << err.message;
}

TEST(Validate, RejectsTetherTooLongForTheExpansion) {
  Params p;
  p.tether.length_m = 5.0e4;  // L/r = 0.0065
  ConfigError err;
  EXPECT_TRUE(validate(p, err)) << err.message;
  p.tether.length_m = 1.0e5;  // L/r = 0.013 > kMaxLengthOverRadius: inside the table range
  EXPECT_FALSE(validate(p, err));
  expect_one_line(err);
  EXPECT_NE(err.message.find("L/r << 1"), std::string::npos) << err.message;
}

TEST(Validate, AppliesTheGeometricLimitsToTheControllersModelToo) {
  Params p;
  ConfigError err;
  ASSERT_TRUE(apply_set(p, "model.orbit_eccentricity=0.2", err));
  EXPECT_FALSE(validate(p, err));
  expect_one_line(err);
  EXPECT_NE(err.message.find("model.orbit_radius_m * (1 - model.orbit_eccentricity)"),
            std::string::npos)
      << err.message;
  p = Params{};
  p.model.tether.length_m = 1.0e5;
  EXPECT_FALSE(validate(p, err));
  EXPECT_NE(err.message.find("model.tether_length_m"), std::string::npos) << err.message;
}

TEST(ModelSection, ATomlModelSectionAndSetReachOnlyTheModel) {
  Params p;
  ConfigError err;
  ASSERT_TRUE(apply_config_text(p, "[model]\ntether_length_m = 5500\n", "m.toml", err))
      << err.message;
  EXPECT_EQ(p.model.tether.length_m, 5500.0);
  EXPECT_EQ(p.tether.length_m, 5000.0);
  ASSERT_TRUE(apply_set(p, "tether.resistivity_ohm_m=3.288e-8", err)) << err.message;
  EXPECT_EQ(p.tether.resistivity_ohm_m, 3.288e-8);
  EXPECT_EQ(p.model.tether.resistivity_ohm_m, 27.4e-9);
  EXPECT_TRUE(validate(p, err)) << err.message;
}

TEST(Validate, RejectsValuesSetInCodeOutsideTheTable) {
  Params p;
  p.tether.area_m2 = std::nan("");
  ConfigError err;
  EXPECT_FALSE(validate(p, err));
  EXPECT_NE(err.message.find("tether.area_m2 is not finite"), std::string::npos) << err.message;
  p = Params{};
  p.actuator.res_u_max_ohm = 0.0;
  EXPECT_FALSE(validate(p, err));
  EXPECT_NE(err.message.find("actuator.res_u_max_ohm"), std::string::npos) << err.message;
}

TEST(Validate, RejectsFractionalSeed) {
  Params p;
  p.sensor.seed = 1.5;
  ConfigError err;
  EXPECT_FALSE(validate(p, err));
  EXPECT_NE(err.message.find("sensor.seed"), std::string::npos) << err.message;
  EXPECT_NE(err.message.find("must be an integer"), std::string::npos) << err.message;
}

TEST(CheckParamValue, TheKindDecidesWhetherAFractionIsAllowed) {
  const ParamSpec* cycles = find_param("safety.recover_cycles");
  const ParamSpec* real = find_param("safety.jump_tol_rad");
  ASSERT_NE(cycles, nullptr);
  ASSERT_NE(real, nullptr);
  ConfigError err;
  EXPECT_TRUE(check_param_value(*cycles, 3.0, "x", err)) << err.message;
  EXPECT_FALSE(check_param_value(*cycles, 3.5, "x", err));
  expect_one_line(err);
  EXPECT_EQ(err.message, "x: safety.recover_cycles = 3.5 must be an integer");
  EXPECT_FALSE(check_param_value(*cycles, 3.0000001, "x", err));
  EXPECT_NE(err.message.find("3.0000001"), std::string::npos) << "the value as given: " << err.message;
  EXPECT_TRUE(check_param_value(*real, 0.5, "x", err)) << err.message;
}

TEST(ConfigOrder, LaterSetWinsOverEarlierSetAndFile) {
  Params p;
  ConfigError err;
  ASSERT_TRUE(apply_config_text(p, "[tether]\nlength_m = 6000\n", "t.toml", err));
  ASSERT_TRUE(apply_set(p, "tether.length_m=7000", err));
  ASSERT_TRUE(apply_set(p, "tether.length_m=8000", err));
  EXPECT_EQ(p.tether.length_m, 8000.0);
}

}  // namespace
}  // namespace tether
