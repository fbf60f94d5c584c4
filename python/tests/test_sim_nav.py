"""The simulator, the INS replay and the attitude estimators from Python, against the
simulator's truth. Bounds are loose, with the reason beside each: they check that the
bindings carry the C++ results over (frames, units, quaternion order), the C++ tests check
the estimators' accuracy."""
import numpy as np

import uavkf

CIRCLE = """
duration_s = 20
seed = 5
[trajectory]
kind = "circle"
center_n = [0, 0, -5]
radius_m = 5
period_s = 20
"""


def angle_deg(q_est, q_true):
    """The rotation angle between two [w, x, y, z] quaternions."""
    dot = np.abs(np.sum(q_est * q_true, axis=1))
    return np.degrees(2 * np.arccos(np.clip(dot, 0.0, 1.0)))


def at(t_est, values, t):
    """The last estimate at or before each time t."""
    i = np.searchsorted(t_est, t + 1e-9, side="right") - 1
    return values[np.clip(i, 0, len(values) - 1)]


def test_simulate_gives_the_streams_at_their_rates():
    log = uavkf.simulate(CIRCLE)
    imu, gnss, truth = log.imu, log.gnss, log.truth
    assert imu["gyro_radps"].shape == (5000, 3)  # 250 Hz for 20 s
    assert gnss["p_n"].shape[1] == 3 and 90 <= len(gnss["t_s"]) <= 101
    assert truth["q_nb"].shape == (2000, 4)
    np.testing.assert_allclose(np.linalg.norm(truth["q_nb"], axis=1), 1.0, atol=1e-12)
    radius = np.hypot(truth["p_n"][1000:, 0], truth["p_n"][1000:, 1])
    assert abs(np.median(radius) - 5.0) < 0.3
    same = uavkf.simulate(CIRCLE)
    np.testing.assert_array_equal(same.imu["accel_mps2"], imu["accel_mps2"])  # seeded, bit-identical
    other = uavkf.simulate(CIRCLE, seed=6)
    assert not np.array_equal(other.imu["accel_mps2"], imu["accel_mps2"])


def test_ins_replay_follows_the_truth():
    log = uavkf.simulate(CIRCLE)
    r = uavkf.replay_ins(log, declination_deg=np.degrees(0.05))  # the simulator's default declination
    track, truth = r["track"], log.truth
    assert r["first_gnss_fix_s"] >= 0
    keep = truth["t_s"] > r["first_gnss_fix_s"] + 2
    p = at(track["t_s"], track["p_n"], truth["t_s"][keep])
    # Horizontal: the INS counts heights from where the replay began (baro zeroed there).
    rmse = np.sqrt(np.mean(np.sum((p[:, :2] - truth["p_n"][keep][:, :2]) ** 2, axis=1)))
    assert rmse < 1.0, rmse
    climb = p[:, 2] - (truth["p_n"][keep][:, 2] - truth["p_n"][0, 2])
    assert np.sqrt(np.mean(climb**2)) < 1.0
    assert r["sensors"]["gnss position"]["accepted"] > 50


def test_smoothed_replay_is_at_track_times_and_follows_the_truth():
    """The smoothed track comes back at a subset of the filtered track's times; its attitude
    error is below the filtered one's there (the C++ test bounds it; here the binding's
    frames and quaternion order are checked)."""
    log = uavkf.simulate(CIRCLE)
    r = uavkf.replay_ins(log, declination_deg=np.degrees(0.05), smooth=True)
    track, smoothed, truth = r["track"], r["smoothed_track"], log.truth
    assert 0 < len(smoothed["t_s"]) < len(track["t_s"])
    assert np.all(np.isin(smoothed["t_s"][1:], track["t_s"]))  # the first is the start
    keep = truth["t_s"] > r["first_gnss_fix_s"] + 2
    t = truth["t_s"][keep]
    q_smoothed = at(smoothed["t_s"], smoothed["q_nb"], t)
    q_filtered = at(smoothed["t_s"], at(track["t_s"], track["q_nb"], smoothed["t_s"]), t)
    smoothed_deg = np.sqrt(np.mean(angle_deg(q_smoothed, truth["q_nb"][keep]) ** 2))
    filtered_deg = np.sqrt(np.mean(angle_deg(q_filtered, truth["q_nb"][keep]) ** 2))
    assert smoothed_deg < filtered_deg, (smoothed_deg, filtered_deg)


def test_attitude_estimators_follow_the_truth():
    log = uavkf.simulate(CIRCLE)
    imu, mag, truth = log.imu, log.mag, log.truth
    mekf, madgwick = uavkf.AttitudeMekf(), uavkf.Madgwick()
    q_mekf, q_madgwick = [], []
    j = 0
    for k in range(len(imu["t_s"])):
        fresh = None
        while j < len(mag["t_s"]) and mag["t_s"][j] <= imu["t_s"][k]:
            fresh = mag["field_b_gauss"][j]
            j += 1
        mekf.update(imu["gyro_radps"][k], imu["accel_mps2"][k], fresh, imu["dt_s"][k])
        madgwick.update(imu["gyro_radps"][k], imu["accel_mps2"][k], None, 0.0 if k == 0 else imu["dt_s"][k])
        q_mekf.append(mekf.q_nb)
        q_madgwick.append(madgwick.q_nb)
    keep = truth["t_s"] > 2
    t = truth["t_s"][keep]
    q_true = truth["q_nb"][keep]
    # Tilt only for the 6D Madgwick run (no magnetometer: its heading is free).
    err_mekf = angle_deg(at(imu["t_s"], np.array(q_mekf), t), q_true)
    assert np.sqrt(np.mean(err_mekf**2)) < 5.0  # includes the simulated 2.9 deg declination
    assert mekf.covariance.shape == (6, 6)
    gravity_est = [quat_rotate_inverse(q, [0, 0, 1]) for q in at(imu["t_s"], np.array(q_madgwick), t)]
    gravity_true = [quat_rotate_inverse(q, [0, 0, 1]) for q in q_true]
    tilt = np.degrees(np.arccos(np.clip(np.sum(np.array(gravity_est) * np.array(gravity_true), axis=1), -1, 1)))
    # The circle's centripetal 0.49 m/s² tilts the accelerometer's "down" by 2.9°, which a
    # complementary filter follows in part.
    assert np.sqrt(np.mean(tilt**2)) < 5.0


def quat_rotate_inverse(q, v):
    """R(q)ᵀ v for q = [w, x, y, z]."""
    w, x, y, z = q
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    return R.T @ np.asarray(v, dtype=float)
