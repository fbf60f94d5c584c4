#pragma once
// The residual tests (fdi/*_detector.hpp) run on the innovation streams of a filter's aid
// sources, each source and test with its own false-alarm budget: the per-sample tests on the
// whole innovation (χ², windowed χ², GLR) and the sequential ones per axis (CUSUM, SPRT, which
// share their source's budget between its axes, so that each test alarms at the stated rate
// per source). Fed with normalised innovations: νᵢ/σᵢ of a sequential (row by row) update, as
// the INS fuses, or L⁻¹ν (S = LLᵀ) of a vector update (fdi/whiten.hpp); N(0, I) without fault.
// For analysis (replays, campaigns): it allocates as detections come. In flight code, use the
// detectors themselves, which never allocate.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "uavkf/core/status.hpp"
#include "uavkf/fdi/chi_square_detector.hpp"
#include "uavkf/fdi/cusum_detector.hpp"
#include "uavkf/fdi/glr_detector.hpp"
#include "uavkf/fdi/sprt_detector.hpp"
#include "uavkf/fdi/windowed_chi_square_detector.hpp"

namespace uavkf::fdi {

enum class ResidualTest : std::uint8_t { ChiSquare, WindowedChiSquare, Glr, Cusum, Sprt };

/// "chi2", "window-chi2", "glr", "cusum", "sprt"
[[nodiscard]] std::string_view to_string(ResidualTest test);
/// Every test, in the order above.
[[nodiscard]] std::span<const ResidualTest> residual_tests();
/// The inverse of to_string; throws std::invalid_argument naming the allowed ones.
[[nodiscard]] ResidualTest residual_test(std::string_view name);

struct ResidualTestOptions {
  double false_alarms_per_hour = 1.0;  ///< per test and source (fault-free innovations)
  double shift_sigma = 1.0;            ///< the bias CUSUM and SPRT are tuned for, in σ
  std::size_t window = 10;             ///< windowed χ²: samples per block
  std::size_t glr_window = 20;         ///< GLR: the onsets considered (≤ kGlrMaxWindow)
  /// SPRT: β, the probability per decision of deciding "no fault" under the shift δ; a smaller
  /// β needs more evidence before the test forgets (B = ln(β/(1 − α))) and costs delay when it
  /// is wrong.
  double sprt_missed_detection = 0.01;
  std::vector<ResidualTest> tests = {ResidualTest::ChiSquare, ResidualTest::WindowedChiSquare,
                                     ResidualTest::Glr, ResidualTest::Cusum, ResidualTest::Sprt};
};

struct Detection {
  double t_s = 0.0;
  std::size_t source = 0;  ///< ResidualMonitor::source_name(source)
  ResidualTest test = ResidualTest::ChiSquare;
  int axis = -1;  ///< the row for CUSUM and SPRT; −1 for the tests on the whole innovation
  double statistic = 0.0, threshold = 0.0;
  int direction = 0;  ///< CUSUM, SPRT: the sign of the shift found
};

/// A run of alarms of one test on one source (and axis): a fault lasting several samples
/// alarms at each restart of the test, and these count as one detection.
struct DetectionEpisode {
  std::size_t source = 0;
  ResidualTest test = ResidualTest::ChiSquare;
  int axis = -1;
  double start_s = 0.0, end_s = 0.0;  ///< the first and the last alarm
  int alarms = 0;
  double peak_ratio = 0.0;  ///< the largest statistic / threshold
};

/// The gap below which two alarms of a test are one episode, unless told otherwise.
inline constexpr double kEpisodeGapS = 1.0;

/// The detections (in time order) grouped per source, test and axis into episodes: an alarm
/// less than `merge_gap_s` after the previous one of the same test continues its episode.
/// Episodes in order of their start.
std::vector<DetectionEpisode> episodes(std::span<const Detection> detections,
                                       double merge_gap_s = kEpisodeGapS);

class ResidualMonitor {
 public:
  /// Throws std::invalid_argument for options no test can be set from.
  explicit ResidualMonitor(ResidualTestOptions options = {});

  /// A source of `rows` (1..3) normalised innovations per update at about `rate_hz`; returns
  /// its index. Throws std::invalid_argument, naming the source, for rows or a rate out of
  /// range or a false-alarm rate no test can be set to at that rate (above one per sample; a
  /// windowed block of n samples needs n·p < 1).
  std::size_t add_source(std::string name, int rows, double rate_hz);

  /// One update of a source at t: its rows' normalised innovations, NaN for a row not fused
  /// (the per-axis tests take the others; the tests on the whole innovation need every row).
  /// Accepted when a row was tested (`detections_added`, when given, says how many alarms it
  /// raised); InvalidInput, nothing tested, for a source out of range, the wrong number of
  /// rows, a non-finite t or no finite row.
  Status add(std::size_t source, double t_s, std::span<const double> normalised,
             int* detections_added = nullptr);

  const std::vector<Detection>& detections() const { return detections_; }
  const std::string& source_name(std::size_t source) const { return sources_.at(source).name; }
  std::size_t sources() const { return sources_.size(); }
  const ResidualTestOptions& options() const { return options_; }

 private:
  using Glr = std::variant<GlrDetector<1>, GlrDetector<2>, GlrDetector<3>>;
  struct Source {
    std::string name;
    int rows;
    std::vector<ChiSquareDetector> chi_square;  // 0 or 1 of each: the options' tests
    std::vector<WindowedChiSquareDetector> windowed;
    std::vector<Glr> glr;
    std::vector<CusumDetector> cusum;  // one per row
    std::vector<SprtDetector> sprt;
  };
  void add_tests(Source& s, double false_alarm_per_sample) const;

  ResidualTestOptions options_;
  std::vector<Source> sources_;
  std::vector<Detection> detections_;
};

}  // namespace uavkf::fdi
