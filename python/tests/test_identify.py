"""uavkf.identify: the CLI's identification from Python, the same numbers and the same errors."""
import json
import os
import subprocess

import numpy as np
import pytest

import uavkf
from conftest import SOURCE_DIR

FIXED_WING = str(SOURCE_DIR / "identify" / "fixed_wing.toml")


def test_fixed_wing_by_each_method_is_within_five_percent_and_three_sigma():
    for method in ["ekf", "output_error"]:
        r = uavkf.identify(FIXED_WING, method=method)
        assert r["model"] == "fixed_wing" and r["method"] == method
        assert list(r["parameters"]) == ["C_L_alpha", "C_L_delta_e", "C_m_alpha", "C_m_q", "C_m_delta_e"]
        for name, p in r["parameters"].items():
            error = p["estimate"] - p["truth"]
            assert abs(error) <= 0.05 * abs(p["truth"]), (method, name, p)
            assert abs(error) <= 3 * p["sigma"], (method, name, p)


def test_history_is_the_convergence_as_arrays():
    r = uavkf.identify(FIXED_WING)
    h = r["history"]
    assert h["parameters"] == list(r["parameters"])
    assert h["estimate"].shape == h["sigma"].shape == (h["t_s"].size, 5)
    assert np.all(np.diff(h["t_s"]) > 0)
    # The last row is the reported estimate; σ shrinks from the prior's.
    last = [p["estimate"] for p in r["parameters"].values()]
    np.testing.assert_allclose(h["estimate"][-1], last, rtol=1e-12)
    assert np.all(h["sigma"][-1] < 0.2 * h["sigma"][0])


def test_same_numbers_as_the_cli(cli):
    out = subprocess.run([cli, "identify", FIXED_WING, "--json"], check=True, capture_output=True, text=True)
    from_cli = json.loads(out.stdout)["parameters"]
    r = uavkf.identify(FIXED_WING)
    for name, p in r["parameters"].items():
        assert p["estimate"] == pytest.approx(from_cli[name]["estimate"], rel=1e-12)
        assert p["sigma"] == pytest.approx(from_cli[name]["sigma"], rel=1e-12)


def test_config_text_seed_and_battery_figures(tmp_path):
    text = open(FIXED_WING).read().replace("duration_s = 30", "duration_s = 15")
    a, b = uavkf.identify(text, seed=3), uavkf.identify(text, seed=4)
    assert a["seed"] == 3 and b["seed"] == 4
    assert a["parameters"]["C_m_alpha"]["estimate"] != b["parameters"]["C_m_alpha"]["estimate"]
    # The battery config's text, its flight cut to 70 s (the SOC error is taken at 60 s).
    identify = SOURCE_DIR / "identify"
    flight = (identify / "battery_flight.toml").read_text().replace("duration_s = 300", "duration_s = 70")
    assert "duration_s = 70" in flight
    (tmp_path / "battery_flight.toml").write_text(flight)
    config = (identify / "battery.toml").read_text()
    cwd = os.getcwd()
    os.chdir(tmp_path)  # a config's text resolves its flight from the working directory
    try:
        battery = uavkf.identify(config, method="ekf")
    finally:
        os.chdir(cwd)
    assert battery["figures"]["soc_error_at_s"] >= 60
    assert abs(battery["figures"]["soc_error"]) < 0.05


def test_bad_config_names_file_line_and_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('model = "fixed_wing"\n[flight]\nduration = 3\n')
    with pytest.raises(RuntimeError, match=r"bad\.toml:3: flight\.duration: unknown key"):
        uavkf.identify(str(bad))
    with pytest.raises(ValueError, match="has no method 'coulomb_counting'"):
        uavkf.identify(FIXED_WING, method="coulomb_counting")


def test_thrust_stand(shared_data):
    csv = shared_data / "crazyflie_thrust_stand" / "cf2.1-stock-prop.csv"
    if not os.path.exists(csv):
        pytest.skip(f"{csv} is absent (the shared data are not here)")
    r = uavkf.identify_thrust_stand(str(csv))
    k_t = r["parameters"]["k_T"]
    assert 1.8e-8 < k_t["estimate"] < 2.3e-8 and k_t["sigma"] > 0
