"""Closed-loop flight from Python: the built-in laws on the truth and on the INS in the loop,
and a control law written in Python (uavkf.fly_closed_loop). Short flights (3-4 s): the suite
runs under AddressSanitizer. The C++ tests (tests/control/) check the laws' accuracy; these
check that the bindings carry the loop over (shapes, units, quaternion order) and that a
Python controller flies, fails and reports its failures cleanly."""
import numpy as np
import pytest

import uavkf

# A hover at 2 m in a steady 2 m/s north wind (no turbulence): the controller has to hold
# against the drag.
HOVER = """
duration_s = 4
seed = 1
[trajectory]
kind = "hover"
position_n = [0, 0, -2]
[wind]
mean_n = [2, 0, 0]
"""

# The default vehicle (sim::quadrotor_450mm(), include/uavkf/sim/quadrotor.hpp).
MASS_KG = 1.5
INERTIA_KGM2 = np.array([0.029, 0.029, 0.055])
ARM_M = 0.225
K_T = 6.1e-6  # N/(rad/s)^2
K_Q = 1.5e-7  # N m/(rad/s)^2
G_MPS2 = 9.80665

# [total thrust, roll, pitch, yaw torque] = MIX @ rotor thrusts, PX4's "Quadrotor X": rotor 0
# front-right CCW, 1 rear-left CCW, 2 front-left CW, 3 rear-right CW; body FRD, so a rotor
# at (x, y) gives roll -y T and pitch +x T, and a CCW rotor +k_Q/k_T T of yaw.
_D = ARM_M / np.sqrt(2.0)
MIX = np.array([
    [1.0, 1.0, 1.0, 1.0],
    [-_D, _D, _D, -_D],
    [_D, -_D, _D, -_D],
    [K_Q / K_T, K_Q / K_T, -K_Q / K_T, -K_Q / K_T],
])
UNMIX = np.linalg.inv(MIX)


def rotation(q):
    """R_nb of a [w, x, y, z] quaternion."""
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def pd_controller(t_s, state, reference):
    """Position PD with a geometric attitude PD (Lee, Leok & McClamroch 2010) in NED/FRD."""
    a = (reference["a_n"] + 4.0 * (reference["p_n"] - state["p_n"])
         + 3.2 * (reference["v_n"] - state["v_n"]))
    f_n = MASS_KG * (a - np.array([0.0, 0.0, G_MPS2]))  # the force the rotors must give, NED
    R = rotation(state["q_nb"])
    thrust = max(-f_n @ R[:, 2], 0.0)  # along -z_b
    z_d = -f_n / np.linalg.norm(f_n)
    yaw = reference["yaw_rad"]
    y_d = np.cross(z_d, [np.cos(yaw), np.sin(yaw), 0.0])
    y_d /= np.linalg.norm(y_d)
    R_d = np.column_stack([np.cross(y_d, z_d), y_d, z_d])
    E = R_d.T @ R - R.T @ R_d
    e_R = 0.5 * np.array([E[2, 1], E[0, 2], E[1, 0]])
    torque = INERTIA_KGM2 * (-36.0 * e_R - 8.4 * state["omega_b"])  # about 6 rad/s, damping 0.7
    thrusts = UNMIX @ np.concatenate([[thrust], torque])
    return np.sqrt(np.maximum(thrusts, 0.0) / K_T)


def test_a_python_pd_controller_holds_the_hover_in_wind():
    calls = []

    def controller(t_s, state, reference):
        calls.append(t_s)
        assert state["q_nb"].shape == (4,) and reference["p_n"].shape == (3,)
        return pd_controller(t_s, state, reference)

    r = uavkf.fly_closed_loop(HOVER, controller=controller, score_from_s=1.0)
    assert len(calls) == 4000  # the physics rate, 1 kHz
    np.testing.assert_allclose(calls[:3], [0.0, 0.001, 0.002])
    m, rec, truth = r["metrics"], r["record"], r["log"].truth
    n = len(rec["t_s"])
    # Measured (seed 1): tracking RMSE 0.0835 m, peak 0.0863 m: a PD's steady offset against
    # the drag, (0.1 N/(m/s) + 5e-5 x 3106 rad/s rotor drag) x 2 m/s / (1.5 kg x 4 /s^2) =
    # 0.085 m (without wind: 0). The C++ PID, with its integrator: 0.054 m.
    assert m["tracking_rmse_m"] < 0.12, m
    assert m["peak_error_m"] < 0.15, m
    assert m["estimate_rmse_m"] == 0.0  # fed the truth
    np.testing.assert_array_equal(rec["fed_p_n"], truth["p_n"][:n])
    np.testing.assert_allclose(rec["reference_p_n"], np.tile([0.0, 0.0, -2.0], (n, 1)))
    # The metrics are ClosedLoopMetrics' definitions over the record (from score_from_s).
    scored = rec["t_s"] >= 1.0
    error = np.linalg.norm(truth["p_n"][:n] - rec["reference_p_n"], axis=1)[scored]
    assert m["scored_samples"] == scored.sum() == 300
    np.testing.assert_allclose(m["tracking_rmse_m"], np.sqrt(np.mean(error**2)), rtol=1e-12)
    np.testing.assert_allclose(m["peak_error_m"], error.max(), rtol=1e-12)
    hover = np.sqrt(MASS_KG * G_MPS2 / (4 * K_T))  # 776.4 rad/s
    effort = np.sqrt(np.mean((rec["command_radps"][scored] - hover) ** 2))
    np.testing.assert_allclose(m["control_effort_radps"], effort, rtol=1e-9)
    assert np.all(np.abs(rec["command_radps"] - hover) < 10.0)  # measured: 3.1 rad/s at most


def test_a_python_controller_on_the_ekf_is_fed_the_estimate():
    fed = []

    def controller(t_s, state, reference):
        fed.append(state["p_n"])
        return pd_controller(t_s, state, reference)

    r = uavkf.fly_closed_loop(HOVER, duration_s=3, controller=controller, feedback="EKF")
    m, rec, truth = r["metrics"], r["record"], r["log"].truth
    # What the callable got at the truth samples' times (0.01 s, then every 10th physics step)
    # is the record's.
    np.testing.assert_allclose(rec["t_s"][:2], [0.01, 0.02])
    np.testing.assert_array_equal(np.array(fed[10::10]), rec["fed_p_n"])
    # Measured (seed 1): estimate RMSE 0.293 m, tracking RMSE 0.371 m (the LQR on the same
    # EKF: 0.276 m): the estimate's error, GNSS-grade, is most of the tracking error.
    assert 0.0 < m["estimate_rmse_m"] < 0.6, m
    assert not np.array_equal(rec["fed_p_n"], truth["p_n"][: len(rec["t_s"])])
    assert m["tracking_rmse_m"] < 0.75, m


def test_the_wind_feed_forward_wraps_a_python_controller():
    r = uavkf.fly_closed_loop(HOVER, duration_s=3, controller=pd_controller, wind_feed_forward=True,
                              score_from_s=1.0)
    m, wind = r["metrics"], r["wind_track"]
    assert wind["wind_n"].shape == (len(wind["t_s"]), 3)
    # Measured (seed 1, 3 s): the wind UKF's horizontal error 0.45 m/s; the PD's offset
    # against the drag taken off by the feed-forward, tracking RMSE 0.037 m against 0.083 m
    # without.
    assert m["wind_rmse_mps"] < 1.0, m
    assert m["tracking_rmse_m"] < 0.06, m


def test_the_scenario_control_table_is_the_default():
    table = HOVER + '[control]\nlaw = "LQR"\n'
    with_table = uavkf.fly_closed_loop(table, duration_s=2, score_from_s=1.0)
    given = uavkf.fly_closed_loop(HOVER, duration_s=2, score_from_s=1.0, law="LQR")
    np.testing.assert_equal(with_table["metrics"], given["metrics"])  # deterministic for a seed
    pid = uavkf.fly_closed_loop(HOVER, duration_s=2, score_from_s=1.0)
    assert pid["metrics"]["tracking_rmse_m"] != given["metrics"]["tracking_rmse_m"]
    # A Python law replaces the table's (only law= and controller= together are refused).
    hover = np.full(4, np.sqrt(MASS_KG * G_MPS2 / (4 * K_T)))
    python = uavkf.fly_closed_loop(table, duration_s=2, score_from_s=1.0, controller=lambda t, s, r: hover)
    np.testing.assert_allclose(python["record"]["command_radps"], np.tile(hover, (199, 1)))


@pytest.mark.parametrize("feedback", ["truth", "EKF"])
def test_the_built_in_lqr_gives_finite_metrics_and_the_record(feedback):
    r = uavkf.fly_closed_loop(HOVER, duration_s=3, law="LQR", feedback=feedback)
    m, rec, log = r["metrics"], r["record"], r["log"]
    n = len(rec["t_s"])
    assert n == len(log.truth["t_s"]) - 1 == 299  # 100 Hz for 3 s; the last truth sample has none
    for key, cols in [("reference_p_n", 3), ("fed_p_n", 3), ("fed_v_n", 3), ("fed_q_nb", 4),
                      ("command_radps", 4)]:
        assert rec[key].shape == (n, cols), key
    np.testing.assert_allclose(np.linalg.norm(rec["fed_q_nb"], axis=1), 1.0, atol=1e-9)
    assert abs(rec["fed_q_nb"][:, 0]).min() > 0.99  # [w, x, y, z]: level, heading north
    for key in ["tracking_rmse_m", "peak_error_m", "control_effort_radps", "command_variation_radps",
                "estimate_rmse_m", "estimate_attitude_rmse_deg"]:
        assert np.isfinite(m[key]), (key, m)
    assert m["tracking_rmse_m"] < 0.6, m  # measured: 0.044 m (truth), 0.276 m (EKF)
    assert np.isnan(m["wind_rmse_mps"]) and np.isnan(m["reallocated_at_s"])
    assert m["scored_samples"] == 100  # from score_from_s = 2 s
    assert (m["estimate_rmse_m"] == 0.0) == (feedback == "truth")


def test_a_raising_controller_propagates_its_exception():
    class Boom(Exception):
        pass

    def controller(t_s, state, reference):
        if t_s >= 0.5:
            raise Boom("at half a second")
        return pd_controller(t_s, state, reference)

    with pytest.raises(Boom, match="at half a second"):
        uavkf.fly_closed_loop(HOVER, duration_s=3, controller=controller)


def test_a_wrong_return_is_a_value_error_naming_the_time():
    with pytest.raises(ValueError, match=r"t = 0 s: expected 4 rotor speeds.*shape \(3,\)"):
        uavkf.fly_closed_loop(HOVER, duration_s=3, controller=lambda t, s, r: np.ones(3))
    with pytest.raises(ValueError, match=r"expected 4 rotor speeds.*a str"):
        uavkf.fly_closed_loop(HOVER, duration_s=3, controller=lambda t, s, r: "fast")

    def nan_later(t_s, state, reference):
        w = pd_controller(t_s, state, reference)
        return w if t_s < 0.25 else np.full(4, np.nan)

    with pytest.raises(ValueError, match=r"t = 0.25 s: non-finite rotor speed"):
        uavkf.fly_closed_loop(HOVER, duration_s=3, controller=nan_later)


def test_law_and_controller_together_are_refused():
    with pytest.raises(TypeError, match="not both"):
        uavkf.fly_closed_loop(HOVER, law="LQR", controller=pd_controller)
    with pytest.raises(ValueError, match="fault_tolerant"):
        uavkf.fly_closed_loop(HOVER, fault_tolerant=True, controller=pd_controller)
    with pytest.raises(ValueError, match="'PID', 'LQR', 'sliding mode'"):
        uavkf.fly_closed_loop(HOVER, law="MPC")
    with pytest.raises(ValueError, match="score_from_s"):
        uavkf.fly_closed_loop(HOVER, score_from_s=10.0)
