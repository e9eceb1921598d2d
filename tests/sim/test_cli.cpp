// Runs the real tether-sim binary (path from the TETHER_SIM_PATH compile definition):
//  - table of malformed arguments and config files: exactly one stderr line starting
//    "tether-sim: error: ", the documented exit code, nothing half-printed;
//  - good runs: the JSON contract keys scripts read, with the paper's reference numbers;
//  - CSV files: the header names with units and rows that parse.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

extern char** environ;

namespace tether {
namespace {

namespace fs = std::filesystem;
using Value = nlohmann::json;

const fs::path& work_dir() {
  static const fs::path dir = [] {
    fs::path d = fs::temp_directory_path() / ("tether_sim_cli_" + std::to_string(::getpid()));
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

// Removes the scratch directory when the test program ends.
class ScratchCleanup : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(work_dir(), ec);
  }
};
[[maybe_unused]] ::testing::Environment* const kCleanup =
    ::testing::AddGlobalTestEnvironment(new ScratchCleanup);

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string write_file(const std::string& name, const std::string& text) {
  const fs::path p = work_dir() / name;
  std::ofstream(p, std::ios::binary) << text;
  return p.string();
}

struct SimRun {
  int rc = -1;
  std::string out, err;
};

SimRun run_sim(const std::vector<std::string>& args, const std::string& stdout_path = "") {
  static int counter = 0;
  const int k = counter++;
  const fs::path out_p = stdout_path.empty() ? work_dir() / ("out" + std::to_string(k)) : fs::path(stdout_path);
  const fs::path err_p = work_dir() / ("err" + std::to_string(k));
  std::vector<std::string> argv_s{TETHER_SIM_PATH};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, out_p.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, err_p.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  SimRun r;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) {
    ADD_FAILURE() << "cannot start " << TETHER_SIM_PATH << ": " << std::strerror(rc);
    return r;
  }
  int status = 0;
  waitpid(pid, &status, 0);
  if (WIFEXITED(status)) {
    r.rc = WEXITSTATUS(status);
  } else {
    r.rc = 1000 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);  // crash: never expected
  }
  if (stdout_path.empty()) r.out = slurp(out_p);
  r.err = slurp(err_p);
  return r;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& a : v) s += (s.empty() ? "" : " ") + a;
  return s;
}

// ----- errors ----------------------------------------------------------------------------

struct ErrorCase {
  const char* name;
  std::vector<std::string> args;
  int rc;
  const char* must_contain;
};

std::ostream& operator<<(std::ostream& os, const ErrorCase& c) { return os << c.name; }

// Config files for the error table, written when a test uses them ("@name" in args).
const std::map<std::string, std::string>& bad_configs() {
  static const std::map<std::string, std::string> files{
      {"bad_syntax", "[orbit\nradius_m = 7e6\n"},
      {"unknown_section", "[orbits]\nradius_m = 7e6\n"},
      {"unknown_key", "[tether]\nlenght_m = 5000\n"},
      {"string_value", "[tether]\nlength_m = \"5 km\"\n"},
      {"out_of_range", "[orbit]\neccentricity = 0.9\n"},
      {"nan_value", "[tether]\narea_m2 = nan\n"},
      {"top_level", "length_m = 5000\n"},
      {"low_perigee", "[orbit]\neccentricity = 0.3\n"},
  };
  return files;
}

std::vector<std::string> resolve_files(std::vector<std::string> args) {
  for (auto& a : args) {
    if (!a.empty() && a[0] == '@') a = write_file(a.substr(1) + ".toml", bad_configs().at(a.substr(1)));
  }
  return args;
}

class CliErrors : public ::testing::TestWithParam<ErrorCase> {};

TEST_P(CliErrors, EndWithOneErrorLineAndTheDocumentedExitCode) {
  const ErrorCase& c = GetParam();
  const SimRun r = run_sim(resolve_files(c.args));
  EXPECT_EQ(r.rc, c.rc) << join(c.args) << "\nstderr: " << r.err;
  ASSERT_FALSE(r.err.empty()) << join(c.args);
  EXPECT_EQ(r.err.rfind("tether-sim: error: ", 0), 0U) << r.err;
  EXPECT_EQ(r.err.back(), '\n') << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "exactly one line: " << r.err;
  EXPECT_NE(r.err.find(c.must_contain), std::string::npos) << r.err;
}

INSTANTIATE_TEST_SUITE_P(
    Table, CliErrors,
    ::testing::Values(
        ErrorCase{"no_subcommand", {}, 2, "subcommand is required"},
        ErrorCase{"unknown_subcommand", {"equilibrium"}, 2, "unknown subcommand 'equilibrium'"},
        ErrorCase{"unknown_option", {"equilibria", "--res-u", "5", "--bogus"}, 2, "--bogus"},
        ErrorCase{"stray_positional", {"equilibria", "--res-u", "5", "extra"}, 2, "extra"},
        ErrorCase{"missing_required", {"equilibria"}, 2, "--res-u is required"},
        ErrorCase{"missing_value", {"equilibria", "--res-u"}, 2, "--res-u"},
        ErrorCase{"non_numeric", {"equilibria", "--res-u", "abc"}, 2, "'abc' is not a finite number"},
        ErrorCase{"trailing_junk", {"resistance", "--theta", "-14.08deg"}, 2, "not a finite number"},
        ErrorCase{"nan_option", {"equilibria", "--res-u", "nan"}, 2, "not a finite number"},
        ErrorCase{"inf_option", {"natural", "--days", "inf"}, 2, "not a finite number"},
        ErrorCase{"negative_resistance", {"equilibria", "--res-u", "-1"}, 2, "cannot be negative"},
        ErrorCase{"resistance_beyond_actuator", {"equilibria", "--res-u", "2e5"}, 3, "actuator range"},
        ErrorCase{"bad_angle_high", {"resistance", "--theta", "181"}, 2, "[-180, 180]"},
        ErrorCase{"bad_angle_low", {"maneuver", "--from", "-400"}, 2, "[-180, 180]"},
        ErrorCase{"infeasible_negative_res", {"resistance", "--theta", "45"}, 3, "negative"},
        ErrorCase{"infeasible_at_minus_90", {"resistance", "--theta", "-90"}, 3, "no finite resistance"},
        ErrorCase{"infeasible_at_zero", {"resistance", "--theta", "0"}, 3, "no control resistance"},
        ErrorCase{"maneuver_to_infeasible", {"maneuver", "--from", "-82.82", "--to", "30"}, 3, "cannot be held"},
        ErrorCase{"negative_days", {"natural", "--days", "-1"}, 2, "(0, 3650]"},
        ErrorCase{"zero_days", {"natural", "--days", "0"}, 2, "(0, 3650]"},
        ErrorCase{"too_many_days", {"natural", "--days", "1e5"}, 2, "(0, 3650]"},
        ErrorCase{"zero_dt", {"maneuver", "--from", "-82.82", "--dt", "0"}, 2, "--dt 0 is out of range"},
        ErrorCase{"negative_dt", {"maneuver", "--from", "-82.82", "--dt", "-1"}, 2, "--dt -1"},
        ErrorCase{"negative_hours", {"maneuver", "--from", "-82.82", "--hours", "-3"}, 2, "--hours"},
        ErrorCase{"zero_wn", {"maneuver", "--from", "-82.82", "--wn", "0"}, 2, "controller.wn_rad_s"},
        ErrorCase{"bad_zeta", {"maneuver", "--from", "-82.82", "--zeta", "-1"}, 2, "controller.zeta"},
        ErrorCase{"gains_same_angle", {"gains", "--from", "-14.08", "--to", "-14.08"}, 3, "same angle"},
        ErrorCase{"phase_needs_csv", {"phase"}, 2, "--csv is required"},
        ErrorCase{"csv_unwritable", {"natural", "--days", "1", "--csv", "/nonexistent_dir/x.csv"}, 2, "cannot open for writing"},
        ErrorCase{"set_unknown_key", {"equilibria", "--res-u", "5", "--set", "orbit.radius=7e6"}, 2, "did you mean orbit.radius_m"},
        ErrorCase{"set_unknown_section", {"params", "--set", "orbt.radius_m=7e6"}, 2, "unknown section 'orbt'"},
        ErrorCase{"set_no_equals", {"params", "--set", "orbit.radius_m"}, 2, "expected section.key=value"},
        ErrorCase{"set_non_numeric", {"params", "--set", "tether.length_m=long"}, 2, "not a finite number"},
        ErrorCase{"set_nan", {"params", "--set", "tether.length_m=nan"}, 2, "not a finite number"},
        ErrorCase{"set_out_of_range", {"params", "--set", "orbit.radius_m=1000"}, 2, "out of range"},
        ErrorCase{"set_missing_arg", {"params", "--set"}, 2, "--set"},
        ErrorCase{"config_missing_file", {"params", "--config", "/nonexistent_dir/c.toml"}, 2, "No such file"},
        ErrorCase{"config_directory", {"params", "--config", "/"}, 2, "directory"},
        ErrorCase{"config_twice", {"params", "--config", "a.toml", "--config", "b.toml"}, 2, "--config"},
        ErrorCase{"config_bad_syntax", {"params", "--config", "@bad_syntax"}, 2, "TOML syntax error"},
        ErrorCase{"config_unknown_section", {"params", "--config", "@unknown_section"}, 2, "unknown section [orbits]"},
        ErrorCase{"config_unknown_key", {"params", "--config", "@unknown_key"}, 2, "did you mean tether.length_m"},
        ErrorCase{"config_string_value", {"params", "--config", "@string_value"}, 2, "must be a number"},
        ErrorCase{"config_out_of_range", {"params", "--config", "@out_of_range"}, 2, "out of range"},
        ErrorCase{"config_nan", {"params", "--config", "@nan_value"}, 2, "not finite"},
        ErrorCase{"config_top_level_key", {"params", "--config", "@top_level"}, 2, "outside any section"},
        ErrorCase{"config_cross_field", {"natural", "--days", "1", "--config", "@low_perigee"}, 2, "perigee"},
        ErrorCase{"config_error_on_every_subcommand",
                  {"maneuver", "--from", "-82.82", "--config", "@unknown_key"}, 2, "unknown parameter"},
        ErrorCase{"equilibria_need_circular_orbit",
                  {"equilibria", "--res-u", "545.8", "--set", "orbit.eccentricity=0.01"}, 3, "circular orbit"},
        ErrorCase{"resistance_needs_circular_orbit",
                  {"resistance", "--theta", "-14.08", "--set", "orbit.eccentricity=0.01"}, 3, "circular orbit"},
        ErrorCase{"gains_need_circular_orbit",
                  {"gains", "--from", "-82.82", "--to", "-14.08", "--set", "orbit.eccentricity=0.01"}, 3, "circular orbit"},
        ErrorCase{"set_error_on_gains", {"gains", "--from", "-82.82", "--to", "-14.08", "--set", "x=1"}, 2,
                  "not of the form section.key"}),
    [](const ::testing::TestParamInfo<ErrorCase>& i) { return std::string(i.param.name); });

TEST(CliErrors, InfeasibleResistanceStillPrintsItsJsonForScripts) {
  const SimRun r = run_sim({"resistance", "--theta", "45", "--json"});
  EXPECT_EQ(r.rc, 3);
  const Value j = Value::parse(r.out);
  EXPECT_FALSE(j.at("feasible").get<bool>());
  EXPECT_DOUBLE_EQ(j.at("theta_deg").get<double>(), 45.0);
  EXPECT_LT(j.at("res_u_ohm").get<double>(), 0.0) << "it would need a negative resistance";
}

TEST(CliErrors, FailedStdoutWriteIsReportedNotSilent) {
  ASSERT_TRUE(fs::exists("/dev/full")) << "this test needs /dev/full";
  const SimRun r = run_sim({"params", "--json"}, "/dev/full");
  EXPECT_EQ(r.rc, 1);
  EXPECT_EQ(r.err, "tether-sim: error: writing standard output failed\n");
}

TEST(CliHelp, HelpExitsZeroAndDocumentsExitCodes) {
  const SimRun r = run_sim({"--help"});
  EXPECT_EQ(r.rc, 0);
  EXPECT_TRUE(r.err.empty()) << r.err;
  EXPECT_NE(r.out.find("Exit status"), std::string::npos);
  EXPECT_NE(r.out.find("3 infeasible request"), std::string::npos);
  for (const char* sub : {"equilibria", "resistance", "natural", "maneuver", "phase", "gains", "params"}) {
    EXPECT_NE(r.out.find(sub), std::string::npos) << sub;
  }
  const SimRun s = run_sim({"maneuver", "--help"});
  EXPECT_EQ(s.rc, 0);
  EXPECT_NE(s.out.find("--set"), std::string::npos);
  EXPECT_NE(s.out.find("--config"), std::string::npos);
}

// ----- good runs: JSON contracts and numbers ----------------------------------------------

Value run_json(const std::vector<std::string>& args) {
  const SimRun r = run_sim(args);
  EXPECT_EQ(r.rc, 0) << join(args) << "\n" << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  EXPECT_EQ(r.out.find('\n'), r.out.size() - 1) << "one JSON object on one line";
  return Value::parse(r.out);
}

const Value* find_equilibrium(const Value& j, double theta_deg, double tol) {
  for (const auto& e : j.at("equilibria")) {
    if (std::abs(e.at("theta_deg").get<double>() - theta_deg) <= tol) return &e;
  }
  return nullptr;
}

TEST(CliEquilibria, At545OhmHasThePapersTwoStableRoots) {
  const Value j = run_json({"equilibria", "--res-u", "545.8", "--json"});
  EXPECT_DOUBLE_EQ(j.at("res_u_ohm").get<double>(), 545.8);
  EXPECT_NEAR(j.at("res_total_ohm").get<double>(), 545.8 + 43.6085, 1e-3);
  ASSERT_EQ(j.at("equilibria").size(), 4U);
  for (const auto& [theta, stable] : {std::pair{-165.940, true}, std::pair{-89.994, false},
                                      std::pair{-14.070, true}, std::pair{90.004, false}}) {
    const Value* e = find_equilibrium(j, theta, 0.02);
    ASSERT_NE(e, nullptr) << theta;
    EXPECT_EQ(e->at("stable").get<bool>(), stable) << theta;
    const auto& ev = e->at("eigenvalues");
    ASSERT_EQ(ev.size(), 2U);
    for (const auto& pair : ev) {
      ASSERT_EQ(pair.size(), 2U) << "[re, im]";
      if (stable) {
        EXPECT_LT(pair[0].get<double>(), 0.0);
      }
    }
    if (!stable) {
      EXPECT_GT(std::max(ev[0][0].get<double>(), ev[1][0].get<double>()), 0.0);
    }
  }
}

TEST(CliEquilibria, WithATruthEffectOnSaysSoAndMovesTheRoots) {
  const Value paper = run_json({"equilibria", "--res-u", "545.8", "--json"});
  EXPECT_TRUE(paper.at("physics").empty());
  const Value j = run_json({"equilibria", "--res-u", "545.8", "--json", "--set", "field.corotating_plasma=1"});
  ASSERT_EQ(j.at("physics").size(), 1U);
  EXPECT_EQ(j.at("physics")[0].get<std::string>(), "corotating_plasma");
  // weaker electrodynamic terms: the stable root near -14 deg moves towards the vertical
  const Value* e = find_equilibrium(j, -14.07, 2.0);
  ASSERT_NE(e, nullptr);
  EXPECT_GT(e->at("theta_deg").get<double>(), -14.07 + 0.1);
  const SimRun t = run_sim({"equilibria", "--res-u", "545.8", "--set", "field.corotating_plasma=1"});
  EXPECT_EQ(t.rc, 0) << t.err;
  EXPECT_NE(t.out.find("for the truth plant"), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("corotating_plasma"), std::string::npos) << t.out;
  const SimRun q = run_sim({"equilibria", "--res-u", "545.8"});
  EXPECT_NE(q.out.find("equilibria of Eq. 11 (circular orbit):"), std::string::npos) << q.out;
}

TEST(CliEquilibria, At101OhmNearTheFold) {
  const Value j = run_json({"equilibria", "--res-u", "101.2", "--json"});
  const Value* e = find_equilibrium(j, -82.82, 0.3);  // paper -82.82, independent -82.592
  ASSERT_NE(e, nullptr);
  EXPECT_TRUE(e->at("stable").get<bool>());
  EXPECT_NE(find_equilibrium(j, -99.200, 0.3), nullptr);
}

TEST(CliEquilibria, TheRootNearZeroIsStableAtLargeResistance) {
  for (const char* res : {"65000", "67000"}) {
    const Value j = run_json({"equilibria", "--res-u", res, "--json"});
    const Value* e = find_equilibrium(j, -0.12, 0.01);
    ASSERT_NE(e, nullptr) << res;
    EXPECT_EQ(e->at("stability").get<std::string>(), "stable") << res;
    EXPECT_TRUE(e->at("stable").get<bool>()) << res;
  }
  const Value r = run_json({"resistance", "--theta", "-0.11", "--json"});
  EXPECT_TRUE(r.at("feasible").get<bool>());
  EXPECT_TRUE(r.at("stable").get<bool>());
}

TEST(CliResistance, InverseOfEq11MatchesReference) {
  for (const auto& [theta, res] : {std::pair{"-14.08", 545.38}, std::pair{"-165.93", 545.39},
                                   std::pair{"-82.82", 101.14}, std::pair{"-100", 101.57},
                                   std::pair{"-176", 2009.1}}) {
    const Value j = run_json({"resistance", "--theta", theta, "--json"});
    EXPECT_TRUE(j.at("feasible").get<bool>()) << theta;
    EXPECT_NEAR(j.at("res_u_ohm").get<double>(), res, 0.05 + 1e-4 * res) << theta;
    EXPECT_NEAR(j.at("theta_deg").get<double>(), std::stod(theta), 1e-12);
  }
}

TEST(CliResistance, RoundTripsThroughEquilibria) {
  const Value r = run_json({"resistance", "--theta", "-36.031", "--json"});
  const double res_u = r.at("res_u_ohm").get<double>();
  EXPECT_NEAR(res_u, 200.0, 0.05);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.12g", res_u);
  const Value e = run_json({"equilibria", "--res-u", buf, "--json"});
  EXPECT_NE(find_equilibrium(e, -36.031, 1e-6), nullptr);
}

TEST(CliManeuver, Fig6SettlesLikeTheReference) {
  // Continuous control (dt -> 0) settles within 0.1 deg after 14.4 h (the reference value).
  const Value fine = run_json({"maneuver", "--from", "-82.82", "--to", "-14.08", "--wn", "1.7e-4",
                               "--zeta", "1", "--dt", "0.1", "--json"});
  EXPECT_NEAR(fine.at("settle_time_h").get<double>(), 14.4, 0.06);
  // The rig's default 1 s zero-order hold lags slightly: 14.54 h (an independent Python
  // re-implementation of Eq. 10 + Eq. 13 with RK4 + ZOH at 1 s gives 14.538 h).
  const Value j = run_json({"maneuver", "--from", "-82.82", "--to", "-14.08", "--wn", "1.7e-4",
                            "--zeta", "1", "--json"});
  for (const char* k : {"settle_time_h", "final_theta_deg", "min_res_u_ohm", "max_res_u_ohm",
                        "min_res_u_unclamped_ohm", "saturated_s"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  EXPECT_NEAR(j.at("settle_time_h").get<double>(), 14.54, 0.03);
  EXPECT_LT(j.at("settle_time_h").get<double>(), 25.0) << "paper: within 25 h";
  EXPECT_NEAR(j.at("final_theta_deg").get<double>(), -14.08, 0.01);
  EXPECT_NEAR(j.at("min_res_u_ohm").get<double>(), 106.5, 0.5);
  EXPECT_NEAR(j.at("max_res_u_ohm").get<double>(), 545.4, 0.5);
  EXPECT_DOUBLE_EQ(j.at("saturated_s").get<double>(), 0.0);
  EXPECT_TRUE(j.at("res_u_in_range").get<bool>());
  EXPECT_DOUBLE_EQ(j.at("dt_s").get<double>(), 1.0) << "default dt";
  EXPECT_DOUBLE_EQ(j.at("hours").get<double>(), 25.0) << "default hours";
}

TEST(CliManeuver, Fig5CommandsNegativeResistanceAndIsClamped) {
  const Value j = run_json({"maneuver", "--from", "-165.93", "--to", "-14.08", "--wn", "1.7e-4",
                            "--zeta", "1", "--json"});
  EXPECT_LT(j.at("min_res_u_unclamped_ohm").get<double>(), -500.0) << "Eq. 13 asks for Res_u < 0 near -90";
  EXPECT_DOUBLE_EQ(j.at("min_res_u_ohm").get<double>(), 0.0) << "clamped at the actuator's 0";
  EXPECT_GT(j.at("saturated_s").get<double>(), 0.0);
  EXPECT_FALSE(j.at("res_u_in_range").get<bool>());
  EXPECT_TRUE(j.at("settled").get<bool>());
  EXPECT_LT(j.at("settle_time_h").get<double>(), 25.0);
  EXPECT_NEAR(j.at("settle_time_h").get<double>(), 15.8, 0.4);
  EXPECT_NEAR(j.at("final_theta_deg").get<double>(), -14.08, 0.01);
}

TEST(CliManeuver, Fig7FastGainSettlesInAbout2AndAHalfHours) {
  const Value j = run_json({"maneuver", "--from", "-176", "--to", "-100", "--wn", "1e-3",
                            "--zeta", "1", "--hours", "6", "--json"});
  EXPECT_NEAR(j.at("settle_time_h").get<double>(), 2.5, 0.1);
  EXPECT_NEAR(j.at("min_res_u_ohm").get<double>(), 101.6, 0.5);
  EXPECT_NEAR(j.at("max_res_u_ohm").get<double>(), 375.7, 1.0);
  EXPECT_GT(j.at("min_res_u_unclamped_ohm").get<double>(), 0.0);
}

TEST(CliManeuver, DefaultsComeFromTheControllerSectionAndSetOverridesThem) {
  const Value d = run_json({"maneuver", "--from", "-82.82", "--hours", "1", "--json"});
  EXPECT_DOUBLE_EQ(d.at("wn_rad_s").get<double>(), 1.7e-4);
  EXPECT_DOUBLE_EQ(d.at("zeta").get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(d.at("to_deg").get<double>(), -14.08);
  const std::string cfg = write_file("ctrl.toml", "[controller]\nwn_rad_s = 5e-4\nzeta = 2\n");
  const Value s = run_json({"maneuver", "--from", "-82.82", "--hours", "1", "--config", cfg,
                            "--set", "controller.zeta=1.5", "--set", "controller.target_deg=-30",
                            "--set", "plant.step_s=2", "--json"});
  EXPECT_DOUBLE_EQ(s.at("wn_rad_s").get<double>(), 5e-4);
  EXPECT_DOUBLE_EQ(s.at("zeta").get<double>(), 1.5) << "--set wins over --config";
  EXPECT_DOUBLE_EQ(s.at("to_deg").get<double>(), -30.0);
  EXPECT_DOUBLE_EQ(s.at("dt_s").get<double>(), 2.0);
}

TEST(CliManeuver, RunsOnAnEllipticOrbitAndSaysSo) {
  const Value j = run_json({"maneuver", "--from", "-82.82", "--hours", "2", "--set",
                            "orbit.eccentricity=0.01", "--json"});
  EXPECT_DOUBLE_EQ(j.at("eccentricity").get<double>(), 0.01);
  const Value c = run_json({"maneuver", "--from", "-82.82", "--hours", "2", "--json"});
  EXPECT_NE(j.at("final_theta_deg").get<double>(), c.at("final_theta_deg").get<double>())
      << "the eccentricity must reach the dynamics";
  const SimRun t = run_sim({"maneuver", "--from", "-82.82", "--hours", "2", "--set",
                            "orbit.eccentricity=0.01"});
  EXPECT_NE(t.out.find("elliptic orbit"), std::string::npos) << t.out;
}

TEST(CliManeuver, ReportsNoModelMismatchWhenTheModelIsTheTruth) {
  const Value j = run_json({"maneuver", "--from", "-82.82", "--hours", "1", "--json"});
  ASSERT_TRUE(j.at("model_mismatch").is_object());
  EXPECT_TRUE(j.at("model_mismatch").empty());
  const SimRun t = run_sim({"maneuver", "--from", "-82.82", "--hours", "1"});
  EXPECT_EQ(t.out.find("differs from the truth"), std::string::npos) << t.out;
}

TEST(CliManeuver, ALongerTrueTetherIsOneSetAwayAndReported) {
  const Value base = run_json({"maneuver", "--from", "-82.82", "--json"});
  const Value j = run_json(
      {"maneuver", "--from", "-82.82", "--set", "tether.length_m=5500", "--json"});
  const Value& mm = j.at("model_mismatch");
  ASSERT_EQ(mm.size(), 1U) << mm.dump();
  EXPECT_DOUBLE_EQ(mm.at("tether.length_m").at("model").get<double>(), 5000.0);
  EXPECT_DOUBLE_EQ(mm.at("tether.length_m").at("truth").get<double>(), 5500.0);
  EXPECT_DOUBLE_EQ(j.at("target_res_u_ohm").get<double>(), base.at("target_res_u_ohm").get<double>())
      << "the controller's target resistance comes from its (unchanged) model";
  EXPECT_NE(j.at("final_theta_deg").get<double>(), base.at("final_theta_deg").get<double>())
      << "the truth reaches the plant";
  const SimRun t = run_sim({"maneuver", "--from", "-82.82", "--hours", "1", "--set",
                            "tether.length_m=5500"});
  EXPECT_NE(t.out.find("differs from the truth plant: tether.length_m truth 5500, model "
                       "(model.tether_length_m) 5000"),
            std::string::npos)
      << t.out;
}

TEST(CliManeuver, AModelOnlyChangeReachesOnlyTheController) {
  const Value base = run_json({"maneuver", "--from", "-82.82", "--json"});
  const Value j = run_json({"maneuver", "--from", "-82.82", "--set",
                            "model.tether_resistivity_ohm_m=3.288e-8", "--json"});
  const Value& mm = j.at("model_mismatch");
  ASSERT_EQ(mm.size(), 1U) << mm.dump();
  EXPECT_DOUBLE_EQ(mm.at("tether.resistivity_ohm_m").at("model").get<double>(), 3.288e-8);
  EXPECT_DOUBLE_EQ(mm.at("tether.resistivity_ohm_m").at("truth").get<double>(), 27.4e-9);
  EXPECT_NE(j.at("target_res_u_ohm").get<double>(), base.at("target_res_u_ohm").get<double>());
  // Both sides changed alike: no mismatch, the paper's tether everywhere but longer.
  const Value both = run_json({"maneuver", "--from", "-82.82", "--hours", "1", "--set",
                               "tether.length_m=5500", "--set", "model.tether_length_m=5500",
                               "--json"});
  EXPECT_TRUE(both.at("model_mismatch").empty());
}

TEST(CliManeuver, ExactLawSettlesOnAnEllipseWhenTheModelKnowsIt) {
  for (const char* e : {"0.01", "0.05"}) {
    const Value j = run_json({"maneuver", "--from", "-82.82", "--set",
                              std::string("orbit.eccentricity=") + e, "--set",
                              std::string("model.orbit_eccentricity=") + e, "--json"});
    EXPECT_TRUE(j.at("settled").get<bool>()) << e;
    EXPECT_NEAR(j.at("settle_time_h").get<double>(), 14.5, 0.4) << e;
    EXPECT_TRUE(j.at("model_mismatch").empty()) << e;
  }
}

TEST(CliNatural, SaysWhichIntegratorItUsed) {
  const Value j = run_json({"natural", "--days", "2", "--json"});
  EXPECT_EQ(j.at("integrator").get<std::string>(), "bulirsch_stoer");
  const Value d = run_json({"natural", "--days", "2", "--integrator", "dopri5", "--json"});
  EXPECT_EQ(d.at("integrator").get<std::string>(), "dopri5");
  EXPECT_NEAR(d.at("final_theta_deg").get<double>(), j.at("final_theta_deg").get<double>(), 1e-3);
  EXPECT_EQ(run_sim({"natural", "--integrator", "euler"}).rc, 2);
}

TEST(CliNatural, Fehlberg78IsSelectableAndAgrees) {
  const Value j = run_json({"natural", "--days", "2", "--json"});
  const Value f = run_json({"natural", "--days", "2", "--integrator", "rkf78", "--json"});
  EXPECT_EQ(f.at("integrator").get<std::string>(), "rkf78");
  EXPECT_NEAR(f.at("final_theta_deg").get<double>(), j.at("final_theta_deg").get<double>(), 1e-3);
  EXPECT_GT(f.at("steps").get<long>(), 0);
}

TEST(CliNatural, Fig4StillMoreThanOneDegreeOffAfter400Days) {
  const Value j = run_json({"natural", "--json"});  // defaults: 101.2-Ohm start, 545.8, 400 d
  EXPECT_NEAR(j.at("from_deg").get<double>(), -82.592, 0.01);
  EXPECT_DOUBLE_EQ(j.at("res_u_ohm").get<double>(), 545.8);
  EXPECT_DOUBLE_EQ(j.at("days").get<double>(), 400.0);
  EXPECT_NEAR(j.at("target_theta_deg").get<double>(), -14.070, 0.02);
  EXPECT_NEAR(j.at("last_above_5deg_days").get<double>(), 235.0, 5.0);
  EXPECT_GT(j.at("last_above_1deg_days").get<double>(), 399.0) << "paper: more than 360 days";
  EXPECT_FALSE(j.at("within_1deg_last_day").get<bool>());
  EXPECT_NEAR(j.at("max_theta_deg").get<double>(), 30.0, 1.0) << "swings up to +30 deg";
  EXPECT_TRUE(j.contains("last_above_0p1deg_days"));
}

TEST(CliGains, Eq17BoundIsAboutThePapers1p7e4) {
  const Value j = run_json({"gains", "--from", "-82.82", "--to", "-14.08", "--json"});
  EXPECT_NEAR(j.at("wn_max").get<double>(), 1.7e-4, 0.1e-4);
  EXPECT_FALSE(j.at("path_crosses_singular").get<bool>());
  EXPECT_TRUE(j.at("check").at("res_u_in_range").get<bool>());
  EXPECT_TRUE(j.at("check").at("settled").get<bool>());
  const Value k = run_json({"gains", "--from", "-165.93", "--to", "-14.08", "--json"});
  EXPECT_TRUE(k.at("path_crosses_singular").get<bool>());
  EXPECT_FALSE(k.at("check").at("res_u_in_range").get<bool>()) << "the numerical check catches it";
}

TEST(CliParams, ConfigAndSetChangeTheEffectiveParameters) {
  const std::string cfg = write_file("tether.toml", "[tether]\nlength_m = 10000\narea_m2 = 2e-6\n");
  const Value j = run_json({"params", "--config", cfg, "--set", "tether.length_m=8000", "--json"});
  double length = 0, area = 0;
  for (const auto& p : j.at("params")) {
    if (p.at("key").get<std::string>() == "tether.length_m") length = p.at("value").get<double>();
    if (p.at("key").get<std::string>() == "tether.area_m2") area = p.at("value").get<double>();
  }
  EXPECT_DOUBLE_EQ(length, 8000.0);
  EXPECT_DOUBLE_EQ(area, 2e-6);
  EXPECT_NEAR(j.at("derived").at("res_i_ohm").get<double>(), 27.4e-9 * 8000.0 / 2e-6, 1e-9);
}

TEST(CliParams, EveryTableKeyIsSettableOnTheCommandLine) {
  const Value d = run_json({"params", "--json"});
  ASSERT_FALSE(d.at("params").empty());
  std::vector<std::string> args{"params", "--json"};
  for (const auto& p : d.at("params")) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s=%.17g", p.at("key").get<std::string>().c_str(), p.at("max").get<double>());
    args.push_back("--set");
    args.push_back(buf);
  }
  const Value j = run_json(args);
  ASSERT_EQ(j.at("params").size(), d.at("params").size());
  for (const auto& p : j.at("params")) {
    EXPECT_DOUBLE_EQ(p.at("value").get<double>(), p.at("max").get<double>()) << p.at("key").get<std::string>();
  }
}

TEST(CliParams, ListsEachParametersKindAndCycleCountsAsIntegers) {
  const Value d = run_json({"params", "--json", "--set", "safety.stale_cycles=7"});
  int integers = 0;
  for (const auto& p : d.at("params")) {
    const std::string key = p.at("key").get<std::string>();
    const std::string kind = p.at("kind").get<std::string>();
    ASSERT_TRUE(kind == "real" || kind == "integer") << key << ": " << kind;
    if (kind == "integer") {
      ++integers;
      EXPECT_TRUE(p.at("value").is_number_integer()) << key;
      EXPECT_TRUE(p.at("min").is_number_integer()) << key;
      EXPECT_TRUE(p.at("max").is_number_integer()) << key;
    }
    if (key == "safety.stale_cycles") {
      EXPECT_EQ(kind, "integer");
      EXPECT_EQ(p.at("value").get<int>(), 7);
    }
    if (key == "safety.jump_tol_rad") {
      EXPECT_EQ(kind, "real");
    }
  }
  EXPECT_EQ(integers, 21) << "sensor.seed, the five safety.*_cycles, safety.time_jump_confirm_samples, "
                              "field.corotating_plasma, field.tilted_dipole, field.oml, tether.thermal, "
                              "actuator.bank_thermal, controller.law, estimator.fdi_{persist,recover}_samples, "
                              "estimator.enabled, controller.track_hold_comp, estimator.law_res_i, "
                              "estimator.torque_scale, controller.track_blind_cycles and "
                              "controller.rt_spin_us";
  const SimRun text = run_sim({"params"});
  ASSERT_EQ(text.rc, 0) << text.err;
  EXPECT_NE(text.out.find("integer"), std::string::npos) << "the text listing names the kind";
  const SimRun toml = run_sim({"params", "--toml"});
  ASSERT_EQ(toml.rc, 0) << toml.err;
  EXPECT_NE(toml.out.find("\nstale_cycles = 3  #"), std::string::npos) << "an integer literal";
}

TEST(CliParams, AFractionalCycleCountIsOneErrorLine) {
  const SimRun r = run_sim({"params", "--set", "safety.stale_cycles=2.5"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_EQ(r.err.rfind("tether-sim: error: ", 0), 0U) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "one line: " << r.err;
  EXPECT_NE(r.err.find("safety.stale_cycles = 2.5 must be an integer"), std::string::npos) << r.err;
  const std::string cfg = write_file("frac.toml", "[safety]\nrecover_cycles = 2.5\n");
  const SimRun c = run_sim({"params", "--config", cfg});
  EXPECT_EQ(c.rc, 2);
  EXPECT_EQ(c.err.find('\n'), c.err.size() - 1) << "one line: " << c.err;
  EXPECT_NE(c.err.find("must be an integer"), std::string::npos) << c.err;
}

TEST(CliParams, TomlDumpRoundTripsThroughConfig) {
  const SimRun dump = run_sim({"params", "--toml", "--set", "tether.length_m=6000", "--set",
                               "orbit.eccentricity=0.001", "--set", "sensor.theta_noise_rad=1e-5"});
  ASSERT_EQ(dump.rc, 0) << dump.err;
  const std::string cfg = write_file("dump.toml", dump.out);
  const Value back = run_json({"params", "--config", cfg, "--json"});
  const Value want = run_json({"params", "--json", "--set", "tether.length_m=6000", "--set",
                               "orbit.eccentricity=0.001", "--set", "sensor.theta_noise_rad=1e-5"});
  ASSERT_EQ(back.at("params").size(), want.at("params").size());
  for (std::size_t i = 0; i < want.at("params").size(); ++i) {
    EXPECT_EQ(back.at("params")[i].at("value").get<double>(), want.at("params")[i].at("value").get<double>())
        << want.at("params")[i].at("key").get<std::string>();
  }
}

TEST(CliErrors, HugeAndBinaryArgumentsGiveABoundedPrintableLine) {
  const std::string huge(100000, 'x');
  const SimRun r = run_sim({"equilibria", "--res-u", "5", huge});
  EXPECT_EQ(r.rc, 2);
  EXPECT_LT(r.err.size(), 600U);
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1);
  const SimRun b = run_sim({"params", "--set", std::string("tether.length_m=\x01\x1b[31m", 18)});
  EXPECT_EQ(b.rc, 2);
  for (std::size_t i = 0; i + 1 < b.err.size(); ++i) {
    EXPECT_GE(static_cast<unsigned char>(b.err[i]), 0x20) << b.err;
  }
}

TEST(CliConfig, RigOnlyParametersAreReportedAsIgnoredNotSilently) {
  const SimRun r = run_sim({"equilibria", "--res-u", "545.8", "--set", "sensor.theta_noise_rad=0.01",
                            "--set", "controller.period_s=5", "--json"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.err.rfind("tether-sim: note: ", 0), 0U) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "one line";
  EXPECT_NE(r.err.find("sensor.theta_noise_rad=0.01"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("controller.period_s=5"), std::string::npos) << r.err;
  EXPECT_NO_THROW({ EXPECT_TRUE(Value::parse(r.out).is_object()); }) << "stdout keeps its JSON";
  const SimRun m = run_sim({"maneuver", "--from", "-82.82", "--hours", "1", "--set", "controller.zeta=2"});
  EXPECT_TRUE(m.err.empty()) << "modelled parameters give no note: " << m.err;
}

TEST(CliConfig, ConfigChangesThePhysics) {
  // A longer tether of the same cross-section: Res_i and the equilibria move.
  const std::string cfg = write_file("long.toml", "[tether]\nlength_m = 10000.0\n");
  const Value j = run_json({"equilibria", "--res-u", "545.8", "--config", cfg, "--json"});
  EXPECT_NEAR(j.at("res_total_ohm").get<double>(), 545.8 + 2 * 43.6085, 1e-3);
  EXPECT_EQ(find_equilibrium(j, -14.070, 0.02), nullptr) << "not the default physics";
}

// ----- CSV output -------------------------------------------------------------------------

std::vector<std::vector<std::string>> read_csv(const std::string& path) {
  std::vector<std::vector<std::string>> rows;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cells.push_back(c);
    rows.push_back(cells);
  }
  return rows;
}

int column(const std::vector<std::string>& header, const std::string& name) {
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return static_cast<int>(i);
  }
  ADD_FAILURE() << "no column " << name;
  return 0;
}

TEST(CliCsv, ManeuverCsvHasUnitColumnsAndTheApproximationConverges) {
  const std::string path = (work_dir() / "m.csv").string();
  const Value j = run_json({"maneuver", "--from", "-82.82", "--to", "-14.08", "--hours", "20",
                            "--sample-every", "60", "--csv", path, "--json"});
  const auto rows = read_csv(path);
  ASSERT_GT(rows.size(), 2U);
  const auto& h = rows[0];
  for (const char* name : {"t_s", "theta_deg", "rate_rad_s", "res_u_ohm", "res_u_unclamped_ohm",
                           "approx_res_u_ohm", "current_A", "emf_V", "power_W"}) {
    column(h, name);
  }
  EXPECT_EQ(static_cast<double>(rows.size() - 1), j.at("csv_rows").get<double>());
  EXPECT_EQ(rows.size() - 1, 20U * 60U + 1U) << "every 60 s over 20 h, plus t = 0";
  const int t = column(h, "t_s"), th = column(h, "theta_deg"), ru = column(h, "res_u_ohm"),
            ap = column(h, "approx_res_u_ohm"), cur = column(h, "current_A"),
            emf = column(h, "emf_V"), pw = column(h, "power_W");
  EXPECT_DOUBLE_EQ(std::stod(rows[1][static_cast<std::size_t>(t)]), 0.0);
  EXPECT_NEAR(std::stod(rows[1][static_cast<std::size_t>(th)]), -82.82, 1e-9);
  const auto& last = rows.back();
  EXPECT_NEAR(std::stod(last[static_cast<std::size_t>(th)]), -14.08, 0.01);
  // term1/term4 - Res_i approaches the actual law as the transient terms die out (Fig. 6b).
  EXPECT_NEAR(std::stod(last[static_cast<std::size_t>(ap)]), std::stod(last[static_cast<std::size_t>(ru)]), 0.5);
  // Electrical columns obey I = emf / Res and P = I^2 Res at every row.
  for (std::size_t r = 1; r < rows.size(); r += 97) {
    const double i = std::stod(rows[r][static_cast<std::size_t>(cur)]);
    const double e = std::stod(rows[r][static_cast<std::size_t>(emf)]);
    const double p = std::stod(rows[r][static_cast<std::size_t>(pw)]);
    const double res = std::stod(rows[r][static_cast<std::size_t>(ru)]) + 43.6084544;
    EXPECT_NEAR(i, e / res, 1e-6 * std::abs(i) + 1e-12) << r;
    EXPECT_NEAR(p, i * i * res, 1e-6 * p + 1e-12) << r;
  }
}

TEST(CliCsv, SaturationColumnUsesTheOneSetOfNames) {
  const std::string path = (work_dir() / "fig5.csv").string();
  run_json({"maneuver", "--from", "-165.93", "--to", "-14.08", "--wn", "1.7e-4", "--zeta", "1",
            "--sample-every", "0", "--csv", path, "--json"});
  const auto rows = read_csv(path);
  ASSERT_GT(rows.size(), 2U);
  const auto sat = static_cast<std::size_t>(column(rows[0], "saturation"));
  std::map<std::string, int> seen;
  for (std::size_t r = 1; r < rows.size(); ++r) ++seen[rows[r][sat]];
  for (const auto& [name, n] : seen) {
    EXPECT_TRUE(name == "none" || name == "low" || name == "high" || name == "open_circuit")
        << name << " (" << n << " rows)";
  }
  EXPECT_GT(seen["low"], 0) << "Fig. 5 clamps a negative resistance at 0";
  EXPECT_GT(seen["none"], 0);
}

TEST(CliCsv, NaturalAndPhaseCsvs) {
  const std::string nat = (work_dir() / "n.csv").string();
  const Value n = run_json({"natural", "--days", "1", "--sample-every", "600", "--csv", nat, "--json"});
  const auto nr = read_csv(nat);
  ASSERT_EQ(nr.size(), 1U + 145U);  // t = 0, 600, ..., 86400
  EXPECT_EQ(nr[0][0], "t_s");
  column(nr[0], "theta_deg");
  column(nr[0], "power_W");
  const std::string ph = (work_dir() / "p.csv").string();
  const Value p = run_json({"phase", "--res-u", "545.8", "--hours", "1", "--theta-step", "60",
                            "--rate-max", "1", "--rate-step", "1", "--csv", ph, "--json"});
  EXPECT_DOUBLE_EQ(p.at("trajectories").get<double>(), 18.0);  // 6 angles x 3 rates
  const auto pr = read_csv(ph);
  ASSERT_GT(pr.size(), 18U);
  EXPECT_EQ(pr[0], (std::vector<std::string>{"traj", "t_s", "theta_deg", "rate_rad_s", "rate_over_omega"}));
  EXPECT_EQ(p.at("equilibria").size(), 4U);
}

TEST(CliText, HumanReadableOutputWithoutJson) {
  const SimRun r = run_sim({"equilibria", "--res-u", "545.8"});
  EXPECT_EQ(r.rc, 0);
  EXPECT_NE(r.out.find("-165.940 deg"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("stable"), std::string::npos);
  EXPECT_EQ(r.out.find('{'), std::string::npos) << "no JSON without --json";
  const SimRun m = run_sim({"maneuver", "--from", "-165.93", "--to", "-14.08"});
  EXPECT_EQ(m.rc, 0);
  EXPECT_NE(m.out.find("clamped"), std::string::npos) << "says that it clamped: " << m.out;
}

// ----- plan and maneuver --law mintime ---------------------------------------------------

TEST(CliPlan, JsonCarriesTheMinimumTimeAndTheSwitchingStructure) {
  const Value j = run_json({"plan", "--from", "-82.82", "--to", "-14.08", "--json"});
  EXPECT_NEAR(j.at("min_time_h").get<double>(), 0.634, 0.01);
  EXPECT_EQ(j.at("structure").get<std::string>(), "low-high");
  ASSERT_EQ(j.at("arcs").size(), 2u);
  EXPECT_EQ(j.at("arcs")[0].at("bound").get<std::string>(), "low");
  EXPECT_NEAR(j.at("end_theta_deg").get<double>(), -14.08, 1e-4);
  const double lo = j.at("res_u_min_ohm").get<double>(), hi = j.at("res_u_max_ohm").get<double>();
  EXPECT_GE(lo, 0.0);
  EXPECT_LT(lo, hi);
  EXPECT_LE(hi, 1.0e5);
  for (const auto& a : j.at("arcs")) {
    EXPECT_GE(a.at("res_u_ohm").get<double>(), lo - 1e-6);
    EXPECT_LE(a.at("res_u_ohm").get<double>(), hi + 1e-6);
  }
  EXPECT_LE(j.at("min_time_h").get<double>(), j.at("coast_brake_time_h").get<double>() + 1e-9);
  const Value full = run_json({"plan", "--from", "-82.82", "--to", "-14.08", "--authority", "1", "--json"});
  EXPECT_LT(full.at("min_time_h").get<double>(), j.at("min_time_h").get<double>());
}

TEST(CliPlan, EnergyObjectiveAndPowerLimitCarryTheirKeys) {
  const Value t = run_json({"plan", "--from", "-165.93", "--to", "-14.08", "--json"});
  EXPECT_EQ(t.at("objective").get<std::string>(), "time");
  EXPECT_FALSE(t.contains("objective_plan"));
  const Value e = run_json({"plan", "--from", "-165.93", "--to", "-14.08", "--objective", "energy", "--json"});
  EXPECT_EQ(e.at("objective").get<std::string>(), "energy");
  const auto& o = e.at("objective_plan");
  EXPECT_LT(o.at("energy_J").get<double>(), e.at("energy_J").get<double>());
  EXPECT_GE(o.at("time_h").get<double>(), e.at("min_time_h").get<double>());
  EXPECT_NEAR(o.at("end_theta_deg").get<double>(), -14.08, 1e-3);
  EXPECT_EQ(o.at("segment_res_u_ohm").size(), 32u);  // kOptSegments
  EXPECT_TRUE(e.at("power_limit_w").is_null());
  const Value p = run_json({"plan", "--from", "-176", "--to", "-100", "--power-limit-w", "1000", "--json"});
  EXPECT_EQ(p.at("power_limit_w").get<double>(), 1000.0);
  EXPECT_LE(p.at("objective_plan").at("max_res_power_w").get<double>(), 1000.0 * (1.0 + 1e-4));
}

TEST(CliPlan, BadObjectiveOptionsAreUsageErrors) {
  for (const auto& args : std::vector<std::vector<std::string>>{
           {"plan", "--from", "-82.82", "--objective", "cheapest"},
           {"plan", "--from", "-82.82", "--objective", "weighted"},
           {"plan", "--from", "-82.82", "--weight", "1e-3"},
           {"plan", "--from", "-82.82", "--objective", "weighted", "--weight", "-1"},
           {"plan", "--from", "-82.82", "--power-limit-w", "0"},
           {"plan", "--from", "-82.82", "--power-limit-w", "nan"}}) {
    const SimRun r = run_sim(args);
    EXPECT_EQ(r.rc, 2) << join(args);
    EXPECT_EQ(r.err.rfind("tether-sim: error: ", 0), 0u) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
}

TEST(CliPlan, NoPlanIsExit3WithOneLine) {
  for (const auto& args : std::vector<std::vector<std::string>>{
           {"plan", "--from", "-82.82", "--to", "0"},
           {"plan", "--from", "-82.82", "--to", "-90"},
           {"plan", "--from", "-82.82", "--to", "-14.08", "--authority", "0.5"},
           {"plan", "--from", "-14.08", "--to", "-14.08"}}) {
    const SimRun r = run_sim(args);
    EXPECT_EQ(r.rc, 3) << join(args);
    EXPECT_EQ(r.err.rfind("tether-sim: error: no plan", 0), 0u) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
  const SimRun bad = run_sim({"plan", "--from", "-82.82", "--authority", "2"});
  EXPECT_EQ(bad.rc, 2);
  EXPECT_NE(bad.err.find("controller.plan_authority"), std::string::npos) << bad.err;
}

TEST(CliManeuver, MinTimeLawKeepsTheContractKeysAndSettlesInUnderAnHour) {
  const Value j = run_json({"maneuver", "--from", "-82.82", "--law", "mintime", "--hours", "2", "--json"});
  EXPECT_EQ(j.at("law").get<std::string>(), "mintime");
  EXPECT_TRUE(j.at("settled").get<bool>());
  EXPECT_LE(j.at("settle_time_h").get<double>(), 1.0);
  EXPECT_EQ(j.at("saturated_s").get<double>(), 0.0);
  EXPECT_TRUE(j.at("res_u_in_range").get<bool>());
  for (const char* k : {"final_theta_deg", "min_res_u_ohm", "max_res_u_ohm", "plan_time_h", "replans"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  const Value e = run_json({"maneuver", "--from", "-82.82", "--hours", "1", "--json"});
  EXPECT_EQ(e.at("law").get<std::string>(), "eq13");
  const SimRun bad = run_sim({"maneuver", "--from", "-82.82", "--law", "pid"});
  EXPECT_EQ(bad.rc, 2);
  EXPECT_NE(bad.err.find("one of eq13, mintime"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace tether
