"""The readers from Python: a log written by the tool reads back; the real PX4 and BROAD
data in ../shared/data when it is there (skipped, with the reason, when not)."""
import subprocess

import numpy as np
import pytest

import uavkf


def test_flight_log_written_by_the_tool_reads_back(cli, tmp_path):
    scenario = tmp_path / "hover.toml"
    scenario.write_text('duration_s = 3\nseed = 2\n[trajectory]\nkind = "hover"\nposition_n = [0, 0, -2]\n')
    subprocess.run([cli, "simulate", str(scenario), "-o", str(tmp_path / "log"), "--no-progress"], check=True,
                   capture_output=True)
    log = uavkf.read_flight_log(tmp_path / "log")
    direct = uavkf.simulate(str(scenario))
    assert log.imu["gyro_radps"].shape == direct.imu["gyro_radps"].shape
    np.testing.assert_allclose(log.imu["gyro_radps"], direct.imu["gyro_radps"], rtol=1e-9, atol=1e-12)


def test_a_malformed_log_raises_with_the_file_named(tmp_path):
    (tmp_path / "imu.csv").write_text("not,a,header\n1,2,3\n")
    with pytest.raises(RuntimeError, match="imu.csv"):
        uavkf.read_flight_log(tmp_path)


def test_px4_replay_csv(shared_data):
    folder = shared_data / "px4_replay_optical_flow"
    if not folder.is_dir():
        pytest.skip(f"{folder}: not present (the PX4 replay data sits beside the project)")
    log = uavkf.read_px4_replay_csv(folder)
    assert len(log.imu["t_s"]) > 10000 and len(log.gnss["t_s"]) > 100
    r = uavkf.replay_ins(log)
    assert r["sensors"]["gnss position"]["accepted"] > 100


def test_broad_trial(shared_data):
    folder = shared_data / "broad"
    trials = sorted(folder.glob("*.hdf5")) if folder.is_dir() else []
    if not trials:
        pytest.skip(f"{folder}: no BROAD trials (the dataset sits beside the project)")
    log = uavkf.read_broad_trial(trials[0])
    assert log.imu["gyro_radps"].shape == log.mag["field_b_gauss"].shape
