#include "uavkf/sysid/short_period_identification.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "uavkf/filters/ekf.hpp"
#include "uavkf/filters/ukf.hpp"
#include "uavkf/sysid/recursive_least_squares.hpp"

namespace uavkf::sysid {

namespace {

constexpr int kParameters = 5;
using ParameterVec = Vec<kParameters>;
// In BasicShortPeriodDerivatives' order.
constexpr std::array<const char*, kParameters> kParameterNames = {"C_L_alpha", "C_L_delta_e", "C_m_alpha",
                                                                  "C_m_q", "C_m_delta_e"};

template <class T, class V>
BasicShortPeriodDerivatives<T> derivatives_of(const V& theta) {
  return {theta(0), theta(1), theta(2), theta(3), theta(4)};
}

ParameterVec vector_of(const ShortPeriodDerivatives& d) {
  return ParameterVec(d.C_L_alpha, d.C_L_delta_e, d.C_m_alpha, d.C_m_q, d.C_m_delta_e);
}

// Process model of the filters: x = [α_a, q, θ], eq. (1) by one RK4 step over the sample
// interval with δe held (the recorded input is held between samples, so this is the simulated
// system up to RK4's error: its step maps an eigenvalue λ to a continuous one off by
// (λdt)⁴/120 relative, 1e-6 at 100 Hz and 3e-4 at 25 Hz, well inside the derivatives' σ). Not
// Euler: its 1 + λdt is off by λdt/2, at ω_n = 10.9 rad/s and 100 Hz a 5% error in the mode,
// which the filter would put into the derivatives. θ random-walks.
//
// Process noise: white noise of PSD diag(q_α, q_q) in (α̇_a, q̇), discretised over the step
// through the dynamics (Van Loan 1978): Q_d = ∫₀^dt Φ(s) Q_c Φ(s)ᵀ ds. Adding Q_c dt to α_a
// alone would miss what a gust does to q within the step (q̇ = M_α α_a + …: the q part of Q_d
// is M_α² q_α dt³/3, correlated 0.87 with α_a's), and the filters then bias the derivatives by
// up to 5σ in MIL-F-8785C light turbulence (measured, 60 s at 100 Hz). Φ(s) is the RK4 map of
// the current estimate's still-air dynamics (`noise_derivatives`), the integral Simpson's rule
// (error ~ (2|λ|dt)⁴/2880, negligible).
struct AugmentedShortPeriod {
  static constexpr int kDim = 2 + kParameters;
  static constexpr int kAlpha = 0, kQ = 1, kTheta = 2;
  static constexpr int kDynamicDof = 2;  // θ's rows of the transition Jacobian are the identity's
  using State = Vec<kDim>;

  ShortPeriodGeometry geometry;
  Vec<2> psd_alpha_q = Vec<2>::Zero();                    ///< q_α (rad²/s), q_q (rad²/s³)
  ParameterVec psd_theta = ParameterVec::Zero();          ///< the derivatives' random walks, 1/s
  double delta_e_rad = 0.0;                               ///< the input held over the coming step
  ParameterVec noise_derivatives = ParameterVec::Zero();  ///< Φ(s) of Q_d; the current estimate

  template <class T>
  VecT<T, kDim> operator()(const VecT<T, kDim>& x, double dt_s) const {
    const BasicShortPeriodState<T> x_next =
        short_period_rk4_step(geometry, derivatives_of<T>(x.template segment<kParameters>(kTheta)),
                              {x(kAlpha), x(kQ)}, delta_e_rad, dt_s);
    VecT<T, kDim> next = x;
    next(kAlpha) = x_next.alpha_rad;
    next(kQ) = x_next.q_radps;
    return next;
  }
  Mat<kDim, kDim> Q(double dt_s) const {
    const auto d = derivatives_of<double>(noise_derivatives);
    const auto transition = [&](double s) {  // Φ(s) of the homogeneous (δe = 0) linear system
      const BasicShortPeriodState<double> alpha_column =
          short_period_rk4_step(geometry, d, {1.0, 0.0}, 0.0, s);
      const BasicShortPeriodState<double> q_column = short_period_rk4_step(geometry, d, {0.0, 1.0}, 0.0, s);
      Mat<2, 2> Phi;
      Phi << alpha_column.alpha_rad, q_column.alpha_rad, alpha_column.q_radps, q_column.q_radps;
      return Phi;
    };
    const Mat<2, 2> Qc = psd_alpha_q.asDiagonal();
    const Mat<2, 2> Phi_mid = transition(0.5 * dt_s), Phi_end = transition(dt_s);
    Mat<kDim, kDim> Qd = Mat<kDim, kDim>::Zero();
    Qd.topLeftCorner<2, 2>() =
        (dt_s / 6.0) * (Qc + 4.0 * Phi_mid * Qc * Phi_mid.transpose() + Phi_end * Qc * Phi_end.transpose());
    Qd.diagonal().segment<kParameters>(kTheta) = psd_theta * dt_s;
    return Qd;
  }
};

// The derivatives' block of an augmented state (or of its covariance's diagonal).
template <class V>
auto theta_of(const V& x) {
  return x.template segment<kParameters>(AugmentedShortPeriod::kTheta);
}

// z = (α vane, q gyro, a_z) of the augmented state, eq. (2).
struct ShortPeriodSensors {
  static constexpr int kDim = 3;
  ShortPeriodGeometry geometry;
  double delta_e_rad = 0.0;  ///< at the sample

  template <class T>
  VecT<T, kDim> operator()(const VecT<T, AugmentedShortPeriod::kDim>& x) const {
    VecT<T, kDim> z;
    z(0) = x(AugmentedShortPeriod::kAlpha);
    z(1) = x(AugmentedShortPeriod::kQ);
    z(2) = short_period_normal_acceleration_mps2(geometry, derivatives_of<T>(theta_of(x)),
                                                 x(AugmentedShortPeriod::kAlpha), delta_e_rad);
    return z;
  }
};

void require(bool ok, const std::string& context, const char* field, const char* condition, double value) {
  if (!ok)
    throw std::invalid_argument(context + ": " + field + " must be " + condition + " (got " +
                                std::to_string(value) + ")");
}

void require_positive_noise(const ShortPeriodSensorNoise& n, const std::string& context) {
  const auto positive = [](double x) { return x > 0.0 && std::isfinite(x); };
  require(positive(n.alpha_sigma_rad), context, "noise.alpha_sigma_rad", "finite and > 0", n.alpha_sigma_rad);
  require(positive(n.q_sigma_radps), context, "noise.q_sigma_radps", "finite and > 0", n.q_sigma_radps);
  require(positive(n.a_z_sigma_mps2), context, "noise.a_z_sigma_mps2", "finite and > 0", n.a_z_sigma_mps2);
}

void require_valid_options(const ShortPeriodFilterOptions& o, const ShortPeriodPrior& prior,
                           const std::string& context) {
  require_positive_noise(o.noise, context);
  const auto non_negative = [](double x) { return x >= 0.0 && std::isfinite(x); };
  const auto positive = [](double x) { return x > 0.0 && std::isfinite(x); };
  require(non_negative(o.gust_sigma_mps), context, "gust_sigma_mps", "finite and >= 0", o.gust_sigma_mps);
  require(positive(o.gust_length_m), context, "gust_length_m", "finite and > 0", o.gust_length_m);
  require(non_negative(o.alpha_model_psd_rad2ps), context, "alpha_model_psd_rad2ps", "finite and >= 0",
          o.alpha_model_psd_rad2ps);
  require(non_negative(o.q_model_psd_rad2ps3), context, "q_model_psd_rad2ps3", "finite and >= 0",
          o.q_model_psd_rad2ps3);
  require(non_negative(o.parameter_random_walk_per_sqrt_s), context, "parameter_random_walk_per_sqrt_s",
          "finite and >= 0", o.parameter_random_walk_per_sqrt_s);
  require(positive(o.initial_alpha_sigma_rad), context, "initial_alpha_sigma_rad", "finite and > 0",
          o.initial_alpha_sigma_rad);
  require(positive(o.initial_q_sigma_radps), context, "initial_q_sigma_radps", "finite and > 0",
          o.initial_q_sigma_radps);
  require(o.iterations >= 1, context, "iterations", ">= 1", o.iterations);
  require(positive(o.history_interval_s), context, "history_interval_s", "finite and > 0",
          o.history_interval_s);
  const ParameterVec mean = vector_of(prior.mean), sigma = vector_of(prior.sigma);
  for (int j = 0; j < kParameters; ++j) {
    const std::string name = std::string("prior.") + kParameterNames[j];
    require(std::isfinite(mean(j)), context, (name + " mean").c_str(), "finite", mean(j));
    require(positive(sigma(j)), context, (name + " sigma").c_str(), "finite and > 0", sigma(j));
  }
}

void require_valid_record(std::span<const ShortPeriodMeasurement> record, const std::string& context) {
  if (record.size() < 2) throw std::invalid_argument(context + ": the record needs at least 2 samples");
  for (std::size_t k = 0; k < record.size(); ++k) {
    const ShortPeriodMeasurement& s = record[k];
    const std::pair<const char*, double> fields[] = {{"t_s", s.t_s},
                                                     {"delta_e_rad", s.delta_e_rad},
                                                     {"alpha_rad", s.alpha_rad},
                                                     {"q_radps", s.q_radps},
                                                     {"a_z_mps2", s.a_z_mps2}};
    for (const auto& [name, value] : fields)
      if (!std::isfinite(value))
        throw std::invalid_argument(context + ": sample " + std::to_string(k) + ": " + name +
                                    " is not finite");
    if (k > 0 && !(s.t_s > record[k - 1].t_s))
      throw std::invalid_argument(context + ": sample " + std::to_string(k) + ": t_s does not increase");
  }
}

Mat<3, 3> measurement_covariance(const ShortPeriodSensorNoise& n) {
  return Vec<3>(n.alpha_sigma_rad * n.alpha_sigma_rad, n.q_sigma_radps * n.q_sigma_radps,
                n.a_z_sigma_mps2 * n.a_z_sigma_mps2)
      .asDiagonal();
}

Identification make_identification(std::string method, const ParameterVec& estimate,
                                   const ParameterVec& sigma,
                                   const std::optional<ShortPeriodDerivatives>& truth) {
  Identification id;
  id.model = "fixed_wing";
  id.method = std::move(method);
  const std::optional<ParameterVec> truth_vec = truth ? std::optional(vector_of(*truth)) : std::nullopt;
  for (int j = 0; j < kParameters; ++j) {
    id.parameters.push_back({kParameterNames[j], "1/rad", estimate(j), sigma(j),
                             truth_vec ? std::optional((*truth_vec)(j)) : std::nullopt});
  }
  return id;
}

// The filters' common loop: predict over each sample interval with the previous sample's δe,
// then fuse the sample.
template <class Filter>
Identification run_filter(const Filter& filter_template, std::string method,
                          std::span<const ShortPeriodMeasurement> record, const ShortPeriodPrior& prior,
                          const ShortPeriodFilterOptions& options,
                          const std::optional<ShortPeriodDerivatives>& truth) {
  const std::string context = "short-period " + method;
  require_valid_record(record, context);
  require_valid_options(options, prior, context);
  const ParameterVec prior_sigma = vector_of(prior.sigma);

  const auto start = std::chrono::steady_clock::now();
  constexpr int N = AugmentedShortPeriod::kDim;
  Filter filter = filter_template;
  const ShortPeriodGeometry& g = filter.model.geometry;
  const double gust_psd =
      3.0 * options.gust_sigma_mps * options.gust_sigma_mps / (options.gust_length_m * g.airspeed_mps);
  filter.model.psd_alpha_q << options.alpha_model_psd_rad2ps + gust_psd, options.q_model_psd_rad2ps3;
  filter.model.psd_theta = (options.parameter_random_walk_per_sqrt_s * prior_sigma).array().square();

  Gaussian<Vec<N>> belief;
  belief.mean << 0.0, 0.0, vector_of(prior.mean);
  Vec<N> sigma0;
  sigma0 << options.initial_alpha_sigma_rad, options.initial_q_sigma_radps, prior_sigma;
  belief.cov = sigma0.array().square().matrix().asDiagonal();

  const Mat<3, 3> R = measurement_covariance(options.noise);
  ShortPeriodSensors sensors{g};
  Identification id = make_identification(method, ParameterVec::Zero(), ParameterVec::Zero(), truth);
  auto sample_history = [&](double t_s) {
    const ParameterVec theta = theta_of(belief.mean);
    const ParameterVec sigma = theta_of(belief.cov.diagonal()).cwiseSqrt();
    id.history.push_back({t_s, std::vector<double>(theta.begin(), theta.end()),
                          std::vector<double>(sigma.begin(), sigma.end())});
  };
  auto fail = [&](std::size_t k, const char* step, Status s) {
    return std::runtime_error(context + ": " + step + " at sample " + std::to_string(k) +
                              " (t = " + std::to_string(record[k].t_s) + " s): " + std::string(to_string(s)));
  };

  double next_history_s = record.front().t_s;
  for (std::size_t k = 0; k < record.size(); ++k) {
    const ShortPeriodMeasurement& s = record[k];
    if (k > 0) {
      filter.model.delta_e_rad = record[k - 1].delta_e_rad;
      filter.model.noise_derivatives = theta_of(belief.mean);
      const Status predicted = filter.predict(belief, s.t_s - record[k - 1].t_s);
      if (predicted != Status::Accepted) throw fail(k, "predict", predicted);
    }
    sensors.delta_e_rad = s.delta_e_rad;
    const Status fused = filter.update(belief, sensors, Vec<3>(s.alpha_rad, s.q_radps, s.a_z_mps2), R).status;
    if (fused != Status::Accepted) throw fail(k, "update", fused);
    if (s.t_s >= next_history_s - 1e-9) {  // the first sample at or after each multiple
      sample_history(s.t_s);
      while (next_history_s <= s.t_s + 1e-9) next_history_s += options.history_interval_s;
    }
  }
  if (id.history.back().t_s != record.back().t_s) sample_history(record.back().t_s);

  const ParameterVec theta = theta_of(belief.mean);
  const ParameterVec sigma = theta_of(belief.cov.diagonal()).cwiseSqrt();
  for (int j = 0; j < kParameters; ++j) {
    id.parameters[j].estimate = theta(j);
    id.parameters[j].sigma = sigma(j);
  }
  id.cost_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return id;
}

AugmentedShortPeriod augmented_model(const ShortPeriodGeometry& g, const std::string& context) {
  require_positive_geometry(g, context + ": known_geometry");
  return AugmentedShortPeriod{g};
}

// --- output error ---------------------------------------------------------------------------

// Time series, one column per output channel (α_a, q, a_z), one row per sample: the sums over
// the record below are then column operations.
using Outputs = Eigen::Matrix<double, Dynamic, 3>;
using Sensitivity = Eigen::Matrix<double, Dynamic, kParameters>;  // ∂y_a/∂θ of one channel a

// y_k = (α_a, q, a_z) of eq. (1)–(2) for the recorded δe, from the first sample's measured α, q.
void simulate_outputs(const ShortPeriodGeometry& g, const ParameterVec& theta,
                      std::span<const ShortPeriodMeasurement> record, Outputs& y) {
  const auto d = derivatives_of<double>(theta);
  BasicShortPeriodState<double> x{record.front().alpha_rad, record.front().q_radps};
  y.resize(static_cast<Eigen::Index>(record.size()), 3);
  for (std::size_t k = 0; k < record.size(); ++k) {
    const double delta_e_rad = record[k].delta_e_rad;
    const auto row = static_cast<Eigen::Index>(k);
    y(row, 0) = x.alpha_rad;
    y(row, 1) = x.q_radps;
    y(row, 2) = short_period_normal_acceleration_mps2(g, d, x.alpha_rad, delta_e_rad);
    if (k + 1 < record.size())
      x = short_period_rk4_step(g, d, x, delta_e_rad, record[k + 1].t_s - record[k].t_s);
  }
}

// Σ_k vᵀ W v of the residuals v = z − y.
double weighted_cost(const Outputs& z, const Outputs& y, const Vec<3>& weight) {
  return (z - y).colwise().squaredNorm().dot(weight.transpose());
}

// --- equation error --------------------------------------------------------------------------

// The zero-phase low-pass of both sides of the equations: a Blackman-windowed sinc of cutoff f_c
// (at most Nyquist), taps j = −M … M with M = ⌈2/(f_c Δt)⌉ (±2 periods of the cutoff: a
// transition band of ~±0.7 f_c), normalised to unit DC gain so the filtered equations keep the
// derivatives' scale.
Eigen::VectorXd low_pass_kernel(double cutoff_hz, double dt_s) {
  const double fc_dt = std::min(cutoff_hz * dt_s, 0.5);
  const auto M = static_cast<Eigen::Index>(std::ceil(2.0 / fc_dt));
  Eigen::VectorXd h(2 * M + 1);
  for (Eigen::Index j = -M; j <= M; ++j) {
    const double x = std::numbers::pi * static_cast<double>(j) / static_cast<double>(M + 1);
    const double window = 0.42 + 0.5 * std::cos(x) + 0.08 * std::cos(2.0 * x);
    const double sinc = j == 0 ? 2.0 * fc_dt
                               : std::sin(2.0 * std::numbers::pi * fc_dt * static_cast<double>(j)) /
                                     (std::numbers::pi * static_cast<double>(j));
    h(j + M) = window * sinc;
  }
  return h / h.sum();
}

// The interval means ᾱ_a, q̄ over [t_j, t_{j+1}] of the moment equation: the mean of the
// polynomial through up to 4 consecutive samples around the interval (a cubic; error
// (11/720)(ωΔt)⁴ of the mean, 3.5e-5 at ω_n and 50 Hz), by the 2-point Gauss–Legendre rule
// on its Lagrange basis, exact for a cubic; for equal spacing (−1, 13, 13, −1)/24. The samples
// are taken within the stretch over which δe is held: where it steps, q̇ and α̇ jump, and a cubic
// across the kink errs by O(Δt²) (measured on noise-free data: the moment derivatives off by
// 1.3e-3 at 50 Hz, 4× less per doubling of the rate, against 2.5e-5 respecting them: the cubic's
// own error). A stretch of 2 or 3 samples takes the line (the trapezoid) or the parabola, and a
// δe that changes at every sample the trapezoid throughout ((ωΔt)²/12, 0.4% at 50 Hz).
struct IntervalStencil {
  std::size_t first = 0;           ///< of the samples used
  std::size_t count = 0;           ///< 2 … 4
  std::array<double, 4> weight{};  ///< of samples first … first + count − 1
};

std::vector<IntervalStencil> interval_stencils(std::span<const ShortPeriodMeasurement> record) {
  const std::size_t n = record.size();
  // Held stretch of each interval j: samples a … b with δe_a = … = δe_{b−1} = δe_j.
  std::vector<std::size_t> stretch_start(n - 1), stretch_end(n - 1);
  for (std::size_t j = 0; j + 1 < n; ++j)
    stretch_start[j] = j > 0 && record[j - 1].delta_e_rad == record[j].delta_e_rad ? stretch_start[j - 1] : j;
  for (std::size_t j = n - 1; j-- > 0;)
    stretch_end[j] =
        j + 2 < n && record[j + 1].delta_e_rad == record[j].delta_e_rad ? stretch_end[j + 1] : j + 1;
  std::vector<IntervalStencil> stencils(n - 1);
  for (std::size_t j = 0; j + 1 < n; ++j) {
    IntervalStencil& st = stencils[j];
    const std::size_t a = stretch_start[j], b = stretch_end[j];
    st.count = std::min<std::size_t>(4, b - a + 1);
    // As centred as the stretch allows, containing j and j + 1: first ∈ [j + 2 − count, j].
    st.first = std::clamp(j > 0 ? j - 1 : 0, std::max(a, j + 2 - st.count), std::min(b + 1 - st.count, j));
    const double h = record[j + 1].t_s - record[j].t_s;
    for (const double g : {0.5 * h * (1.0 - 1.0 / std::sqrt(3.0)), 0.5 * h * (1.0 + 1.0 / std::sqrt(3.0))}) {
      for (std::size_t m = 0; m < st.count; ++m) {
        double l = 0.5;
        const double tau_m = record[st.first + m].t_s - record[j].t_s;
        for (std::size_t i = 0; i < st.count; ++i)
          if (i != m) {
            const double tau_i = record[st.first + i].t_s - record[j].t_s;
            l *= (g - tau_i) / (tau_m - tau_i);
          }
        st.weight[m] += l;
      }
    }
  }
  return stencils;
}

// The filtered rows: row r is the kernel h applied to samples first + r − M … first + r + M of
// the unfiltered series.
template <int P>
void filter_rows(const Eigen::Matrix<double, Dynamic, P>& phi, const Eigen::VectorXd& y,
                 const Eigen::VectorXd& h, Eigen::Index first, Eigen::Index rows, EquationErrorRows<P>& out) {
  const Eigen::Index M = (h.size() - 1) / 2;
  out.regressors.resize(rows, P);
  out.response.resize(rows);
  for (Eigen::Index r = 0; r < rows; ++r) {
    const Eigen::Index start = first + r - M;
    out.regressors.row(r) = h.transpose() * phi.middleRows(start, h.size());
    out.response(r) = h.dot(y.segment(start, h.size()));
  }
}

void require_valid_options(const EquationErrorOptions& o, const std::string& context) {
  const auto positive = [](double x) { return x > 0.0 && std::isfinite(x); };
  require_positive_noise(o.noise, context);
  require(positive(o.low_pass_cutoff_hz), context, "low_pass_cutoff_hz", "finite and > 0",
          o.low_pass_cutoff_hz);
  require(o.residual_correlation_window_s >= 0.0 && std::isfinite(o.residual_correlation_window_s), context,
          "residual_correlation_window_s", "finite and >= 0", o.residual_correlation_window_s);
  require(positive(o.prior_sigma), context, "prior_sigma", "finite and > 0", o.prior_sigma);
  require(positive(o.history_interval_s), context, "history_interval_s", "finite and > 0",
          o.history_interval_s);
}

void require_valid_equation_error_input(std::span<const ShortPeriodMeasurement> record,
                                        const ShortPeriodGeometry& known_geometry,
                                        const EquationErrorOptions& options, const std::string& context) {
  require_positive_geometry(known_geometry, context + ": known_geometry");
  require_valid_record(record, context);
  require_valid_options(options, context);
}

ShortPeriodEquationErrorRegression equation_error_regression(std::span<const ShortPeriodMeasurement> record,
                                                             const ShortPeriodGeometry& g,
                                                             const EquationErrorOptions& options,
                                                             const std::string& context) {
  const auto n = static_cast<Eigen::Index>(record.size());
  const double dt_s = (record.back().t_s - record.front().t_s) / static_cast<double>(n - 1);
  const Eigen::VectorXd h = low_pass_kernel(options.low_pass_cutoff_hz, dt_s);
  const Eigen::Index M = (h.size() - 1) / 2;
  // Lift rows centred on samples M … n−1−M, moment rows on intervals M … n−2−M.
  const Eigen::Index lift_rows = n - 2 * M, moment_rows = n - 1 - 2 * M;
  if (lift_rows < 3 || moment_rows < 4)
    throw std::invalid_argument(context + ": the record has " + std::to_string(n) + " samples; the " +
                                std::to_string(options.low_pass_cutoff_hz) + " Hz low-pass needs at least " +
                                std::to_string(2 * M + 5));
  const double lift_per_coefficient_mps2 = dynamic_pressure_pa(g) * g.wing_area_m2 / g.mass_kg;
  const double moment_per_coefficient_radps2 =
      dynamic_pressure_pa(g) * g.wing_area_m2 * g.chord_m / g.inertia_yy_kgm2;
  const double rate_scale_s = g.chord_m / (2.0 * g.airspeed_mps);

  Eigen::Matrix<double, Dynamic, 2> lift_phi(n, 2);
  Eigen::VectorXd lift_y(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const ShortPeriodMeasurement& s = record[static_cast<std::size_t>(k)];
    lift_phi.row(k) << s.alpha_rad, s.delta_e_rad;
    lift_y(k) = -s.a_z_mps2 / lift_per_coefficient_mps2;  // eq. (2)
  }
  const std::vector<IntervalStencil> stencils = interval_stencils(record);
  Eigen::Matrix<double, Dynamic, 3> moment_phi(n - 1, 3);
  Eigen::VectorXd moment_y(n - 1);
  for (std::size_t j = 0; j + 1 < record.size(); ++j) {
    const IntervalStencil& st = stencils[j];
    double alpha_mean = 0.0, q_mean = 0.0;
    for (std::size_t m = 0; m < st.count; ++m) {
      alpha_mean += st.weight[m] * record[st.first + m].alpha_rad;
      q_mean += st.weight[m] * record[st.first + m].q_radps;
    }
    const auto row = static_cast<Eigen::Index>(j);
    moment_phi.row(row) << alpha_mean, rate_scale_s * q_mean, record[j].delta_e_rad;
    moment_y(row) = (record[j + 1].q_radps - record[j].q_radps) /
                    ((record[j + 1].t_s - record[j].t_s) * moment_per_coefficient_radps2);  // eq. (1)
  }

  ShortPeriodEquationErrorRegression out;
  filter_rows<2>(lift_phi, lift_y, h, M, lift_rows, out.lift);
  filter_rows<3>(moment_phi, moment_y, h, M, moment_rows, out.moment);
  // A row is complete at the last sample its window reads: the lift row r's is r + 2M; the
  // moment row r's the last of its intervals' stencils (j + 1 … j + 3 for interval j).
  for (Eigen::Index r = 0; r < lift_rows; ++r)
    out.lift.complete_at.push_back(static_cast<std::size_t>(r + 2 * M));
  std::size_t last_read = 0;
  for (Eigen::Index r = 0; r < moment_rows; ++r) {
    for (Eigen::Index j = r == 0 ? 0 : r + 2 * M; j <= r + 2 * M; ++j) {
      const IntervalStencil& st = stencils[static_cast<std::size_t>(j)];
      last_read = std::max(last_read, st.first + st.count - 1);
    }
    out.moment.complete_at.push_back(last_read);
  }
  // The dependent variables' white sensor noise through the filter (and q's difference).
  Eigen::VectorXd difference_of_h = Eigen::VectorXd::Zero(h.size() + 1);
  difference_of_h.head(h.size()) += h;
  difference_of_h.tail(h.size()) -= h;
  out.lift.sigma = options.noise.a_z_sigma_mps2 / lift_per_coefficient_mps2 * h.norm();
  out.moment.sigma =
      options.noise.q_sigma_radps * difference_of_h.norm() / (dt_s * moment_per_coefficient_radps2);
  return out;
}

// The σ of one equation's estimate: Cov = P (P₀⁻¹ + Σ_{|l|≤L} w_l R̂(l) Σ_k φ_k φ_{k+l}ᵀ / σ⁴) P
// with P the RLS posterior of nominal row σ, R̂(l) = (1/N) Σ_k v_k v_{k+l} the residuals'
// autocorrelation and Bartlett weights w_l = 1 − |l|/(L + 1), which keep the sum positive
// semi-definite (the equation-error form of Morelli & Klein, J. Guid. Control Dyn. 20(1), 1997;
// Klein & Morelli 2006, ch. 5). With the residuals white of variance σ² it is P; a derivative the
// rows do not excite keeps its prior σ (P₀ there).
template <int P>
Vec<P> coloured_residual_sigma(const EquationErrorRows<P>& rows, const RecursiveLeastSquares<P>& rls,
                               double prior_sigma, Eigen::Index lags) {
  const Eigen::Index n = rows.response.size();
  const Eigen::VectorXd v = rows.response - rows.regressors * rls.estimate();
  lags = std::min(lags, n - 1);
  Mat<P, P> information = Mat<P, P>::Identity() / (prior_sigma * prior_sigma);
  const double sigma4 = std::pow(rows.sigma, 4);
  for (Eigen::Index l = 0; l <= lags; ++l) {
    const Eigen::Index m = n - l;
    const double R_l = v.head(m).dot(v.tail(m)) / static_cast<double>(n);
    const Mat<P, P> T_l = rows.regressors.topRows(m).transpose() * rows.regressors.bottomRows(m);
    if (l == 0) {
      information += (R_l / sigma4) * T_l;
    } else {
      const double w_l = 1.0 - static_cast<double>(l) / static_cast<double>(lags + 1);
      information += (w_l * R_l / sigma4) * (T_l + T_l.transpose());
    }
  }
  const Mat<P, P>& Pcov = rls.belief().cov;
  return (Pcov * information * Pcov).diagonal().cwiseSqrt();
}

}  // namespace

ShortPeriodPrior relative_prior(const ShortPeriodDerivatives& guess, double relative_sigma) {
  const ParameterVec sigma = relative_sigma * vector_of(guess).cwiseAbs();
  return {guess, derivatives_of<double>(sigma)};
}

Identification identify_short_period_ekf(std::span<const ShortPeriodMeasurement> record,
                                         const ShortPeriodGeometry& known_geometry,
                                         const ShortPeriodPrior& prior,
                                         const ShortPeriodFilterOptions& options,
                                         const std::optional<ShortPeriodDerivatives>& truth) {
  const std::string method = options.iterations > 1 ? "iekf" : "ekf";
  const Ekf<AugmentedShortPeriod> ekf(augmented_model(known_geometry, "short-period " + method),
                                      EkfOptions{options.iterations});
  return run_filter(ekf, method, record, prior, options, truth);
}

Identification identify_short_period_ukf(std::span<const ShortPeriodMeasurement> record,
                                         const ShortPeriodGeometry& known_geometry,
                                         const ShortPeriodPrior& prior,
                                         const ShortPeriodFilterOptions& options,
                                         const std::optional<ShortPeriodDerivatives>& truth) {
  const Ukf<AugmentedShortPeriod> ukf(augmented_model(known_geometry, "short-period ukf"));
  return run_filter(ukf, "ukf", record, prior, options, truth);
}

Identification identify_short_period_output_error(std::span<const ShortPeriodMeasurement> record,
                                                  const ShortPeriodGeometry& known_geometry,
                                                  const ShortPeriodDerivatives& initial_guess,
                                                  const OutputErrorOptions& options,
                                                  const std::optional<ShortPeriodDerivatives>& truth) {
  const std::string context = "short-period output error";
  require_positive_geometry(known_geometry, context + ": known_geometry");
  require_valid_record(record, context);
  require_positive_noise(options.noise, context);
  require(options.max_iterations >= 1, context, "max_iterations", ">= 1", options.max_iterations);
  require(options.finite_difference_step > 0.0 && std::isfinite(options.finite_difference_step), context,
          "finite_difference_step", "finite and > 0", options.finite_difference_step);
  require(
      options.residual_correlation_window_s >= 0.0 && std::isfinite(options.residual_correlation_window_s),
      context, "residual_correlation_window_s", "finite and >= 0", options.residual_correlation_window_s);
  const ParameterVec guess = vector_of(initial_guess);
  for (int j = 0; j < kParameters; ++j)
    require(std::isfinite(guess(j)), context, (std::string("initial_guess.") + kParameterNames[j]).c_str(),
            "finite", guess(j));
  const auto start = std::chrono::steady_clock::now();
  const ShortPeriodGeometry& g = known_geometry;
  const Vec<3> weight = measurement_covariance(options.noise).diagonal().cwiseInverse();  // W = R⁻¹
  const auto n = static_cast<Eigen::Index>(record.size());
  Outputs z(n, 3);
  for (Eigen::Index k = 0; k < n; ++k) {
    const ShortPeriodMeasurement& s = record[static_cast<std::size_t>(k)];
    z.row(k) << s.alpha_rad, s.q_radps, s.a_z_mps2;
  }

  // Output sensitivities ∂y/∂θ by central differences (Klein & Morelli 2006, ch. 6).
  std::array<Sensitivity, 3> S;
  Outputs y, y_plus, y_minus;
  auto sensitivities = [&](const ParameterVec& theta) {
    for (Sensitivity& S_a : S) S_a.resize(n, kParameters);
    for (int j = 0; j < kParameters; ++j) {
      const double h = options.finite_difference_step * std::max(std::abs(theta(j)), 1e-3);
      ParameterVec tp = theta, tm = theta;
      tp(j) += h;
      tm(j) -= h;
      simulate_outputs(g, tp, record, y_plus);
      simulate_outputs(g, tm, record, y_minus);
      for (int a = 0; a < 3; ++a) S[a].col(j) = (y_plus.col(a) - y_minus.col(a)) / (2.0 * h);
    }
  };
  // Information M = Σ Sᵀ W S and gradient Σ Sᵀ W v at the current outputs y.
  auto normal_equations = [&](Mat<kParameters, kParameters>& M, ParameterVec& gradient) {
    M.setZero();
    gradient.setZero();
    for (int a = 0; a < 3; ++a) {
      M.noalias() += weight(a) * (S[a].transpose() * S[a]);
      gradient.noalias() += weight(a) * (S[a].transpose() * (z.col(a) - y.col(a)));
    }
  };

  ParameterVec theta = guess;
  simulate_outputs(g, theta, record, y);
  double cost = weighted_cost(z, y, weight);
  double damping = 1e-3;  // Levenberg–Marquardt λ on diag(M)
  Mat<kParameters, kParameters> M;
  ParameterVec gradient;
  Outputs y_trial;
  for (int it = 0; it < options.max_iterations; ++it) {
    sensitivities(theta);
    normal_equations(M, gradient);
    bool improved = false;
    double trial_cost = cost;
    ParameterVec trial;
    while (!improved && damping < 1e8) {
      Mat<kParameters, kParameters> M_damped = M;
      M_damped.diagonal() *= 1.0 + damping;
      trial = theta + M_damped.ldlt().solve(gradient);
      simulate_outputs(g, trial, record, y_trial);
      trial_cost = weighted_cost(z, y_trial, weight);
      improved = std::isfinite(trial_cost) && trial_cost < cost;
      damping = improved ? std::max(damping / 10.0, 1e-9) : damping * 10.0;
    }
    if (!improved) break;  // no descent left: at the minimum to rounding
    const double decrease = (cost - trial_cost) / cost;
    theta = trial;
    y.swap(y_trial);
    cost = trial_cost;
    if (decrease < options.relative_cost_tolerance) break;
  }

  // The covariance: the Cramér–Rao bound M⁻¹ at the estimate holds for white residuals of
  // covariance R. Turbulence adds its response to the residuals — coloured over the short
  // period and beyond — and then M⁻¹, even scaled by the residual variance, is overoptimistic
  // by several times. The residuals' own autocorrelation R̂(l) = (1/N) Σ v_k v_{k+l}ᵀ gives
  // (Morelli & Klein, J. Guid. Control Dyn. 20(1), 1997; Klein & Morelli 2006, ch. 6)
  //   Cov = M⁻¹ [Σ_l w_l Σ_k A_kᵀ R̂(l) A_{k+l}] M⁻¹,   A_k = W S_k,
  // here over |l| ≤ L (the correlation window) with Bartlett weights w_l = 1 − |l|/(L + 1), which
  // keep it positive semi-definite. With L = 0 it is s² M⁻¹ for R̂(0) = s²R: the bound scaled by
  // the residual variance.
  sensitivities(theta);
  normal_equations(M, gradient);
  const Outputs v = z - y;
  std::array<Sensitivity, 3> A;  // W S, per channel
  for (int a = 0; a < 3; ++a) A[a] = weight(a) * S[a];
  const double mean_dt_s = (record.back().t_s - record.front().t_s) / static_cast<double>(n - 1);
  const Eigen::Index lags =
      std::min<Eigen::Index>(std::llround(options.residual_correlation_window_s / mean_dt_s), n - 1);
  Mat<kParameters, kParameters> middle = Mat<kParameters, kParameters>::Zero();
  for (Eigen::Index l = 0; l <= lags; ++l) {
    const Eigen::Index m = n - l;
    Mat<kParameters, kParameters> T_l = Mat<kParameters, kParameters>::Zero();
    for (int a = 0; a < 3; ++a) {
      Sensitivity RA(m, kParameters);  // Σ_b R̂(l)_ab A_b, lagged by l
      RA.setZero();
      for (int b = 0; b < 3; ++b)
        RA += (v.col(a).head(m).dot(v.col(b).tail(m)) / static_cast<double>(n)) * A[b].bottomRows(m);
      T_l.noalias() += A[a].topRows(m).transpose() * RA;
    }
    const double w_l = 1.0 - static_cast<double>(l) / static_cast<double>(lags + 1);
    middle += l == 0 ? T_l : Mat<kParameters, kParameters>(w_l * (T_l + T_l.transpose()));
  }
  // A derivative the record does not excite (no elevator input: C_δe) leaves M singular; its σ is
  // then infinite rather than the pseudo-inverse's 0. The test is on M scaled to unit diagonal.
  const ParameterVec scale = M.diagonal().cwiseSqrt();
  bool identified = (scale.array() > 0.0).all();
  if (identified) {
    const Eigen::LDLT<Mat<kParameters, kParameters>> normalised(
        (scale.cwiseInverse().asDiagonal() * M * scale.cwiseInverse().asDiagonal()).eval());
    identified = normalised.isPositive() && normalised.rcond() > 1e-12;
  }
  const Mat<kParameters, kParameters> M_inv = M.ldlt().solve(Mat<kParameters, kParameters>::Identity());
  const Mat<kParameters, kParameters> covariance = M_inv * middle * M_inv;
  const ParameterVec sigma = identified ? ParameterVec(covariance.diagonal().cwiseSqrt())
                                        : ParameterVec::Constant(std::numeric_limits<double>::infinity());

  Identification id = make_identification("output_error", theta, sigma, truth);
  id.cost_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return id;
}

ShortPeriodEquationErrorRegression short_period_equation_error_regression(
    std::span<const ShortPeriodMeasurement> record, const ShortPeriodGeometry& known_geometry,
    const EquationErrorOptions& options) {
  const std::string context = "short-period equation error";
  require_valid_equation_error_input(record, known_geometry, options, context);
  return equation_error_regression(record, known_geometry, options, context);
}

Identification identify_short_period_equation_error(std::span<const ShortPeriodMeasurement> record,
                                                    const ShortPeriodGeometry& known_geometry,
                                                    const EquationErrorOptions& options,
                                                    const std::optional<ShortPeriodDerivatives>& truth) {
  const std::string context = "short-period equation error";
  require_valid_equation_error_input(record, known_geometry, options, context);
  const auto start = std::chrono::steady_clock::now();
  const ShortPeriodEquationErrorRegression rows =
      equation_error_regression(record, known_geometry, options, context);

  const double prior_variance = options.prior_sigma * options.prior_sigma;
  RecursiveLeastSquares<2> lift({Vec<2>::Zero(), Mat<2, 2>::Identity() * prior_variance});
  RecursiveLeastSquares<3> moment({Vec<3>::Zero(), Mat<3, 3>::Identity() * prior_variance});
  // Σ ν²/S over the rows: the weighted residual sum of squares of the current estimate (the RLS
  // identity), for the history's residual-variance scaling.
  double lift_cost = 0.0, moment_cost = 0.0;
  std::size_t lift_next = 0, moment_next = 0;

  Identification id = make_identification("rls", ParameterVec::Zero(), ParameterVec::Zero(), truth);
  auto sample_history = [&](double t_s) {
    ParameterVec theta, sigma;
    theta << lift.estimate(), moment.estimate();
    const double lift_scale = lift_cost / static_cast<double>(lift_next - 2);
    const double moment_scale = moment_cost / static_cast<double>(moment_next - 3);
    sigma << (lift.belief().cov.diagonal() * lift_scale).cwiseSqrt(),
        (moment.belief().cov.diagonal() * moment_scale).cwiseSqrt();
    id.history.push_back({t_s, std::vector<double>(theta.begin(), theta.end()),
                          std::vector<double>(sigma.begin(), sigma.end())});
  };
  auto add = [&](auto& rls, const auto& equation, std::size_t r, double& cost, std::size_t k) {
    const UpdateReport<1> report = rls.add(equation.regressors.row(static_cast<Eigen::Index>(r)).transpose(),
                                           equation.response(static_cast<Eigen::Index>(r)), equation.sigma);
    if (report.status != Status::Accepted)
      throw std::runtime_error(context + ": row at sample " + std::to_string(k) +
                               " (t = " + std::to_string(record[k].t_s) +
                               " s): " + std::string(to_string(report.status)));
    cost += report.nis;
  };

  double next_history_s = record.front().t_s;
  for (std::size_t k = 0; k < record.size(); ++k) {
    for (; lift_next < rows.lift.complete_at.size() && rows.lift.complete_at[lift_next] <= k; ++lift_next)
      add(lift, rows.lift, lift_next, lift_cost, k);
    for (; moment_next < rows.moment.complete_at.size() && rows.moment.complete_at[moment_next] <= k;
         ++moment_next)
      add(moment, rows.moment, moment_next, moment_cost, k);
    const double t_s = record[k].t_s;
    if (lift_next > 2 && moment_next > 3 && t_s >= next_history_s - 1e-9) {  // both determined
      sample_history(t_s);
      while (next_history_s <= t_s + 1e-9) next_history_s += options.history_interval_s;
    }
  }
  // The last sample completes both equations' last rows, so the history is not empty.
  if (id.history.back().t_s != record.back().t_s) sample_history(record.back().t_s);

  const double mean_dt_s = (record.back().t_s - record.front().t_s) / static_cast<double>(record.size() - 1);
  const Eigen::Index lags = std::llround(options.residual_correlation_window_s / mean_dt_s);
  ParameterVec theta, sigma;
  theta << lift.estimate(), moment.estimate();
  sigma << coloured_residual_sigma(rows.lift, lift, options.prior_sigma, lags),
      coloured_residual_sigma(rows.moment, moment, options.prior_sigma, lags);
  for (int j = 0; j < kParameters; ++j) {
    id.parameters[j].estimate = theta(j);
    id.parameters[j].sigma = sigma(j);
  }
  id.cost_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return id;
}

}  // namespace uavkf::sysid
