// candump -l log format: writer, reader, malformed input, interop with can-utils' log2asc
// and with cantools' log pattern.
// g++ 12 with -fsanitize=address reports a false -Wmaybe-uninitialized inside std::regex.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include "can/bus/candump_log.hpp"

#include <gtest/gtest.h>
#include <linux/can/error.h>

#include <cstdlib>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>

#include "tests/can/bus/test_util.hpp"

namespace tether::can {
namespace {

using test::make_frame;
constexpr int64_t kTs = 1436509052'249713'000;

TEST(CandumpFormat, ClassicFrameLineMatchesCandump) {
  EXPECT_EQ(format_candump_line(kTs, "vcan0", make_frame(0x123, {0xDE, 0xAD, 0xBE, 0xEF})),
            "(1436509052.249713) vcan0 123#DEADBEEF");
  EXPECT_EQ(format_candump_line(kTs, "vcan0", make_frame(0x7, {})), "(1436509052.249713) vcan0 007#");
}

TEST(CandumpFormat, ExtendedRemoteAndErrorFrames) {
  EXPECT_EQ(format_candump_line(kTs, "can0", make_frame(0x1F334455 | CAN_EFF_FLAG, {0x11, 0x22})),
            "(1436509052.249713) can0 1F334455#1122");
  EXPECT_EQ(format_candump_line(kTs, "can0", make_frame(0x123 | CAN_RTR_FLAG, {})), "(1436509052.249713) can0 123#R");
  auto rtr4 = make_frame(0x123 | CAN_RTR_FLAG, {});
  rtr4.can_dlc = 4;
  EXPECT_EQ(format_candump_line(kTs, "can0", rtr4), "(1436509052.249713) can0 123#R4");
  ::can_frame err{};
  err.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  err.can_dlc = CAN_ERR_DLC;
  EXPECT_EQ(format_candump_line(kTs, "can0", err), "(1436509052.249713) can0 20000040#0000000000000000");
}

TEST(CandumpFormat, SmallAndNegativeTimestampsArePadded) {
  EXPECT_EQ(format_candump_line(1'000'001'000, "vcan0", make_frame(0x1, {1})), "(0000000001.000001) vcan0 001#01");
  EXPECT_EQ(format_candump_line(-5, "vcan0", make_frame(0x1, {1})), "(0000000000.000000) vcan0 001#01");
}

TEST(CandumpFormat, AppendingAddsTheSameLineAndReusesTheBuffer) {
  std::string out = "x";
  const auto f = make_frame(0x123, {0xDE, 0xAD, 0xBE, 0xEF});
  append_candump_line(out, kTs, "vcan0", f);
  // Built with +=, not "x" + std::string&&: gcc 12 -O3 warns a false -Wrestrict on that operator+
  // once inlined into this file's unity batch (gcc bug 105329).
  std::string want = "x";
  want += format_candump_line(kTs, "vcan0", f);
  EXPECT_EQ(out, want);
  out.reserve(256);
  const char* buffer = out.data();
  out.clear();
  for (int i = 0; i < 3; ++i) append_candump_line(out, kTs, "vcan0", f);
  EXPECT_EQ(out.data(), buffer);  // no new buffer while it has room
  EXPECT_EQ(out, format_candump_line(kTs, "vcan0", f) + format_candump_line(kTs, "vcan0", f) +
                     format_candump_line(kTs, "vcan0", f));
}

TEST(CandumpParse, ReadsWhatCandumpWrites) {
  CandumpEntry e;
  std::string err;
  ASSERT_TRUE(parse_candump_line("(1436509052.249713) vcan0 123#DEADBEEF", e, err)) << err;
  EXPECT_EQ(e.timestamp_ns, kTs);
  EXPECT_EQ(e.channel, "vcan0");
  EXPECT_TRUE(test::same_frame(e.frame, make_frame(0x123, {0xDE, 0xAD, 0xBE, 0xEF})));
  ASSERT_TRUE(parse_candump_line("(1436509052.249713) vcan0 20000040#0000000000000000\r\n", e, err)) << err;
  EXPECT_EQ(e.frame.can_id, CAN_ERR_FLAG | CAN_ERR_BUSOFF);  // no EFF flag on error frames
  ASSERT_TRUE(parse_candump_line("(1.5) can1 00000123#", e, err)) << err;
  EXPECT_EQ(e.frame.can_id, 0x123u | CAN_EFF_FLAG);
  EXPECT_EQ(e.timestamp_ns, 1'500'000'000);
  ASSERT_TRUE(parse_candump_line("(1.000001) can1 123#R3", e, err)) << err;
  EXPECT_EQ(e.frame.can_id, 0x123u | CAN_RTR_FLAG);
  EXPECT_EQ(e.frame.can_dlc, 3);
}

TEST(CandumpParse, AcceptsDotSeparatorsRawDlcAndDirectionMarker) {
  CandumpEntry e;
  std::string err;
  ASSERT_TRUE(parse_candump_line("(1.0) vcan0 123#11.22.33 T", e, err)) << err;
  EXPECT_TRUE(test::same_frame(e.frame, make_frame(0x123, {0x11, 0x22, 0x33})));
  ASSERT_TRUE(parse_candump_line("(1.0) vcan0 123#1122334455667788_C", e, err)) << err;
  EXPECT_EQ(e.frame.can_dlc, 8);
  EXPECT_EQ(e.frame.len8_dlc, 0xC);
  EXPECT_EQ(format_candump_line(1'000'000'000, "vcan0", e.frame), "(0000000001.000000) vcan0 123#1122334455667788_C");
}

TEST(CandumpParse, MalformedLinesAreRejectedWithAReason) {
  const char* bad[] = {
      "garbage",
      "(123) vcan0 123#00",
      "(1.5)vcan0 123#00",
      "(1.5) vcan0",
      "(1.5) vcan0 123",
      "(1.5) vcan0 1234#00",
      "(1.5) vcan0 800#00",
      "(1.5) vcan0 40000000#00",
      "(1.5) vcan0 12G#00",
      "(1.5) vcan0 123#0",
      "(1.5) vcan0 123#0G",
      "(1.5) vcan0 123#001122334455667788",
      "(1.5) vcan0 123##1AA",
      "(1.5) vcan0 123#R9",
      "(1.5) vcan0 123#00 extra",
      "(1.5) vcan0 123#1122_C",
      "(1.5) averyveryverylongname 123#00",
      "(1.1234567891) vcan0 123#00",
  };
  for (const char* l : bad) {
    CandumpEntry e;
    std::string err;
    EXPECT_FALSE(parse_candump_line(l, e, err)) << l;
    EXPECT_FALSE(err.empty()) << l;
    EXPECT_EQ(err.find('\n'), std::string::npos);
  }
}

TEST(CandumpLogText, ErrorsCarryLineNumbersAndGoodLinesSurvive) {
  const std::string text =
      "(1436509052.249713) vcan0 123#DEADBEEF\n"
      "not a frame\n"
      "\n"
      "(1436509052.249714) vcan0 124#\n"
      "(1436509052.249715) vcan0 125#0\n"
      "(1436509052.249716) vcan0 126#01";  // no final newline
  const CandumpLog log = parse_candump_text(text);
  ASSERT_TRUE(log.io_ok);
  EXPECT_EQ(log.lines, 6u);
  ASSERT_EQ(log.entries.size(), 3u);
  EXPECT_EQ(log.entries[2].frame.can_id, 0x126u);
  ASSERT_EQ(log.error_count, 2u);
  ASSERT_EQ(log.errors.size(), 2u);
  EXPECT_EQ(log.errors[0].line, 2u);
  EXPECT_EQ(log.errors[1].line, 5u);
  EXPECT_NE(log.errors[1].message.find("odd"), std::string::npos) << log.errors[1].message;
}

TEST(CandumpLogText, ManyErrorsAreAllCountedButOnlyTheFirstKept) {
  std::string text;
  for (int i = 0; i < 500; ++i) text += "junk\n";
  const CandumpLog log = parse_candump_text(text);
  EXPECT_EQ(log.error_count, 500u);
  EXPECT_EQ(log.errors.size(), kCandumpMaxErrorsKept);
}

::can_frame random_frame(std::mt19937& rng) {
  ::can_frame f{};
  const unsigned kind = rng() % 4;
  f.can_dlc = static_cast<uint8_t>(rng() % 9);
  for (unsigned i = 0; i < f.can_dlc; ++i) f.data[i] = static_cast<uint8_t>(rng());
  if (kind == 0) f.can_id = rng() & CAN_SFF_MASK;
  if (kind == 1) f.can_id = (rng() & CAN_EFF_MASK) | CAN_EFF_FLAG;
  if (kind == 2) {
    f.can_id = (rng() & CAN_SFF_MASK) | CAN_RTR_FLAG;
    std::memset(f.data, 0, sizeof f.data);
  }
  if (kind == 3) {
    f.can_id = CAN_ERR_FLAG | (rng() & CAN_ERR_MASK);
    f.can_dlc = CAN_ERR_DLC;
  }
  return f;
}

TEST(CandumpLogFile, WriterAndReaderRoundTripEveryFrameKind) {
  test::TempBusDir d;
  const std::string path = d.path + "/rt.log";
  std::mt19937 rng(12345);
  std::vector<RxFrame> sent;
  {
    CandumpWriter w;
    ASSERT_TRUE(w.open(path)) << w.error();
    int64_t ts = kTs;
    for (int i = 0; i < 3000; ++i) {
      ts += static_cast<int64_t>(rng() % 5'000'000) * 1000;  // whole microseconds
      sent.push_back(RxFrame{random_frame(rng), ts});
      w.write(sent.back(), "vcan0");
    }
    EXPECT_EQ(w.lines_written(), 3000u);
  }  // destructor flushes
  const CandumpLog log = read_candump_log(path);
  ASSERT_TRUE(log.io_ok) << log.io_error;
  EXPECT_EQ(log.error_count, 0u);
  ASSERT_EQ(log.entries.size(), sent.size());
  for (std::size_t i = 0; i < sent.size(); ++i) {
    const auto& e = log.entries[i];
    EXPECT_EQ(e.timestamp_ns, sent[i].timestamp_ns) << i;
    EXPECT_EQ(e.channel, "vcan0");
    EXPECT_EQ(e.frame.can_id, sent[i].frame.can_id) << i;
    EXPECT_EQ(e.frame.can_dlc, sent[i].frame.can_dlc) << i;
    EXPECT_EQ(std::memcmp(e.frame.data, sent[i].frame.data, 8), 0) << i;
  }
}

TEST(CandumpLogFile, FlushPutsBufferedLinesIntoTheFileAndCloseReportsSuccess) {
  test::TempBusDir d;
  const std::string path = d.path + "/fl.log";
  CandumpWriter w;
  ASSERT_TRUE(w.open(path));
  w.write(kTs, "vcan0", make_frame(0x1, {1}));
  EXPECT_EQ(read_candump_log(path).entries.size(), 0u);  // still buffered
  ASSERT_TRUE(w.flush());
  EXPECT_EQ(read_candump_log(path).entries.size(), 1u);
  w.write(kTs, "vcan0", make_frame(0x2, {2}));
  ASSERT_TRUE(w.close());
  EXPECT_EQ(read_candump_log(path).entries.size(), 2u);
  w.write(kTs, "vcan0", make_frame(0x3, {3}));  // closed: counted, not written
  EXPECT_EQ(w.dropped_lines(), 1u);
}

TEST(CandumpLogFile, UnopenableFilesGiveOneLineErrors) {
  CandumpWriter w;
  EXPECT_FALSE(w.open("/proc/no/such/dir/x.log"));
  EXPECT_NE(w.error().find("cannot open"), std::string::npos) << w.error();
  const CandumpLog log = read_candump_log("/no/such/file.log");
  EXPECT_FALSE(log.io_ok);
  EXPECT_NE(log.io_error.find("No such file"), std::string::npos) << log.io_error;
}

TEST(CandumpChannel, ChannelNamesAreWhatToolsAccept) {
  EXPECT_EQ(candump_channel_name("vcan0"), "vcan0");
  EXPECT_EQ(candump_channel_name("unix:rig"), "unixrig");
  EXPECT_EQ(candump_channel_name("mem:a-b.c"), "memabc");
  EXPECT_EQ(candump_channel_name(":::"), "can");
  EXPECT_EQ(candump_channel_name("unix:" + std::string(40, 'x')).size(), 15u);
}

TEST(CandumpInterop, LinesMatchCantoolsCandumpLogPattern) {
  // cantools.logreader.CandumpDefaultLogPattern (named groups removed for std::regex).
  const std::regex cantools(
      R"(^\s*?\(([\d.]+?)\)\s+?([a-zA-Z0-9]+)\s+?([0-9A-F]+?)#(#[0-9A-F])?(R|([0-9A-Fa-f]{2})*)(\s+[RT])?$)");
  std::mt19937 rng(7);
  for (int i = 0; i < 500; ++i) {
    ::can_frame f = random_frame(rng);
    if (f.can_id & CAN_RTR_FLAG) f.can_dlc = 0;  // cantools only knows "#R"
    const std::string l = format_candump_line(kTs + i * 1000, candump_channel_name("unix:rig"), f);
    EXPECT_TRUE(std::regex_match(l, cantools)) << l;
  }
}

TEST(CandumpInterop, Log2ascFromCanUtilsConvertsOurLog) {
  const std::string log2asc = TETHER_LOG2ASC;
  ASSERT_FALSE(log2asc.empty()) << "log2asc (can-utils) not found at configure time: run scripts/setup.sh";
  test::TempBusDir d;
  const std::string in = d.path + "/in.log", out = d.path + "/out.asc";
  {
    CandumpWriter w;
    ASSERT_TRUE(w.open(in));
    w.write(kTs, "vcan0", make_frame(0x123, {0xDE, 0xAD, 0xBE, 0xEF}));
    w.write(kTs + 87'000, "vcan0", make_frame(0x1F334455 | CAN_EFF_FLAG, {0x11, 0x22}));
    w.write(kTs + 187'000, "vcan0", make_frame(0x123 | CAN_RTR_FLAG, {}));
  }
  const std::string cmd = log2asc + " -I " + in + " -O " + out + " vcan0";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream f(out);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string asc = ss.str();
  EXPECT_NE(asc.find("0.000000 1  123             Rx   d 4 DE AD BE EF"), std::string::npos) << asc;
  EXPECT_NE(asc.find("0.000087 1  1F334455x       Rx   d 2 11 22"), std::string::npos) << asc;
  EXPECT_NE(asc.find("0.000187 1  123             Rx   r"), std::string::npos) << asc;
}

}  // namespace
}  // namespace tether::can
