"""The bound filters at dynamic sizes, checked against closed forms and each other.

Tolerances: KF against the numpy Kalman filter below, 1e-9 (both exact algebra, rounding
only); EKF with central-difference Jacobians of a linear model, 1e-6 (the difference
quotient of a linear map is exact up to rounding of ~1e-16 / 1e-6 per entry); UKF against
KF on a linear model, 1e-8 (the unscented transform of a linear map is exact).
"""
import json
import subprocess

import numpy as np
import pytest

import uavkf

DT, Q_PSD = 0.1, 0.5


def cv_model():
    F = np.eye(4)
    F[0, 2] = F[1, 3] = DT
    Q = np.zeros((4, 4))
    for i in range(2):
        Q[i, i] = Q_PSD * DT**3 / 3
        Q[i, i + 2] = Q[i + 2, i] = Q_PSD * DT**2 / 2
        Q[i + 2, i + 2] = Q_PSD * DT
    H = np.hstack([np.eye(2), np.zeros((2, 2))])
    return F, Q, H


def numpy_kf(mean, cov, zs, F, Q, H, R):
    """The textbook Kalman filter, written here independently of the library."""
    out = []
    for z in zs:
        mean, cov = F @ mean, F @ cov @ F.T + Q
        if np.all(np.isfinite(z)):
            S = H @ cov @ H.T + R
            K = cov @ H.T @ np.linalg.inv(S)
            mean = mean + K @ (z - H @ mean)
            I_KH = np.eye(len(mean)) - K @ H
            cov = I_KH @ cov @ I_KH.T + K @ R @ K.T
        out.append((mean.copy(), cov.copy()))
    return out


def measurements(n=50, seed=3):
    rng = np.random.default_rng(seed)
    t = DT * np.arange(1, n + 1)
    return np.column_stack([100 + 0.1 * t, 5 * t]) + rng.normal(size=(n, 2))


PRIOR_MEAN = np.array([100.0, 0.0, 0.0, 5.0])
PRIOR_COV = np.diag([25.0, 25.0, 4.0, 4.0])


def run(filter_step, zs):
    b = uavkf.Gaussian(PRIOR_MEAN, PRIOR_COV)
    out = []
    for z in zs:
        filter_step(b, z)
        out.append((b.mean.copy(), b.cov.copy()))
    return out


def assert_same(a, b, tol):
    assert len(a) == len(b)
    for (ma, Pa), (mb, Pb) in zip(a, b):
        np.testing.assert_allclose(ma, mb, atol=tol, rtol=0)
        np.testing.assert_allclose(Pa, Pb, atol=tol, rtol=0)


def test_kf_equals_the_textbook_filter():
    F, Q, H = cv_model()
    R = np.eye(2)
    zs = measurements()
    kf = uavkf.Kf(F, lambda dt: Q)
    got = run(lambda b, z: (kf.predict(b, DT), kf.update(b, H, z, R)), zs)
    assert_same(got, numpy_kf(PRIOR_MEAN, PRIOR_COV, zs, F, Q, H, R), 1e-9)


def test_ekf_and_ukf_equal_the_kf_on_a_linear_model():
    F, Q, H = cv_model()
    R = np.eye(2)
    zs = measurements()
    kf = uavkf.Kf(F, Q)
    reference = run(lambda b, z: (kf.predict(b, DT), kf.update(b, H, z, R)), zs)
    f = lambda x, dt: F @ x  # noqa: E731
    h = lambda x: H @ x  # noqa: E731
    ekf = uavkf.Ekf(f, Q, jacobian=lambda x, dt: F)
    assert_same(run(lambda b, z: (ekf.predict(b, DT), ekf.update(b, h, z, R, jacobian=lambda x: H)), zs),
                reference, 1e-9)
    ekf_numeric = uavkf.Ekf(f, Q)  # central differences
    assert_same(run(lambda b, z: (ekf_numeric.predict(b, DT), ekf_numeric.update(b, h, z, R)), zs), reference, 1e-6)
    ukf = uavkf.Ukf(f, Q)
    assert_same(run(lambda b, z: (ukf.predict(b, DT), ukf.update(b, h, z, R)), zs), reference, 1e-8)


def test_gate_rejects_an_outlier_and_leaves_the_belief():
    F, Q, H = cv_model()
    kf = uavkf.Kf(F, Q)
    b = uavkf.Gaussian(PRIOR_MEAN, np.eye(4))
    kf.predict(b, DT)
    before = b.mean.copy()
    r = kf.update(b, H, np.array([200.0, 0.5]), np.eye(2), policy="gate")
    assert r.status == uavkf.Status.GatedOut
    np.testing.assert_array_equal(b.mean, before)
    assert r.nis > 1000


def test_bad_input_gets_a_status_and_leaves_the_belief():
    F, Q, H = cv_model()
    kf = uavkf.Kf(F, Q)
    b = uavkf.Gaussian(PRIOR_MEAN, PRIOR_COV)
    r = kf.update(b, H, np.array([np.nan, 1.0]), np.eye(2))
    assert r.status == uavkf.Status.InvalidInput
    np.testing.assert_array_equal(b.mean, PRIOR_MEAN)
    assert kf.predict(b, -1.0) == uavkf.Status.InvalidInput
    with pytest.raises(ValueError):
        uavkf.Gaussian(np.zeros(3), np.eye(2))
    with pytest.raises(ValueError):
        kf.update(b, H, np.zeros(2), np.eye(2), policy="no-such-policy")


def test_python_kf_reproduces_the_cpp_campaign(cli, tmp_path):
    """The C++ tool's KF run (fixed-size, compiled models) and the Python one (dynamic size,
    models from numpy) on the same measurements: the estimates agree to 1e-9."""
    suite = tmp_path / "suite.toml"
    suite.write_text('name = "check"\nseeds = 1\n[[scenario]]\nname = "cv"\napplication = "tracking"\n'
                     'case = "constant-velocity"\nestimators = ["KF"]\n')
    subprocess.run([cli, "compare", str(suite), "-o", str(tmp_path / "out"), "--no-progress"], check=True,
                   capture_output=True)
    trace = json.loads((tmp_path / "out" / "traces" / "cv" / "kf.json").read_text())
    zs = np.array(trace["measurements"], dtype=float)
    F, Q, H = cv_model()
    kf = uavkf.Kf(F, Q)
    got = run(lambda b, z: (kf.predict(b, DT), kf.update(b, H, z, np.eye(2))), zs)
    for c in range(2):
        cpp = np.array(trace["estimate"][c], dtype=float)
        np.testing.assert_allclose([m[c] for m, _ in got], cpp, atol=1e-9, rtol=0)
        np.testing.assert_allclose([np.sqrt(P[c, c]) for _, P in got], np.array(trace["sigma"][c], dtype=float),
                                   atol=1e-9, rtol=0)


def test_wrong_shapes_raise_value_error_and_leave_the_belief():
    F, Q, H = cv_model()
    kf = uavkf.Kf(F, Q)
    b = uavkf.Gaussian(PRIOR_MEAN, PRIOR_COV)
    with pytest.raises(ValueError, match="H"):
        kf.update(b, np.eye(3), np.zeros(3), np.eye(3))
    with pytest.raises(ValueError, match="R"):
        kf.update(b, H, np.zeros(2), np.eye(3))
    with pytest.raises(ValueError, match="F"):
        uavkf.Kf(np.eye(3), Q).predict(b, DT)
    ekf = uavkf.Ekf(lambda x, dt: F @ x, Q)
    with pytest.raises(ValueError, match=r"h\(x\)"):
        ekf.update(b, lambda x: x[:3], np.zeros(2), np.eye(2))
    with pytest.raises(ValueError, match="f"):
        uavkf.Ekf(lambda x, dt: x[:2], Q).predict(b, DT)
    with pytest.raises(ValueError, match="jacobian"):
        ekf.update(b, lambda x: x[:2], np.zeros(2), np.eye(2), jacobian=lambda x: np.eye(2))
    np.testing.assert_array_equal(b.mean, PRIOR_MEAN)
    np.testing.assert_array_equal(b.cov, PRIOR_COV)


def test_belief_views_stay_valid_and_the_size_is_fixed():
    """b.cov is a view: it writes the belief, survives a reassignment (which copies into the
    same storage; it used to free it) and a callback cannot resize the belief mid-update."""
    F, Q, H = cv_model()
    b = uavkf.Gaussian(PRIOR_MEAN, PRIOR_COV)
    view = b.cov
    b.cov = 2.0 * np.eye(4)
    assert view.sum() == pytest.approx(8.0)
    view[0, 0] = 5.0
    assert b.cov[0, 0] == 5.0
    with pytest.raises(ValueError, match="Gaussian.cov"):
        b.cov = np.eye(2)
    with pytest.raises(ValueError, match="Gaussian.mean"):
        b.mean = np.zeros(3)
    np.testing.assert_array_equal(b.mean, PRIOR_MEAN)

    b = uavkf.Gaussian(PRIOR_MEAN, PRIOR_COV)

    def resizing_Q(dt):
        b.mean = np.zeros(2)
        return Q

    with pytest.raises(ValueError, match="Gaussian.mean"):
        uavkf.Kf(F, resizing_Q).predict(b, DT)
    np.testing.assert_array_equal(b.mean, PRIOR_MEAN)
    np.testing.assert_array_equal(b.cov, PRIOR_COV)


def numpy_rts(filtered, predicted, F):
    """The textbook RTS backward pass (G = P F' P_pred^-1), written here independently."""
    smoothed = [filtered[-1]]
    for k in range(len(filtered) - 2, -1, -1):
        (m, P), (mp, Pp), (ms, Ps) = filtered[k], predicted[k + 1], smoothed[0]
        G = P @ F.T @ np.linalg.inv(Pp)
        smoothed.insert(0, (m + G @ (ms - mp), P + G @ (Ps - Pp) @ G.T))
    return smoothed


def test_rts_smoother_equals_the_textbook_smoother():
    """Tolerance 1e-9: both exact algebra on the same filtered track, rounding only."""
    F, Q, H = cv_model()
    R = np.eye(2)
    kf, smoother = uavkf.Kf(F, Q), uavkf.RtsSmoother()
    b = uavkf.Gaussian(PRIOR_MEAN, PRIOR_COV)
    smoother.start(b)
    filtered, predicted = [(b.mean.copy(), b.cov.copy())], [None]
    for z in measurements():
        status, C = kf.predict_with_cross_covariance(b, DT)
        assert status == uavkf.Status.Accepted
        prediction = uavkf.Gaussian(b.mean.copy(), b.cov.copy())
        predicted.append((b.mean.copy(), b.cov.copy()))
        kf.update(b, H, z, R)
        filtered.append((b.mean.copy(), b.cov.copy()))
        smoother.add(prediction, C, b)
    assert len(smoother) == len(filtered)
    got = [(s.mean, s.cov) for s in smoother.smooth()]
    assert_same(got, numpy_rts(filtered, predicted, F), 1e-9)
    # the smoothed covariance is never above the filtered one
    assert all(np.trace(s[1]) <= np.trace(f[1]) + 1e-12 for s, f in zip(got, filtered))
    with pytest.raises(ValueError):
        uavkf.RtsSmoother().smooth()


def test_imm_of_two_identical_modes_is_the_kf():
    """Two modes with the same model: mixing and combination are identities, so the IMM's
    combined estimate equals the KF's (1e-9, rounding only) and the probabilities stay 0.5."""
    F, Q, H = cv_model()
    R = np.eye(2)
    zs = measurements()
    kf = uavkf.Kf(F, Q)
    reference = run(lambda b, z: (kf.predict(b, DT), kf.update(b, H, z, R)), zs)
    imm = uavkf.ImmKf(uavkf.Kf(F, Q), uavkf.Kf(F, Q), np.array([[0.9, 0.1], [0.1, 0.9]]))
    b = imm.initial_belief(uavkf.Gaussian(PRIOR_MEAN, PRIOR_COV), np.array([0.5, 0.5]))
    got = []
    for z in zs:
        assert imm.predict(b, DT) == uavkf.Status.Accepted
        assert imm.update(b, H, z, R) == uavkf.Status.Accepted
        c = b.combined()
        got.append((c.mean, c.cov))
    assert_same(got, reference, 1e-9)
    np.testing.assert_allclose(b.probabilities, [0.5, 0.5], atol=1e-12)
    with pytest.raises(ValueError):
        uavkf.ImmKf(uavkf.Kf(F, Q), uavkf.Kf(F, Q), np.array([[0.9, 0.2], [0.1, 0.9]]))
