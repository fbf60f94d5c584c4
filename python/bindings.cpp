// The uavkf Python module (pybind11 + numpy): the generic filters at dynamic sizes with models
// as Python callables, the simulator, the INS replay and the attitude estimators, the log
// readers. Vectors and matrices are numpy arrays; quaternions are [w, x, y, z].
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <variant>

#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "scenario/identification_run.hpp"
#include "scenario/scenario.hpp"
#include "uavkf/control/closed_loop_run.hpp"
#include "uavkf/fdi/residual_monitor.hpp"
#include "uavkf/io/broad.hpp"
#include "uavkf/io/flight_log_csv.hpp"
#include "uavkf/io/px4_log.hpp"
#include "uavkf/io/px4_replay_csv.hpp"
#include "uavkf/io/thrust_stand_csv.hpp"
#include "uavkf/nav/ins_replay.hpp"
#include "uavkf/nav/kalman_ahrs.hpp"
#include "uavkf/nav/madgwick.hpp"
#include "uavkf/nav/mahony.hpp"
#include "uavkf/sim/simulator.hpp"
#include "uavkf/sysid/thrust_stand_fit.hpp"
#include "uavkf/uavkf.hpp"

namespace py = pybind11;
using namespace uavkf;

namespace {

// Sizes are checked where Python hands data over: a wrong shape is a ValueError, never an
// out-of-bounds access in the C++ core.
template <class M>
const M& expect_shape(const M& m, Eigen::Index rows, Eigen::Index cols, const char* what) {
  if (m.rows() != rows || m.cols() != cols)
    throw py::value_error(std::string(what) + ": expected shape (" + std::to_string(rows) + ", " +
                          std::to_string(cols) + "), got (" + std::to_string(m.rows()) + ", " +
                          std::to_string(m.cols()) + ")");
  return m;
}

// A matrix given as an array, or as a callable of dt.
using MatrixOfDt = std::variant<MatX, py::function>;
MatX evaluate(const MatrixOfDt& m, double dt, Eigen::Index n, const char* what) {
  const MatX a =
      std::holds_alternative<MatX>(m) ? std::get<MatX>(m) : std::get<py::function>(m)(dt).cast<MatX>();
  return expect_shape(a, n, n, what);
}

// A process model x' = f(x, dt) from Python, with its Jacobian from Python when given (else
// central differences, as core/model.hpp does for a model without one).
struct PyProcess {
  using State = VecX;
  py::function f;
  std::optional<py::function> jacobian;
  MatrixOfDt Q_;

  // Q(dt) has no state to take its size from: the size of the last state propagated.
  mutable Eigen::Index n = -1;

  VecX operator()(const VecX& x, double dt) const {
    n = x.size();
    return expect_shape(VecX(f(x, dt).cast<VecX>()), x.size(), 1, "f(x, dt)");
  }
  VecX operator()(const VecX& x, double dt, MatX* J) const {
    if (jacobian) {
      *J = expect_shape(MatX((*jacobian)(x, dt).cast<MatX>()), x.size(), x.size(), "jacobian(x, dt)");
    } else {
      *J = numeric_jacobian([&](const VecX& xx) { return (*this)(xx, dt); }, x);
    }
    return (*this)(x, dt);
  }
  MatX Q(double dt) const { return evaluate(Q_, dt, n, "Q"); }
};

// The linear model x' = F(dt) x for the Kalman filter.
struct PyLinearProcess {
  using State = VecX;
  MatrixOfDt F_, Q_;
  mutable Eigen::Index n = -1;  ///< the belief's size, set before each predict
  VecX operator()(const VecX& x, double dt) const { return F(dt) * x; }
  MatX F(double dt) const { return evaluate(F_, dt, n, "F"); }
  MatX Q(double dt) const { return evaluate(Q_, dt, n, "Q"); }
};

struct PyMeasurement {
  static constexpr int kDim = Dynamic;
  int m;
  py::function h;
  std::optional<py::function> jacobian;
  int dim() const { return m; }
  VecX operator()(const VecX& x) const { return expect_shape(VecX(h(x).cast<VecX>()), m, 1, "h(x)"); }
  VecX operator()(const VecX& x, MatX* J) const {
    if (jacobian) {
      *J = expect_shape(MatX((*jacobian)(x).cast<MatX>()), m, x.size(), "jacobian(x)");
    } else {
      *J = numeric_jacobian([&](const VecX& xx) { return (*this)(xx); }, x);
    }
    return (*this)(x);
  }
};

struct PyLinearMeasurement {
  static constexpr int kDim = Dynamic;
  MatX H_;
  int dim() const { return static_cast<int>(H_.rows()); }
  MatX H() const { return H_; }
  VecX operator()(const VecX& x) const { return H_ * x; }
};

using Belief = Gaussian<VecX>;

// A belief whose mean or cov was reassigned to another size.
const Belief& checked(const Belief& b) {
  expect_shape(b.cov, b.mean.size(), b.mean.size(), "belief.cov");
  return b;
}

// The correction policies a Python caller picks by name.
template <class Filter, class Hm>
UpdateReport<Dynamic> update_with(const Filter& filter, Belief& b, const Hm& h, const VecX& z, const MatX& R,
                                  const std::string& policy) {
  checked(b);
  expect_shape(R, z.size(), z.size(), "R");
  if (policy == "standard") return filter.update(b, h, z, R);
  if (policy == "gate") return filter.update(b, h, z, R, ChiSquareGate{});
  if (policy == "huber") return filter.update(b, h, z, R, HuberWeighting{});
  if (policy == "student-t") return filter.update(b, h, z, R, StudentTWeighting{});
  throw py::value_error("policy: expected 'standard', 'gate', 'huber' or 'student-t', got '" + policy + "'");
}

constexpr const char* kCrossCovarianceDoc =
    "predict(), and C = cov(x_k, x_k+1) for RtsSmoother.add: returns (status, C)";

// The measurement size is z's; h(x), its Jacobian and R must match it (ValueError).
template <class Filter>
void bind_nonlinear(py::module_& m, const char* name, const char* doc) {
  py::class_<Filter>(m, name, doc)
      .def(py::init([](py::function f, MatrixOfDt Q, std::optional<py::function> jacobian) {
             return Filter(PyProcess{std::move(f), std::move(jacobian), std::move(Q)});
           }),
           py::arg("f"), py::arg("Q"), py::arg("jacobian") = py::none(),
           "f(x, dt) -> x'; Q: array or callable Q(dt); jacobian(x, dt) -> F (default: central differences)")
      .def(
          "predict",
          [](const Filter& filter, Belief& b, double dt) {
            checked(b);
            return filter.predict(b, dt);
          },
          py::arg("belief"), py::arg("dt"))
      .def(
          "predict_with_cross_covariance",
          [](const Filter& filter, Belief& b, double dt) {
            checked(b);
            MatX C;
            const Status s = filter.predict(b, dt, &C);
            return std::make_pair(s, C);
          },
          py::arg("belief"), py::arg("dt"), kCrossCovarianceDoc)
      .def(
          "update",
          [](const Filter& filter, Belief& b, py::function h, const VecX& z, const MatX& R,
             std::optional<py::function> jacobian, const std::string& policy) {
            const PyMeasurement model{static_cast<int>(z.size()), std::move(h), std::move(jacobian)};
            return update_with(filter, b, model, z, R, policy);
          },
          py::arg("belief"), py::arg("h"), py::arg("z"), py::arg("R"), py::arg("jacobian") = py::none(),
          py::arg("policy") = "standard", "h(x) -> z; jacobian(x) -> H (default: central differences)");
}

// Fixed-size vectors as the rows of an (n, size) array.
template <class V>
py::array_t<double> rows(const std::vector<V>& v) {
  constexpr int kSize = V::RowsAtCompileTime;
  py::array_t<double> a({static_cast<py::ssize_t>(v.size()), py::ssize_t{kSize}});
  auto r = a.mutable_unchecked<2>();
  for (std::size_t i = 0; i < v.size(); ++i)
    for (int c = 0; c < kSize; ++c) r(i, c) = v[i](c);
  return a;
}

Eigen::Vector4d wxyz(const Eigen::Quaterniond& q) { return {q.w(), q.x(), q.y(), q.z()}; }

py::array_t<double> quaternion_rows(const std::vector<Eigen::Quaterniond>& q) {
  py::array_t<double> a({static_cast<py::ssize_t>(q.size()), py::ssize_t{4}});
  auto r = a.mutable_unchecked<2>();
  for (std::size_t i = 0; i < q.size(); ++i)
    for (int c = 0; c < 4; ++c) r(i, c) = wxyz(q[i])(c);
  return a;
}

// A stream of samples as a dict of numpy arrays, one per field.
template <class Sample>
py::dict stream(const std::vector<Sample>& samples) {
  py::dict d;
  auto column = [&](const char* name, auto get) {
    std::vector<double> v;
    v.reserve(samples.size());
    for (const Sample& s : samples) v.push_back(get(s));
    d[name] = py::array_t<double>(static_cast<py::ssize_t>(v.size()), v.data());
  };
  auto vec3 = [&](const char* name, auto get) {
    std::vector<Vec<3>> v;
    v.reserve(samples.size());
    for (const Sample& s : samples) v.push_back(get(s));
    d[name] = rows(v);
  };
  column("t_s", [](const Sample& s) { return s.t_s; });
  if constexpr (std::is_same_v<Sample, ImuSample>) {
    column("dt_s", [](const ImuSample& s) { return s.dt_s; });
    vec3("gyro_radps", [](const ImuSample& s) { return s.gyro_radps; });
    vec3("accel_mps2", [](const ImuSample& s) { return s.accel_mps2; });
  } else if constexpr (std::is_same_v<Sample, TruthSample>) {
    vec3("p_n", [](const TruthSample& s) { return s.p_n; });
    vec3("v_n", [](const TruthSample& s) { return s.v_n; });
    vec3("omega_b", [](const TruthSample& s) { return s.omega_b; });
    vec3("wind_n", [](const TruthSample& s) { return s.wind_n; });
    std::vector<Eigen::Quaterniond> q;
    for (const TruthSample& s : samples) q.push_back(s.q_nb);
    d["q_nb"] = quaternion_rows(q);
    column("battery_soc", [](const TruthSample& s) { return s.battery_soc; });
  } else if constexpr (std::is_same_v<Sample, GnssSample>) {
    column("t_received_s", [](const GnssSample& s) { return s.t_received_s; });
    vec3("p_n", [](const GnssSample& s) { return s.p_n; });
    vec3("v_n", [](const GnssSample& s) { return s.v_n; });
    column("horizontal_accuracy_m", [](const GnssSample& s) { return s.horizontal_accuracy_m; });
  } else if constexpr (std::is_same_v<Sample, BaroSample>) {
    column("altitude_m", [](const BaroSample& s) { return s.altitude_m; });
  } else if constexpr (std::is_same_v<Sample, MagSample>) {
    vec3("field_b_gauss", [](const MagSample& s) { return s.field_b_gauss; });
  } else if constexpr (std::is_same_v<Sample, RangeSample>) {
    column("range_m", [](const RangeSample& s) { return s.range_m; });
  }
  return d;
}

py::dict track_dict(const std::vector<nav::InsTrackPoint>& track) {
  std::vector<double> t;
  std::vector<Vec<3>> p, v;
  std::vector<Eigen::Quaterniond> q;
  for (const nav::InsTrackPoint& k : track) {
    t.push_back(k.t_s);
    p.push_back(k.p_n);
    v.push_back(k.v_n);
    q.push_back(k.q_nb);
  }
  py::dict d;
  d["t_s"] = py::array_t<double>(static_cast<py::ssize_t>(t.size()), t.data());
  d["p_n"] = rows(p);
  d["v_n"] = rows(v);
  d["q_nb"] = quaternion_rows(q);
  return d;
}

py::dict replay(const FlightLog& log, bool mag_wind, bool use_flow, bool use_range,
                const std::vector<std::pair<double, double>>& gnss_outages, double declination_deg,
                bool smooth) {
  if (log.imu.empty()) throw py::value_error("replay_ins: the log has no IMU samples");
  nav::InsReplayOptions o;
  o.ins.declination_rad = declination_deg * std::numbers::pi / 180.0;
  o.mag_wind_states = mag_wind;
  o.use_flow = use_flow;
  o.use_range = use_range;
  o.smooth = smooth;
  for (const auto& [start, length] : gnss_outages) o.gnss_outages.push_back({start, start + length});
  nav::InsReplayResult r;
  {
    py::gil_scoped_release release;  // pure C++ from here on
    r = nav::replay_ins(log, o);
  }
  py::dict sensors;
  for (const nav::InnovationStats& s : r.sensors) {
    py::dict d;
    d["samples"] = s.samples;
    d["accepted"] = s.accepted;
    d["rejected"] = s.rejected;
    d["innovation_rms"] = s.innovation_rms();
    d["normalised_innovation_rms"] = s.normalised_innovation_rms();
    d["fraction_test_ratio_below_1"] = s.fraction_test_ratio_below_1();
    sensors[py::str(s.sensor)] = d;
  }
  py::dict out;
  out["track"] = track_dict(r.track);
  if (smooth) out["smoothed_track"] = track_dict(r.smoothed_track);
  out["sensors"] = sensors;
  out["first_gnss_fix_s"] = r.first_gnss_fix_s;
  out["gnss_position_reset_s"] = r.gnss_position_reset_s;
  out["imu_gaps"] =
      py::dict(py::arg("count") = r.imu_gaps.count, py::arg("seconds") = r.imu_gaps.seconds,
               py::arg("longest_s") = r.imu_gaps.longest_s, py::arg("first_s") = r.imu_gaps.first_s);
  const nav::NonFiniteSamples& nf = r.non_finite;
  out["non_finite_samples"] = py::dict(
      py::arg("imu") = nf.imu, py::arg("gnss") = nf.gnss, py::arg("baro") = nf.baro, py::arg("mag") = nf.mag,
      py::arg("range") = nf.range, py::arg("flow") = nf.flow, py::arg("uwb") = nf.uwb);
  py::list outages;
  for (const nav::OutageReturn& o : r.outage_returns) outages.append(o.horizontal_innovation_m);
  out["outage_return_m"] = outages;
  return out;
}

// A config argument is a file when it is one line ending in .toml, else the config's text.
bool is_toml_file(const std::string& config) {
  return config.find('\n') == std::string::npos && config.ends_with(".toml");
}

// The flight `simulate` and `fly_closed_loop` take: a scenario (a .toml file or its text), its
// seed and duration replaced when given.
scenario::Scenario flight(const std::string& scenario, std::optional<std::uint64_t> seed,
                          std::optional<double> duration_s) {
  scenario::Scenario s = is_toml_file(scenario) ? scenario::load_scenario(scenario)
                                                : scenario::parse_scenario(scenario, "<scenario text>");
  if (seed) s.config.seed = *seed;
  if (duration_s) s.config.duration_s = *duration_s;
  return s;
}

// A control law written in Python: controller(t_s, state, reference) -> 4 rotor speeds (rad/s),
// fed what the loop feeds a built-in law (the truth or the estimate). A flight with one runs
// with the GIL held throughout, as the filters with Python models do: each physics step is a
// plain call, and a Python exception leaves sim::simulate as error_already_set (the C++ frames
// only unwind).
class PyController final : public sim::Controller {
 public:
  explicit PyController(py::function f) : f_(std::move(f)) {}

  sim::Vec4 command(const sim::ControlInput& in) override {
    const sim::QuadrotorState& x = in.state;
    const sim::Reference& r = in.reference;
    const py::object out = f_(in.t_s,
                              py::dict(py::arg("p_n") = x.p_n, py::arg("v_n") = x.v_n,
                                       py::arg("q_nb") = wxyz(x.q_nb), py::arg("omega_b") = x.omega_b),
                              py::dict(py::arg("p_n") = r.p_n, py::arg("v_n") = r.v_n, py::arg("a_n") = r.a_n,
                                       py::arg("yaw_rad") = r.yaw_rad));
    const auto speeds = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(out);
    if (!speeds || speeds.ndim() != 1 || speeds.size() != 4) {
      std::ostringstream got;
      if (speeds) {
        got << "an array of shape (";
        for (py::ssize_t i = 0; i < speeds.ndim(); ++i) got << (i ? ", " : "") << speeds.shape(i);
        got << (speeds.ndim() == 1 ? ",)" : ")");
      } else {
        got << "a " << py::str(py::type::handle_of(out).attr("__name__")).cast<std::string>();
      }
      throw py::value_error(at(in.t_s) + "expected 4 rotor speeds (rad/s), got " + got.str());
    }
    const sim::Vec4 w(speeds.at(0), speeds.at(1), speeds.at(2), speeds.at(3));
    if (!w.allFinite()) {
      std::ostringstream got;
      got << w.transpose();
      throw py::value_error(at(in.t_s) + "non-finite rotor speed in [" + got.str() + "]");
    }
    return w;
  }

 private:
  static std::string at(double t_s) {
    std::ostringstream s;
    s << "controller at t = " << t_s << " s: ";
    return s.str();
  }
  py::function f_;
};

// One of the names control::to_string gives (the [control] table's), or a ValueError.
template <class Enum, std::size_t N>
Enum named(const std::string& what, const std::string& name, const Enum (&all)[N]) {
  std::string names;
  for (const Enum e : all) {
    if (control::to_string(e) == name) return e;
    names += std::string(names.empty() ? "" : ", ") + "'" + control::to_string(e) + "'";
  }
  throw py::value_error("fly_closed_loop: " + what + ": expected " + names + ", got '" + name + "'");
}

double positive(const char* what, double v) {
  if (!(v > 0.0) || !std::isfinite(v))
    throw py::value_error(std::string("fly_closed_loop: ") + what + " must be positive and finite");
  return v;
}

// A closed-loop run as a dict: the log, the loop's record as arrays, the metrics.
py::dict closed_loop_dict(control::ClosedLoopRun&& run) {
  std::vector<double> t;
  std::vector<Vec<3>> reference, fed_p, fed_v;
  std::vector<Eigen::Quaterniond> fed_q;
  std::vector<Vec<4>> command;
  for (const sim::ControlSample& r : run.record) {
    t.push_back(r.t_s);
    reference.push_back(r.reference.p_n);
    fed_p.push_back(r.fed_p_n);
    fed_v.push_back(r.fed_v_n);
    fed_q.push_back(r.fed_q_nb);
    command.push_back(r.command_radps);
  }
  const control::ClosedLoopMetrics& m = run.metrics;
  py::dict out(
      py::arg("record") =
          py::dict(py::arg("t_s") = py::array_t<double>(static_cast<py::ssize_t>(t.size()), t.data()),
                   py::arg("reference_p_n") = rows(reference), py::arg("fed_p_n") = rows(fed_p),
                   py::arg("fed_v_n") = rows(fed_v), py::arg("fed_q_nb") = quaternion_rows(fed_q),
                   py::arg("command_radps") = rows(command)),
      py::arg("metrics") = py::dict(
          py::arg("tracking_rmse_m") = m.tracking_rmse_m, py::arg("peak_error_m") = m.peak_error_m,
          py::arg("control_effort_radps") = m.control_effort_radps,
          py::arg("command_variation_radps") = m.command_variation_radps,
          py::arg("estimate_rmse_m") = m.estimate_rmse_m,
          py::arg("estimate_velocity_rmse_mps") = m.estimate_velocity_rmse_mps,
          py::arg("estimate_attitude_rmse_deg") = m.estimate_attitude_rmse_deg,
          py::arg("wind_rmse_mps") = m.wind_rmse_mps, py::arg("reallocated_at_s") = m.reallocated_at_s,
          py::arg("scored_samples") = m.scored_samples));
  if (!run.wind_track.empty()) {
    std::vector<double> tw;
    std::vector<Vec<3>> wind;
    for (const control::WindEstimateSample& w : run.wind_track) {
      tw.push_back(w.t_s);
      wind.push_back(w.wind_n);
    }
    out["wind_track"] =
        py::dict(py::arg("t_s") = py::array_t<double>(static_cast<py::ssize_t>(tw.size()), tw.data()),
                 py::arg("wind_n") = rows(wind));
  }
  out["log"] = py::cast(std::move(run.log));
  return out;
}

constexpr const char* kFlyClosedLoopDoc =
    R"(A closed-loop flight (control::fly_closed_loop, `uavkf compare`'s control rows).

The flight is `simulate`'s (scenario: a .toml file or its text; seed, duration_s replace
the scenario's). Each option left None takes the scenario's [control] value, else the default:
  law: "PID" (the cascaded PID) | "LQR" (hover LQR) | "sliding mode"; default "PID"
  feedback: "truth" | "EKF" | "UKF" (the INS in the loop) | "AHRS" (its attitude, the true
    position); default "truth"
  wind_feed_forward: the wind UKF's disturbance taken off the reference; default False
  fault_tolerant: rotor-loss detection and re-allocation (built-in laws only); default False
  model_mass_scale, model_inertia_scale: the controller's model of the vehicle, as scales of
    the simulated vehicle's mass and inertia (model error); default 1.0
  score_from_s: metrics from this time (s), in [0, duration_s); default 2.0
  controller: a Python law instead of `law` (TypeError with both), called at the physics rate
    (1 kHz) as controller(t_s, state, reference) -> 4 rotor speeds, rad/s (rotors 0 front-right
    CCW, 1 rear-left CCW, 2 front-left CW, 3 rear-right CW); state: the fed state (the truth,
    or the EKF/UKF estimate), dict of p_n (m, NED), v_n (m/s), q_nb ([w, x, y, z], body FRD to
    NED), omega_b (rad/s, FRD); reference: dict of p_n (m), v_n (m/s), a_n (m/s^2), yaw_rad.
    Its exceptions propagate; a return that is not 4 finite numbers is a ValueError naming t.

Returns a dict:
  log: the FlightLog
  record: the loop at the truth samples' times (log.truth[i] is record[i]'s instant):
    t_s (N,), reference_p_n (N, 3) m, fed_p_n (N, 3) m, fed_v_n (N, 3) m/s,
    fed_q_nb (N, 4) [w, x, y, z], command_radps (N, 4) rad/s
  metrics (from score_from_s; true position against the reference, fed state against the
    truth): tracking_rmse_m, peak_error_m, control_effort_radps (RMS of the commands' deviation
    from hover speed), command_variation_radps (RMS change between records), estimate_rmse_m,
    estimate_velocity_rmse_mps, estimate_attitude_rmse_deg, wind_rmse_mps (NaN without
    feed-forward), reallocated_at_s (NaN: never), scored_samples
  wind_track (with wind_feed_forward): t_s (M,), wind_n (M, 3) m/s, the wind UKF's estimate
Raises ValueError for a bad option, RuntimeError when the flight diverges.)";

py::dict fly(const std::string& scenario, std::optional<std::uint64_t> seed, std::optional<double> duration_s,
             const std::optional<std::string>& law, const std::optional<std::string>& feedback,
             std::optional<bool> wind_feed_forward, std::optional<bool> fault_tolerant,
             std::optional<double> model_mass_scale, std::optional<double> model_inertia_scale,
             std::optional<double> score_from_s, std::optional<py::function> controller) {
  if (controller && law)
    throw py::type_error(
        "fly_closed_loop: give law= (a built-in law) or controller= (a Python one), not both");
  const scenario::Scenario s = flight(scenario, seed, duration_s);
  const sim::SimulationConfig& c = s.config;
  control::ClosedLoopOptions o = s.control.value_or(scenario::closed_loop_defaults(c));
  if (law) o.law = named("law", *law, scenario::kControlLaws);
  if (feedback) o.feedback = named("feedback", *feedback, scenario::kFeedbackSources);
  if (wind_feed_forward) o.wind_feed_forward = *wind_feed_forward;
  if (fault_tolerant) o.fault_tolerant = *fault_tolerant;
  if (model_mass_scale)
    o.model->mass_kg = c.vehicle.mass_kg * positive("model_mass_scale", *model_mass_scale);
  if (model_inertia_scale)
    o.model->inertia_kgm2 = c.vehicle.inertia_kgm2 * positive("model_inertia_scale", *model_inertia_scale);
  if (score_from_s) o.score_from_s = *score_from_s;
  if (!(o.score_from_s >= 0.0 && o.score_from_s < c.duration_s))
    throw py::value_error("fly_closed_loop: score_from_s must be in [0, duration_s)");
  if (controller && o.fault_tolerant)
    throw py::value_error(
        "fly_closed_loop: fault_tolerant re-allocates a built-in law's mixer; it cannot with controller=");
  control::ClosedLoopRun run;
  if (controller) {
    PyController law(std::move(*controller));
    o.outside_law = &law;
    run = control::fly_closed_loop(c, o);  // with the GIL: it calls Python every step
  } else {
    py::gil_scoped_release release;
    run = control::fly_closed_loop(c, o);
  }
  return closed_loop_dict(std::move(run));
}

// One identification as the CLI's --json prints it, with the history as numpy arrays.
py::dict identification_dict(const scenario::IdentificationRun& r, const std::string& source,
                             std::uint64_t seed) {
  py::dict params;
  py::list names;
  for (const sysid::IdentifiedParameter& p : r.id.parameters) {
    params[py::str(p.name)] = py::dict(
        py::arg("estimate") = p.estimate, py::arg("sigma") = p.sigma,
        py::arg("truth") = p.truth ? py::object(py::float_(*p.truth)) : py::none(), py::arg("unit") = p.unit);
    names.append(p.name);
  }
  const auto rows = static_cast<py::ssize_t>(r.id.history.size());
  const auto cols = static_cast<py::ssize_t>(r.id.parameters.size());
  py::array_t<double> t(rows), estimate({rows, cols}), sigma({rows, cols});
  auto tv = t.mutable_unchecked<1>();
  auto ev = estimate.mutable_unchecked<2>();
  auto sv = sigma.mutable_unchecked<2>();
  for (py::ssize_t i = 0; i < rows; ++i) {
    const sysid::ConvergenceSample& h = r.id.history[static_cast<std::size_t>(i)];
    tv(i) = h.t_s;
    for (py::ssize_t j = 0; j < cols; ++j) {
      ev(i, j) = h.estimate[static_cast<std::size_t>(j)];
      sv(i, j) = h.sigma[static_cast<std::size_t>(j)];
    }
  }
  py::dict figures;
  for (const auto& [name, value] : r.figures) figures[py::str(name)] = value;
  return py::dict(py::arg("model") = r.id.model, py::arg("method") = r.id.method, py::arg("source") = source,
                  py::arg("seed") = seed, py::arg("samples") = r.samples, py::arg("skipped") = r.skipped,
                  py::arg("cost_s") = r.id.cost_s, py::arg("parameters") = params,
                  py::arg("figures") = figures,
                  py::arg("history") = py::dict(py::arg("parameters") = names, py::arg("t_s") = t,
                                                py::arg("estimate") = estimate, py::arg("sigma") = sigma));
}

// The attitude estimators share one Python shape: update(gyro, accel, mag=None, dt) and q_nb.
template <class Filter>
void bind_complementary(py::class_<Filter>& c) {
  c.def(
       "update",
       [](Filter& f, const Vec<3>& gyro, const Vec<3>& accel, std::optional<Vec<3>> mag, double dt) {
         if (mag) return f.update(gyro, accel, *mag, dt).status;
         return f.update(gyro, accel, dt).status;
       },
       py::arg("gyro_radps"), py::arg("accel_mps2"), py::arg("mag") = py::none(), py::arg("dt_s"))
      .def_property_readonly("q_nb", [](const Filter& f) { return wxyz(f.q_nb()); });
}

}  // namespace

PYBIND11_MODULE(_uavkf, m) {
  m.doc() = "uavkf: Kalman filtering for unmanned aerial vehicles (C++ core)";

  py::enum_<Status>(m, "Status")
      .value("Accepted", Status::Accepted)
      .value("GatedOut", Status::GatedOut)
      .value("InvalidInput", Status::InvalidInput)
      .value("NumericalFailure", Status::NumericalFailure)
      .value("OutsideValidity", Status::OutsideValidity);

  py::class_<Belief>(m, "Gaussian", "A Gaussian belief: mean and covariance (dynamic size)")
      .def(py::init([](const VecX& mean, const MatX& cov) {
             if (cov.rows() != mean.size() || cov.cols() != mean.size())
               throw py::value_error("Gaussian: cov must be n x n for a mean of size n");
             return Belief{mean, cov};
           }),
           py::arg("mean"), py::arg("cov"))
      // `b.cov` is a view into the belief (b.cov[0, 0] = 4 writes it); an assignment copies into
      // the same storage and keeps the size, so a view taken earlier never dangles and a callback
      // cannot resize the belief under a running predict or update (a new size is a new Gaussian).
      .def_property(
          "mean", [](Belief& b) -> VecX& { return b.mean; },
          [](Belief& b, const VecX& v) { b.mean = expect_shape(v, b.mean.size(), 1, "Gaussian.mean"); },
          py::return_value_policy::reference_internal)
      .def_property(
          "cov", [](Belief& b) -> MatX& { return b.cov; },
          [](Belief& b, const MatX& c) {
            b.cov = expect_shape(c, b.cov.rows(), b.cov.cols(), "Gaussian.cov");
          },
          py::return_value_policy::reference_internal)
      .def("__repr__", [](const Belief& b) { return "Gaussian(n=" + std::to_string(b.mean.size()) + ")"; });

  py::class_<UpdateReport<Dynamic>>(m, "UpdateReport")
      .def_readonly("status", &UpdateReport<Dynamic>::status)
      .def_readonly("innovation", &UpdateReport<Dynamic>::innovation)
      .def_readonly("S", &UpdateReport<Dynamic>::S)
      .def_readonly("nis", &UpdateReport<Dynamic>::nis)
      .def_readonly("weight", &UpdateReport<Dynamic>::weight)
      .def_readonly("test_ratio", &UpdateReport<Dynamic>::test_ratio);

  using PyKf = Kf<PyLinearProcess>;
  py::class_<PyKf>(m, "Kf", "The Kalman filter on x' = F x + w, z = H x + v (Joseph-form update)")
      .def(py::init([](MatrixOfDt F, MatrixOfDt Q) {
             return PyKf(PyLinearProcess{std::move(F), std::move(Q)});
           }),
           py::arg("F"), py::arg("Q"), "F, Q: arrays, or callables of dt")
      .def(
          "predict",
          [](const PyKf& kf, Belief& b, double dt) {
            kf.model.n = checked(b).mean.size();
            return kf.predict(b, dt);
          },
          py::arg("belief"), py::arg("dt"))
      .def(
          "predict_with_cross_covariance",
          [](const PyKf& kf, Belief& b, double dt) {
            kf.model.n = checked(b).mean.size();
            MatX C;
            const Status s = kf.predict(b, dt, &C);
            return std::make_pair(s, C);
          },
          py::arg("belief"), py::arg("dt"), kCrossCovarianceDoc)
      .def(
          "update",
          [](const PyKf& kf, Belief& b, const MatX& H, const VecX& z, const MatX& R,
             const std::string& policy) {
            return update_with(kf, b, PyLinearMeasurement{expect_shape(H, z.size(), b.mean.size(), "H")}, z,
                               R, policy);
          },
          py::arg("belief"), py::arg("H"), py::arg("z"), py::arg("R"), py::arg("policy") = "standard");

  using PyRts = RtsSmoother<VecX>;
  py::class_<PyRts>(
      m, "RtsSmoother",
      "Fixed-interval Rauch-Tung-Striebel smoother over a Kf/Ekf/Ukf track: start(filtered_0), then "
      "per step add(predicted, C, filtered) with C from predict_with_cross_covariance; smooth()")
      .def(py::init<>())
      .def(
          "start", [](PyRts& s, const Belief& filtered) { s.start(checked(filtered)); }, py::arg("filtered"))
      .def(
          "add",
          [](PyRts& s, const Belief& predicted, const MatX& C, const Belief& filtered) {
            const Eigen::Index n = checked(predicted).mean.size();
            expect_shape(checked(filtered).cov, n, n, "filtered");
            s.add(predicted, expect_shape(C, n, n, "C"), filtered);
          },
          py::arg("predicted"), py::arg("C"), py::arg("filtered"))
      .def("__len__", &PyRts::size)
      .def(
          "smooth",
          [](const PyRts& s) {
            std::vector<Belief> out;
            if (const Status status = s.smooth(out); status != Status::Accepted)
              throw py::value_error(status == Status::InvalidInput
                                        ? "RtsSmoother: nothing to smooth (start() first)"
                                        : "RtsSmoother: a predicted covariance is not positive definite");
            return out;
          },
          "The smoothed beliefs, oldest first (the start's included)");

  // IMM over two Kf modes (e.g. a quiet and a manoeuvring process noise).
  using PyImm = Imm<PyKf, 2>;
  using PyImmBelief = PyImm::Belief;
  py::class_<PyImmBelief>(m, "ImmBelief", "The IMM's mode-conditioned beliefs and mode probabilities")
      .def_readonly("modes", &PyImmBelief::modes)
      .def_readonly("probabilities", &PyImmBelief::probabilities)
      .def("combined", &PyImmBelief::combined, "The moment-matched Gaussian of the mixture");
  // The Kf models read the belief's size before each predict (PyLinearProcess::n).
  auto sized = [](const PyImm& imm, const PyImmBelief& b) {
    for (const PyKf& f : imm.mode_filters()) f.model.n = checked(b.modes[0]).mean.size();
  };
  py::class_<PyImm>(m, "ImmKf", "Interacting multiple model estimator over two Kf modes (filters/imm.hpp)")
      .def(py::init([](const PyKf& mode0, const PyKf& mode1, const Mat<2, 2>& transition) {
             try {
               return PyImm({mode0, mode1}, transition);
             } catch (const std::invalid_argument& e) {
               throw py::value_error(e.what());
             }
           }),
           py::arg("mode0"), py::arg("mode1"), py::arg("transition"),
           "transition[i, j] = P(mode j next | mode i now), rows summing to 1")
      .def(
          "initial_belief",
          [](const PyImm& imm, const Belief& prior, const Vec<2>& probabilities) {
            try {
              return imm.initial_belief(checked(prior), probabilities);
            } catch (const std::invalid_argument& e) {
              throw py::value_error(e.what());
            }
          },
          py::arg("prior"), py::arg("probabilities"))
      .def(
          "predict",
          [sized](const PyImm& imm, PyImmBelief& b, double dt) {
            sized(imm, b);
            return imm.predict(b, dt);
          },
          py::arg("belief"), py::arg("dt"))
      .def(
          "update",
          [](const PyImm& imm, PyImmBelief& b, const MatX& H, const VecX& z, const MatX& R) {
            const Eigen::Index n = checked(b.modes[0]).mean.size();
            expect_shape(R, z.size(), z.size(), "R");
            return imm.update(b, PyLinearMeasurement{expect_shape(H, z.size(), n, "H")}, z, R).status;
          },
          py::arg("belief"), py::arg("H"), py::arg("z"), py::arg("R"),
          "Mode-matched update; returns its status");
  bind_nonlinear<Ekf<PyProcess>>(m, "Ekf", "The extended Kalman filter, models as Python callables");
  bind_nonlinear<Ukf<PyProcess>>(m, "Ukf", "The unscented Kalman filter (Merwe's scaled sigma points)");

  py::class_<FlightLog>(m, "FlightLog", "A flight: its streams as dicts of numpy arrays (SI units, NED, FRD)")
      .def_readonly("source", &FlightLog::source)
      .def_property_readonly("truth", [](const FlightLog& l) { return stream(l.truth); })
      .def_property_readonly("imu", [](const FlightLog& l) { return stream(l.imu); })
      .def_property_readonly("gnss", [](const FlightLog& l) { return stream(l.gnss); })
      .def_property_readonly("baro", [](const FlightLog& l) { return stream(l.baro); })
      .def_property_readonly("mag", [](const FlightLog& l) { return stream(l.mag); })
      .def_property_readonly("range", [](const FlightLog& l) { return stream(l.range); })
      .def("__repr__", [](const FlightLog& l) {
        return "FlightLog('" + l.source + "', imu=" + std::to_string(l.imu.size()) +
               ", gnss=" + std::to_string(l.gnss.size()) + ")";
      });

  m.def(
      "simulate",
      [](const std::string& scenario, std::optional<std::uint64_t> seed, std::optional<double> duration_s) {
        const sim::SimulationConfig c = flight(scenario, seed, duration_s).config;
        py::gil_scoped_release release;
        return sim::simulate(c);
      },
      py::arg("scenario"), py::arg("seed") = py::none(), py::arg("duration_s") = py::none(),
      "Flies a scenario (a .toml file or its text) in the quadrotor simulator");
  m.def("fly_closed_loop", &fly, py::arg("scenario"), py::arg("seed") = py::none(),
        py::arg("duration_s") = py::none(), py::kw_only(), py::arg("law") = py::none(),
        py::arg("feedback") = py::none(), py::arg("wind_feed_forward") = py::none(),
        py::arg("fault_tolerant") = py::none(), py::arg("model_mass_scale") = py::none(),
        py::arg("model_inertia_scale") = py::none(), py::arg("score_from_s") = py::none(),
        py::arg("controller") = py::none(), kFlyClosedLoopDoc);
  m.def(
      "identify",
      [](const std::string& config, std::optional<std::string> method, std::optional<std::uint64_t> seed) {
        scenario::IdentificationConfig c =
            is_toml_file(config) ? scenario::load_identification_config(config)
                                 : scenario::parse_identification_config(config, "<identification config>",
                                                                         std::filesystem::current_path());
        if (method) c = scenario::with_method(std::move(c), *method);
        const std::uint64_t s = seed ? *seed : c.seed();
        scenario::IdentificationRun r;
        {
          py::gil_scoped_release release;
          r = scenario::run_identification(c, s);
        }
        return identification_dict(r, c.source, s);
      },
      py::arg("config"), py::arg("method") = py::none(), py::arg("seed") = py::none(),
      "System identification (`uavkf identify`): an identification config (a .toml file or its text, "
      "identify/*.toml), by its method or `method`, on its flight or the one of `seed`. Returns a dict: "
      "model, method, source, seed, samples, skipped, cost_s, parameters {name: {estimate, sigma, truth, "
      "unit}}, figures {name: value} and history {parameters, t_s, estimate (rows x parameters), sigma}");
  m.def(
      "identify_thrust_stand",
      [](const std::filesystem::path& csv) {
        const ThrustStandSweep sweep = io::read_thrust_stand_csv(csv);
        const sysid::ThrustStandFit f =
            sysid::fit_thrust_stand(std::span<const ThrustStandSample>(sweep.samples));
        py::dict params;
        for (const auto& [name, e] : sysid::named_parameters(f))
          params[name] = py::dict(py::arg("estimate") = e.estimate, py::arg("sigma") = e.sigma,
                                  py::arg("truth") = py::none());
        return py::dict(py::arg("source") = sweep.source, py::arg("samples") = f.samples,
                        py::arg("parameters") = params,
                        py::arg("thrust_residual_rms_N") = f.thrust_residual_rms_n);
      },
      py::arg("csv"),
      "The rotor coefficients of a thrust-stand sweep (`uavkf identify --thrust-stand`), each with its "
      "sigma");
  m.def(
      "detect_faults",
      [](const Eigen::VectorXd& t, const MatX& normalised, std::optional<double> rate_hz,
         double false_alarms_per_hour, double shift_sigma, std::size_t window, std::size_t glr_window,
         std::optional<std::vector<std::string>> tests, double merge_gap_s, const std::string& source) {
        if (normalised.rows() != t.size() || normalised.cols() < 1 || normalised.cols() > 3)
          throw std::invalid_argument("detect_faults: normalised must be (len(t), 1..3)");
        if (t.size() < 2 || !t.allFinite() ||
            !((t.tail(t.size() - 1) - t.head(t.size() - 1)).minCoeff() > 0.0))
          throw std::invalid_argument("detect_faults: t must hold at least 2 finite, increasing times");
        fdi::ResidualTestOptions o;
        o.false_alarms_per_hour = false_alarms_per_hour;
        o.shift_sigma = shift_sigma;
        o.window = window;
        o.glr_window = glr_window;
        if (tests) {
          o.tests.clear();
          for (const std::string& name : *tests) o.tests.push_back(fdi::residual_test(name));
        }
        fdi::ResidualMonitor monitor(o);
        const double rate = rate_hz ? *rate_hz : (t.size() - 1) / (t(t.size() - 1) - t(0));
        const std::size_t s = monitor.add_source(source, static_cast<int>(normalised.cols()), rate);
        std::vector<double> row(static_cast<std::size_t>(normalised.cols()));
        for (Eigen::Index k = 0; k < t.size(); ++k) {
          for (Eigen::Index i = 0; i < normalised.cols(); ++i)
            row[static_cast<std::size_t>(i)] = normalised(k, i);
          std::ignore = monitor.add(s, t(k), row);
        }
        py::list detections, runs;
        for (const fdi::Detection& d : monitor.detections())
          detections.append(py::dict(py::arg("t_s") = d.t_s,
                                     py::arg("test") = std::string(fdi::to_string(d.test)),
                                     py::arg("axis") = d.axis, py::arg("statistic") = d.statistic,
                                     py::arg("threshold") = d.threshold, py::arg("direction") = d.direction));
        for (const fdi::DetectionEpisode& e : fdi::episodes(monitor.detections(), merge_gap_s))
          runs.append(py::dict(py::arg("start_s") = e.start_s, py::arg("end_s") = e.end_s,
                               py::arg("test") = std::string(fdi::to_string(e.test)),
                               py::arg("axis") = e.axis, py::arg("alarms") = e.alarms,
                               py::arg("peak_ratio") = e.peak_ratio));
        return py::dict(py::arg("source") = source, py::arg("rate_hz") = rate,
                        py::arg("detections") = detections, py::arg("episodes") = runs);
      },
      py::arg("t"), py::arg("normalised"), py::arg("rate_hz") = py::none(),
      py::arg("false_alarms_per_hour") = 1.0, py::arg("shift_sigma") = 1.0, py::arg("window") = 10,
      py::arg("glr_window") = 20, py::arg("tests") = py::none(), py::arg("merge_gap_s") = fdi::kEpisodeGapS,
      py::arg("source") = "residual",
      "The residual tests of fdi/ (chi2, window-chi2, glr, cusum, sprt) on one innovation stream: t (n,) and "
      "normalised innovations (n, 1..3), N(0, I) without fault, NaN for rows not fused. Returns detections "
      "and "
      "episodes (alarms less than merge_gap_s apart) as lists of dicts");
  m.def(
      "read_flight_log", [](const std::filesystem::path& dir) { return io::read_flight_log(dir); },
      py::arg("dir"));
  m.def(
      "read_ulog", [](const std::filesystem::path& file) { return io::read_px4_log(file).log; },
      py::arg("file"), "A PX4 ULog file as a FlightLog");
  m.def(
      "read_px4_replay_csv",
      [](const std::filesystem::path& dir) { return io::read_px4_replay_csv(dir).log; }, py::arg("dir"));
  m.def(
      "read_broad_trial", [](const std::filesystem::path& file) { return io::read_broad_trial(file).log; },
      py::arg("file"), "A BROAD trial (HDF5) as a FlightLog");
  m.def("replay_ins", &replay, py::arg("log"), py::arg("mag_wind") = false, py::arg("use_flow") = true,
        py::arg("use_range") = true, py::arg("gnss_outages") = std::vector<std::pair<double, double>>{},
        py::arg("declination_deg") = 0.0, py::arg("smooth") = false,
        "The INS over a FlightLog: its track and per-sensor innovation statistics; outages as (start, "
        "length) s; "
        "with smooth, also the RTS-smoothed track (smoothed_track, at the smoother's epochs)");

  py::class_<nav::AttitudeMekf>(m, "AttitudeMekf", "The multiplicative EKF AHRS (gyro bias states)")
      .def(py::init<>())
      .def(
          "update",
          [](nav::AttitudeMekf& a, const Vec<3>& gyro, const Vec<3>& accel, std::optional<Vec<3>> mag,
             double dt) { return a.update(gyro, accel, mag ? &*mag : nullptr, dt).status; },
          py::arg("gyro_radps"), py::arg("accel_mps2"), py::arg("mag") = py::none(), py::arg("dt_s"))
      .def_property_readonly("q_nb", [](const nav::AttitudeMekf& a) { return wxyz(a.attitude()); })
      .def_property_readonly("covariance", [](const nav::AttitudeMekf& a) { return MatX(a.belief().cov); });
  py::class_<nav::Madgwick> madgwick(m, "Madgwick", "Madgwick's gradient-descent complementary filter");
  madgwick.def(py::init([](double beta) { return nav::Madgwick({.beta = beta}); }), py::arg("beta") = 0.12);
  bind_complementary(madgwick);
  py::class_<nav::Mahony> mahony(m, "Mahony", "Mahony's explicit complementary filter");
  mahony.def(py::init([](double kp, double ki) { return nav::Mahony({.kp = kp, .ki = ki}); }),
             py::arg("kp") = 0.74, py::arg("ki") = 0.0012);
  bind_complementary(mahony);
}
