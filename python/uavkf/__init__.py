"""uavkf: Kalman filtering for unmanned aerial vehicles.

The C++ core through pybind11, numpy arrays in and out:

- filters at dynamic sizes with models as Python callables: ``Kf``, ``Ekf``, ``Ukf`` on a
  ``Gaussian`` belief, corrections ``policy="standard" | "gate" | "huber" | "student-t"``;
  ``RtsSmoother`` over their tracks (``predict_with_cross_covariance``), ``ImmKf`` over two
  ``Kf`` modes;
- the quadrotor simulator: ``simulate(scenario_toml, seed=None, duration_s=None)``;
- closed-loop flight: ``fly_closed_loop(scenario_toml, law="PID" | "LQR" | "sliding mode",
  feedback="truth" | "EKF" | "UKF", ...)`` or with ``controller=callable(t_s, state,
  reference) -> 4 rotor speeds``: the log, the loop's record and the tracking metrics;
- system identification: ``identify(config_toml, method=None, seed=None)`` (``uavkf identify``:
  estimates, sigmas, truths and the convergence history) and ``identify_thrust_stand(csv)``;
- fault detection: ``detect_faults(t, normalised)``, the residual tests on an innovation stream;
- navigation: ``replay_ins(log, smooth=False)``, ``AttitudeMekf``, ``Madgwick``, ``Mahony``;
- readers: ``read_flight_log``, ``read_ulog``, ``read_px4_replay_csv``, ``read_broad_trial``;
- ``uavkf.report``: the HTML report of a ``uavkf compare`` run (matplotlib).

Quaternions are [w, x, y, z], body to NED.
"""
from ._uavkf import (  # noqa: F401
    AttitudeMekf,
    Ekf,
    FlightLog,
    Gaussian,
    ImmBelief,
    ImmKf,
    Kf,
    Madgwick,
    Mahony,
    RtsSmoother,
    Status,
    Ukf,
    UpdateReport,
    read_broad_trial,
    read_flight_log,
    read_px4_replay_csv,
    detect_faults,
    fly_closed_loop,
    identify,
    identify_thrust_stand,
    read_ulog,
    replay_ins,
    simulate,
)

__all__ = [
    "AttitudeMekf", "Ekf", "FlightLog", "Gaussian", "Kf", "Madgwick", "Mahony", "Status", "Ukf",
    "UpdateReport", "detect_faults", "fly_closed_loop", "identify", "identify_thrust_stand", "read_broad_trial",
    "read_flight_log", "read_px4_replay_csv", "read_ulog", "replay_ins", "simulate",
]
