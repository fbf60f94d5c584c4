#include "uavkf/sysid/quadrotor_identification.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "uavkf/filters/ekf.hpp"
#include "uavkf/filters/ukf.hpp"

namespace uavkf::sysid {
namespace {

constexpr int kN = 26;
using RigidBodyState = Vec<kN>;
// Blocks of the state, and the parameters' places in θ.
constexpr int kV = 0, kW = 3, kRotor = 6, kBa = 10, kBg = 13, kTheta = 16, kParams = 10;
constexpr int kMass = 0, kKt = 1, kKq = 2, kDxy = 3, kDz = 4, kKrd = 5, kJx = 6, kJy = 7, kJz = 8, kTau = 9;
// The in-plane drag pair is estimated linearly, as multiples of its prior medians: the force
// is D_xy + k_rd Σw, linear in the two, and its logarithms made the ridge of equal force curved,
// on which the EKF came out 5% off at 5.6σ (tests/sysid/test_quadrotor_identification.cpp).
constexpr bool kLinear[kParams] = {false, false, false, true, false, true, false, false, false, false};

// The "Quadrotor X" layout of sim/quadrotor.hpp (PX4's): 0 front-right CCW, 1 rear-left CCW,
// 2 front-left CW, 3 rear-right CW; FRD body axes.
struct Layout {
  std::array<Vec<3>, 4> r_b;
  std::array<double, 4> spin{1.0, 1.0, -1.0, -1.0};
  double drag_xy_scale = 1.0, rotor_drag_scale = 1.0;  // the linear pair's units (kLinear)
  Layout(double arm, double drag_xy, double rotor_drag)
      : drag_xy_scale(drag_xy), rotor_drag_scale(rotor_drag) {
    const double a = arm / std::sqrt(2.0);
    r_b = {Vec<3>(a, a, 0.0), Vec<3>(-a, -a, 0.0), Vec<3>(a, -a, 0.0), Vec<3>(-a, a, 0.0)};
  }
};

template <class T>
struct Wrench {
  VecT<T, 3> force_b, torque_b;
};

// Body force and torque at the state (the header's equations).
template <class T>
Wrench<T> wrench(const VecT<T, kN>& x, const Mat<3, 3>& R_nb, const Layout& layout) {
  using std::exp;
  const T kt = exp(x(kTheta + kKt)), kq = exp(x(kTheta + kKq));
  const VecT<T, 3> v_b = R_nb.transpose().template cast<T>() * x.template segment<3>(kV);
  Wrench<T> w{VecT<T, 3>::Zero(), VecT<T, 3>::Zero()};
  T speed_sum(0.0);
  for (int i = 0; i < 4; ++i) {
    const T wi = x(kRotor + i);
    const T thrust = kt * wi * wi;
    w.force_b(2) -= thrust;
    // rᵢ × (0, 0, −thrust) = (−r_y thrust, r_x thrust, 0)
    w.torque_b(0) -= layout.r_b[i](1) * thrust;
    w.torque_b(1) += layout.r_b[i](0) * thrust;
    w.torque_b(2) += layout.spin[i] * kq * wi * wi;
    speed_sum += (wi < 0.0 ? -wi : wi);
  }
  const T dxy =
      layout.drag_xy_scale * x(kTheta + kDxy) + layout.rotor_drag_scale * x(kTheta + kKrd) * speed_sum;
  w.force_b(0) -= dxy * v_b(0);
  w.force_b(1) -= dxy * v_b(1);
  w.force_b(2) -= exp(x(kTheta + kDz)) * v_b(2);
  return w;
}

struct RigidBodyProcess {
  using State = sysid::RigidBodyState;
  const QuadrotorKnowns* knowns = nullptr;
  const QuadrotorIdentificationNoise* noise = nullptr;
  const Layout* layout = nullptr;
  Mat<3, 3> R_nb = Mat<3, 3>::Identity();  // attitude over the step (mid-interval)
  Vec<4> command = Vec<4>::Zero();         // held over the step

  template <class T>
  VecT<T, kN> operator()(const VecT<T, kN>& x0, double dt) const {
    using std::exp;
    constexpr double kSubstep = 1e-3;
    const int n = std::max(1, static_cast<int>(std::ceil(dt / kSubstep - 1e-9)));
    const double h = dt / n;
    VecT<T, kN> x = x0;
    const T m = exp(x(kTheta + kMass));
    const VecT<T, 3> J(exp(x(kTheta + kJx)), exp(x(kTheta + kJy)), exp(x(kTheta + kJz)));
    const T half_decay = exp(-0.5 * h / exp(x(kTheta + kTau)));
    // The rigid body's rates of change at a state.
    const auto rates = [&](const VecT<T, kN>& y, VecT<T, 3>& a_n, VecT<T, 3>& omega_dot) {
      const Wrench<T> w = wrench<T>(y, R_nb, *layout);
      a_n = R_nb.template cast<T>() * w.force_b / m;
      a_n(2) += knowns->gravity_mps2;
      const VecT<T, 3> omega = y.template segment<3>(kW);
      omega_dot = (w.torque_b - omega.cross(J.cwiseProduct(omega))).cwiseQuotient(J);
    };
    VecT<T, 4> c;
    for (int i = 0; i < 4; ++i)
      c(i) = std::clamp(command(i), knowns->rotor_speed_min_radps, knowns->rotor_speed_max_radps);
    for (int s = 0; s < n; ++s) {
      // The rotors' exact response to the command over half a substep and over the whole one.
      const VecT<T, 4> w0 = x.template segment<4>(kRotor);
      const VecT<T, 4> w_half = c + (w0 - c) * half_decay;
      // Midpoint rule for v and ω (Euler's O(h) lag of the velocity behind the force biased
      // the drag), with the rotors at their exact mid-substep speed.
      VecT<T, 3> a_n, omega_dot;
      rates(x, a_n, omega_dot);
      VecT<T, kN> mid = x;
      mid.template segment<3>(kV) += 0.5 * h * a_n;
      mid.template segment<3>(kW) += 0.5 * h * omega_dot;
      mid.template segment<4>(kRotor) = w_half;
      rates(mid, a_n, omega_dot);
      x.template segment<3>(kV) += h * a_n;
      x.template segment<3>(kW) += h * omega_dot;
      x.template segment<4>(kRotor) = c + (w_half - c) * half_decay;
    }
    return x;
  }

  Mat<kN, kN> Q(double dt) const {
    Vec<kN> q = Vec<kN>::Zero();
    const auto sq = [](double v) { return v * v; };
    q.segment<3>(kV).setConstant(sq(noise->velocity_process_sigma) * dt);
    q.segment<3>(kW).setConstant(sq(noise->rate_process_sigma) * dt);
    q.segment<4>(kRotor).setConstant(sq(noise->rotor_process_sigma) * dt);
    q.segment<3>(kBa).setConstant(sq(noise->accel_bias_random_walk) * dt);
    q.segment<3>(kBg).setConstant(sq(noise->gyro_bias_random_walk) * dt);
    q.segment<kParams>(kTheta).setConstant(sq(noise->parameter_random_walk) * dt);
    return q.asDiagonal();
  }
};

// Accelerometer and gyro: f_b/m + b_a, ω_b + b_g.
struct ImuMeasurement {
  static constexpr int kDim = 6;
  Mat<3, 3> R_nb;
  const Layout* layout;
  template <class T>
  VecT<T, 6> operator()(const VecT<T, kN>& x) const {
    using std::exp;
    VecT<T, 6> z;
    z.template head<3>() =
        wrench<T>(x, R_nb, *layout).force_b / exp(x(kTheta + kMass)) + x.template segment<3>(kBa);
    z.template tail<3>() = x.template segment<3>(kW) + x.template segment<3>(kBg);
    return z;
  }
};

struct VelocityMeasurement {
  static constexpr int kDim = 3;
  template <class T>
  VecT<T, 3> operator()(const VecT<T, kN>& x) const {
    return x.template segment<3>(kV);
  }
};

struct RotorSpeedMeasurement {
  static constexpr int kDim = 4;
  template <class T>
  VecT<T, 4> operator()(const VecT<T, kN>& x) const {
    return x.template segment<4>(kRotor);
  }
};

// Electrical power of the motors: Σ k_Q |wᵢ|³ / η (the simulator's, sim/battery.hpp).
struct MotorPowerMeasurement {
  static constexpr int kDim = 1;
  double efficiency = 1.0;
  template <class T>
  VecT<T, 1> operator()(const VecT<T, kN>& x) const {
    using std::exp;
    T p(0.0);
    for (int i = 0; i < 4; ++i) {
      const T w = x(kRotor + i) < 0.0 ? -x(kRotor + i) : x(kRotor + i);
      p += w * w * w;
    }
    VecT<T, 1> z;
    z(0) = exp(x(kTheta + kKq)) * p / efficiency;
    return z;
  }
};

struct Event {
  enum Kind { Imu, Motors, Gnss, Battery } kind;
  double t_s;
  std::size_t index;
};

// The log's truth attitude at t (slerp between samples; clamped at the ends).
class AttitudeTrack {
 public:
  explicit AttitudeTrack(const std::vector<TruthSample>& truth) : truth_(truth) {}
  Mat<3, 3> at(double t) {
    while (k_ + 1 < truth_.size() && truth_[k_ + 1].t_s <= t) ++k_;
    while (k_ > 0 && truth_[k_].t_s > t) --k_;
    if (k_ + 1 >= truth_.size() || t <= truth_[k_].t_s) return truth_[k_].q_nb.toRotationMatrix();
    const double f = (t - truth_[k_].t_s) / (truth_[k_ + 1].t_s - truth_[k_].t_s);
    return truth_[k_].q_nb.slerp(f, truth_[k_ + 1].q_nb).toRotationMatrix();
  }

 private:
  const std::vector<TruthSample>& truth_;
  std::size_t k_ = 0;
};

// The logged command acting over (a, b], which lies between two consecutive motor stamps
// (every motor sample is an event): the one stamped at or before a, or the first stamped at or
// after b (QuadrotorKnowns::CommandHold).
Vec<4> command_over(const std::vector<MotorSample>& motors, double a, double b,
                    QuadrotorKnowns::CommandHold hold, std::size_t& k) {
  if (hold == QuadrotorKnowns::CommandHold::FromStamp) {
    while (k + 1 < motors.size() && motors[k + 1].t_s <= a) ++k;
  } else {
    while (k + 1 < motors.size() && motors[k].t_s < b) ++k;
  }
  return motors[k].command_radps;
}

void check(const QuadrotorKnowns& k, const QuadrotorPrior& p, const QuadrotorIdentificationNoise& noise,
           const QuadrotorIdentificationOptions& options) {
  const auto fail = [](const std::string& field, const char* why) {
    throw std::invalid_argument("quadrotor identification: " + field + ": " + why);
  };
  if (!(k.arm_m > 0.0) || !std::isfinite(k.arm_m)) fail("arm_m", "must be > 0");
  if (!(k.propulsion_efficiency > 0.0 && k.propulsion_efficiency <= 1.0))
    fail("propulsion_efficiency", "must be in (0, 1]");
  if (!(k.rotor_speed_max_radps > k.rotor_speed_min_radps))
    fail("rotor_speed_max_radps", "must be > the minimum");
  for (const double offset : {k.imu_time_offset_s, k.power_time_offset_s})
    if (std::isinf(offset)) fail("imu_time_offset_s/power_time_offset_s", "must be finite (imu: or NaN)");
  for (const auto& [q, name] : {std::pair{p.mass_kg, "mass_kg"},
                                {p.thrust_coefficient, "thrust_coefficient"},
                                {p.torque_coefficient, "torque_coefficient"},
                                {p.drag_xy_nspm, "drag_xy_nspm"},
                                {p.drag_z_nspm, "drag_z_nspm"},
                                {p.rotor_drag_nspmrad, "rotor_drag_nspmrad"},
                                {p.inertia_x_kgm2, "inertia_x_kgm2"},
                                {p.inertia_y_kgm2, "inertia_y_kgm2"},
                                {p.inertia_z_kgm2, "inertia_z_kgm2"},
                                {p.motor_time_constant_s, "motor_time_constant_s"}})
    if (!(q.median > 0.0 && q.log_sigma > 0.0 && std::isfinite(q.median) && std::isfinite(q.log_sigma)))
      fail(name, "median and log_sigma must be > 0");
  const auto positive = [](double v) { return v > 0.0 && std::isfinite(v); };
  if (!positive(options.history_period_s)) fail("history_period_s", "must be > 0");
  if (!(options.ukf_alpha > 0.0 && options.ukf_alpha <= 1.0)) fail("ukf_alpha", "must be in (0, 1]");
  for (const auto& [v, name] : {std::pair{noise.accel_sigma_mps2, "accel_sigma_mps2"},
                                {noise.gyro_sigma_radps, "gyro_sigma_radps"},
                                {noise.rotor_speed_sigma_radps, "rotor_speed_sigma_radps"},
                                {noise.voltage_sigma_v, "voltage_sigma_v"},
                                {noise.current_sigma_a, "current_sigma_a"},
                                {noise.accel_bias_sigma_mps2, "accel_bias_sigma_mps2"},
                                {noise.gyro_bias_sigma_radps, "gyro_bias_sigma_radps"}})
    if (!positive(v)) fail(name, "must be > 0");
  for (const auto& [v, name] : {std::pair{noise.accel_bias_random_walk, "accel_bias_random_walk"},
                                {noise.gyro_bias_random_walk, "gyro_bias_random_walk"},
                                {noise.velocity_process_sigma, "velocity_process_sigma"},
                                {noise.rate_process_sigma, "rate_process_sigma"},
                                {noise.rotor_process_sigma, "rotor_process_sigma"},
                                {noise.parameter_random_walk, "parameter_random_walk"}})
    if (!(v >= 0.0 && std::isfinite(v))) fail(name, "must be >= 0");
}

const char* kNames[kParams] = {"mass",       "k_T", "k_Q", "drag_xy", "drag_z",
                               "rotor_drag", "J_x", "J_y", "J_z",     "motor_time_constant"};
const char* kUnits[kParams] = {
    "kg",     "N/(rad/s)^2", "N m/(rad/s)^2", "N/(m/s)", "N/(m/s)", "N/((m/s)(rad/s))",
    "kg m^2", "kg m^2",      "kg m^2",        "s"};

void record(const Gaussian<RigidBodyState>& b, double t, const Layout& layout, Identification& out) {
  ConvergenceSample row{t, {}, {}};
  for (int i = 0; i < kParams; ++i) {
    const double mu = b.mean(kTheta + i), sd = std::sqrt(b.cov(kTheta + i, kTheta + i));
    const double scale = i == kDxy ? layout.drag_xy_scale : i == kKrd ? layout.rotor_drag_scale : 0.0;
    row.estimate.push_back(kLinear[i] ? scale * mu : std::exp(mu));
    row.sigma.push_back(kLinear[i] ? scale * sd : std::exp(mu) * sd);
  }
  out.history.push_back(std::move(row));
}

// The samples the estimator can use: a stamp, a command or an attitude that is not finite
// cannot be placed or held (a measured value that is not finite is refused by its update).
struct UsableLog {
  std::vector<TruthSample> truth;
  std::vector<MotorSample> motors;
  std::vector<ImuSample> imu;
  std::vector<GnssSample> gnss;
  std::vector<BatterySample> battery;
  std::size_t dropped = 0;
};

UsableLog usable(const FlightLog& log) {
  UsableLog u;
  const auto keep = [&u](auto& out, const auto& in, auto ok) {
    for (const auto& s : in) {
      if (ok(s))
        out.push_back(s);
      else
        ++u.dropped;
    }
  };
  keep(u.truth, log.truth,
       [](const TruthSample& s) { return std::isfinite(s.t_s) && s.q_nb.coeffs().allFinite(); });
  keep(u.motors, log.motors, [](const MotorSample& s) {
    return std::isfinite(s.t_s) && s.command_radps.allFinite() && s.speed_radps.allFinite();
  });
  keep(u.imu, log.imu, [](const ImuSample& s) { return std::isfinite(s.t_s) && std::isfinite(s.dt_s); });
  keep(u.gnss, log.gnss, [](const GnssSample& s) { return std::isfinite(s.t_s); });
  keep(u.battery, log.battery, [](const BatterySample& s) { return std::isfinite(s.t_s); });
  return u;
}

template <class Filter>
Identification run(Filter filter, const FlightLog& raw, const QuadrotorKnowns& knowns,
                   const QuadrotorPrior& prior, const QuadrotorIdentificationNoise& noise,
                   const QuadrotorIdentificationOptions& options, std::size_t* skipped) {
  const auto start = std::chrono::steady_clock::now();
  const UsableLog log = usable(raw);
  const auto first_velocity =
      std::find_if(log.gnss.begin(), log.gnss.end(), [](const GnssSample& g) { return g.v_n.allFinite(); });
  if (log.truth.empty() || log.motors.empty() || log.imu.empty() || first_velocity == log.gnss.end())
    throw std::invalid_argument(
        "quadrotor identification: no usable attitude (truth/mocap), motor, IMU or GNSS velocity sample");
  const Layout& layout = *filter.model.layout;
  std::vector<Event> events;
  events.reserve(log.imu.size() + log.motors.size() + log.gnss.size() + log.battery.size());
  // An IMU sample is a mean over its interval, fused at the time it stands for (QuadrotorKnowns).
  for (std::size_t i = 0; i < log.imu.size(); ++i)
    events.push_back({Event::Imu,
                      log.imu[i].t_s + (std::isnan(knowns.imu_time_offset_s) ? -0.5 * log.imu[i].dt_s
                                                                             : knowns.imu_time_offset_s),
                      i});
  for (std::size_t i = 0; i < log.motors.size(); ++i) events.push_back({Event::Motors, log.motors[i].t_s, i});
  for (std::size_t i = 0; i < log.gnss.size(); ++i) events.push_back({Event::Gnss, log.gnss[i].t_s, i});
  for (std::size_t i = 0; i < log.battery.size(); ++i)
    events.push_back({Event::Battery, log.battery[i].t_s + knowns.power_time_offset_s, i});
  std::stable_sort(events.begin(), events.end(),
                   [](const Event& a, const Event& b) { return a.t_s < b.t_s; });

  // The start: velocity and rotor speeds from the first usable samples, biases zero,
  // parameters at their priors' medians.
  Gaussian<RigidBodyState> b;
  b.mean.setZero();
  b.mean.segment<3>(kV) = first_velocity->v_n;
  b.mean.segment<4>(kRotor) = log.motors.front().speed_radps;
  const LogNormalPrior priors[kParams] = {
      prior.mass_kg,        prior.thrust_coefficient,   prior.torque_coefficient, prior.drag_xy_nspm,
      prior.drag_z_nspm,    prior.rotor_drag_nspmrad,   prior.inertia_x_kgm2,     prior.inertia_y_kgm2,
      prior.inertia_z_kgm2, prior.motor_time_constant_s};
  Vec<kN> var;
  const auto sq = [](double v) { return v * v; };
  var.segment<3>(kV).setConstant(sq(0.3));
  var.segment<3>(kW).setConstant(sq(0.1));
  var.segment<4>(kRotor).setConstant(sq(10.0));
  var.segment<3>(kBa).setConstant(sq(noise.accel_bias_sigma_mps2));
  var.segment<3>(kBg).setConstant(sq(noise.gyro_bias_sigma_radps));
  for (int i = 0; i < kParams; ++i) {
    // A linear parameter in units of its median: mean 1, σ its prior's relative σ.
    b.mean(kTheta + i) = kLinear[i] ? 1.0 : std::log(priors[i].median);
    var(kTheta + i) = sq(priors[i].log_sigma);
  }
  b.cov = var.asDiagonal();

  Identification out;
  out.model = "quadrotor";
  for (int i = 0; i < kParams; ++i) out.parameters.push_back({kNames[i], kUnits[i], 0.0, 0.0, {}});
  AttitudeTrack attitude(log.truth);
  std::size_t command_index = 0, bad = log.dropped;
  double t = events.front().t_s, next_history = t;
  const Mat<6, 6> R_imu =
      (Vec<6>() << Vec<3>::Constant(sq(noise.accel_sigma_mps2)), Vec<3>::Constant(sq(noise.gyro_sigma_radps)))
          .finished()
          .asDiagonal();
  for (const Event& e : events) {
    if (e.t_s > t) {
      Filter step = filter;
      step.model.R_nb = attitude.at(0.5 * (t + e.t_s));
      step.model.command = command_over(log.motors, t, e.t_s, knowns.command_hold, command_index);
      if (step.predict(b, e.t_s - t) != Status::Accepted) ++bad;
      t = e.t_s;
    }
    Status st = Status::Accepted;
    switch (e.kind) {
      case Event::Imu: {
        const ImuSample& s = log.imu[e.index];
        Vec<6> z;
        z << s.accel_mps2, s.gyro_radps;
        st = filter.update(b, ImuMeasurement{attitude.at(t), &layout}, z, R_imu).status;
        break;
      }
      case Event::Motors:
        st = filter
                 .update(b, RotorSpeedMeasurement{}, log.motors[e.index].speed_radps,
                         Mat<4, 4>::Identity() * sq(noise.rotor_speed_sigma_radps))
                 .status;
        break;
      case Event::Gnss: {
        const GnssSample& g = log.gnss[e.index];
        st = filter.update(b, VelocityMeasurement{}, g.v_n, Mat<3, 3>::Identity() * sq(g.speed_accuracy_mps))
                 .status;
        break;
      }
      case Event::Battery: {
        const BatterySample& s = log.battery[e.index];
        // V·I = P_motors + V I_av; σ from the monitor's voltage and current noise.
        const double p = s.voltage_v * (s.current_a - knowns.avionics_current_a);
        const double var_p =
            sq(s.current_a * noise.voltage_sigma_v) + sq(s.voltage_v * noise.current_sigma_a);
        st =
            filter.update(b, MotorPowerMeasurement{knowns.propulsion_efficiency}, Vec<1>(p), Mat<1, 1>(var_p))
                .status;
        break;
      }
    }
    if (st != Status::Accepted) ++bad;
    if (t >= next_history) {
      record(b, t, layout, out);
      next_history += options.history_period_s;
    }
  }
  if (out.history.back().t_s != t) record(b, t, layout, out);
  for (int i = 0; i < kParams; ++i) {
    out.parameters[i].estimate = out.history.back().estimate[i];
    out.parameters[i].sigma = out.history.back().sigma[i];
  }
  out.cost_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (skipped) *skipped = bad;
  return out;
}

}  // namespace

Identification identify_quadrotor(const FlightLog& log, const QuadrotorKnowns& knowns,
                                  const QuadrotorPrior& prior, const QuadrotorIdentificationNoise& noise,
                                  const QuadrotorIdentificationOptions& options, std::size_t* skipped) {
  check(knowns, prior, noise, options);
  const Layout layout(knowns.arm_m, prior.drag_xy_nspm.median, prior.rotor_drag_nspmrad.median);
  RigidBodyProcess process;
  process.knowns = &knowns;
  process.noise = &noise;
  process.layout = &layout;
  Identification id;
  switch (options.method) {
    case QuadrotorMethod::Ukf:
      id = run(Ukf<RigidBodyProcess>(process, MerweScaledSigmaPoints{options.ukf_alpha}), log, knowns, prior,
               noise, options, skipped);
      id.method = "ukf";
      break;
    case QuadrotorMethod::Iekf:
      // Three linearisations: a fourth moved no estimate by 0.01% on the excitation flight.
      id = run(Ekf<RigidBodyProcess>(process, EkfOptions{3}), log, knowns, prior, noise, options, skipped);
      id.method = "iekf";
      break;
    case QuadrotorMethod::Ekf:
      id = run(Ekf<RigidBodyProcess>(process), log, knowns, prior, noise, options, skipped);
      id.method = "ekf";
      break;
  }
  return id;
}

}  // namespace uavkf::sysid
