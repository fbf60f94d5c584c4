// Input files (io/input_file.hpp): a regular file, or a link to one, opens; a missing file, a
// directory, a FIFO, a device and a link to a device are refused by name and kind before any
// open (a FIFO would block it), by the check itself and by every reader; lines and whole files
// are read within their limits, and quoted input is cut.
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>

#include "support/fifo_guard.hpp"
#include "uavkf/io/broad.hpp"
#include "uavkf/io/flight_log_csv.hpp"
#include "uavkf/io/input_file.hpp"
#include "uavkf/io/px4_replay_csv.hpp"
#include "uavkf/io/thrust_stand_csv.hpp"

namespace uavkf::io {
namespace test_input_file {

namespace fs = std::filesystem;

// Per process, so concurrent test runs do not share a directory.
fs::path fresh_dir(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("uavkf_test_" + std::to_string(::getpid()) + "_input_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

template <class F>
std::string error_of(F&& read) {
  try {
    read();
  } catch (const FormatError& e) {
    return e.what();
  }
  return "no error";
}

TEST(InputFile, GivenARegularFileOrALinkToOneThenItOpens) {
  const fs::path dir = fresh_dir("regular");
  std::ofstream(dir / "a.csv") << "12345";
  fs::create_symlink(dir / "a.csv", dir / "link.csv");
  EXPECT_EQ(check_regular_file(dir / "a.csv"), 5u);
  EXPECT_EQ(check_regular_file(dir / "link.csv"), 5u);
  EXPECT_EQ(read_text_file(dir / "link.csv"), "12345");
  EXPECT_TRUE(path_exists(dir / "link.csv"));
  EXPECT_FALSE(path_exists(dir / "none.csv"));
  fs::remove_all(dir);
}

TEST(InputFile, GivenAnythingButARegularFileThenTheCheckNamesItsKind) {
  const fs::path dir = fresh_dir("special");
  const std::string d = dir.string();
  EXPECT_EQ(error_of([&] { check_regular_file(dir / "none.csv"); }), d + "/none.csv: no such file");
  EXPECT_EQ(error_of([&] { check_regular_file(dir); }), d + ": not a regular file (a directory)");
  const test_support::FifoGuard fifo(dir / "fifo.csv");
  ASSERT_TRUE(fifo.created());
  EXPECT_EQ(error_of([&] { open_regular_file(dir / "fifo.csv"); }),
            d + "/fifo.csv: not a regular file (a FIFO)");
  fs::create_symlink("/dev/zero", dir / "zero.csv");
  EXPECT_EQ(error_of([&] { read_text_file(dir / "zero.csv"); }),
            d + "/zero.csv: not a regular file (a character device, a symbolic link to /dev/zero)");
  fs::create_symlink(dir / "gone.csv", dir / "dangling.csv");
  EXPECT_EQ(error_of([&] { check_regular_file(dir / "dangling.csv"); }),
            d + "/dangling.csv: no such file (a symbolic link to " + d + "/gone.csv)");
  EXPECT_TRUE(path_exists(dir / "dangling.csv"));  // an optional file's name is taken
  fs::create_symlink(dir / "loop_b", dir / "loop_a");
  fs::create_symlink(dir / "loop_a", dir / "loop_b");
  EXPECT_EQ(error_of([&] { check_regular_file(dir / "loop_a"); }).rfind(d + "/loop_a: cannot be read (", 0),
            0u);
  fs::remove_all(dir);
}

// Each reader refuses a FIFO and a link to /dev/zero in place of its file, before opening it.
TEST(InputFile, GivenAFifoOrALinkToDevZeroThenEveryReaderRefusesIt) {
  const fs::path dir = fresh_dir("readers");
  const std::string d = dir.string();
  {
    const test_support::FifoGuard fifo(dir / "imu_data.csv");
    ASSERT_TRUE(fifo.created());
    EXPECT_EQ(error_of([&] { read_px4_replay_csv(dir); }), d + "/imu_data.csv: not a regular file (a FIFO)");
  }
  fs::remove(dir / "imu_data.csv");
  {
    const test_support::FifoGuard fifo(dir / "imu.csv");
    EXPECT_EQ(error_of([&] { read_flight_log(dir); }), d + "/imu.csv: not a regular file (a FIFO)");
  }
  fs::remove(dir / "imu.csv");
  {
    const test_support::FifoGuard fifo(dir / "stand.csv");
    EXPECT_EQ(error_of([&] { read_thrust_stand_csv(dir / "stand.csv"); }),
              d + "/stand.csv: not a regular file (a FIFO)");
  }
  {
    const test_support::FifoGuard fifo(dir / "trial.hdf5");
    EXPECT_EQ(error_of([&] { read_broad_trial(dir / "trial.hdf5"); }),
              d + "/trial.hdf5: not a regular file (a FIFO)");
  }
  const std::string zero = ": not a regular file (a character device, a symbolic link to /dev/zero)";
  fs::create_symlink("/dev/zero", dir / "baro_data.csv");
  EXPECT_EQ(error_of([&] { read_px4_replay_csv(dir); }), d + "/baro_data.csv" + zero);
  fs::create_symlink("/dev/zero", dir / "baro.csv");
  EXPECT_EQ(error_of([&] { read_flight_log(dir); }), d + "/baro.csv" + zero);
  fs::create_symlink("/dev/zero", dir / "zero.hdf5");
  EXPECT_EQ(error_of([&] { read_broad_trial(dir / "zero.hdf5"); }), d + "/zero.hdf5" + zero);
  EXPECT_EQ(error_of([&] { read_thrust_stand_csv(dir / "zero.hdf5"); }), d + "/zero.hdf5" + zero);
  fs::remove_all(dir);
}

TEST(InputFile, GivenALineOverTheLimitThenItIsRefusedByNumber) {
  const fs::path dir = fresh_dir("lines");
  const fs::path file = dir / "lines.csv";
  std::ofstream(file) << "a\r\n" << std::string(kMaxLineBytes, 'x') << "\n\nlast";
  LineReader ok(file);
  std::string line;
  ASSERT_TRUE(ok.next(line));
  EXPECT_EQ(line, "a");  // without its \r\n
  ASSERT_TRUE(ok.next(line));
  EXPECT_EQ(line.size(), kMaxLineBytes);  // at the limit: read
  ASSERT_TRUE(ok.next(line));
  EXPECT_EQ(line, "");
  ASSERT_TRUE(ok.next(line));
  EXPECT_EQ(line, "last");  // no newline at the end
  EXPECT_EQ(ok.line_number(), 4u);
  EXPECT_FALSE(ok.next(line));

  // One byte over, and a long line without any newline (read only up to the limit).
  std::ofstream(file) << "a\n" << std::string(kMaxLineBytes + 1, 'x') << "\nb\n";
  LineReader over(file);
  EXPECT_TRUE(over.next(line));
  EXPECT_EQ(error_of([&] { over.next(line); }), file.string() + ":2: line longer than 65536 bytes");
  std::ofstream(file) << std::string(3 * kMaxLineBytes, ',');
  LineReader endless(file);
  EXPECT_EQ(error_of([&] { endless.next(line); }), file.string() + ":1: line longer than 65536 bytes");
  fs::remove_all(dir);
}

TEST(InputFile, GivenAFileOverTheWholeFileLimitThenItIsRefused) {
  const fs::path dir = fresh_dir("whole");
  std::ofstream(dir / "big.toml") << std::string(101, '#');
  EXPECT_EQ(read_text_file(dir / "big.toml", 101).size(), 101u);
  EXPECT_EQ(error_of([&] { read_text_file(dir / "big.toml", 100); }),
            (dir / "big.toml").string() + ": more than 100 bytes (the limit of a file read whole)");
  fs::remove_all(dir);
}

TEST(InputFile, QuotedInputIsCutAtACharacterWithItsLength) {
  EXPECT_EQ(quoted_excerpt("x"), "'x'");
  EXPECT_EQ(quoted_excerpt(std::string(60, 'a')), "'" + std::string(60, 'a') + "'");
  EXPECT_EQ(quoted_excerpt(std::string(5'000'000, 'a')), "'" + std::string(60, 'a') + "…' (5000000 bytes)");
  // "é" is two bytes: a cut between them moves before the character.
  EXPECT_EQ(quoted_excerpt("abcé", 4), "'abc…' (5 bytes)");
}

}  // namespace test_input_file
}  // namespace uavkf::io
