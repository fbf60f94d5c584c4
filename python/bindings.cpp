// The uavkf Python module (pybind11 + numpy): the generic filters at dynamic sizes with models
// as Python callables, the simulator, the INS replay and the attitude estimators, the log
// readers. Vectors and matrices are numpy arrays; quaternions are [w, x, y, z].
#include <numbers>
#include <optional>
#include <string>
#include <variant>

#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "scenario/identification_run.hpp"
#include "scenario/scenario.hpp"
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

py::array_t<double> rows(const std::vector<Vec<3>>& v) {
  py::array_t<double> a({static_cast<py::ssize_t>(v.size()), py::ssize_t{3}});
  auto r = a.mutable_unchecked<2>();
  for (std::size_t i = 0; i < v.size(); ++i)
    for (int c = 0; c < 3; ++c) r(i, c) = v[i](c);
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
  py::list outages;
  for (const nav::OutageReturn& o : r.outage_returns) outages.append(o.horizontal_innovation_m);
  out["outage_return_m"] = outages;
  return out;
}

// A config argument is a file when it is one line ending in .toml, else the config's text.
bool is_toml_file(const std::string& config) {
  return config.find('\n') == std::string::npos && config.ends_with(".toml");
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
        const scenario::Scenario s = is_toml_file(scenario)
                                         ? scenario::load_scenario(scenario)
                                         : scenario::parse_scenario(scenario, "<scenario text>");
        sim::SimulationConfig c = s.config;
        if (seed) c.seed = *seed;
        if (duration_s) c.duration_s = *duration_s;
        py::gil_scoped_release release;
        return sim::simulate(c);
      },
      py::arg("scenario"), py::arg("seed") = py::none(), py::arg("duration_s") = py::none(),
      "Flies a scenario (a .toml file or its text) in the quadrotor simulator");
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
