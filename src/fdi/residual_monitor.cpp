#include "uavkf/fdi/residual_monitor.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace uavkf::fdi {
namespace {

constexpr std::pair<ResidualTest, std::string_view> kNames[] = {
    {ResidualTest::ChiSquare, "chi2"},
    {ResidualTest::WindowedChiSquare, "window-chi2"},
    {ResidualTest::Glr, "glr"},
    {ResidualTest::Cusum, "cusum"},
    {ResidualTest::Sprt, "sprt"}};

bool uses(const ResidualTestOptions& o, ResidualTest t) {
  return std::find(o.tests.begin(), o.tests.end(), t) != o.tests.end();
}

}  // namespace

std::vector<DetectionEpisode> episodes(std::span<const Detection> detections, double merge_gap_s) {
  std::vector<DetectionEpisode> out;
  std::vector<std::size_t> open;  // indices into out of each (source, test, axis)'s last episode
  for (const Detection& d : detections) {
    const auto same = [&](std::size_t i) {
      return out[i].source == d.source && out[i].test == d.test && out[i].axis == d.axis;
    };
    const auto last = std::find_if(open.begin(), open.end(), same);
    const double ratio = d.statistic / d.threshold;
    if (last != open.end() && d.t_s - out[*last].end_s < merge_gap_s) {
      DetectionEpisode& e = out[*last];
      e.end_s = d.t_s;
      ++e.alarms;
      e.peak_ratio = std::max(e.peak_ratio, ratio);
      continue;
    }
    out.push_back({d.source, d.test, d.axis, d.t_s, d.t_s, 1, ratio});
    if (last != open.end()) {
      *last = out.size() - 1;
    } else {
      open.push_back(out.size() - 1);
    }
  }
  return out;
}

std::span<const ResidualTest> residual_tests() {
  static constexpr ResidualTest all[] = {ResidualTest::ChiSquare, ResidualTest::WindowedChiSquare,
                                         ResidualTest::Glr, ResidualTest::Cusum, ResidualTest::Sprt};
  return all;
}

std::string_view to_string(ResidualTest test) {
  for (const auto& [t, name] : kNames)
    if (t == test) return name;
  return "?";
}

ResidualTest residual_test(std::string_view name) {
  std::string allowed;
  for (const auto& [t, n] : kNames) {
    if (n == name) return t;
    allowed += (allowed.empty() ? "" : ", ") + std::string(n);
  }
  throw std::invalid_argument("no residual test '" + std::string(name) + "' (one of: " + allowed + ")");
}

ResidualMonitor::ResidualMonitor(ResidualTestOptions options) : options_(std::move(options)) {
  const ResidualTestOptions& o = options_;
  if (!(o.false_alarms_per_hour > 0.0) || !std::isfinite(o.false_alarms_per_hour))
    throw std::invalid_argument("residual tests: false_alarms_per_hour must be > 0");
  if (!(o.shift_sigma > 0.0) || !std::isfinite(o.shift_sigma))
    throw std::invalid_argument("residual tests: shift_sigma must be > 0");
  if (o.window < 1) throw std::invalid_argument("residual tests: window must be >= 1");
  if (o.glr_window < 1 || o.glr_window > kGlrMaxWindow)
    throw std::invalid_argument("residual tests: glr_window must be in [1, " + std::to_string(kGlrMaxWindow) +
                                "]");
  if (o.tests.empty()) throw std::invalid_argument("residual tests: no test chosen");
}

std::size_t ResidualMonitor::add_source(std::string name, int rows, double rate_hz) {
  if (rows < 1 || rows > 3)
    throw std::invalid_argument("residual monitor: source '" + name + "' must have 1 to 3 rows");
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz))
    throw std::invalid_argument("residual monitor: source '" + name + "' needs a rate > 0 Hz");
  const ResidualTestOptions& o = options_;
  Source s{name, rows, {}, {}, {}, {}, {}};
  try {
    add_tests(s, per_sample_false_alarm(o.false_alarms_per_hour, rate_hz));
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("residual monitor: source '" + name + "' at " + std::to_string(rate_hz) +
                                " Hz and " + std::to_string(o.false_alarms_per_hour) +
                                " false alarms per hour: " + e.what());
  }
  sources_.push_back(std::move(s));
  return sources_.size() - 1;
}

void ResidualMonitor::add_tests(Source& s, double p) const {
  const ResidualTestOptions& o = options_;
  const int rows = s.rows;
  if (uses(o, ResidualTest::ChiSquare)) s.chi_square.emplace_back(rows, p);
  if (uses(o, ResidualTest::WindowedChiSquare)) s.windowed.emplace_back(rows, o.window, p);
  if (uses(o, ResidualTest::Glr)) {
    if (rows == 1) s.glr.emplace_back(GlrDetector<1>(o.glr_window, p));
    if (rows == 2) s.glr.emplace_back(GlrDetector<2>(o.glr_window, p));
    if (rows == 3) s.glr.emplace_back(GlrDetector<3>(o.glr_window, p));
  }
  for (int i = 0; i < rows; ++i) {
    if (uses(o, ResidualTest::Cusum)) s.cusum.emplace_back(o.shift_sigma, p / rows);
    if (uses(o, ResidualTest::Sprt)) s.sprt.emplace_back(o.shift_sigma, p / rows, o.sprt_missed_detection);
  }
}

Status ResidualMonitor::add(std::size_t source, double t_s, std::span<const double> x, int* added) {
  if (added) *added = 0;
  if (source >= sources_.size() || static_cast<int>(x.size()) != sources_[source].rows || !std::isfinite(t_s))
    return Status::InvalidInput;
  Source& s = sources_[source];
  const std::size_t before = detections_.size();
  const auto note = [&](ResidualTest test, int axis, const Decision& d, int direction) {
    if (d.alarm) detections_.push_back({t_s, source, test, axis, d.statistic, d.threshold, direction});
  };
  const bool whole = std::all_of(x.begin(), x.end(), [](double v) { return std::isfinite(v); });
  if (whole) {
    double nis = 0.0;
    for (double v : x) nis += v * v;
    for (const ChiSquareDetector& d : s.chi_square) note(ResidualTest::ChiSquare, -1, d.add(nis), 0);
    for (WindowedChiSquareDetector& d : s.windowed) note(ResidualTest::WindowedChiSquare, -1, d.add(nis), 0);
    for (Glr& g : s.glr)
      std::visit(
          [&](auto& d) {
            using V = std::remove_cvref_t<decltype(d.jump())>;
            note(ResidualTest::Glr, -1, d.add(Eigen::Map<const V>(x.data())), 0);
          },
          g);
  }
  for (int i = 0; i < s.rows; ++i) {
    if (!std::isfinite(x[i])) continue;
    if (!s.cusum.empty()) {
      const Decision d = s.cusum[i].add(x[i]);
      note(ResidualTest::Cusum, i, d, s.cusum[i].direction());
    }
    if (!s.sprt.empty()) {
      const Decision d = s.sprt[i].add(x[i]);
      note(ResidualTest::Sprt, i, d, s.sprt[i].direction());
    }
  }
  if (added) *added = static_cast<int>(detections_.size() - before);
  return whole || std::any_of(x.begin(), x.end(), [](double v) { return std::isfinite(v); })
             ? Status::Accepted
             : Status::InvalidInput;
}

}  // namespace uavkf::fdi
