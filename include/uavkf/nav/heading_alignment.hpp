#pragma once
// In-flight alignment from an unknown heading (up to 180° off, no magnetometer): a Gaussian
// sum (Alspach & Sorenson 1972) of complete INS filters, one per heading hypothesis spread
// evenly round the circle, each with a heading σ of half the spacing. Each hypothesis runs
// as a normal INS (for the survey's ref. [29], Wang, Lv & Wu 2017: the adaptive UKF,
// InsUkf with the receiver's accuracy scale learned from the innovations); the weights
// follow the likelihood of every GNSS innovation, w ∝ w · Π N(ν; 0, S). A single filter
// cannot do this: linearised (EKF) or with sigma points (UKF, whose 16-state sigma points
// spread 4σ and wrap round beyond π), a large error is far outside where the error model
// holds — from 150° the EKF ends 53° and the UKF 28° off after 25 s on the simulator
// (tests/nav/test_heading_alignment.cpp). One hypothesis starts within half a spacing (30°
// for six), where the filter converges; the others' innovations grow and their weights vanish.
// The default parameters learn the receiver's accuracy scale (the adaptive part); the
// survey's adaptive UKF is HeadingAlignment<InsUkf>.
// PX4 EKF2 solves the same problem with its EKF-GSF yaw estimator (small 3-state filters).
#include <array>
#include <cmath>
#include <numbers>

#include "uavkf/nav/ins/ins_filter.hpp"

namespace uavkf::nav {

template <class Ins, int kHypotheses = 6>
class HeadingAlignment {
 public:
  static_assert(kHypotheses >= 2);

  explicit HeadingAlignment(InsParams p = {}, const InsAids& aids = adaptive_gnss()) {
    for (Ins& f : filters_) f = Ins(p, aids);
  }

  /// The default sources, the receiver's accuracy scale learned.
  static InsAids adaptive_gnss() {
    InsAids a;
    a.get<GnssAid>().params.accuracy_adaptive = true;
    return a;
  }

  /// A levelled attitude q_level (its heading is the first hypothesis, the others turned from
  /// it by 360°/N), position p_n with σ.
  Status initialise(const Eigen::Quaterniond& q_level, const Vec<3>& p_n, double position_sigma_m,
                    double baro_bias_m = 0.0) {
    constexpr double kSpacing = 2.0 * std::numbers::pi / kHypotheses;
    // The hypotheses differ only in heading: inputs one refuses, all refuse — checked first.
    if (!q_level.coeffs().allFinite() || !(q_level.norm() > 0.0) || !p_n.allFinite() ||
        !(position_sigma_m > 0.0) || !std::isfinite(baro_bias_m))
      return Status::InvalidInput;
    for (int i = 0; i < kHypotheses; ++i) {
      const Eigen::Quaterniond q =
          Eigen::Quaterniond(Eigen::AngleAxisd(i * kSpacing, Vec<3>::UnitZ())) * q_level;
      const Status s = filters_[i].initialise(q, 0.5 * kSpacing, p_n, position_sigma_m, baro_bias_m);
      if (s != Status::Accepted) return s;
      log_weights_[i] = -std::log(static_cast<double>(kHypotheses));
    }
    return Status::Accepted;
  }

  /// Every hypothesis predicts (none is left behind): the first failure's status.
  Status predict(const ImuSample& imu) {
    Status result = Status::Accepted;
    for (Ins& f : filters_) {
      const Status s = f.predict(imu);
      if (s != Status::Accepted && result == Status::Accepted) result = s;
    }
    return result;
  }

  /// GNSS into every hypothesis; the weights take the likelihood of its innovations.
  /// Returns the report of the hypothesis that is best after it.
  GnssReport fuse(const GnssSample& g) {
    std::array<GnssReport, kHypotheses> r;
    for (int i = 0; i < kHypotheses; ++i) {
      r[i] = filters_[i].fuse(g);
      log_weights_[i] += log_likelihood(r[i].position) + log_likelihood(r[i].velocity);
    }
    normalise();
    return r[best_index()];
  }

  void fuse(const BaroSample& b) {
    for (Ins& f : filters_) f.fuse(b);
  }

  /// The hypothesis of highest weight, its weight.
  const Ins& best() const { return filters_[best_index()]; }
  double best_weight() const { return std::exp(log_weights_[best_index()]); }
  double weight(int i) const { return std::exp(log_weights_[i]); }

 private:
  // Rows fused or gated alike: a gated row is the strongest evidence against a hypothesis.
  template <int M>
  static double log_likelihood(const AidingReport<M>& r) {
    double l = 0.0;
    for (int i = 0; i < M; ++i) {
      if (r.row_status[i] != Status::Accepted && r.row_status[i] != Status::GatedOut) continue;
      const double s = r.innovation_sigma(i), z = r.innovation(i) / s;
      l += -0.5 * z * z - std::log(s);
    }
    return l;
  }

  void normalise() {
    double top = log_weights_[0];
    for (double l : log_weights_) top = std::max(top, l);
    double sum = 0.0;
    for (double l : log_weights_) sum += std::exp(l - top);
    // A floor keeps every hypothesis able to come back (a manoeuvre can reverse the evidence).
    for (double& l : log_weights_) l = std::max(l - top - std::log(sum), kLogWeightFloor);
  }

  int best_index() const {
    int best = 0;
    for (int i = 1; i < kHypotheses; ++i)
      if (log_weights_[i] > log_weights_[best]) best = i;
    return best;
  }

  static constexpr double kLogWeightFloor = -50.0;
  std::array<Ins, kHypotheses> filters_;
  std::array<double, kHypotheses> log_weights_{};
};

}  // namespace uavkf::nav
