// tether-mc end to end (mc_main in process, real files): results never depend on threads,
// shards or order; --only re-runs one case; merge equals the single run bit for bit and
// refuses missing, duplicate and foreign shards; a failed criterion exits 4; bad input exits 2;
// a rig run (real tether-plant + tether-fw in lockstep) ends on the offline run's final angle.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common/json.hpp"
#include "mc/app.hpp"

namespace tether::mc {
namespace {

namespace fs = std::filesystem;

class McCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("tether-mc-test-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    campaign_ = (dir_ / "c.toml").string();
    write(campaign_, kCampaign);
  }
  void TearDown() override { fs::remove_all(dir_); }

  static void write(const std::string& p, const std::string& text) {
    std::ofstream f(p);
    f << text;
  }
  static std::string read(const fs::path& p) {
    std::ifstream f(p);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  }
  int mc(std::vector<std::string> args, std::string* last_line = nullptr) {
    std::vector<const char*> argv{"tether-mc"};
    for (const auto& a : args) argv.push_back(a.c_str());
    std::ostringstream out;
    const int rc = mc_main(static_cast<int>(argv.size()), argv.data(), out);
    if (last_line != nullptr) {
      std::string s = out.str(), line;
      std::istringstream in(s);
      while (std::getline(in, line))
        if (!line.empty()) *last_line = line;
    }
    return rc;
  }
  std::string out(const std::string& name) const { return (dir_ / name).string(); }

  static constexpr const char* kCampaign = R"([campaign]
name = "small"
runs = 12
seed = 99
from_deg = -176
to_deg = -100
wn_rad_s = 1e-3
hours = 3
max_settle_h = 3
criteria = ["ok_fraction >= 0"]
[params.sensor]
theta_noise_rad = 2e-6
rate_noise_rad_s = 1e-9
[[dispersion]]
key = "tether.length_m"
dist = "truncated_normal"
rel_sigma = 0.05
rel_lo = -0.15
rel_hi = 0.15
[[dispersion]]
key = "model.field_dipole_moment_A_m2"
dist = "uniform"
rel_lo = -0.05
rel_hi = 0.05
)";
  fs::path dir_;
  std::string campaign_;
};

// SIGINT while a long campaign runs: the lines written so far stay, every one a complete run
// record, and the summary says interrupted and counts just those runs; exit 128 + SIGINT.
TEST_F(McCli, SigintKeepsTheRunsWrittenSoFarAndTheSummarySaysInterrupted) {
  std::string text = kCampaign;
  text.replace(text.find("runs = 12"), 9, "runs = 100000");
  write(campaign_, text);
  const fs::path lines = dir_ / "int" / "runs.jsonl";
  std::thread killer([&] {
    for (int i = 0; i < 6000; ++i) {  // up to 60 s for the first lines
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      if (fs::exists(lines) && read(lines).find('\n') != std::string::npos) break;
    }
    ::kill(::getpid(), SIGINT);
  });
  std::string last;
  const int rc = mc({"run", campaign_, "--out", out("int"), "--threads", "2", "--quiet"}, &last);
  killer.join();
  EXPECT_EQ(rc, 128 + SIGINT);
  const Json summary = Json::parse(last);
  EXPECT_TRUE(summary.at("interrupted").get<bool>());
  const Json on_disk = Json::parse(read(dir_ / "int" / "summary.json"));
  EXPECT_EQ(on_disk, summary);
  std::istringstream in(read(lines));
  std::string line;
  uint64_t n = 0, prev = 0;
  while (std::getline(in, line)) {
    const Json j = Json::parse(line);
    EXPECT_TRUE(j.contains("ok") && j.contains("final_error_deg")) << line;
    const uint64_t idx = j.at("index").get<uint64_t>();
    if (n > 0) {
      EXPECT_GT(idx, prev);
    }
    prev = idx;
    ++n;
  }
  EXPECT_GT(n, 0u);
  EXPECT_LT(n, 100000u);
  EXPECT_EQ(summary.at("runs").get<uint64_t>(), n);
  EXPECT_FALSE(fs::exists(dir_ / "int" / "junit.xml"));
  // a merge of the partial folder names the missing runs
  EXPECT_EQ(mc({"merge", out("int")}), 2);
}

// tether-mc plot: re-runs the worst, percentile and sampled runs (each ending on its recorded
// final angle) and writes two PNGs; python3-matplotlib missing is a failure, not a skip.
TEST_F(McCli, PlotMakesNonEmptyPngsOfASmallCampaign) {
  ASSERT_EQ(mc({"run", campaign_, "--out", out("p"), "--threads", "2", "--quiet"}), 0);
  std::string last;
  ASSERT_EQ(mc({"plot", out("p"), "--sample", "6"}, &last), 0) << last;
  const Json j = Json::parse(last);
  ASSERT_EQ(j.at("plots").size(), 2u);
  for (const Json& p : j.at("plots")) {
    const std::string png = read(p.get<std::string>());
    EXPECT_GT(png.size(), 5000u) << p;
    EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << p;
  }
  // one trajectory per plotted run, each from t = 0 to the end of the campaign (3 h)
  std::istringstream csv(read(j.at("traces").get<std::string>()));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "index,role,t_h,theta_deg");
  std::set<std::string> runs;
  double t_max = 0;
  while (std::getline(csv, line)) {
    runs.insert(line.substr(0, line.find(',')));
    const auto a = line.find(',', line.find(',') + 1);
    t_max = std::max(t_max, std::stod(line.substr(a + 1)));
  }
  EXPECT_GE(runs.size(), 6u);
  EXPECT_NEAR(t_max, 3.0, 0.02);
  // a folder without runs is a clear error
  EXPECT_EQ(mc({"plot", out("nosuch")}), 2);
}

TEST_F(McCli, ResultsDoNotDependOnThreadsShardsOrOrder) {
  std::string s1, s2;
  ASSERT_EQ(mc({"run", campaign_, "--threads", "1", "--quiet", "--out", out("t1")}, &s1), 0);
  ASSERT_EQ(mc({"run", campaign_, "--threads", "2", "--quiet", "--out", out("t2")}, &s2), 0);
  EXPECT_EQ(read(out("t1") + "/runs.jsonl"), read(out("t2") + "/runs.jsonl"));
  EXPECT_EQ(read(out("t1") + "/summary.json"), read(out("t2") + "/summary.json"));
  EXPECT_EQ(s1, s2);
  EXPECT_EQ(s1 + "\n", read(out("t1") + "/summary.json"));  // the last stdout line
  // the runs differ from each other (dispersed, noisy)
  const Json sj = Json::parse(s1);
  EXPECT_LT(sj["metrics"]["final_error_deg"]["min"].get<double>(),
            sj["metrics"]["final_error_deg"]["max"].get<double>());
  EXPECT_EQ(sj["runs"], 12);
  EXPECT_TRUE(fs::exists(out("t1") + "/junit.xml"));
}

TEST_F(McCli, MergedShardsEqualTheSingleRunBitForBit) {
  std::string single, merged;
  ASSERT_EQ(mc({"run", campaign_, "--quiet", "--out", out("all")}, &single), 0);
  std::vector<std::string> margs{"merge"};
  for (int i = 3; i >= 0; --i) {  // shards merged in any order
    std::string name = "s", spec = std::to_string(i);
    name += spec;
    spec += "/4";
    const std::string d = out(name);
    std::string shard_summary;
    ASSERT_EQ(mc({"run", campaign_, "--shard", spec, "--quiet", "--out", d},
                 &shard_summary),
              0);
    EXPECT_EQ(Json::parse(shard_summary)["runs"], 3);
    EXPECT_TRUE(Json::parse(shard_summary)["pass"].is_null());
    EXPECT_FALSE(fs::exists(d + "/junit.xml"));
    margs.push_back(d);
  }
  margs.push_back("--out");
  margs.push_back(out("merged"));
  ASSERT_EQ(mc(margs, &merged), 0);
  EXPECT_EQ(merged, single);
  EXPECT_EQ(read(out("merged") + "/summary.json"), read(out("all") + "/summary.json"));
  EXPECT_EQ(read(out("merged") + "/runs.jsonl"), read(out("all") + "/runs.jsonl"));
  EXPECT_EQ(read(out("merged") + "/junit.xml"), read(out("all") + "/junit.xml"));
}

TEST_F(McCli, OnlyReRunsOneCaseAndGetsTheSameResult) {
  ASSERT_EQ(mc({"run", campaign_, "--quiet", "--out", out("all")}), 0);
  ASSERT_EQ(mc({"run", campaign_, "--only", "7", "--quiet", "--out", out("one")}), 0);
  std::istringstream all(read(out("all") + "/runs.jsonl"));
  std::string line;
  for (int i = 0; i <= 7; ++i) std::getline(all, line);
  EXPECT_EQ(line + "\n", read(out("one") + "/runs.jsonl"));
}

TEST_F(McCli, MergeRefusesMissingDuplicateAndForeignShards) {
  ASSERT_EQ(mc({"run", campaign_, "--shard", "0/2", "--quiet", "--out", out("a")}), 0);
  ASSERT_EQ(mc({"run", campaign_, "--shard", "1/2", "--quiet", "--out", out("b")}), 0);
  EXPECT_EQ(mc({"merge", out("a")}), 2);                    // missing
  EXPECT_EQ(mc({"merge", out("a"), out("a"), out("b")}), 2);  // duplicate
  ASSERT_EQ(mc({"run", campaign_, "--runs", "13", "--shard", "1/2", "--quiet", "--out", out("c")}), 0);
  EXPECT_EQ(mc({"merge", out("a"), out("c")}), 2);  // another campaign (runs differ)
  const std::string other = out("other.toml");
  write(other, std::string(kCampaign) + "\n# changed\n");
  ASSERT_EQ(mc({"run", other, "--shard", "1/2", "--quiet", "--out", out("d")}), 0);
  EXPECT_EQ(mc({"merge", out("a"), out("d")}), 2);  // another campaign file (digest)
  EXPECT_EQ(mc({"merge", out("a"), out("b")}), 0);
}

TEST_F(McCli, AFailedCriterionExitsFourAndItsJUnitHasTheFailure) {
  write(campaign_, std::string(kCampaign).replace(std::string(kCampaign).find("ok_fraction >= 0"),
                                                   16, "ok_fraction >= 2"));
  std::string s;
  EXPECT_EQ(mc({"run", campaign_, "--quiet", "--out", out("f")}, &s), kExitCriterionFailed);
  EXPECT_EQ(Json::parse(s)["pass"], false);
  EXPECT_NE(read(out("f") + "/junit.xml").find("<failure"), std::string::npos);
}

TEST_F(McCli, BadInputExitsTwo) {
  EXPECT_EQ(mc({"run", campaign_, "--shard", "5/4", "--out", out("x")}), 2);
  EXPECT_EQ(mc({"run", campaign_, "--shard", "4/4", "--out", out("x")}), 2);
  EXPECT_EQ(mc({"run", campaign_, "--only", "12", "--out", out("x")}), 2);
  EXPECT_EQ(mc({"run", out("nosuch.toml"), "--out", out("x")}), 2);
  write(out("bad.toml"), std::string(kCampaign) + "[[dispersion]]\nkey = \"tether.nosuch\"\ndist = \"normal\"\nsigma = 1\n");
  EXPECT_EQ(mc({"run", out("bad.toml"), "--out", out("x")}), 2);
  write(out("range.toml"), std::string(kCampaign) + "[[dispersion]]\nkey = \"tether.lc_fraction\"\ndist = \"uniform\"\nlo = 0\nhi = 2\n");
  EXPECT_EQ(mc({"run", out("range.toml"), "--out", out("x")}), 2);
  write(out("syntax.toml"), "[campaign\n");
  EXPECT_EQ(mc({"run", out("syntax.toml"), "--out", out("x")}), 2);
  EXPECT_EQ(mc({"merge", out("nosuch")}), 2);
}

TEST_F(McCli, ARigRunEndsOnTheOfflineRunsFinalAngle) {
  ASSERT_EQ(::setenv("TETHER_PLANT", TETHER_PLANT_PATH, 1), 0);
  ASSERT_EQ(::setenv("TETHER_FW", TETHER_FW_PATH, 1), 0);
  ::setenv("TETHER_BUS_DIR", dir_.c_str(), 1);
  std::string s;
  const int rc = mc({"run", campaign_, "--only", "5", "--rig", "1", "--quiet", "--out", out("rig")}, &s);
  ASSERT_EQ(rc, 0) << s;
  const Json j = Json::parse(s);
  ASSERT_EQ(j["rig"].size(), 1u) << s;
  EXPECT_EQ(j["rig"][0]["index"], 5);
  EXPECT_TRUE(j["rig"][0]["match"].get<bool>()) << s;
  EXPECT_LE(j["rig"][0]["difference_deg"].get<double>(), 1e-9);
  ::unsetenv("TETHER_BUS_DIR");
}

// Faults and initial rates on the rig: tether-mc passes each run's drawn faults (--fault, at
// their drawn times) and initial rate (--rate-deg-s) to tether-plant, and the rig's final angle
// is the offline run's. Four runs, each with a share of the faults below and its own rate.
TEST_F(McCli, RigRunsWithFaultsAndRatesEndOnTheOfflineAngle) {  // a short name: the bus socket path holds it
  ASSERT_EQ(::setenv("TETHER_PLANT", TETHER_PLANT_PATH, 1), 0);
  ASSERT_EQ(::setenv("TETHER_FW", TETHER_FW_PATH, 1), 0);
  ::setenv("TETHER_BUS_DIR", dir_.c_str(), 1);
  std::string text = kCampaign;
  text.replace(text.find("runs = 12"), 9, "runs = 4");
  text += R"([initial]
rate_sigma_deg_s = 2e-3
[[fault]]
kind = "sensor.dropout"
duration_s = 120
probability = 0.75
t_min_h = 0.1
t_max_h = 1
[[fault]]
kind = "sensor.bias_step"
value = 0.0349
duration_s = 600
probability = 0.5
t_min_h = 0.5
t_max_h = 1.5
[[fault]]
kind = "actuator.stuck_at"
value = 300
duration_s = 120
probability = 0.5
t_min_h = 0.2
t_max_h = 2
[[fault]]
kind = "sensor.stuck_hold"
duration_s = 200
probability = 0.5
t_min_h = 1
t_max_h = 2
)";
  write(campaign_, text);
  std::string s;
  const int rc = mc({"run", campaign_, "--rig", "4", "--quiet", "--out", out("rigf")}, &s);
  ASSERT_EQ(rc, 0) << s;
  const Json j = Json::parse(s);
  ASSERT_EQ(j["rig"].size(), 4u) << s;
  std::vector<size_t> drawn(4, 0);
  std::ifstream lines(out("rigf") + "/runs.jsonl");
  for (std::string l; std::getline(lines, l);) {
    const Json r = Json::parse(l);
    drawn.at(r["index"].get<size_t>()) = r["faults"].size();
  }
  size_t faults = 0;
  for (size_t i = 0; i < 4; ++i) {
    faults += drawn[i];
    EXPECT_EQ(j["rig"][i]["index"], i);
    EXPECT_TRUE(j["rig"][i]["match"].get<bool>()) << s;
    EXPECT_LE(j["rig"][i]["difference_deg"].get<double>(), 1e-9);
    // the rig's plant applied each of the run's drawn faults
    const Json pj = Json::parse(read(out("rigf") + "/rig-" + std::to_string(i) + "/plant.json"));
    EXPECT_EQ(pj["faults_scheduled"].get<size_t>(), drawn[i]) << i;
  }
  EXPECT_GE(faults, 4u);  // seed 99 gives the four runs faults: the check is not a silent no-op
  ::unsetenv("TETHER_BUS_DIR");
}

// A fault value tether-plant would refuse (a sensor stuck beyond pi rad) still runs offline;
// --rig refuses it with the reason (one line, exit 2).
TEST_F(McCli, RigRefusesAFaultValueThePlantCannotTake) {
  write(campaign_, std::string(kCampaign) + "[[fault]]\nkind = \"sensor.stuck_at\"\nvalue = 5.0\n");
  EXPECT_EQ(mc({"run", campaign_, "--rig", "1", "--quiet", "--out", out("r")}), 2);
  std::string s;
  EXPECT_EQ(mc({"run", campaign_, "--runs", "1", "--quiet", "--out", out("o")}, &s), 0);
  EXPECT_TRUE(Json::parse(s)["worst"][0]["rerun_rig"].is_null()) << s;
}

}  // namespace
}  // namespace tether::mc
