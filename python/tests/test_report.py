"""The report of a small campaign renders in headless Chromium with every image decoded."""
import re
import shutil
import subprocess

import pytest

from conftest import SOURCE_DIR, environment_without_preload

SUITE = """
name = "report check"
seeds = 2
[[scenario]]
name = "outliers"
application = "tracking"
condition = "outliers"
case = "outliers"
estimators = ["KF", "Huber-KF"]
[[scenario]]
name = "attitude"
application = "attitude"
estimators = ["mekf", "mahony"]
[scenario.flight]
duration_s = 4
[scenario.flight.trajectory]
kind = "hover"
position_n = [0, 0, -2]
[[scenario]]
name = "fixed wing"
application = "identification"
identify = "IDENTIFY"
estimators = ["EKF", "output error"]
"""


def chromium():
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if not exe:
        pytest.skip("chromium is not installed (scripts/deps.sh installs Debian's)")
    return exe


def test_report_renders_with_its_images(cli, tmp_path):
    suite = tmp_path / "suite.toml"
    suite.write_text(SUITE.replace("IDENTIFY", str(SOURCE_DIR / "identify" / "fixed_wing.toml")))
    out = tmp_path / "results"
    subprocess.run([cli, "compare", str(suite), "-o", str(out), "--no-progress"], check=True, capture_output=True)
    subprocess.run([cli, "report", str(out)], check=True, capture_output=True)
    page = out / "report.html"
    text = page.read_text()
    images = len(re.findall(r"<img ", text))
    assert images >= 9  # per scenario: accuracy, estimates, errors (+ consistency); accuracy, convergence
    assert "Huber-KF" in text and "mahony" in text
    assert 'alt="fixed wing convergence"' in text  # the identification's parameter convergence
    dom = subprocess.run([chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=10000",
                          "--user-data-dir=" + str(tmp_path / "chromium"), "--dump-dom", page.as_uri()],
                         check=True, capture_output=True, text=True, timeout=120, env=environment_without_preload())
    loaded = re.search(r'data-images="(\d+)/(\d+)"', dom.stdout)
    assert loaded, dom.stdout[:500]
    assert loaded.group(1) == loaded.group(2) == str(images)


def test_identification_page(cli, tmp_path):
    out = tmp_path / "identified"
    subprocess.run([cli, "identify", str(SOURCE_DIR / "identify" / "fixed_wing.toml"), "-o", str(out)], check=True,
                   capture_output=True)
    subprocess.run([cli, "report", str(out)], check=True, capture_output=True)
    text = (out / "report.html").read_text()
    assert 'alt="parameter convergence"' in text
    for name in ["C_L_alpha", "C_L_delta_e", "C_m_alpha", "C_m_q", "C_m_delta_e"]:
        assert f"<td>{name}</td>" in text


def test_control_scenarios_plot_reference_truth_and_estimate(cli, tmp_path):
    import json

    out = tmp_path / "control"
    subprocess.run([cli, "compare", str(SOURCE_DIR / "tests" / "cli" / "control_suite.toml"), "-o", str(out),
                    "--no-progress", "--threads", "2"], check=True, capture_output=True)
    results = json.loads((out / "results.json").read_text())
    circle = results["scenarios"][0]
    assert circle["application"] == "control" and circle["rmse_label"] == "tracking RMSE (m)"
    rows = {e["name"]: e for e in circle["estimators"]}
    assert set(rows) == {"PID (truth)", "LQR (EKF)", "PID (EKF) + wind feed-forward"}
    assert rows["PID (truth)"]["family"] == "truth" and rows["LQR (EKF)"]["family"] == "EKF"
    assert rows["PID (truth)"]["extra"]["estimate_rmse_m"] == 0.0  # fed the truth
    assert rows["LQR (EKF)"]["extra"]["estimate_rmse_m"] > 0.0
    assert rows["PID (EKF) + wind feed-forward"]["extra"]["wind_rmse_mps"] > 0.0
    rotor = {e["name"]: e for e in results["scenarios"][1]["estimators"]}
    assert "tracking_rmse_during_m" in rotor["PID (EKF)"]["extra"]
    assert rotor["PID (EKF) + fault-tolerant"]["extra"]["reallocated_at_s"] >= 4.0  # the fault's start
    trace = json.loads((out / "traces" / "circle-in-wind" / "lqr-ekf.json").read_text())
    assert len(trace["reference"]) == len(trace["truth"]) == len(trace["estimate"]) == 3
    assert len(trace["reference"][0]) == len(trace["t_s"]) > 100
    subprocess.run([cli, "report", str(out)], check=True, capture_output=True)
    text = (out / "report.html").read_text()
    assert 'alt="circle in wind paths"' in text and 'alt="circle in wind tracking errors"' in text
    assert 'alt="rotor loss paths"' in text
