// --state-file: atomic round trip, strict parsing, the background saver (retried with backoff),
// a temporary file that is new, private and never a symlink, restoring in the CLI (a corrupt
// file: STANDBY with a warning), "no jump across a restart": a fresh controller restored from
// the state commands what the old one did for the same state, and a restart during auto SAFE
// starts in auto SAFE (MANEUVER again only through the gate); the law is kept across a restart.
#include <gtest/gtest.h>

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "common/physics.hpp"
#include "firmware/fw_app.hpp"
#include "firmware/state_file.hpp"

namespace tether::fw {
namespace {

std::string temp_path(const char* tag) {
  return std::string("/tmp/tether_fw_state_") + tag + "_" + std::to_string(::getpid());
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Files in /tmp whose name starts with the base name of `prefix`.
int files_starting_with(const std::string& prefix) {
  const std::string base = prefix.substr(prefix.find_last_of('/') + 1);
  int n = 0;
  if (DIR* d = ::opendir("/tmp")) {
    while (const dirent* e = ::readdir(d)) {
      if (std::string(e->d_name).rfind(base, 0) == 0) ++n;
    }
    ::closedir(d);
  }
  return n;
}

ParseResult parse(const std::vector<std::string>& args, FwOptions& o) {
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  return parse_fw_args(static_cast<int>(argv.size()), argv.data(), o);
}

TEST(StateFile, RoundTripIsExactAndLeavesNoTemporary) {
  const std::string p = temp_path("rt");
  PersistentState s{deg_to_rad(-14.08), 1.7e-4, 1.0, ModeRequest::Maneuver, true};
  std::string err;
  ASSERT_TRUE(write_state_file(p, s, err)) << err;
  PersistentState back;
  bool exists = false;
  ASSERT_TRUE(read_state_file(p, back, exists, err)) << err;
  EXPECT_TRUE(exists);
  EXPECT_EQ(back.target_rad, s.target_rad);
  EXPECT_EQ(back.wn_rad_s, s.wn_rad_s);
  EXPECT_EQ(back.zeta, s.zeta);
  EXPECT_EQ(back.mode, s.mode);
  EXPECT_EQ(back.auto_safe, s.auto_safe);
  EXPECT_EQ(back.law, Law::Eq13);
  EXPECT_EQ(files_starting_with(p + ".tmp"), 0) << "no temporary left";
  s.law = Law::MinTime;
  ASSERT_TRUE(write_state_file(p, s, err)) << err;
  ASSERT_TRUE(read_state_file(p, back, exists, err)) << err;
  EXPECT_EQ(back, s);
  EXPECT_NE(read_text(p).find("law=mintime\n"), std::string::npos) << read_text(p);
  ::unlink(p.c_str());
}

TEST(StateFile, FilesWithoutALawReadAsEq13AndABadLawIsRefused) {
  const std::string p = temp_path("nolaw");
  write_text(p, "target_rad=-0.2\nwn_rad_s=1.7e-4\nzeta=1\nmode=maneuver\nauto_safe=0\n");
  PersistentState s;
  s.law = Law::MinTime;
  bool exists = false;
  std::string err;
  ASSERT_TRUE(read_state_file(p, s, exists, err)) << err;
  EXPECT_EQ(s.law, Law::Eq13);
  write_text(p, "target_rad=-0.2\nwn_rad_s=1.7e-4\nzeta=1\nmode=maneuver\nlaw=fastest\n");
  err.clear();
  EXPECT_FALSE(read_state_file(p, s, exists, err));
  EXPECT_NE(err.find("law must be eq13 or mintime"), std::string::npos) << err;
  EXPECT_EQ(err.find('\n'), std::string::npos) << err;
  ::unlink(p.c_str());
}

TEST(StateFile, FilesWithoutAutoSafeReadAsNotInAutoSafe) {
  const std::string p = temp_path("noauto");
  write_text(p, "target_rad=-0.2\nwn_rad_s=1.7e-4\nzeta=1\nmode=maneuver\n");
  PersistentState s;
  s.auto_safe = true;
  bool exists = false;
  std::string err;
  ASSERT_TRUE(read_state_file(p, s, exists, err)) << err;
  EXPECT_FALSE(s.auto_safe);
  write_text(p, "target_rad=-0.2\nwn_rad_s=1.7e-4\nzeta=1\nmode=maneuver\nauto_safe=yes\n");
  EXPECT_FALSE(read_state_file(p, s, exists, err));
  ::unlink(p.c_str());
}

TEST(StateFile, TheTemporaryIsNewPrivateAndNeverFollowsAPlantedSymlink) {
  const std::string p = temp_path("symlink");
  const std::string victim = temp_path("victim");
  write_text(victim, "precious\n");
  ::unlink((p + ".tmp").c_str());
  ASSERT_EQ(::symlink(victim.c_str(), (p + ".tmp").c_str()), 0);  // the old fixed name
  std::string err;
  ASSERT_TRUE(write_state_file(p, PersistentState{-0.25, 2e-4, 1.5, ModeRequest::Hold}, err)) << err;
  EXPECT_EQ(read_text(victim), "precious\n") << "the symlink's target was overwritten";
  struct stat st {};
  ASSERT_EQ(::lstat(p.c_str(), &st), 0);
  EXPECT_TRUE(S_ISREG(st.st_mode));
  EXPECT_EQ(st.st_mode & 0777, 0600u) << "the state file is private";
  ::unlink((p + ".tmp").c_str());
  EXPECT_EQ(files_starting_with(p + ".tmp"), 0);
  ::unlink(p.c_str());
  ::unlink(victim.c_str());
}

TEST(StateFile, MissingFileIsNotAnError) {
  PersistentState s;
  bool exists = true;
  std::string err;
  EXPECT_TRUE(read_state_file(temp_path("missing"), s, exists, err));
  EXPECT_FALSE(exists);
}

TEST(StateFile, MalformedFilesAreOneLineErrors) {
  const std::vector<std::string> bad = {
      "target_rad=-0.2\nwn_rad_s=1.7e-4\nzeta=1\n",                    // no mode
      "target_rad=-0.2\nwn_rad_s=1.7e-4\nzeta=1\nmode=fly\n",          // bad mode
      "target_rad=nan\nwn_rad_s=1.7e-4\nzeta=1\nmode=hold\n",          // not finite
      "target_rad=-0.2\nwn_rad_s=fast\nzeta=1\nmode=hold\n",           // not a number
      "target_rad=-0.2\nwn_rad_s=1.7e-4\nzeta=1\nmode=hold\nx=1\n",    // unknown key
      "garbage\n",
      "",
  };
  const std::string p = temp_path("bad");
  for (const auto& text : bad) {
    write_text(p, text);
    PersistentState s;
    bool exists = false;
    std::string err;
    EXPECT_FALSE(read_state_file(p, s, exists, err)) << text;
    EXPECT_FALSE(err.empty());
    EXPECT_EQ(err.find('\n'), std::string::npos) << err;
  }
  ::unlink(p.c_str());
}

TEST(StateFile, SaverWritesTheLastPostedState) {
  const std::string p = temp_path("saver");
  {
    StateSaver saver;
    saver.start(p);
    for (int i = 0; i < 100; ++i) {
      saver.post(PersistentState{-0.01 * i, 1e-4, 1.0, ModeRequest::Hold});
    }
    saver.post(PersistentState{-0.25, 2e-4, 1.5, ModeRequest::Safe});
    saver.stop();
    EXPECT_GE(saver.writes(), 1u);
    EXPECT_LE(saver.writes(), 101u);
    EXPECT_EQ(saver.failures(), 0u);
  }
  PersistentState s;
  bool exists = false;
  std::string err;
  ASSERT_TRUE(read_state_file(p, s, exists, err)) << err;
  EXPECT_EQ(s.target_rad, -0.25);
  EXPECT_EQ(s.wn_rad_s, 2e-4);
  EXPECT_EQ(s.zeta, 1.5);
  EXPECT_EQ(s.mode, ModeRequest::Safe);
  ::unlink(p.c_str());
}

TEST(StateFile, SaverReportsAnUnwritablePath) {
  StateSaver saver;
  saver.start("/nonexistent-dir/state");
  saver.post(PersistentState{-0.25, 2e-4, 1.5, ModeRequest::Hold});
  saver.stop();
  EXPECT_EQ(saver.writes(), 0u);
  EXPECT_GE(saver.failures(), 1u) << "every failed attempt is counted (stop() tries once more)";
  EXPECT_LE(saver.failures(), 2u);
  EXPECT_TRUE(saver.unsaved());
  EXPECT_NE(saver.last_error().find("/nonexistent-dir/state"), std::string::npos) << saver.last_error();
  EXPECT_EQ(saver.last_error().find('\n'), std::string::npos);
}

// A write that fails (its directory is missing) is not marked done: it is retried, with a
// growing backoff, until the directory appears, and then written.
TEST(StateFile, SaverRetriesAFailedWriteWithBackoffUntilItSucceeds) {
  const std::string dir = temp_path("retrydir");
  const std::string p = dir + "/state";
  ::rmdir(dir.c_str());
  StateSaver saver;
  saver.start(p);
  saver.post(PersistentState{-0.25, 2e-4, 1.5, ModeRequest::Hold});
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  const uint64_t failed = saver.failures();
  EXPECT_GE(failed, 2u) << "retried";
  EXPECT_LE(failed, 7u) << "backoff: a fixed 20 ms retry would have tried about 20 times";
  EXPECT_TRUE(saver.unsaved());
  EXPECT_EQ(saver.writes(), 0u);
  ASSERT_EQ(::mkdir(dir.c_str(), 0700), 0);
  for (int i = 0; i < 100 && saver.writes() == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(saver.writes(), 1u);
  EXPECT_FALSE(saver.unsaved());
  saver.stop();
  PersistentState s;
  bool exists = false;
  std::string err;
  ASSERT_TRUE(read_state_file(p, s, exists, err)) << err;
  EXPECT_EQ(s.target_rad, -0.25);
  EXPECT_EQ(s.mode, ModeRequest::Hold);
  ::unlink(p.c_str());
  ::rmdir(dir.c_str());
}

// A truncated or corrupt file does not stop a restart: tether-fw starts in STANDBY (whatever
// --mode says), with the command line's target and gains, and one warning line saying why.
TEST(StateFile, ACorruptOrTruncatedFileStartsInStandbyWithAWarning) {
  const std::string p = temp_path("corrupt");
  for (const std::string& text : {std::string("target_rad=-0.3\nwn_rad_s=1.7e-4\nze"),  // truncated
                                 std::string("\x01\x02garbage"), std::string(""),
                                 std::string("target_rad=7\nwn_rad_s=1.7e-4\nzeta=1\nmode=maneuver\n")}) {
    write_text(p, text);
    FwOptions o;
    const ParseResult r =
        parse({"tether-fw", "--state-file", p, "--target", "-20", "--mode", "maneuver"}, o);
    ASSERT_TRUE(r.run) << "refused to start: " << r.message;
    EXPECT_EQ(o.mode, ModeRequest::Standby) << text;
    EXPECT_FALSE(o.state_restored);
    EXPECT_FALSE(o.state_auto_safe);
    EXPECT_NEAR(o.params.controller.target_deg, -20.0, 1e-12);
    EXPECT_NE(o.state_warning.find(p), std::string::npos) << o.state_warning;
    EXPECT_NE(o.state_warning.find("STANDBY"), std::string::npos) << o.state_warning;
    EXPECT_EQ(o.state_warning.find('\n'), std::string::npos) << o.state_warning;
  }
  ::unlink(p.c_str());
}

TEST(StateFile, CliRestoresTheStateOverTheCommandLine) {
  const std::string p = temp_path("cli");
  std::string err;
  ASSERT_TRUE(write_state_file(p, PersistentState{deg_to_rad(-20.0), 2e-4, 1.5, ModeRequest::Hold},
                               err));
  const std::vector<std::string> args = {"tether-fw", "--state-file", p,    "--target",
                                         "-14.08",    "--mode",       "maneuver"};
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  FwOptions o;
  const ParseResult r = parse_fw_args(static_cast<int>(argv.size()), argv.data(), o);
  ASSERT_TRUE(r.run) << r.message;
  EXPECT_TRUE(o.state_restored);
  EXPECT_NEAR(o.params.controller.target_deg, -20.0, 1e-12);
  EXPECT_EQ(o.params.controller.wn_rad_s, 2e-4);
  EXPECT_EQ(o.params.controller.zeta, 1.5);
  EXPECT_EQ(o.mode, ModeRequest::Hold);
  EXPECT_EQ(o.params.controller.law, 0u);

  // The law is restored over --law as the target is over --target: a resumed maneuver keeps it.
  PersistentState fast{deg_to_rad(-20.0), 2e-4, 1.5, ModeRequest::Maneuver};
  fast.law = Law::MinTime;
  ASSERT_TRUE(write_state_file(p, fast, err)) << err;
  std::vector<std::string> args_law = args;
  args_law.insert(args_law.end(), {"--law", "eq13"});
  FwOptions ol;
  const ParseResult rl = parse(args_law, ol);
  ASSERT_TRUE(rl.run) << rl.message;
  EXPECT_EQ(ol.params.controller.law, 1u);
  EXPECT_EQ(ol.mode, ModeRequest::Maneuver);

  write_text(p, "target_rad=-1.5707963\nwn_rad_s=1.7e-4\nzeta=1\nmode=hold\n");  // -90 deg
  FwOptions o2;
  const ParseResult r2 = parse_fw_args(static_cast<int>(argv.size()), argv.data(), o2);
  EXPECT_FALSE(r2.run) << "an infeasible restored target is refused like --target";
  EXPECT_EQ(r2.exit_code, 2);
  ::unlink(p.c_str());
}

TEST(StateFile, RestartedControllerResumesWithoutAJumpInTheCommand) {
  Params p;
  p.controller.target_deg = -14.08;
  p.estimator.enabled = 0;  // the raw-sample path: its sensor faults send to SAFE
  const Physics ph(p);
  Controller before(ph, SafetyParams{}, ModeRequest::Maneuver);
  OperatorRequest q;
  q.set_target = true;
  q.target_rad = deg_to_rad(-20.0);
  ASSERT_EQ(before.request(q), RequestResult::Accepted);
  // The same state every second: a rate this small moves theta less than the frozen-sensor
  // check's minimum (1e-6 rad per sample), so the repeated reading is plausible.
  TetherState x{deg_to_rad(-60.0), 5e-7};
  ControllerOutput last{};
  for (uint32_t k = 0; k < 20; ++k) {
    SensedInput in;
    in.has_sample = true;
    in.sample_time_s = k;
    in.x = x;
    last = before.step(in, 1.0);
  }
  ASSERT_EQ(last.mode, Mode::Maneuver);
  const PersistentState saved = snapshot(before);
  EXPECT_EQ(saved.mode, ModeRequest::Maneuver);

  Params p2 = p;
  p2.controller.target_deg = rad_to_deg(saved.target_rad);
  p2.controller.wn_rad_s = saved.wn_rad_s;
  p2.controller.zeta = saved.zeta;
  Controller after(Physics(p2), SafetyParams{}, saved.mode);
  ControllerOutput o{};
  for (uint32_t k = 20; k < 22; ++k) {  // BOOT -> STANDBY -> MANEUVER
    SensedInput in;
    in.has_sample = true;
    in.sample_time_s = k;
    in.x = x;
    o = after.step(in, 1.0);
  }
  ASSERT_EQ(o.mode, Mode::Maneuver);
  EXPECT_NEAR(o.command.res_u_ohm, last.command.res_u_ohm, 1e-9 * last.command.res_u_ohm);
}

TEST(StateFile, TheSnapshotCarriesTheLawInForceAndALawRequestChangesIt) {
  Params p;
  p.controller.target_deg = -14.08;
  p.controller.law = 1;
  Controller c(Physics(p), SafetyParams{}, ModeRequest::Standby);
  EXPECT_EQ(snapshot(c).law, Law::MinTime);
  OperatorRequest q;
  q.set_law = true;
  q.law = Law::Eq13;
  ASSERT_EQ(c.request(q), RequestResult::Accepted);
  EXPECT_EQ(snapshot(c).law, Law::Eq13);
}

TEST(StateFile, OperatorModeIsWhatARestartShouldResume) {
  Params raw;
  raw.estimator.enabled = 0;  // the raw-sample path: its sensor faults send to SAFE
  const Physics ph{raw};
  Controller c(ph, SafetyParams{}, ModeRequest::Maneuver);
  EXPECT_EQ(c.operator_mode(), ModeRequest::Maneuver) << "pending in BOOT";
  SensedInput in;
  in.has_sample = true;
  in.x = TetherState{deg_to_rad(-82.82), 0.0};
  for (uint32_t k = 0; k < 3; ++k) {
    in.sample_time_s = k;
    c.step(in, 1.0);
  }
  in.sample_time_s = 3;
  in.e2e_rejected = 1;
  ASSERT_EQ(c.step(in, 1.0).mode, Mode::Safe);
  EXPECT_EQ(c.operator_mode(), ModeRequest::Maneuver) << "auto SAFE returns to MANEUVER";
  // ... but a restart must not go BOOT, STANDBY, MANEUVER unchecked: the state says auto SAFE,
  // and a controller restored from it starts in auto SAFE.
  const PersistentState saved = snapshot(c);
  EXPECT_EQ(saved.mode, ModeRequest::Maneuver);
  EXPECT_TRUE(saved.auto_safe);
  const std::string p = temp_path("autosafe");
  std::string err;
  ASSERT_TRUE(write_state_file(p, saved, err)) << err;
  FwOptions o;
  ASSERT_TRUE(parse({"tether-fw", "--state-file", p}, o).run);
  EXPECT_EQ(o.mode, ModeRequest::Maneuver);
  EXPECT_TRUE(o.state_auto_safe);
  ::unlink(p.c_str());
  Controller restarted(ph, SafetyParams{}, o.mode, o.state_auto_safe);
  EXPECT_EQ(restarted.mode(), Mode::Safe);
  for (uint32_t k = 0; k < 3; ++k) {  // healthy, but fewer than recover_cycles
    SensedInput h;
    h.has_sample = true;
    h.sample_time_s = 10 + k;
    h.x = TetherState{deg_to_rad(-82.82), 0.0};
    EXPECT_EQ(restarted.step(h, 1.0).mode, Mode::Safe) << k;
  }
  EXPECT_TRUE(snapshot(restarted).auto_safe);
  OperatorRequest q;
  q.mode = ModeRequest::Safe;
  ASSERT_EQ(c.request(q), RequestResult::Accepted);
  EXPECT_EQ(c.operator_mode(), ModeRequest::Safe);
}

}  // namespace
}  // namespace tether::fw
