// The wind model against closed forms: the MIL-F-8785C low-altitude scales, the mean wind
// alone, the 1 − cosine gust, and the Dryden turbulence's variance and autocorrelation over
// long runs at two step sizes; then the axes and the seeding.
//
// Statistical tolerances are 4 standard errors for a record of length T_rec ≫ T (continuous-
// time asymptotics; the exact discretisation makes the samples those of the continuous
// process):  SE(s/σ) = ½ √(2 ∫R²dτ / (σ⁴ T_rec)),  SE(mean) = √(∫R dτ / T_rec),  and Bartlett's
// SE of the autocorrelation at lag T, √(B T / T_rec), with ∫R² = σ⁴ T, ∫R = 2σ² T, B = 0.594
// for u (first order) and ∫R² = 0.625 σ⁴ T, ∫R = σ² T, B = 0.481 for v, w (second order).
// The spread of these statistics over 20 seeds agrees with these SEs (to ±30%, what 20 seeds
// resolve).
#include <cmath>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "uavkf/sim/wind.hpp"

namespace uavkf::sim {
namespace test_wind {

WindParams turbulent(double w20_mps) {
  WindParams p;
  p.turbulence.wind_speed_20ft_mps = w20_mps;
  return p;
}

// Golden values: the MIL-F-8785C formulas evaluated in feet, independently, in double.
TEST(Wind, DrydenScalesMatchTheLowAltitudeFormulas) {
  DrydenTurbulence d;
  d.wind_speed_20ft_mps = 15.4;  // moderate
  DrydenScales s = dryden_scales(d, 30.0);
  EXPECT_NEAR(s.sigma_mps.z(), 1.54, 1e-12);
  EXPECT_NEAR(s.sigma_mps.x() / s.sigma_mps.z(), 1.7192913047291842, 1e-12);
  EXPECT_EQ(s.sigma_mps.y(), s.sigma_mps.x());
  EXPECT_NEAR(s.length_m.x(), 152.46482336943856, 1e-9);
  EXPECT_EQ(s.length_m.y(), s.length_m.x());
  EXPECT_NEAR(s.length_m.z(), 30.0, 1e-12);
  // At 1000 ft, 0.177 + 0.000823 h = 1: L_u = L_v = L_w = h and σ_u = σ_w.
  s = dryden_scales(d, 304.8);
  EXPECT_NEAR(s.length_m.x(), 304.8, 1e-9);
  EXPECT_NEAR(s.length_m.z(), 304.8, 1e-9);
  EXPECT_NEAR(s.sigma_mps.x(), s.sigma_mps.z(), 1e-12);
  // Clamped below the floor (3 m) and above 1000 ft.
  EXPECT_NEAR(dryden_scales(d, 0.0).length_m.x(), 22.7108005752531, 1e-9);
  EXPECT_EQ(dryden_scales(d, -5.0).sigma_mps, dryden_scales(d, 3.0).sigma_mps);
  EXPECT_EQ(dryden_scales(d, 2000.0).length_m, dryden_scales(d, 304.8).length_m);
}

TEST(Wind, WithoutTurbulenceOrGustsTheWindIsExactlyTheMean) {
  WindParams p;
  p.mean_n_mps = Vec3{3.0, -4.0, 0.5};
  WindField wind(p, 7);
  for (int k = 1; k <= 2000; ++k)  // altitude and airspeed swept through the clamps
    EXPECT_EQ(wind.step(k * 1e-3, 1e-3, 0.2 * k, 0.01 * k), p.mean_n_mps);
}

// (A/2)(1 − cos(2π τ/d)): 0 at τ = 0 and d, A/2 at d/4, A at d/2; zero outside. The values
// are exact up to the rounding of t₀ + τ − t₀ and of cos, hence 1e-12.
TEST(Wind, GustIsTheOneMinusCosinePulse) {
  WindParams p;
  p.mean_n_mps = Vec3{1.0, 0.0, 0.0};
  p.gusts = {Gust{2.0, 0.8, Vec3{0.0, 6.0, -2.0}}};
  WindField wind(p, 1);
  const auto gust_at = [&](double t) { return Vec3(wind.step(t, 1e-3, 10.0, 5.0) - p.mean_n_mps); };
  EXPECT_EQ(gust_at(1.999), Vec3::Zero());
  EXPECT_LT(gust_at(2.0).norm(), 1e-12);
  EXPECT_LT((gust_at(2.2) - 0.5 * p.gusts[0].amplitude_n_mps).norm(), 1e-12);
  EXPECT_LT((gust_at(2.4) - p.gusts[0].amplitude_n_mps).norm(), 1e-12);
  EXPECT_LT(gust_at(2.8).norm(), 1e-12);
  EXPECT_EQ(gust_at(2.801), Vec3::Zero());
  // Two gusts superpose.
  p.gusts.push_back(Gust{2.2, 0.4, Vec3{1.0, 0.0, 0.0}});
  WindField two(p, 1);
  const Vec3 both = two.step(2.4, 1e-3, 10.0, 5.0) - p.mean_n_mps;
  EXPECT_LT((both - Vec3{1.0, 6.0, -2.0}).norm(), 1e-12);
}

struct Statistics {
  Vec3 mean_mps;
  Vec3 std_mps;
  Vec3 lag_s;            // the requested lags rounded to whole steps
  Vec3 autocorrelation;  // at lag_s
};

// Runs the turbulence (no mean wind: u north, v east, w down) for duration_s at a fixed
// altitude and airspeed and returns sample moments and autocorrelations near lags_s.
Statistics run(const WindParams& p, std::uint64_t seed, double dt_s, double duration_s, double altitude_m,
               double airspeed_mps, const Vec3& lags_s) {
  WindField wind(p, seed);
  const int n = static_cast<int>(std::lround(duration_s / dt_s));
  std::vector<Vec3> x(n);
  for (int k = 0; k < n; ++k) x[k] = wind.step((k + 1) * dt_s, dt_s, altitude_m, airspeed_mps);
  Statistics s{Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
  for (const Vec3& xk : x) s.mean_mps += xk / n;
  Vec3 var = Vec3::Zero();
  for (const Vec3& xk : x) var += (xk - s.mean_mps).cwiseAbs2() / n;
  s.std_mps = var.cwiseSqrt();
  for (int i = 0; i < 3; ++i) {
    const int lag = static_cast<int>(std::lround(lags_s(i) / dt_s));
    s.lag_s(i) = lag * dt_s;
    double c = 0.0;
    for (int k = 0; k + lag < n; ++k) c += (x[k](i) - s.mean_mps(i)) * (x[k + lag](i) - s.mean_mps(i));
    s.autocorrelation(i) = c / (n * var(i));
  }
  return s;
}

// At 10 ft, severe turbulence, V chosen so T_u = T_v = 0.5 s (only L/V enters, so a fast
// vehicle makes a short test); T_w = 0.066 s. 1000 s is 2000 T_u and 15 100 T_w, so by the
// formulas above the 4-SE bounds are: s/σ 6.3% (u), 5% (v), 1.8% (w); mean 0.13σ_u, 0.09σ_v,
// 0.033σ_w; autocorrelation at lag T: 0.069 (u), 0.062 (v), 0.023 (w). The closed forms at
// lag T: R_u/σ² = e⁻¹, R_{v,w}/σ² = ½ e⁻¹ (evaluated at the lag rounded to whole steps).
// Checked at 1 kHz (the physics rate) and 250 Hz: the same bounds at both show that the
// variance does not depend on dt.
TEST(Wind, DrydenVarianceAndAutocorrelationMatchTheSpectra) {
  const WindParams p = turbulent(23.1);
  const double h = 10.0 * 0.3048;
  const DrydenScales k = dryden_scales(p.turbulence, h);
  const double airspeed = k.length_m.x() / 0.5;
  const Vec3 time_scale_s = k.length_m / airspeed;  // T_u, T_v, T_w
  const Vec3 std_tolerance{0.063, 0.05, 0.018};
  const Vec3 mean_tolerance{0.13, 0.09, 0.033};
  const Vec3 rho_tolerance{0.069, 0.062, 0.023};
  for (const double dt : {1e-3, 4e-3}) {
    const Statistics s = run(p, 42, dt, 1000.0, h, airspeed, time_scale_s);
    const Vec3 r = s.lag_s.cwiseQuotient(time_scale_s);  // ≈ 1
    const Vec3 rho{std::exp(-r(0)), (1.0 - 0.5 * r(1)) * std::exp(-r(1)),
                   (1.0 - 0.5 * r(2)) * std::exp(-r(2))};
    for (int i = 0; i < 3; ++i) {
      SCOPED_TRACE(testing::Message() << "dt " << dt << " component " << i);
      EXPECT_NEAR(s.std_mps(i) / k.sigma_mps(i), 1.0, std_tolerance(i));
      EXPECT_NEAR(s.mean_mps(i) / k.sigma_mps(i), 0.0, mean_tolerance(i));
      EXPECT_NEAR(s.autocorrelation(i), rho(i), rho_tolerance(i));
    }
  }
}

// A mean wind towards the east turns the turbulence axes by 90°: with the same seed,
// (north, east) = (−v, u) where a mean wind towards the north gives (u, v). A calm mean uses
// the north axes. Same arithmetic on the same draws, so exact to rounding of the rotation.
TEST(Wind, TurbulenceAxesFollowTheMeanWindHeading) {
  WindParams north = turbulent(15.4), east = turbulent(15.4), calm = turbulent(15.4);
  north.mean_n_mps = Vec3{5.0, 0.0, 0.0};
  east.mean_n_mps = Vec3{0.0, 5.0, 0.0};
  WindField a(north, 3), b(east, 3), c(calm, 3);
  for (int k = 1; k <= 500; ++k) {
    const Vec3 ta = a.step(k * 1e-3, 1e-3, 20.0, 5.0) - north.mean_n_mps;
    const Vec3 tb = b.step(k * 1e-3, 1e-3, 20.0, 5.0) - east.mean_n_mps;
    const Vec3 tc = c.step(k * 1e-3, 1e-3, 20.0, 5.0);
    EXPECT_LT((tb - Vec3{-ta.y(), ta.x(), ta.z()}).norm(), 1e-12);
    EXPECT_LT((tc - ta).norm(), 1e-12);
  }
}

TEST(Wind, SameSeedSameSequenceDifferentSeedDifferent) {
  const WindParams p = turbulent(7.7);
  WindField a(p, 11), b(p, 11), c(p, 12);
  int differing = 0;
  for (int k = 1; k <= 1000; ++k) {
    const double t = k * 1e-3, h = 1.0 + 0.05 * k, v = 0.01 * k;  // varying conditions
    const Vec3 wa = a.step(t, 1e-3, h, v);
    EXPECT_EQ(wa, b.step(t, 1e-3, h, v));
    differing += wa != c.step(t, 1e-3, h, v);
  }
  EXPECT_EQ(differing, 1000);
}

TEST(Wind, RejectsInvalidParameters) {
  WindParams p = turbulent(-1.0);
  EXPECT_THROW(WindField(p, 1), std::invalid_argument);
  p = turbulent(7.7);
  p.turbulence.min_airspeed_mps = 0.0;
  EXPECT_THROW(WindField(p, 1), std::invalid_argument);
  p = turbulent(7.7);
  p.gusts = {Gust{1.0, 0.0, Vec3::Ones()}};
  EXPECT_THROW(WindField(p, 1), std::invalid_argument);
  WindField wind(turbulent(7.7), 1);
  EXPECT_THROW(wind.step(0.0, 0.0, 10.0, 5.0), std::invalid_argument);
}

}  // namespace test_wind
}  // namespace uavkf::sim
