// The ULog reader and the PX4 conversion. Small logs built here cover every message type of the
// spec (nested formats, arrays, padding, multi-instance topics, appended data) and one fault
// each; every prefix and random byte flips of them, and of a real log, read or fail with
// FormatError naming an offset, never crash (the suite also runs under ASan + UBSan). The
// real logs of ../shared/data/px4_ulog (pyulog's test data) are checked for content when
// present.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "uavkf/io/px4_log.hpp"
#include "uavkf/io/ulog.hpp"

namespace uavkf::io {
namespace test_ulog {

namespace fs = std::filesystem;

template <class T>
std::string raw(T v) {
  std::string s(sizeof v, '\0');
  std::memcpy(s.data(), &v, sizeof v);
  return s;
}

// A ULog file written message by message; `starts` holds each message's offset.
struct UlogBuilder {
  std::string bytes;
  std::vector<std::size_t> starts;

  explicit UlogBuilder(std::uint8_t version = 1) {
    bytes = std::string("\x55\x4c\x6f\x67\x01\x12\x35", 7) + char(version) + raw<std::uint64_t>(1000);
  }
  UlogBuilder& message(char type, const std::string& body) {
    starts.push_back(bytes.size());
    bytes += raw(static_cast<std::uint16_t>(body.size())) + type + body;
    return *this;
  }
  UlogBuilder& key_value(char type, const std::string& key, const std::string& value,
                         const std::string& before = "") {
    return message(type, before + char(key.size()) + key + value);
  }
  UlogBuilder& subscribe(std::uint8_t multi_id, std::uint16_t msg_id, const std::string& name) {
    return message('A', char(multi_id) + raw(msg_id) + name);
  }
  UlogBuilder& data(std::uint16_t msg_id, const std::string& row) { return message('D', raw(msg_id) + row); }
};

// A log written to a file for read_px4_log, removed again when this goes out of scope. Per
// process, so concurrent test runs do not share files.
class TempLog {
 public:
  TempLog(const std::string& bytes, const std::string& name)
      : path_(fs::temp_directory_path() / ("uavkf_test_" + std::to_string(::getpid()) + "_" + name)) {
    std::ofstream(path_, std::ios::binary) << bytes;
  }
  ~TempLog() { fs::remove(path_); }
  TempLog(const TempLog&) = delete;
  TempLog& operator=(const TempLog&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

std::string slurp(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// One `outer` row: timestamp, in[0..1].v[0..1], labels, k, flag; without the trailing padding
// (as PX4's logger writes it) unless `padded`.
std::string outer_row(std::uint64_t t, float v0, std::int16_t k, bool padded = false) {
  std::string row = raw(t);
  for (int i = 0; i < 2; ++i)
    row += raw(v0 + 2.0f * i) + raw(v0 + 2.0f * i + 1.0f) + std::string(3, '\0') + "abcd";
  row += raw(k) + char(1);
  return padded ? row + std::string(5, '\0') : row;
}

// Every message type once or more.
UlogBuilder rich_log() {
  UlogBuilder b;
  b.message('B', std::string(16, '\0') + std::string(24, '\0'));
  b.message('F', "outer:uint64_t timestamp;inner[2] in;int16_t k;bool flag;uint8_t[5] _padding0;");
  b.message('F', "inner:float[2] v;uint8_t[3] _padding0;char[4] label;");  // used before defined
  b.message('F', "tick:uint16_t timestamp;int32_t n;");
  b.key_value('I', "char[3] sys_name", "PX4");
  b.key_value('I', "uint32_t ver_sw_release", raw<std::uint32_t>(0x010402ff));
  b.key_value('I', "float[3] offsets", raw(1.0f) + raw(2.0f) + raw(3.0f));
  b.key_value('M', "char[5] perf", "hello", std::string(1, '\0'));
  b.key_value('M', "char[6] perf", " world", std::string(1, '\1'));
  b.key_value('M', "char[5] perf", "again", std::string(1, '\0'));
  b.key_value('P', "int32_t MAV_SYS_ID", raw<std::int32_t>(1));
  b.key_value('P', "float EKF2_GPS_DELAY", raw(110.0f));
  b.key_value('Q', "float EKF2_GPS_DELAY", raw(100.0f), std::string(1, '\1'));
  b.key_value('Q', "int32_t MAV_SYS_ID", raw<std::int32_t>(2), std::string(1, '\3'));
  b.subscribe(0, 0, "outer");
  b.subscribe(1, 1, "outer");
  b.subscribe(0, 2, "tick");
  b.message('L', '6' + raw<std::uint64_t>(5) + "[commander] Takeoff detected");
  b.data(0, outer_row(100, 1.0f, -7));
  b.data(1, outer_row(150, 10.0f, 3, true));
  b.message('S', "\x2f\x73\x13\x20\x25\x0c\xbb\x12");
  b.data(0, outer_row(200, 5.0f, 8));
  b.message('O', raw<std::uint16_t>(20));
  b.key_value('P', "float EKF2_GPS_DELAY", raw(120.0f));
  b.message('C', '3' + raw<std::uint16_t>(7) + raw<std::uint64_t>(250) + "tagged");
  b.data(2, raw<std::uint16_t>(65000) + raw<std::int32_t>(1));
  b.data(2, raw<std::uint16_t>(100) + raw<std::int32_t>(2));
  b.message('R', raw<std::uint16_t>(1));
  return b;
}

UlogFile read_bytes(const std::string& bytes, const UlogOptions& options = {}) {
  return read_ulog({reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()}, "test.ulg", options);
}

// The offset a FormatError names ("FILE: offset N: reason"); fails the test if there is none.
std::size_t error_offset(const FormatError& e) {
  const std::string what = e.what();
  const std::size_t at = what.find(": offset ");
  std::size_t offset = 0, end = 0;
  if (at != std::string::npos) offset = std::stoul(what.substr(at + 9), &end);
  EXPECT_TRUE(end > 0 && what.compare(at + 9 + end, 2, ": ") == 0) << what;
  return offset;
}

// Expects FormatError at `offset` with `reason` in its message.
void expect_error(const std::string& bytes, std::size_t offset, const std::string& reason,
                  const UlogOptions& options = {}) {
  try {
    read_bytes(bytes, options);
    ADD_FAILURE() << "no error; expected '" << reason << "'";
  } catch (const FormatError& e) {
    EXPECT_EQ(error_offset(e), offset) << e.what();
    EXPECT_NE(std::string(e.what()).find(reason), std::string::npos) << e.what();
  }
}

TEST(Ulog, ReadsEveryMessageType) {
  const UlogFile u = read_bytes(rich_log().bytes);
  EXPECT_EQ(u.version, 1);
  EXPECT_EQ(u.start_us, 1000u);
  EXPECT_FALSE(u.truncated_at);
  ASSERT_EQ(u.topics.size(), 3u);

  const UlogTopic* outer = u.topic("outer");
  ASSERT_NE(outer, nullptr);
  EXPECT_EQ(outer->format_size, 46u);
  EXPECT_EQ(outer->row_size, 41u);  // stored without the trailing padding
  std::vector<std::string> names;
  for (const UlogColumn& c : outer->columns) names.push_back(c.name);
  EXPECT_EQ(names, (std::vector<std::string>{"timestamp", "in[0].v[0]", "in[0].v[1]", "in[1].v[0]",
                                             "in[1].v[1]", "k", "flag"}));
  EXPECT_EQ(outer->find("in[1].v[0]")->offset, 23u);  // 8 + (8 + 3 + 4)
  ASSERT_EQ(outer->size(), 2u);
  EXPECT_EQ(outer->timestamp_us(), (std::vector<double>{100, 200}));
  EXPECT_EQ(outer->column("in[1].v[1]"), (std::vector<double>{4, 8}));
  EXPECT_EQ(outer->column("k"), (std::vector<double>{-7, 8}));
  EXPECT_EQ(outer->column("flag"), (std::vector<double>{1, 1}));
  EXPECT_THROW(outer->column("in[0].label"), std::out_of_range);  // strings are not columns

  const UlogTopic* second = u.topic("outer", 1);
  ASSERT_NE(second, nullptr);
  EXPECT_EQ(second->column("in[0].v[0]"), (std::vector<double>{10}));
  // The uint16 timestamp wraps after 65535 µs.
  EXPECT_EQ(u.topic("tick")->timestamp_us(), (std::vector<double>{65000, 65636}));

  EXPECT_EQ(std::get<std::string>(u.info.at("sys_name")), "PX4");
  EXPECT_EQ(std::get<double>(u.info.at("ver_sw_release")), 0x010402ff);
  EXPECT_EQ(std::get<std::vector<double>>(u.info.at("offsets")), (std::vector<double>{1, 2, 3}));
  const auto& perf = u.info_multi.at("perf");
  ASSERT_EQ(perf.size(), 2u);
  EXPECT_EQ(perf[0], (std::vector<UlogValue>{std::string("hello"), std::string(" world")}));
  EXPECT_EQ(perf[1], (std::vector<UlogValue>{std::string("again")}));

  EXPECT_EQ(u.parameters.at("MAV_SYS_ID"), 1.0);
  EXPECT_EQ(u.parameters.at("EKF2_GPS_DELAY"), 110.0);
  ASSERT_EQ(u.parameter_changes.size(), 1u);
  EXPECT_EQ(u.parameter_changes[0].t_us, 200u);
  EXPECT_EQ(u.parameter_changes[0].value, 120.0);
  EXPECT_EQ(u.default_parameters_system.at("EKF2_GPS_DELAY"), 100.0);
  EXPECT_EQ(u.default_parameters_system.at("MAV_SYS_ID"), 2.0);
  EXPECT_EQ(u.default_parameters_setup.size(), 1u);

  ASSERT_EQ(u.messages.size(), 2u);
  EXPECT_EQ(u.messages[0].level, 6);
  EXPECT_FALSE(u.messages[0].tag);
  EXPECT_EQ(u.messages[0].text, "[commander] Takeoff detected");
  EXPECT_EQ(u.messages[1].level, 3);
  EXPECT_EQ(u.messages[1].tag, 7);
  EXPECT_EQ(u.messages[1].t_us, 250u);
  ASSERT_EQ(u.dropouts.size(), 1u);
  EXPECT_EQ(u.dropouts[0].duration_ms, 20);
  EXPECT_EQ(u.dropouts[0].t_us, 200u);
}

TEST(Ulog, ReadsAppendedDataAfterAMessageCutAtTheOffset) {
  UlogBuilder b;
  b.message('B', std::string(8, '\0') + '\1' + std::string(7, '\0') + std::string(24, '\0'));
  b.message('F', "t:uint64_t timestamp;float x;");
  b.subscribe(0, 0, "t");
  b.data(0, raw<std::uint64_t>(1) + raw(1.0f));
  const std::string cut = raw<std::uint16_t>(14) + 'D' + raw<std::uint16_t>(0) + "\2\0";
  b.bytes += cut;  // the writer stopped inside this message
  const std::uint64_t offset = b.bytes.size();
  b.bytes.replace(16 + 3 + 16, 8, raw(offset));
  b.data(0, raw<std::uint64_t>(3) + raw(3.0f));
  b.message('L', '4' + raw<std::uint64_t>(3) + "hardfault");
  const UlogFile u = read_bytes(b.bytes);
  EXPECT_EQ(u.appended_offsets, (std::vector<std::uint64_t>{offset}));
  EXPECT_EQ(u.topic("t")->timestamp_us(), (std::vector<double>{1, 3}));
  EXPECT_EQ(u.messages.size(), 1u);
  EXPECT_FALSE(u.truncated_at);
}

TEST(Ulog, ToleratesAnOldVersionWithoutFlagBits) {
  UlogBuilder b(0);
  b.message('F', "t:uint64_t timestamp;");
  b.subscribe(0, 0, "t");
  b.data(0, raw<std::uint64_t>(7));
  const UlogFile u = read_bytes(b.bytes);
  EXPECT_EQ(u.version, 0);
  EXPECT_EQ(u.topic("t")->size(), 1u);
}

// A valid log with one message appended, to get one fault each.
std::string with(char type, const std::string& body) {
  UlogBuilder b = rich_log();
  b.message(type, body);
  return b.bytes;
}

TEST(Ulog, MalformedInputIsAnErrorAtItsOffset) {
  std::string bytes = rich_log().bytes;
  bytes[0] = 'X';
  expect_error(bytes, 0, "wrong magic");
  expect_error(rich_log().bytes.substr(0, 10), 0, "shorter than the 16-byte header");

  UlogBuilder flags;
  flags.message('B', std::string(9, '\0') + '\1' + std::string(30, '\0'));
  expect_error(flags.bytes, 16, "unknown incompatible flag bits");
  UlogBuilder short_flags;
  short_flags.message('B', std::string(20, '\0'));
  expect_error(short_flags.bytes, 16, "flag bits message of 20 bytes");
  const std::size_t at = rich_log().bytes.size();  // where `with` puts its message
  expect_error(with('B', std::string(40, '\0')), at, "must be the first message");

  expect_error(with('Z', "xyz"), at, "unknown message type 0x5a 'Z'");
  EXPECT_NO_THROW(read_bytes(with('Z', "xyz"), {.skip_unknown_types = true}));
  expect_error(with('D', raw<std::uint16_t>(9) + "12345678"), at,
               "data for msg_id 9, which has no subscription");
  expect_error(with('D', raw<std::uint16_t>(1) + outer_row(300, 0, 0)), at, "which was unsubscribed");
  expect_error(with('D', raw<std::uint16_t>(0) + outer_row(300, 0, 0).substr(0, 40)), at,
               "data for 'outer' of 40 bytes, its format 41..46");
  expect_error(with('D', raw<std::uint16_t>(0) + outer_row(300, 0, 0, true) + "x"), at, "of 47 bytes");
  expect_error(with('D', "\1"), at, "data message of 1 bytes, needs 2");
  expect_error(with('A', char(0) + raw<std::uint16_t>(0) + "tick"), at, "msg_id 0 subscribed twice");
  expect_error(with('A', char(0) + raw<std::uint16_t>(5) + "nosuch"), at,
               "subscription to undefined format 'nosuch'");
  expect_error(with('A', std::string("\0\5", 2)), at, "subscription message of 2 bytes, needs 4");
  expect_error(with('R', raw<std::uint16_t>(77)), at, "removing msg_id 77");
  expect_error(with('S', "\x2f\x73\x13\x20\x25\x0c\xbb\x13"), at, "without the sync magic");
  expect_error(with('L', 'x' + raw<std::uint64_t>(5) + "hi"), at, "log level 0x78");
  expect_error(with('C', "3\1"), at, "tagged logged string message of 2 bytes, needs 11");
  expect_error(with('I', std::string(1, char(200)) + "char[3] abc"), at,
               "key of 200 bytes runs past its message");
  expect_error(with('I', std::string(1, char(5)) + "float xyz"), at, "malformed key 'float'");
  expect_error(with('I', std::string(1, char(9)) + "float xyz" + "12"), at,
               "value of 'xyz' has 2 bytes, its type 4");
  expect_error(with('P', std::string(1, char(13)) + "char[2] PARAM" + "ab"), at,
               "parameter 'PARAM' is not a number");
  expect_error(with('F', "nocolon"), at, "format without a 'name:' prefix");
  expect_error(with('F', "x:float[2x] a;"), at, "malformed field 'float[2x] a'");
  expect_error(with('F', "x:float;"), at, "malformed field 'float'");
  expect_error(with('F', "x:;;"), at, "format 'x' has no fields");
}

// Formats that refer to an undefined type, to themselves, or nest or multiply without bound
// fail at the subscription that lays them out, without a huge allocation or a deep recursion.
TEST(Ulog, BadFormatsFailAtTheirSubscription) {
  const auto expect_subscription_error = [](const std::vector<std::string>& formats,
                                            const std::string& reason) {
    UlogBuilder b;
    for (const std::string& f : formats) b.message('F', f);
    const std::size_t at = b.bytes.size();
    b.subscribe(0, 0, "top");
    expect_error(b.bytes, at, reason);
  };
  expect_subscription_error({"top:uint64_t timestamp;nosuch x;"}, "undefined type 'nosuch' in format 'top'");
  expect_subscription_error({"top:uint64_t timestamp;a x;", "a:b y;", "b:a z;"},
                            "format 'a' contains itself (through 'b')");
  expect_subscription_error({"top:uint64_t timestamp;top[2] x;"}, "format 'top' contains itself");
  std::vector<std::string> chain{"top:uint64_t timestamp;f0 x;"};
  for (int i = 0; i < 40; ++i)
    chain.push_back("f" + std::to_string(i) + ":f" + std::to_string(i + 1) + " x;");
  chain.push_back("f40:uint8_t y;");
  expect_subscription_error(chain, "formats nested deeper than 32 levels");
  expect_subscription_error({"top:uint64_t timestamp;char[40000] a;char[40000] b;"},
                            "'top' is larger than a data message can hold");
  expect_subscription_error({"m0:uint8_t[65535] a;", "m1:m0[65535] x;", "top:uint64_t timestamp;m1 y;"},
                            "larger than a data message can hold");
  expect_subscription_error({"top:float timestamp;"}, "'top' has no unsigned integer timestamp field");
  // A zero-length array of an undefined type still names it.
  expect_subscription_error({"top:uint64_t timestamp;nosuch[0] x;"}, "undefined type");
}

// The spec's rule for logs that stop abruptly, and the optional size check: every prefix of
// a log reads up to its last whole message, or with reject_truncated fails at the cut one.
TEST(Ulog, EveryPrefixReadsOrFailsAtTheCutMessage) {
  const UlogBuilder b = rich_log();
  const UlogFile full = read_bytes(b.bytes);
  for (std::size_t n = 0; n <= b.bytes.size(); ++n) {
    const std::string prefix = b.bytes.substr(0, n);
    if (n < 16) {
      expect_error(prefix, 0, "shorter than the 16-byte header");
      continue;
    }
    // The message the cut falls in, if any.
    std::optional<std::size_t> cut;
    for (const std::size_t s : b.starts)
      if (s < n) cut = s;
    const bool whole =
        n == b.bytes.size() || std::find(b.starts.begin(), b.starts.end(), n) != b.starts.end();
    if (whole) cut.reset();
    SCOPED_TRACE("prefix of " + std::to_string(n) + " bytes");
    const UlogFile u = read_bytes(prefix);
    EXPECT_EQ(u.truncated_at, cut);
    std::size_t rows = 0;
    for (const UlogTopic& t : u.topics) rows += t.size();
    EXPECT_LE(rows, 5u);
    if (cut)
      expect_error(prefix, *cut, "runs past the end of the file", {.reject_truncated = true});
    else
      EXPECT_NO_THROW(read_bytes(prefix, {.reject_truncated = true}));
  }
  EXPECT_EQ(full.topics.size(), 3u);
}

TEST(Ulog, ASizeFieldPastTheEndOfTheFile) {
  const std::string valid = rich_log().bytes;
  const std::string bytes = valid + raw<std::uint16_t>(0xffff) + 'D' + std::string("\0\0abc", 5);
  EXPECT_EQ(read_bytes(bytes).truncated_at, valid.size());
  expect_error(bytes, valid.size(), "message of 65535 bytes runs past the end of the file",
               {.reject_truncated = true});
  // The size field of the first format message, corrupted.
  const UlogBuilder b = rich_log();
  std::string first = b.bytes;
  first.replace(b.starts[1], 2, raw<std::uint16_t>(0xfff0));
  expect_error(first, b.starts[1], "runs past the end", {.reject_truncated = true});
}

// ---- hostile files: the limits, each an error at its message before the memory is taken ----

// The growth of this process's peak resident memory while `read` runs, in MiB. ctest runs each
// test in its own process, so it is the read's own peak (in a process whose peak was already
// higher it reads low, never high). Under ASan it includes shadow and quarantine: the bounds
// below are generous for that; the unbounded reader needed gigabytes.
template <class Read>
double peak_growth_mib(Read&& read) {
  const auto peak_kib = [] {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return static_cast<double>(u.ru_maxrss);
  };
  const double before = peak_kib();
  read();
  return (peak_kib() - before) / 1024.0;
}

// Expects `bytes` to fail at the message starting at `offset`, the error naming the file.
void expect_limit(const std::string& bytes, std::size_t offset, const std::string& reason) {
  expect_error(bytes, offset, reason);
  try {
    read_bytes(bytes);
  } catch (const FormatError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("test.ulg: offset ", 0), 0u) << e.what();
  }
}

TEST(UlogLimits, NamesOfFormatsFieldsAndTypesAtMost255Bytes) {
  const std::string n255(255, 'n'), n256(256, 'n');
  UlogBuilder ok;
  ok.message('F', n255 + ":uint64_t timestamp;float " + n255 + ";");
  ok.subscribe(0, 0, n255);
  EXPECT_EQ(read_bytes(ok.bytes).topics.at(0).columns.at(1).name, n255);
  for (const std::string& format :
       {n256 + ":uint64_t timestamp;", "top:uint64_t timestamp;float " + n256 + ";",
        "top:uint64_t timestamp;" + n256 + " x;"}) {
    UlogBuilder b;
    b.message('F', format);
    expect_limit(b.bytes, b.starts.back(), "of 256 bytes, longer than 255");
  }
  // A subscription naming a format longer than any can be: refused before it is copied.
  UlogBuilder sub;
  sub.message('F', "top:uint64_t timestamp;");
  sub.subscribe(0, 0, std::string(60000, 'x'));
  expect_limit(sub.bytes, sub.starts.back(), "subscription to undefined format 'xxx");
}

TEST(UlogLimits, AtMost4096ColumnsAFormatAlsoThroughNesting) {
  const auto subscribed = [](const std::vector<std::string>& formats) {
    UlogBuilder b;
    for (const std::string& f : formats) b.message('F', f);
    b.subscribe(0, 0, "top");
    return b;
  };
  EXPECT_EQ(
      read_bytes(subscribed({"top:uint64_t timestamp;uint8_t[4095] a;"}).bytes).topics[0].columns.size(),
      4096u);
  UlogBuilder flat = subscribed({"top:uint64_t timestamp;uint8_t[4096] a;"});
  expect_limit(flat.bytes, flat.starts.back(), "format 'top' has more than 4096 columns (at field 'a')");
  // 64 × 64 scalars from two 30-byte formats: the nesting multiplies, the limit sees it first.
  UlogBuilder nested = subscribed({"m:uint8_t[64] a;", "top:uint64_t timestamp;m[64] x;"});
  expect_limit(nested.bytes, nested.starts.back(), "format 'top' has more than 4096 columns (at field 'x')");
}

TEST(UlogLimits, ColumnNamesAtMost512BytesHoweverNested) {
  // Three levels of 200-byte names make 605-byte column names (each level copies the prefix).
  const std::string a(200, 'a'), b(200, 'b'), c(200, 'c');
  UlogBuilder deep;
  deep.message('F', "inner:uint8_t[8] " + a + ";");
  deep.message('F', "middle:inner " + b + ";");
  deep.message('F', "top:uint64_t timestamp;middle " + c + ";");
  deep.subscribe(0, 0, "top");
  expect_limit(deep.bytes, deep.starts.back(),
               "a column name of 605 bytes (field '" + c.substr(0, 64) + "...')");
  UlogBuilder two;  // 200 + 1 + 203 = 404: fine
  two.message('F', "inner:uint8_t[8] " + a + ";");
  two.message('F', "top:uint64_t timestamp;inner " + b + ";");
  two.subscribe(0, 0, "top");
  EXPECT_EQ(read_bytes(two.bytes).topics[0].columns.back().name, b + "." + a + "[7]");
}

TEST(UlogLimits, AtMost1024Subscriptions) {
  UlogBuilder b;
  b.message('F', "t:uint64_t timestamp;");
  for (int i = 0; i < 1024; ++i)
    b.subscribe(static_cast<std::uint8_t>(i), static_cast<std::uint16_t>(i), "t");
  EXPECT_EQ(read_bytes(b.bytes).topics.size(), 1024u);
  b.subscribe(0, 1024, "t");
  expect_limit(b.bytes, b.starts.back(), "more than 1024 subscriptions");
}

// The audit's 7 KB file: 1,000 subscriptions of one wide format with long column names (3.1 GB
// before). Each subscription copies ~1 MB of columns, so the memory budget (8 bytes a byte of
// the file + 8 MiB) refuses it at the subscription that would exceed it, having taken little.
TEST(UlogLimits, ManySubscriptionsOfAWideFormatAreRefusedWithinTheBudget) {
  UlogBuilder b;
  b.message('F', "w:uint64_t timestamp;uint8_t[4000] " + std::string(200, 'w') + ";");
  for (int i = 0; i < 1000; ++i) b.subscribe(0, static_cast<std::uint16_t>(i), "w");
  ASSERT_LT(b.bytes.size(), 8000u);
  std::optional<FormatError> error;
  const double growth = peak_growth_mib([&] {
    try {
      read_bytes(b.bytes);
    } catch (const FormatError& e) {
      error = e;
    }
  });
  ASSERT_TRUE(error) << "read within the bound?";
  const std::size_t at = error_offset(*error);
  EXPECT_NE(std::find(b.starts.begin(), b.starts.end(), at), b.starts.end()) << error->what();
  EXPECT_EQ(b.bytes[at + 2], 'A') << error->what();
  EXPECT_NE(std::string(error->what()).find("would take more than"), std::string::npos) << error->what();
  EXPECT_LT(growth, 100.0);
  RecordProperty("peak_growth_mib", std::to_string(growth));
}

// The audit's padded rows: a timestamp and 65,000 bytes of trailing padding, which the writer
// leaves out: 13-byte messages. Kept without the padding, the rows take 8 bytes each (they
// took 65,008: 650 MB for this 130 KB file); a row that does carry its padding is cut to the
// same 8 bytes.
TEST(UlogLimits, PaddedRowsAreKeptWithoutTheirPadding) {
  UlogBuilder b;
  b.message('F', "pad:uint64_t timestamp;uint8_t[65000] _padding0;");
  b.subscribe(0, 0, "pad");
  for (std::uint64_t t = 0; t < 10000; ++t) b.data(0, raw(t));
  b.data(0, raw<std::uint64_t>(10000) + std::string(65000, '\0'));
  UlogFile u;
  const double growth = peak_growth_mib([&] { u = read_bytes(b.bytes); });
  const UlogTopic& t = u.topics.at(0);
  EXPECT_EQ(t.format_size, 65008u);
  EXPECT_EQ(t.row_size, 8u);
  ASSERT_EQ(t.size(), 10001u);
  EXPECT_LE(t.rows.size(), b.bytes.size());
  EXPECT_EQ(t.timestamp_us().back(), 10000.0);
  EXPECT_LT(growth, 100.0);
  RecordProperty("peak_growth_mib", std::to_string(growth));
}

// Files built to amplify, of 7–131 KB: long names nested, many formats of long names, many
// wide subscriptions with few rows, a key-value of a nested type. Each reads or is refused,
// and the read's peak stays far below the gigabytes the unbounded reader took.
TEST(UlogLimits, AmplifyingFilesReadWithinTheBoundOrAreRefused) {
  std::vector<std::pair<std::string, std::string>> files;
  {
    UlogBuilder b;  // 20 levels of 255-byte names, 2 elements each
    for (int i = 0; i < 20; ++i)
      b.message(
          'F', "f" + std::to_string(i) + ":f" + std::to_string(i + 1) + "[2] " + std::string(255, 'n') + ";");
    b.message('F', "f20:uint8_t[8] " + std::string(255, 'm') + ";");
    b.message('F', "top:uint64_t timestamp;f0 x;");
    b.subscribe(0, 0, "top");
    files.emplace_back("nested long names", b.bytes);
  }
  {
    UlogBuilder b;  // 180 formats of 255-byte field names, each subscribed with one row
    for (int i = 0; i < 180; ++i) {
      std::string f = "g" + std::to_string(i) + ":uint64_t timestamp;";
      for (char c = 'a'; c < 'a' + 2; ++c) f += "float[16] " + std::string(254, c) + ";";
      b.message('F', f);
    }
    for (int i = 0; i < 180; ++i) {
      b.subscribe(0, static_cast<std::uint16_t>(i), "g" + std::to_string(i));
      b.data(static_cast<std::uint16_t>(i), std::string(8 + 128, '\0'));
    }
    files.emplace_back("many long-named formats", b.bytes);
  }
  {
    UlogBuilder b;  // an I message of a nested type: 4,096 values, no column names made
    b.message('F', "m:uint8_t[64] " + std::string(200, 'v') + ";");
    b.key_value('I', "m[64] values", std::string(4096, '\1'));
    files.emplace_back("nested key-value", b.bytes);
  }
  for (const auto& file : files) {
    const auto& [what, bytes] = file;  // clang 14's lambdas cannot capture a structured binding
    SCOPED_TRACE(what);
    ASSERT_LT(bytes.size(), 140u * 1024);
    std::string outcome = "read";
    const double growth = peak_growth_mib([&outcome, &file] {
      const std::string& bytes = file.second;
      try {
        read_bytes(bytes);
      } catch (const FormatError& e) {
        outcome = e.what();
        error_offset(e);
      }
    });
    EXPECT_LT(growth, 100.0) << outcome;
    RecordProperty(what, outcome.substr(0, 120) + "; peak growth " + std::to_string(growth) + " MiB");
  }
  UlogBuilder b;
  b.message('F', "m:uint8_t[64] v;");
  b.key_value('I', "m[64] values", std::string(4096, '\1'));
  EXPECT_EQ(std::get<std::vector<double>>(read_bytes(b.bytes).info.at("values")),
            std::vector<double>(4096, 1.0));
}

// Only a regular file is opened: a FIFO (which would block) and a directory are refused by
// name, before any read.
TEST(UlogLimits, OnlyARegularFileIsOpened) {
  const fs::path dir = fs::temp_directory_path() / ("uavkf_test_" + std::to_string(::getpid()) + "_ulog_dir");
  fs::create_directories(dir);
  const fs::path fifo = dir / "fifo.ulg";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const auto message = [](const fs::path& file) {
    try {
      read_ulog(file);
    } catch (const FormatError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message(fifo), fifo.string() + ": not a regular file");
  EXPECT_EQ(message(dir), dir.string() + ": not a regular file");
  EXPECT_EQ(message(dir / "none.ulg"), (dir / "none.ulg").string() + ": no such file");
  fs::remove_all(dir);
}

// The conversion's own memory: a log of the smallest IMU rows the conversion accepts (int8
// values, a uint8 timestamp: 14 bytes a message) becomes 112-byte ImuSamples plus the columns
// decoded on the way, about 20 bytes a byte of the file at its peak: bounded, and measured here.
TEST(UlogLimits, TheConversionOfTinyRowsStaysWithinASmallFactor) {
  UlogBuilder b;
  b.message('F',
            "sensor_combined:uint8_t timestamp;int8_t[3] gyro_rad;uint8_t gyro_integral_dt;"
            "int8_t[3] accelerometer_m_s2;uint8_t accelerometer_integral_dt;");
  b.subscribe(0, 0, "sensor_combined");
  for (int k = 0; k < 100'000; ++k) b.data(0, std::string(1, char(k % 200)) + std::string(8, '\1'));
  Px4Log p;
  const double growth = peak_growth_mib([&] { p = px4_flight_log(read_bytes(b.bytes), "tiny.ulg"); });
  EXPECT_EQ(p.log.imu.size(), 100'000u);  // the uint8 timestamp in ms, unwrapped
  EXPECT_TRUE(p.warnings.empty()) << p.warnings.front();
  const double file_mib = static_cast<double>(b.bytes.size()) / (1 << 20);
  EXPECT_LT(growth, 40 * file_mib + 16.0) << file_mib << " MiB file";
  RecordProperty("file_mib", std::to_string(file_mib));
  RecordProperty("peak_growth_mib", std::to_string(growth));
}

// Outcome counts of reading corrupted copies: every one reads or fails with FormatError naming
// an offset inside the file; nothing else is thrown and nothing crashes.
struct Outcomes {
  int read = 0, failed = 0;
  void add(const std::string& bytes, const UlogOptions& options = {}) {
    try {
      read_bytes(bytes, options);
      ++read;
    } catch (const FormatError& e) {
      EXPECT_LE(error_offset(e), bytes.size()) << e.what();
      ++failed;
    }
  }
};

TEST(Ulog, RandomByteFlipsReadOrFailWithAnOffset) {
  const UlogBuilder b = rich_log();
  std::mt19937_64 rng(20261214);
  Outcomes random, headers;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string bytes = b.bytes;
    const int flips = 1 + static_cast<int>(rng() % 4);
    for (int i = 0; i < flips; ++i) bytes[rng() % bytes.size()] ^= static_cast<char>(1 + rng() % 255);
    random.add(bytes, {.reject_truncated = trial % 2 == 0});
  }
  // Every byte of every message header (size and type), set to a few values.
  for (const std::size_t s : b.starts)
    for (std::size_t i = 0; i < 3; ++i)
      for (const char v : {'\0', '\x01', '\x7f', '\xff', 'D', 'F'}) {
        std::string bytes = b.bytes;
        bytes[s + i] = v;
        headers.add(bytes, {.reject_truncated = true});
      }
  EXPECT_GT(random.failed, 500);
  EXPECT_GT(headers.failed, 100);
  RecordProperty("random_flips_failed", random.failed);
  RecordProperty("header_flips_failed", headers.failed);
}

// ---- the real logs --------------------------------------------------------------------------

fs::path data_file(const char* name) { return fs::path(UAVKF_PX4_ULOG_DIR) / name; }

#define SKIP_WITHOUT(file)                                                        \
  do {                                                                            \
    if (!fs::exists(file))                                                        \
      GTEST_SKIP() << (file)                                                      \
                   << " not found (../shared/data/px4_ulog: pyulog's test data, " \
                      "github.com/PX4/pyulog)";                                   \
  } while (false)

double rate_hz(const std::vector<double>& t_us) {
  return (static_cast<double>(t_us.size()) - 1.0) / ((t_us.back() - t_us.front()) * 1e-6);
}

void expect_monotonic(const UlogFile& u) {
  for (const UlogTopic& t : u.topics) {
    const std::vector<double> ts = t.timestamp_us();
    EXPECT_TRUE(std::is_sorted(ts.begin(), ts.end())) << t.name << " " << int(t.multi_id);
  }
}

TEST(UlogData, SampleHasImuAt248HzAndTheOnboardAttitude) {
  const fs::path file = data_file("sample.ulg");
  SKIP_WITHOUT(file);
  const UlogFile u = read_ulog(file, {.reject_truncated = true});
  EXPECT_EQ(u.version, 0);
  const UlogTopic* imu = u.topic("sensor_combined");
  ASSERT_NE(imu, nullptr);
  EXPECT_EQ(imu->size(), 17070u);
  const std::vector<double> t = imu->timestamp_us();
  EXPECT_NEAR(rate_hz(t), 248.0, 1.0);
  EXPECT_NEAR((t.back() - t.front()) * 1e-6, 68.9, 0.1);
  EXPECT_EQ(u.topic("vehicle_attitude")->size(), 6461u);
  EXPECT_EQ(u.topic("vehicle_local_position")->size(), 678u);
  EXPECT_EQ(u.topic("distance_sensor", 2)->size(), 0u);  // subscribed, never logged
  EXPECT_EQ(std::get<std::string>(u.info.at("sys_name")), "PX4");
  EXPECT_EQ(std::get<std::string>(u.info.at("ver_hw")), "AUAV_X21");
  EXPECT_EQ(u.parameters.size(), 493u);  // and 6 changes in flight: 499 messages
  EXPECT_EQ(u.parameter_changes.size(), 6u);
  ASSERT_EQ(u.messages.size(), 4u);
  EXPECT_EQ(u.messages[0].level, 3);
  EXPECT_EQ(u.messages[0].text, "[sensors] no barometer found on /dev/baro0 (2)");
  EXPECT_EQ(u.dropouts.size(), 4u);
  expect_monotonic(u);
}

TEST(UlogData, SmallLogHasGpsBaroMagAndMultiInstanceTopics) {
  const fs::path file = data_file("sample_log_small.ulg");
  SKIP_WITHOUT(file);
  const UlogFile u = read_ulog(file, {.reject_truncated = true});
  EXPECT_EQ(u.version, 1);
  const UlogTopic* gps = u.topic("vehicle_gps_position");
  ASSERT_NE(gps, nullptr);
  EXPECT_EQ(gps->size(), 32u);
  EXPECT_NEAR(rate_hz(gps->timestamp_us()), 5.0, 0.2);
  EXPECT_EQ(gps->column("lat").front(), 634170622);  // decoded independently (Python struct)
  EXPECT_EQ(gps->column("fix_type").front(), 3);
  EXPECT_EQ(u.topic("vehicle_air_data")->size(), 120u);
  EXPECT_EQ(u.topic("vehicle_magnetometer")->size(), 319u);
  EXPECT_NEAR(u.topic("sensor_combined")->column("accelerometer_m_s2[2]").front(), -9.634243, 1e-6);
  EXPECT_EQ(u.topic("actuator_outputs", 1)->size(), 65u);
  EXPECT_EQ(u.topic("sensor_accel", 2)->size(), 6u);
  EXPECT_NE(u.topic("estimator_innovation_test_ratios"), nullptr);
  EXPECT_EQ(std::get<std::string>(u.info.at("ver_hw")), "CUBEPILOT_CUBEORANGE");
  EXPECT_EQ(std::get<std::string>(u.info.at("ver_sw_branch")), "v1.11.2_w_rc_sysid");
  EXPECT_FALSE(u.info_multi.empty());
  EXPECT_EQ(u.parameters.size() + u.parameter_changes.size(), 980u);
  ASSERT_EQ(u.messages.size(), 3u);
  EXPECT_EQ(u.messages[0].text, "[commander] Takeoff detected");
  expect_monotonic(u);
}

TEST(UlogData, EventsLogHasLoggedMessagesAndDefaultParameters) {
  const fs::path file = data_file("sample_px4_events.ulg");
  SKIP_WITHOUT(file);
  const UlogFile u = read_ulog(file, {.reject_truncated = true});
  EXPECT_EQ(u.compat_flags[0] & 1, 1);  // DEFAULT_PARAMETERS
  EXPECT_GT(u.default_parameters_system.size() + u.default_parameters_setup.size(), 0u);
  EXPECT_EQ(u.messages.size(), 18u);
  EXPECT_EQ(u.messages[1].text, "[logger] Start file log (type: full)");
  EXPECT_NEAR(rate_hz(u.topic("sensor_combined")->timestamp_us()), 250.0, 0.5);
  EXPECT_EQ(u.topic("event")->size(), 38u);
  EXPECT_EQ(std::get<std::string>(u.info.at("ver_hw")), "PX4_SITL");
  expect_monotonic(u);
}

// A real log cut at every length of its first KiB and at 30 more: it reads up to the cut (the
// spec's rule), and with reject_truncated fails exactly where the default read says it was cut.
// Then random byte flips.
TEST(UlogData, CorruptedCopiesOfARealLogReadOrFailWithAnOffset) {
  const fs::path file = data_file("sample_log_small.ulg");
  SKIP_WITHOUT(file);
  const std::string bytes = slurp(file);
  const std::size_t full_rows = read_ulog(file).topic("sensor_combined")->size();
  std::vector<std::size_t> lengths;
  for (std::size_t n = 0; n <= 1024; ++n) lengths.push_back(n);
  for (std::size_t i = 1; i <= 30; ++i) lengths.push_back(bytes.size() * i / 31);
  int cut = 0;
  for (const std::size_t n : lengths) {
    const std::string prefix = bytes.substr(0, n);
    if (n < 16) {
      expect_error(prefix, 0, "shorter than the 16-byte header");
      continue;
    }
    const UlogFile u = read_bytes(prefix);
    if (const UlogTopic* t = u.topic("sensor_combined")) {
      EXPECT_LE(t->size(), full_rows);
    }
    if (n % 4 != 0 && n <= 1024) continue;  // the strict read on a quarter of the short ones
    try {
      read_bytes(prefix, {.reject_truncated = true});
      EXPECT_FALSE(u.truncated_at) << n;
    } catch (const FormatError& e) {
      EXPECT_EQ(error_offset(e), u.truncated_at.value_or(bytes.size() + 1)) << e.what();
      ++cut;
    }
  }
  EXPECT_GT(cut, 200);
  // Flips in the first 128 KiB (the definitions: formats, info, parameters; and data), cut
  // there, and a few in the whole file.
  std::mt19937_64 rng(7);
  Outcomes flips;
  for (int trial = 0; trial < 55; ++trial) {
    std::string copy = trial < 50 ? bytes.substr(0, 128 * 1024) : bytes;
    for (int i = 0; i < 8; ++i) copy[rng() % copy.size()] ^= static_cast<char>(1 + rng() % 255);
    flips.add(copy);
  }
  EXPECT_GT(flips.failed, 25);
  RecordProperty("real_flips_failed", flips.failed);
}

// ---- the conversion into a FlightLog --------------------------------------------------------

TEST(Px4Log, SampleImuRateUnitsAndTheOldSensorCombinedMagnetometer) {
  const fs::path file = data_file("sample.ulg");
  SKIP_WITHOUT(file);
  const Px4Log p = read_px4_log(file);
  EXPECT_TRUE(p.warnings.empty()) << p.warnings.front();  // nothing screened out of a sound log
  const FlightLog& log = p.log;
  ASSERT_EQ(log.imu.size(), 17070u);
  EXPECT_NEAR((log.imu.size() - 1) / (log.imu.back().t_s - log.imu.front().t_s), 248.0, 1.0);
  EXPECT_NEAR(log.imu[0].dt_s, 0.004, 1e-6);  // a float in seconds in this old message
  double accel = 0.0;
  for (std::size_t k = 0; k < 250; ++k) accel += log.imu[k].accel_mps2.norm() / 250;
  EXPECT_NEAR(accel, 9.81, 0.3);  // at rest before take-off
  EXPECT_LT((log.imu[9].delta_angle_rad - log.imu[9].gyro_radps * log.imu[9].dt_s).norm(), 1e-12);
  // A new magnetometer sample every few rows, from sensor_combined's relative timestamps:
  // a 100 Hz magnetometer (6759 samples, counted independently in Python).
  EXPECT_EQ(log.mag.size(), 6759u);
  EXPECT_NEAR(log.mag[0].field_b_gauss.norm(), 0.5, 0.25);
  EXPECT_TRUE(log.gnss.empty() && log.baro.empty());
  const auto missing = [&](const std::string& what) {
    return std::find(p.missing.begin(), p.missing.end(), what) != p.missing.end();
  };
  EXPECT_TRUE(missing("no GNSS"));
  EXPECT_TRUE(missing("no barometer"));
  EXPECT_EQ(p.estimate.attitude.size(), 6461u);
  EXPECT_NEAR(p.estimate.attitude[100].q_nb.norm(), 1.0, 1e-5);
  EXPECT_EQ(p.estimate.local_position.size(), 678u);
  for (std::size_t k = 1; k < log.mag.size(); ++k) ASSERT_LT(log.mag[k - 1].t_s, log.mag[k].t_s);
}

TEST(Px4Log, SmallLogGnssInNedFromTheFirstFix) {
  const fs::path file = data_file("sample_log_small.ulg");
  SKIP_WITHOUT(file);
  const Px4Log p = read_px4_log(file);
  EXPECT_TRUE(p.warnings.empty()) << p.warnings.front();  // nothing screened out of a sound log
  const FlightLog& log = p.log;
  ASSERT_EQ(log.gnss.size(), 32u);
  EXPECT_DOUBLE_EQ(p.gnss_origin_lat_deg, 63.4170622);
  EXPECT_TRUE(log.gnss[0].p_n.isZero(0.0));
  // The second fix is 1e-6 deg south, 5e-7 deg west and 122 mm higher: flat-earth metres.
  const double lat = 63.4170622 * std::numbers::pi / 180, a = 6378137.0, e2 = 0.00669437999014;
  const double n = a / std::sqrt(1 - e2 * std::sin(lat) * std::sin(lat));
  const double m = n * (1 - e2) / (1 - e2 * std::sin(lat) * std::sin(lat));
  const Vec<3> expected{-10e-7 * std::numbers::pi / 180 * m,
                        -5e-7 * std::numbers::pi / 180 * n * std::cos(lat), 0.122};
  EXPECT_LT((log.gnss[1].p_n - expected).norm(), 1e-3);
  EXPECT_NEAR(log.gnss[0].horizontal_accuracy_m, 3.26, 1e-6);
  EXPECT_NEAR(log.gnss[0].speed_accuracy_mps, 0.651, 1e-6);
  EXPECT_NEAR(log.gnss[1].v_n.x(), -0.093, 1e-6);
  ASSERT_EQ(log.baro.size(), 120u);
  EXPECT_EQ(log.baro[0].altitude_m, 0.0);
  EXPECT_GT(p.baro_reference_m, 0.0);
  EXPECT_EQ(log.mag.size(), 319u);
  EXPECT_NEAR(log.imu[0].dt_s, 0.004889, 1e-9);  // uint32 µs
  EXPECT_NEAR(log.imu[0].accel_mps2.norm(), 9.8, 0.3);
  EXPECT_TRUE(p.missing.size() >= 2);  // no range finder, no optical flow
}

// PX4's own local position (SITL) against the GNSS converted here: after their origins are
// aligned, the tracks agree within the receiver's noise.
TEST(Px4Log, EventsLogGnssAgreesWithPx4LocalPosition) {
  const fs::path file = data_file("sample_px4_events.ulg");
  SKIP_WITHOUT(file);
  const Px4Log p = read_px4_log(file);
  EXPECT_TRUE(p.warnings.empty()) << p.warnings.front();  // nothing screened out of a sound log
  const FlightLog& log = p.log;
  EXPECT_EQ(log.gnss.size(), 423u);  // the 3D fixes with a valid velocity
  EXPECT_NEAR((log.imu.size() - 1) / (log.imu.back().t_s - log.imu.front().t_s), 250.0, 0.5);
  EXPECT_NEAR(log.imu[0].accel_mps2.norm(), 9.8, 0.3);
  const auto& lpos = p.estimate.local_position;
  ASSERT_FALSE(lpos.empty());
  std::vector<Vec<3>> diff;
  for (const GnssSample& g : log.gnss) {
    const auto it = std::lower_bound(lpos.begin(), lpos.end(), g.t_s,
                                     [](const Px4PositionSample& s, double t) { return s.t_s < t; });
    if (it != lpos.end() && std::abs(it->t_s - g.t_s) < 0.06 && it->p_n.allFinite())
      diff.push_back(g.p_n - it->p_n);
  }
  ASSERT_GT(diff.size(), 100u);
  Vec<3> mean = Vec<3>::Zero();
  for (const Vec<3>& d : diff) mean += d / static_cast<double>(diff.size());
  double rms = 0.0;
  for (const Vec<3>& d : diff) rms += (d - mean).head<2>().squaredNorm() / diff.size();
  EXPECT_LT(std::sqrt(rms), 0.1);  // 1.7 cm here
  RecordProperty("horizontal_rms_m", std::to_string(std::sqrt(rms)));
}

TEST(Px4Log, GnssInDegreesAndATopicWithoutAField) {
  UlogBuilder b;
  b.message('F',
            "vehicle_gps_position:uint64_t timestamp;uint64_t timestamp_sample;"
            "double latitude_deg;double longitude_deg;double altitude_msl_m;float eph;"
            "float epv;float s_variance_m_s;float vel_n_m_s;float vel_e_m_s;float vel_d_m_s;"
            "uint8_t fix_type;bool vel_ned_valid;uint8_t[6] _padding0;");
  b.subscribe(0, 0, "vehicle_gps_position");
  const auto fix = [&](std::uint64_t t, double lat, double lon, std::uint8_t type) {
    b.data(0, raw(t) + raw<std::uint64_t>(t - 100) + raw(lat) + raw(lon) + raw(500.0) + raw(1.5f) +
                  raw(2.5f) + raw(0.3f) + raw(1.0f) + raw(2.0f) + raw(3.0f) + char(type) + char(1));
  };
  fix(1'000'000, 10.0, 10.0, 0);  // no fix: left out
  fix(2'000'000, 47.0, 8.0, 3);
  fix(3'000'000, 47.01, 8.0, 3);
  fix(4'000'000, 47.0, 8.01, 3);
  const Px4Log p = read_px4_log(TempLog(b.bytes, "gps.ulg").path());
  ASSERT_EQ(p.log.gnss.size(), 3u);
  EXPECT_DOUBLE_EQ(p.log.gnss[0].t_s, 1.9999);  // timestamp_sample
  EXPECT_DOUBLE_EQ(p.log.gnss[0].t_received_s, 2.0);
  const double lat = 47.005 * std::numbers::pi / 180, a = 6378137.0, e2 = 0.00669437999014;
  const double s2 = std::sin(lat) * std::sin(lat);
  const double m = a * (1 - e2) / std::pow(1 - e2 * s2, 1.5), n = a / std::sqrt(1 - e2 * s2);
  EXPECT_NEAR(p.log.gnss[1].p_n.x(), 0.01 * std::numbers::pi / 180 * (m + 500), 0.01);
  EXPECT_NEAR(p.log.gnss[1].p_n.y(), 0.0, 1e-6);
  EXPECT_GT(p.log.gnss[1].p_n.z(), 0.05);  // the tangent plane leaves the curved Earth
  EXPECT_LT(p.log.gnss[1].p_n.z(), 0.15);
  EXPECT_NEAR(p.log.gnss[2].p_n.y(),
              0.01 * std::numbers::pi / 180 * (n + 500) * std::cos(47 * std::numbers::pi / 180), 0.01);
  EXPECT_EQ(p.log.gnss[2].v_n, Vec<3>(1.0, 2.0, 3.0));
  EXPECT_EQ(p.log.gnss[2].vertical_accuracy_m, 2.5);
  EXPECT_TRUE(p.log.imu.empty());
  EXPECT_EQ(p.missing.front(), "no IMU (sensor_combined)");

  UlogBuilder lacking;
  lacking.message('F', "sensor_combined:uint64_t timestamp;float[3] gyro_rad;");
  lacking.subscribe(0, 0, "sensor_combined");
  lacking.data(0, raw<std::uint64_t>(1) + std::string(12, '\0'));
  try {
    read_px4_log(TempLog(lacking.bytes, "lacking.ulg").path());
    ADD_FAILURE() << "no error";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("lacking.ulg: topic sensor_combined has no column "
                                         "gyro_integral_dt"),
              std::string::npos)
        << e.what();
  }
}

// ---- the conversion's screening: sorted, finite streams --------------------------------------

// A PX4 log of current topics: 100 Hz IMU for 2 s, baro, magnetometer and GNSS, each written by
// `rows` so a test can put a fault in.
struct Px4Builder {
  UlogBuilder b;
  // `mag_decl_deg`: an EKF2_MAG_DECL parameter, in the Definitions section.
  explicit Px4Builder(std::optional<float> mag_decl_deg = std::nullopt) {
    if (mag_decl_deg) b.key_value('P', "float EKF2_MAG_DECL", raw(*mag_decl_deg));
    b.message('F',
              "sensor_combined:uint64_t timestamp;float[3] gyro_rad;uint32_t gyro_integral_dt;"
              "float[3] accelerometer_m_s2;uint32_t accelerometer_integral_dt;");
    b.message('F', "vehicle_air_data:uint64_t timestamp;uint64_t timestamp_sample;float baro_alt_meter;");
    b.message('F',
              "vehicle_magnetometer:uint64_t timestamp;uint64_t timestamp_sample;float[3] magnetometer_ga;");
    b.message('F',
              "vehicle_gps_position:uint64_t timestamp;uint64_t timestamp_sample;"
              "double latitude_deg;double longitude_deg;double altitude_msl_m;float eph;"
              "float epv;float s_variance_m_s;float vel_n_m_s;float vel_e_m_s;float vel_d_m_s;"
              "uint8_t fix_type;bool vel_ned_valid;uint8_t[6] _padding0;");
    b.subscribe(0, 0, "sensor_combined");
    b.subscribe(0, 1, "vehicle_air_data");
    b.subscribe(0, 2, "vehicle_magnetometer");
    b.subscribe(0, 3, "vehicle_gps_position");
  }
  void imu(std::uint64_t t_us, float gyro_x = 0.01f) {
    b.data(0, raw(t_us) + raw(gyro_x) + raw(0.0f) + raw(0.0f) + raw<std::uint32_t>(10000) + raw(0.0f) +
                  raw(0.0f) + raw(-9.81f) + raw<std::uint32_t>(10000));
  }
  void baro(std::uint64_t t_us, float alt_m) { b.data(1, raw(t_us) + raw(t_us) + raw(alt_m)); }
  void mag(std::uint64_t t_us, float x) { b.data(2, raw(t_us) + raw(t_us) + raw(x) + raw(0.0f) + raw(0.4f)); }
  void gnss(std::uint64_t t_us, double lat_deg) {
    b.data(3, raw(t_us) + raw(t_us) + raw(lat_deg) + raw(8.0) + raw(500.0) + raw(1.5f) + raw(2.5f) +
                  raw(0.3f) + raw(0.0f) + raw(0.0f) + raw(0.0f) + char(3) + char(1));
  }
  Px4Log convert() const { return px4_flight_log(read_bytes(b.bytes), "px4.ulg"); }
};

template <class S>
bool sorted_by_time(const std::vector<S>& v) {
  return std::is_sorted(v.begin(), v.end(), [](const S& a, const S& b) { return a.t_s < b.t_s; });
}

bool has_warning(const Px4Log& p, const std::string& text) {
  return std::any_of(p.warnings.begin(), p.warnings.end(),
                     [&](const std::string& w) { return w.find(text) != std::string::npos; });
}

std::string warnings(const Px4Log& p) {
  std::string all;
  for (const std::string& w : p.warnings) all += w + "\n";
  return all;
}

constexpr float kNanF = std::numeric_limits<float>::quiet_NaN();

// GIVEN a log whose first baro sample is PX4's 3e38 and second NaN, whose first magnetometer
// sample is NaN, with a NaN IMU row, an IMU row stamped 3 h ahead, an IMU row and a baro row
// behind earlier ones, a GNSS fix stamped 10 s ahead (inside the span) and one 2 h ahead.
// THEN every stream is sorted and finite, the baro reference is the first plausible sample,
// the fixes after the one 10 s ahead all stay (sorted), and the warnings count each case.
TEST(Px4Screening, StreamsAreSortedFiniteAndCounted) {
  Px4Builder x(3e38f);
  const std::uint64_t t0 = 1'000'000;
  for (int k = 0; k < 200; ++k) {
    const std::uint64_t t = t0 + 10'000u * static_cast<std::uint64_t>(k);
    x.imu(t);
    if (k == 50) x.imu(t + 3ull * 3600 * 1'000'000);  // corrupt stamp
    if (k == 60) x.imu(t, kNanF);
    if (k == 70) x.imu(t - 55'000);  // behind the rows before it
    if (k % 10 == 0) {
      x.baro(t, k == 0 ? 3e38f : k == 10 ? kNanF : 500.0f + 0.01f * static_cast<float>(k));
      x.mag(t, k == 0 ? kNanF : 0.2f);
    }
    if (k == 95) x.baro(t - 300'000, 499.0f);  // behind
    if (k % 20 == 0) x.gnss(t + (k == 20 ? 10'000'000u : 0u), 47.0 + 1e-6 * k);
    if (k == 100) x.gnss(t + 2ull * 3600 * 1'000'000, 10.0);  // beyond the span + 1 h
  }
  const Px4Log p = x.convert();
  const FlightLog& log = p.log;
  SCOPED_TRACE(warnings(p));

  EXPECT_EQ(log.imu.size(), 201u);  // 200 + the one behind, sorted in; the late and NaN rows out
  EXPECT_TRUE(sorted_by_time(log.imu));
  EXPECT_LT(log.imu.back().t_s, 3.0);
  for (const ImuSample& s : log.imu) ASSERT_TRUE(s.gyro_radps.allFinite() && std::isfinite(s.t_s));
  EXPECT_TRUE(has_warning(p, "imu: 1 samples dropped (non-finite values)"));
  EXPECT_TRUE(has_warning(p, "imu: 1 samples dropped (timestamp more than 1 h from both neighbours)"));
  EXPECT_TRUE(has_warning(p, "imu: 1 samples out of time order"));

  ASSERT_EQ(log.baro.size(), 19u);  // 20 − 3e38 − NaN + the one behind
  EXPECT_TRUE(sorted_by_time(log.baro));
  EXPECT_DOUBLE_EQ(p.baro_reference_m, 500.0f + 0.01f * 20.0f);  // the first finite, plausible one
  EXPECT_EQ(log.baro.front().altitude_m, 0.0);
  EXPECT_TRUE(has_warning(p, "baro: 1 samples dropped (non-finite values)"));
  EXPECT_TRUE(has_warning(p, "baro: 1 samples dropped (|altitude| of 1e5 m or more)"));
  EXPECT_TRUE(has_warning(p, "baro: 1 samples out of time order"));

  EXPECT_EQ(log.mag.size(), 19u);
  EXPECT_TRUE(log.mag.front().field_b_gauss.allFinite());
  EXPECT_TRUE(has_warning(p, "mag: 1 samples dropped (non-finite values)"));

  ASSERT_EQ(log.gnss.size(), 10u);  // every fix but the one 2 h ahead
  EXPECT_TRUE(sorted_by_time(log.gnss));
  EXPECT_DOUBLE_EQ(log.gnss.back().t_s, 1.2 + 10.0);  // the one 10 s ahead, sorted to the end
  EXPECT_DOUBLE_EQ(p.gnss_origin_lat_deg, 47.0);
  EXPECT_TRUE(
      has_warning(p, "gnss: 1 samples dropped (timestamp more than 1 h outside the IMU's time span)"));
  EXPECT_TRUE(has_warning(p, "gnss: 8 samples out of time order"));  // those behind the one 10 s ahead

  EXPECT_TRUE(std::isnan(p.mag_declination_deg));
  EXPECT_TRUE(has_warning(p, "is not a declination in [-180, 180] deg: treated as absent"));
}

TEST(Px4Screening, DeclinationInDegreesWithin180) {
  for (const float decl : {5.5f, -180.0f, 180.5f, kNanF, 3e38f}) {
    Px4Builder x(decl);
    x.imu(1'000'000);
    const Px4Log p = x.convert();
    if (std::abs(decl) <= 180.0f)
      EXPECT_EQ(p.mag_declination_deg, decl);
    else
      EXPECT_TRUE(std::isnan(p.mag_declination_deg) && p.warnings.size() == 1) << decl << warnings(p);
  }
}

// A log whose every IMU, baro and GNSS sample is non-finite or implausible has no such stream
// (and says so), never a reference of 3e38 or a NaN sample handed on.
TEST(Px4Screening, OnlyImplausibleSamplesMeanNoStream) {
  Px4Builder x;
  x.imu(1'000'000, kNanF);
  x.baro(1'000'000, 3e38f);
  x.baro(1'100'000, -2e5f);
  x.gnss(1'000'000, 91.0);
  const Px4Log p = x.convert();
  EXPECT_TRUE(p.log.baro.empty());
  EXPECT_TRUE(std::isnan(p.baro_reference_m));
  EXPECT_TRUE(p.log.gnss.empty());
  EXPECT_TRUE(std::isnan(p.gnss_origin_lat_deg));
  EXPECT_TRUE(has_warning(p, "baro: 2 samples dropped")) << warnings(p);
  EXPECT_TRUE(has_warning(p, "gnss: 1 samples dropped (latitude beyond")) << warnings(p);
  EXPECT_NE(std::find(p.missing.begin(), p.missing.end(), "no barometer"), p.missing.end());
  EXPECT_TRUE(p.log.imu.empty());
  EXPECT_NE(
      std::find(p.missing.begin(), p.missing.end(), "no IMU (every sensor_combined sample screened out)"),
      p.missing.end());
}

}  // namespace test_ulog
}  // namespace uavkf::io
