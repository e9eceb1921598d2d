// SecOC-style authentication (can/codec/secoc.hpp): the AES-CMAC wrapper against RFC 4493, the
// authenticator frames, what the verifier rejects and why, freshness across restarts, key files.
#include "can/codec/secoc.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "can/codec/endpoint.hpp"

namespace tether::can::secoc {
namespace {

std::vector<uint8_t> hex(std::string_view h) {
  std::vector<uint8_t> v;
  for (std::size_t i = 0; i + 1 < h.size(); i += 2) v.push_back(static_cast<uint8_t>(std::stoi(std::string(h.substr(i, 2)), nullptr, 16)));
  return v;
}
Key key_of(std::string_view h) {
  Key k{};
  const auto v = hex(h);
  std::copy(v.begin(), v.end(), k.begin());
  return k;
}
std::vector<uint8_t> tag_of(Cmac& m, const std::vector<uint8_t>& msg) {
  Tag t{};
  EXPECT_TRUE(m.tag(msg, t));
  return {t.begin(), t.end()};
}

TEST(Cmac, MatchesTheRfc4493TestVectors) {
  Cmac m(key_of("2b7e151628aed2a6abf7158809cf4f3c"));
  ASSERT_TRUE(m.ok());
  const std::string m64 =
      "6bc1bee22e409f96e93d7e117393172aae2d8a571e03ac9c9eb76fac45af8e51"
      "30c81c46a35ce411e5fbc1191a0a52eff69f2445df4f9b17ad2b417be66c3710";
  EXPECT_EQ(tag_of(m, {}), hex("bb1d6929e95937287fa37d129b756746"));
  EXPECT_EQ(tag_of(m, hex(m64.substr(0, 32))), hex("070a16b46b4d4144f79bdd9dd04a287c"));
  EXPECT_EQ(tag_of(m, hex(m64.substr(0, 80))), hex("dfa66747de9ae63030ca32611497c827"));
  EXPECT_EQ(tag_of(m, hex(m64)), hex("51f0bebf7e3b9d92fc49741779363cfe"));
  // the context restarts per tag: the same message again gives the same tag
  EXPECT_EQ(tag_of(m, {}), hex("bb1d6929e95937287fa37d129b756746"));
}

TEST(Cmac, MovedFromWrapperIsNotUsable) {
  Cmac a(key_of("2b7e151628aed2a6abf7158809cf4f3c"));
  Cmac b(std::move(a));
  EXPECT_TRUE(b.ok());
  EXPECT_FALSE(a.ok());  // NOLINT(bugprone-use-after-move): the contract under test
  Tag t{};
  EXPECT_FALSE(a.tag({}, t));
}

TEST(SecOc, AuthenticatorIdsFollowTheirFramesAndAreFree) {
  EXPECT_EQ(auth_can_id(FrameId::ResistorSetpoint), 0x101);
  EXPECT_EQ(auth_can_id(FrameId::SimStep), 0x121);
  EXPECT_EQ(auth_can_id(FrameId::OperatorCommand), 0x201);
  EXPECT_EQ(auth_can_id(FrameId::FaultInject), 0x211);
  // the sensor group 0x110-0x112 and the telemetry pair 0x400/0x401: just after the group
  EXPECT_EQ(auth_can_id(FrameId::SensorAngle), 0x113);
  EXPECT_EQ(auth_can_id(FrameId::SensorRate), 0x114);
  EXPECT_EQ(auth_can_id(FrameId::SensorTime), 0x115);
  EXPECT_EQ(auth_can_id(FrameId::PlantElectrical), 0x402);
  EXPECT_EQ(auth_can_id(FrameId::PlantActuator), 0x403);
  EXPECT_EQ(auth_can_id(FrameId::ConfigDigest), 0x501);
  EXPECT_EQ(auth_can_id(FrameId::HeartbeatPlant), 0x721);
  EXPECT_EQ(auth_can_id(FrameId::ControllerStatus), 0);  // not protected
  EXPECT_EQ(auth_can_id(FrameId::OperatorLaw), 0x203);  // commands the controller: protected
  EXPECT_EQ(auth_can_id(FrameId::ControllerEstimate), 0);  // a status frame: displayed only
  for (FrameId p : kProtectedFrames) {
    EXPECT_EQ(find_frame(auth_can_id(p)), nullptr);
    EXPECT_GT(auth_can_id(p), frame_spec(p).can_id);
    EXPECT_EQ(auth_index(auth_can_id(p)), protected_index(p));
  }
  EXPECT_EQ(auth_index(0x201), protected_index(FrameId::OperatorCommand));
  EXPECT_EQ(auth_index(0x111), -1);
}

TEST(KeyText, EveryProtectedFrameCanHaveItsOwnKey) {
  std::string text;
  for (std::size_t i = 0; i < kProtectedCount; ++i) {
    char hex[40];
    std::snprintf(hex, sizeof hex, "%02zx0102030405060708090a0b0c0d0e0f", i);
    text += std::string(frame_spec(kProtectedFrames[i]).name) + " " + hex + "\n";
  }
  KeySet ks;
  std::string err;
  ASSERT_TRUE(parse_keys(text, ks, err)) << err;
  for (std::size_t i = 0; i < kProtectedCount; ++i) {
    ASSERT_TRUE(ks.keys[i].has_value());
    EXPECT_EQ((*ks.keys[i])[0], i);
  }
}

TEST(SecOc, MacInputIsDataIdThenFrameBytesThenFullFreshnessLowFirst) {
  ::can_frame f{};
  f.can_id = 0x100;
  f.len = 8;
  for (int i = 0; i < 8; ++i) f.data[i] = static_cast<uint8_t>(0x10 + i);
  std::array<uint8_t, 18> m{};
  ASSERT_EQ(mac_input(frame_spec(FrameId::ResistorSetpoint), f, 0x0102030405060708ull, m), 18u);
  const std::array<uint8_t, 18> want{0x00, 0xE1, 0x10, 0x11, 0x12, 0x13, 0x14, 0x15, 0x16,
                                     0x17, 0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01};
  EXPECT_EQ(m, want);
}

TEST(SecOc, FreshnessIsReconstructedNearTheReceiverClock) {
  const uint64_t t = 0x0000'0005'FFFF'FFF0ull;
  EXPECT_EQ(reconstruct_freshness(0xFFFFFFF0u, t), t);
  EXPECT_EQ(reconstruct_freshness(0x00000010u, t), 0x0000'0006'0000'0010ull);  // sender past the wrap
  EXPECT_EQ(reconstruct_freshness(0xFFFFFF00u, 0x0000'0006'0000'0010ull), 0x0000'0005'FFFF'FF00ull);
  EXPECT_EQ(reconstruct_freshness(0xFFFFFFFFu, 5), 0xFFFFFFFFull);  // no underflow near zero
}

// --- a sender and a receiver sharing a key --------------------------------------------------
const Key kKey = key_of("000102030405060708090a0b0c0d0e0f");
KeySet all_keys(const Key& k = kKey) {
  KeySet ks;
  for (auto& slot : ks.keys) slot = k;
  return ks;
}
constexpr uint64_t kT0 = 1'781'000'000'000'000ull;  // some wall clock, us since the epoch

struct Wire {
  Sender enc;  // E2E alive counters
  Signer sig{all_keys()};
  Verifier ver{all_keys()};
  ::can_frame setpoint(double ohm, uint16_t sample) {
    ::can_frame f{};
    EXPECT_EQ(enc.encode(ResistorSetpoint{false, ohm, sample}, f), EncodeStatus::Ok);
    return f;
  }
  ::can_frame auth_for(const ::can_frame& f, uint64_t t) {
    ::can_frame a{};
    EXPECT_TRUE(sig.sign(f, t, a));
    return a;
  }
  // Feeds frame then authenticator; the released frame or nullopt.
  std::optional<::can_frame> deliver(const ::can_frame& f, const ::can_frame& a, uint64_t t) {
    EXPECT_EQ(ver.on_frame(f, t), nullptr);  // held
    const ::can_frame* out = ver.on_frame(a, t);
    if (out == nullptr) return std::nullopt;
    return *out;
  }
};

bool same(const ::can_frame& a, const ::can_frame& b) {
  return a.can_id == b.can_id && a.len == b.len && std::equal(a.data, a.data + a.len, b.data);
}

TEST(SecOc, SignedFrameIsHeldThenReleasedByItsAuthenticator) {
  Wire w;
  const ::can_frame f = w.setpoint(545.38, 7);
  const ::can_frame a = w.auth_for(f, kT0);
  EXPECT_EQ(a.can_id, 0x101u);
  EXPECT_EQ(a.len, 8);
  const auto out = w.deliver(f, a, kT0 + 300);
  ASSERT_TRUE(out);
  EXPECT_TRUE(same(*out, f));
  EXPECT_EQ(w.ver.counters().verified_total(), 1u);
  EXPECT_EQ(w.ver.counters().rejected_total(), 0u);
  EXPECT_EQ(w.ver.newest_freshness(FrameId::ResistorSetpoint), kT0);
  // and the released frame decodes as before (E2E untouched)
  E2EReceiverState rx;
  ResistorSetpoint m{};
  EXPECT_TRUE(accepted(decode(*out, rx, m)));
  EXPECT_EQ(m.sample_counter, 7);
}

TEST(SecOc, TamperedPayloadIsBadMac) {
  Wire w;
  ::can_frame f = w.setpoint(545.38, 7);
  const ::can_frame a = w.auth_for(f, kT0);
  for (int bit = 0; bit < 64; ++bit) {
    Wire r;
    ::can_frame bad = f;
    bad.data[bit / 8] ^= static_cast<uint8_t>(1u << (bit % 8));
    EXPECT_FALSE(r.deliver(bad, a, kT0)) << bit;
    EXPECT_EQ(r.ver.counters().count(Reject::BadMac), 1u) << bit;
  }
}

TEST(SecOc, TamperedMacOrFreshnessIsBadMac) {
  for (int bit = 0; bit < 64; ++bit) {
    Wire w;
    const ::can_frame f = w.setpoint(545.38, 7);
    ::can_frame a = w.auth_for(f, kT0);
    a.data[bit / 8] ^= static_cast<uint8_t>(1u << (bit % 8));
    EXPECT_FALSE(w.deliver(f, a, kT0)) << bit;
    EXPECT_EQ(w.ver.counters().count(Reject::BadMac), 1u) << bit;
  }
}

TEST(SecOc, MacOverAnotherDataIdIsBadMac) {
  Wire w;
  const ::can_frame f = w.setpoint(545.38, 7);
  // An authenticator computed as if the frame had SimStep's data ID (a frame moved between ids).
  FrameSpec other = frame_spec(FrameId::ResistorSetpoint);
  other.data_id = frame_spec(FrameId::SimStep).data_id;
  std::array<uint8_t, 18> m{};
  const std::size_t n = mac_input(other, f, kT0, m);
  Cmac mac(kKey);
  Tag t{};
  ASSERT_TRUE(mac.tag(std::span<const uint8_t>(m.data(), n), t));
  ::can_frame a{};
  a.can_id = auth_can_id(FrameId::ResistorSetpoint);
  a.len = 8;
  for (int b = 0; b < 4; ++b) a.data[b] = static_cast<uint8_t>(kT0 >> (8 * b));
  for (int b = 0; b < 4; ++b) a.data[4 + b] = t[static_cast<std::size_t>(b)];
  EXPECT_FALSE(w.deliver(f, a, kT0));
  EXPECT_EQ(w.ver.counters().count(Reject::BadMac), 1u);
  // the correct data ID is accepted (same construction, so the forgery above differed only there)
  EXPECT_TRUE(w.deliver(f, w.auth_for(f, kT0), kT0));
}

TEST(SecOc, WrongKeyIsBadMac) {
  Wire w;
  Signer attacker(all_keys(key_of("ffeeddccbbaa99887766554433221100")));
  const ::can_frame f = w.setpoint(1.0, 9);
  ::can_frame a{};
  ASSERT_TRUE(attacker.sign(f, kT0, a));
  EXPECT_FALSE(w.deliver(f, a, kT0));
  EXPECT_EQ(w.ver.counters().count(Reject::BadMac), 1u);
}

TEST(SecOc, ReplayedFrameIsStaleFreshness) {
  Wire w;
  const ::can_frame f = w.setpoint(545.38, 7);
  const ::can_frame a = w.auth_for(f, kT0);
  ASSERT_TRUE(w.deliver(f, a, kT0));
  EXPECT_FALSE(w.deliver(f, a, kT0 + 1000));  // the same pair again
  EXPECT_EQ(w.ver.counters().count(Reject::StaleFreshness), 1u);
  // an older genuine pair recorded earlier is stale too
  Wire v;
  const ::can_frame f1 = v.setpoint(1.0, 1), f2 = v.setpoint(2.0, 2);
  const ::can_frame a1 = v.auth_for(f1, kT0), a2 = v.auth_for(f2, kT0 + 1000);
  ASSERT_TRUE(v.deliver(f2, a2, kT0 + 1000));
  EXPECT_FALSE(v.deliver(f1, a1, kT0 + 1000));
  EXPECT_EQ(v.ver.counters().count(Reject::StaleFreshness), 1u);
  EXPECT_EQ(v.ver.counters().count(Reject::MissingAuth), 0u);  // the replayed frame counted once
}

TEST(SecOc, SenderFreshnessStrictlyIncreasesWhenTheClockStandsStill) {
  Wire w;
  for (int i = 0; i < 5; ++i) {
    const ::can_frame f = w.setpoint(1.0 + i, static_cast<uint16_t>(i));
    EXPECT_TRUE(w.deliver(f, w.auth_for(f, kT0), kT0)) << i;  // same clock reading every time
    EXPECT_EQ(w.sig.last_freshness(FrameId::ResistorSetpoint), kT0 + static_cast<uint64_t>(i));
  }
}

TEST(SecOc, FreshnessSurvivesASenderRestartAndAClockGoneBackIsRejected) {
  Wire w;
  const ::can_frame f = w.setpoint(1.0, 1);
  ASSERT_TRUE(w.deliver(f, w.auth_for(f, kT0 + 5'000), kT0 + 5'000));
  // restart 2 s later: a fresh Signer (no state kept) and fresh E2E counters
  Sender enc2;
  Signer restarted(all_keys());
  ::can_frame g{};
  enc2.encode(ResistorSetpoint{false, 2.0, 1}, g);
  ::can_frame ga{};
  ASSERT_TRUE(restarted.sign(g, kT0 + 2'000'000, ga));
  EXPECT_TRUE(w.deliver(g, ga, kT0 + 2'000'000));
  // a restart whose wall clock went back before the newest accepted value: refused, not reused
  Signer back(all_keys());
  ::can_frame h = g, ha{};
  ASSERT_TRUE(back.sign(h, kT0 + 1'000'000, ha));
  EXPECT_FALSE(w.deliver(h, ha, kT0 + 2'000'100));
  EXPECT_EQ(w.ver.counters().count(Reject::StaleFreshness), 1u);
}

TEST(SecOc, AfterAReceiverRestartAReplayOlderThanMaxAgeIsStale) {
  Wire w;
  const ::can_frame f = w.setpoint(1.0, 1);
  const ::can_frame a = w.auth_for(f, kT0);
  Verifier fresh(all_keys());  // restarted receiver: no newest value
  EXPECT_EQ(fresh.on_frame(f, kT0 + 6'000'000), nullptr);
  EXPECT_EQ(fresh.on_frame(a, kT0 + 6'000'000), nullptr);  // 6 s old > max_age 5 s
  EXPECT_EQ(fresh.counters().count(Reject::StaleFreshness), 1u);
  Verifier fresh2(all_keys());
  EXPECT_EQ(fresh2.on_frame(f, kT0 + 1'000'000), nullptr);
  EXPECT_NE(fresh2.on_frame(a, kT0 + 1'000'000), nullptr);  // within max_age: accepted once
}

TEST(SecOc, AFrameSlippedInBeforeTheAuthenticatorIsDroppedAndTheGenuineOneGoesThrough) {
  Wire w;
  const ::can_frame genuine = w.setpoint(545.38, 7);
  const ::can_frame a = w.auth_for(genuine, kT0);
  Sender attacker;  // counter+1 takeover: same frame, attacker's content, E2E counter + 1
  attacker.e2e_state(FrameId::ResistorSetpoint).counter = w.enc.e2e_state(FrameId::ResistorSetpoint).counter;
  ::can_frame forged{};
  attacker.encode(ResistorSetpoint{true, 0.0, 8}, forged);
  EXPECT_EQ(w.ver.on_frame(genuine, kT0), nullptr);
  EXPECT_EQ(w.ver.on_frame(forged, kT0), nullptr);
  const ::can_frame* out = w.ver.on_frame(a, kT0);
  ASSERT_NE(out, nullptr);
  EXPECT_TRUE(same(*out, genuine));
  // the forged frame is still held: it expires without an authenticator
  EXPECT_EQ(w.ver.counters().count(Reject::MissingAuth), 0u);
  w.ver.expire(kT0 + 600'000);
  EXPECT_EQ(w.ver.counters().count(Reject::MissingAuth), 1u);
}

TEST(SecOc, FrameWithoutAuthenticatorIsNeverDeliveredAndCountedMissing) {
  Wire w;
  const ::can_frame f = w.setpoint(1.0, 1);
  EXPECT_EQ(w.ver.on_frame(f, kT0), nullptr);
  ::can_frame other{};  // any later frame (here an unprotected status frame) passes and expires the held one
  w.enc.encode(ControllerLoop{1, 0, 0}, other);
  EXPECT_EQ(w.ver.on_frame(other, kT0 + 100), &other);
  EXPECT_EQ(w.ver.counters().count(Reject::MissingAuth), 0u);
  EXPECT_EQ(w.ver.on_frame(other, kT0 + 500'001), &other);
  EXPECT_EQ(w.ver.counters().count(Reject::MissingAuth), 1u);
  // more unauthenticated frames than the hold table: the oldest are pushed out, counted
  for (int i = 0; i < 6; ++i) w.ver.on_frame(w.setpoint(1.0, static_cast<uint16_t>(i)), kT0 + 600'000);
  EXPECT_EQ(w.ver.counters().count(Reject::MissingAuth), 3u);
}

TEST(SecOc, AuthenticatorWithoutFrameIsUnpaired) {
  Wire w;
  const ::can_frame f = w.setpoint(1.0, 1);
  EXPECT_EQ(w.ver.on_frame(w.auth_for(f, kT0), kT0), nullptr);
  EXPECT_EQ(w.ver.counters().count(Reject::UnpairedAuth), 1u);
}

TEST(SecOc, KeyFileWithoutAFramesKeyRejectsThatFrameAsNoKey) {
  KeySet only_setpoint;
  only_setpoint.keys[static_cast<std::size_t>(protected_index(FrameId::ResistorSetpoint))] = kKey;
  Verifier v(only_setpoint);
  Sender enc;
  ::can_frame f{};
  enc.encode(FaultInject{true, 3, 0.01f}, f);
  EXPECT_EQ(v.on_frame(f, kT0), nullptr);
  EXPECT_EQ(v.counters().count(Reject::NoKey), 1u);
  Signer s(only_setpoint);
  ::can_frame a{};
  EXPECT_FALSE(s.sign(f, kT0, a));  // no key: not signed
  EXPECT_TRUE(s.signs(FrameId::ResistorSetpoint));
  EXPECT_FALSE(s.signs(FrameId::FaultInject));
}

TEST(SecOc, WithoutKeysEveryFramePassesAndAuthenticatorsAreDropped) {
  Verifier v(KeySet{});
  EXPECT_FALSE(v.enabled());
  Sender enc;
  ::can_frame f{};
  enc.encode(OperatorCommand{ControllerMode::Hold, 0.1, 0, 0}, f);
  EXPECT_EQ(v.on_frame(f, kT0), &f);
  Signer s(all_keys());
  ::can_frame a{};
  ASSERT_TRUE(s.sign(f, kT0, a));
  EXPECT_EQ(v.on_frame(a, kT0), nullptr);
  EXPECT_EQ(v.counters().auth_ignored, 1u);
  EXPECT_EQ(v.counters().rejected_total(), 0u);
  Signer none(KeySet{});
  EXPECT_FALSE(none.enabled());
  EXPECT_FALSE(none.sign(f, kT0, a));
}

TEST(SecOc, FramesThisNodeDoesNotVerifyPassUnchecked) {
  const std::array<FrameId, 1> plant_side{FrameId::FaultInject};
  Verifier v(all_keys(), plant_side);
  Sender enc;
  ::can_frame op{};
  enc.encode(OperatorCommand{ControllerMode::Hold, 0.1, 0, 0}, op);
  EXPECT_EQ(v.on_frame(op, kT0), &op);
  Signer s(all_keys());
  ::can_frame a{};
  s.sign(op, kT0, a);
  EXPECT_EQ(v.on_frame(a, kT0), nullptr);
  EXPECT_EQ(v.counters().auth_ignored, 1u);
  EXPECT_EQ(v.counters().rejected_total(), 0u);
}

// --- key files --------------------------------------------------------------------------------
class KeyFile : public ::testing::Test {
 protected:
  std::filesystem::path dir_;
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("secoc_test_" + std::to_string(::getpid()) + "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text, mode_t mode) {
    const auto p = dir_ / name;
    std::ofstream(p) << text;
    ::chmod(p.c_str(), mode);
    return p.string();
  }
};

TEST_F(KeyFile, Mode0600IsLoaded) {
  const std::string p = write("k", "# rig keys\n* 000102030405060708090a0b0c0d0e0f\n", 0600);
  KeySet ks;
  std::string err;
  ASSERT_TRUE(load_key_file(p, ks, err)) << err;
  for (const auto& k : ks.keys) EXPECT_EQ(k, kKey);
}

TEST_F(KeyFile, Mode0644IsRefusedWithOneLine) {
  const std::string p = write("k", "* 000102030405060708090a0b0c0d0e0f\n", 0644);
  KeySet ks;
  std::string err;
  EXPECT_FALSE(load_key_file(p, ks, err));
  EXPECT_FALSE(ks.any());
  EXPECT_NE(err.find("mode 0644"), std::string::npos) << err;
  EXPECT_NE(err.find("0600"), std::string::npos) << err;
  EXPECT_EQ(err.find('\n'), std::string::npos);
  ::chmod(p.c_str(), 0640);
  EXPECT_FALSE(load_key_file(p, ks, err));  // group read alone is refused too
}

TEST_F(KeyFile, SymlinkAndMissingFileAreRefused) {
  const std::string target = write("k", "* 000102030405060708090a0b0c0d0e0f\n", 0600);
  const auto link = dir_ / "link";
  std::filesystem::create_symlink(target, link);
  KeySet ks;
  std::string err;
  EXPECT_FALSE(load_key_file(link.string(), ks, err));
  EXPECT_NE(err.find("symbolic link"), std::string::npos) << err;
  EXPECT_FALSE(load_key_file((dir_ / "absent").string(), ks, err));
  EXPECT_NE(err.find("absent"), std::string::npos) << err;
}

TEST(KeyText, PerFrameEntriesOverrideTheDefault) {
  KeySet ks;
  std::string err;
  ASSERT_TRUE(parse_keys("OperatorCommand 2b7e151628aed2a6abf7158809cf4f3c  # operator's key\n"
                         "* 000102030405060708090A0B0C0D0E0F\n",
                         ks, err))
      << err;
  EXPECT_EQ(ks.key(FrameId::OperatorCommand), key_of("2b7e151628aed2a6abf7158809cf4f3c"));
  EXPECT_EQ(ks.key(FrameId::SimStep), kKey);
  EXPECT_EQ(ks.key(FrameId::SensorAngle), kKey);
  EXPECT_FALSE(ks.key(FrameId::ControllerStatus).has_value());  // not a protected frame
  KeySet one;
  ASSERT_TRUE(parse_keys("FaultInject 000102030405060708090a0b0c0d0e0f\n", one, err));
  EXPECT_TRUE(one.key(FrameId::FaultInject).has_value());
  EXPECT_FALSE(one.key(FrameId::ResistorSetpoint).has_value());
}

TEST(KeyText, MalformedEntriesAreRefusedNamingTheLine) {
  KeySet ks;
  std::string err;
  EXPECT_FALSE(parse_keys("", ks, err));
  EXPECT_NE(err.find("no key"), std::string::npos);
  EXPECT_FALSE(parse_keys("\n* 0001\n", ks, err));
  EXPECT_NE(err.find("line 2"), std::string::npos) << err;
  EXPECT_FALSE(parse_keys("* 000102030405060708090a0b0c0d0e0g\n", ks, err));
  EXPECT_FALSE(parse_keys("ControllerStatus 000102030405060708090a0b0c0d0e0f\n", ks, err));
  EXPECT_NE(err.find("unknown frame 'ControllerStatus'"), std::string::npos) << err;
  EXPECT_FALSE(parse_keys("* 000102030405060708090a0b0c0d0e0f extra\n", ks, err));
  EXPECT_FALSE(parse_keys("SimStep 000102030405060708090a0b0c0d0e0f\nSimStep 000102030405060708090a0b0c0d0e0f\n", ks, err));
  EXPECT_FALSE(ks.any());
}

}  // namespace
}  // namespace tether::can::secoc
