#!/usr/bin/env python3
"""The hostile-input corpus: malformed scenarios and suites, ULog amplifiers, truncations and byte
flips of the shared logs, CSV sets, HDF5 trials, special files, bad output folders and the
Python scripts that once broke the bindings, each run against the tool (or the interpreter)
under an address-space limit and a time limit. A case passes when the program ends by itself
in time with exit 0 (a result) or 1 with the tool's one-line "uavkf: error: " naming the file
(a Python case: a result or a Python exception), no signal, no std::bad_alloc, no sanitizer
report, and a refused output folder left absent.

    corpus.py OUT --tool BUILD/bin/uavkf [--python /usr/bin/python3 --pythonpath BUILD/python]
              [--shared ../shared/data] [--limit-gb 4] [--timeout 60] [--quick] [--jobs N]

The corpus is regenerated in OUT on every run (seeded: the same cases each time); --quick keeps
one case per kind (what `make test` runs on the sanitized tool); the full corpus is
`make hostile`.
"""
import argparse
import concurrent.futures
import os
import pathlib
import random
import resource
import shutil
import signal
import struct
import subprocess
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import ulog  # noqa: E402

SCENARIO = 'duration_s = 2\nseed = 1\n[vehicle]\npreset = "quad450"\n'


class Case:
    """One run: argv (with {tool}, {python}), what it must end in ("error": exit 1 with the
    message, "ok": exit 0, "any": either), and the output folder that must not exist when it
    refuses."""

    def __init__(self, name, argv, expect="error", match=None, absent=None, python=False):
        self.name, self.argv, self.expect, self.match, self.absent, self.python = (
            name, argv, expect, match, absent, python)


class Corpus:
    def __init__(self, root, quick):
        self.root, self.quick, self.cases = root, quick, []
        self.rng = random.Random(19)

    def dir(self, name):
        d = self.root / name
        d.mkdir(parents=True, exist_ok=True)
        return d

    def file(self, name, content):
        p = self.root / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(content if isinstance(content, bytes) else content.encode())
        return p

    def add(self, *args, **kwargs):
        self.cases.append(Case(*args, **kwargs))

    def pick(self, items, quick_count=1):
        return items[:quick_count] if self.quick else items


def scenarios(c):
    bad = {
        "duration_tiny": "duration_s = 1e-4\n",
        "duration_short": "duration_s = 5e-3\n",
        "duration_huge": "duration_s = 1e20\n",
        "duration_long": "duration_s = 1e9\n",
        "rate_huge": "duration_s = 10\nphysics_rate_hz = 1e9\n",
        "mass_tiny": "duration_s = 10\n[vehicle]\nmass_kg = 1e-300\n",
        "wind_huge": "duration_s = 10\n[wind]\nmean_n = [1e300, 0, 0]\n",
        "circle_period_tiny": ('duration_s = 10\n[trajectory]\nkind = "circle"\ncenter_n = [0, 0, -2]\n'
                               "radius_m = 5\nperiod_s = 1e-9\n"),
        "fault_nan": ('duration_s = 4\n[[faults]]\nsensor = "gnss"\nkind = "bias_step"\nstart_s = 1\n'
                      "end_s = 3\nmagnitude = nan\n"),
        "fault_inf": ('duration_s = 4\n[[faults]]\nsensor = "baro"\nkind = "drift"\nstart_s = 1\n'
                      "end_s = 3\nmagnitude = inf\n"),
        "not_toml": "\x00\xff\xfe garbage [[[",
        "deep_nesting": "a = " + "[" * 5000 + "]" * 5000 + "\n",
        "long_key": "k" * 1_000_000 + " = 1\n",
        "wrong_type": 'duration_s = "ten"\n',
    }
    for name, text in c.pick(list(bad.items()), 4):
        f = c.file(f"scenario/{name}.toml", text)
        out = c.root / f"scenario/{name}.out"
        c.add(f"scenario/{name}", ["{tool}", "simulate", str(f), "-o", str(out), "--no-progress"],
              match=f.name, absent=out)
    d = c.dir("scenario/a_directory.toml")
    c.add("scenario/directory", ["{tool}", "simulate", str(d), "-o", str(c.root / "scenario/dir.out")],
          match="a_directory.toml", absent=c.root / "scenario/dir.out")
    fifo = c.root / "scenario/fifo.toml"
    os.mkfifo(fifo)
    c.add("scenario/fifo", ["{tool}", "simulate", str(fifo), "-o", str(c.root / "scenario/fifo.out")],
          match="fifo.toml", absent=c.root / "scenario/fifo.out")
    zero = c.root / "scenario/zero.toml"
    zero.symlink_to("/dev/zero")
    c.add("scenario/dev_zero", ["{tool}", "simulate", str(zero), "-o", str(c.root / "scenario/zero.out")],
          match="zero.toml", absent=c.root / "scenario/zero.out")


def suites(c):
    bad = {
        "huge_campaign": ('name = "x"\nseeds = 10000\n[[scenario]]\nname = "s"\napplication = "attitude"\n'
                          'estimators = ["mekf"]\n[scenario.flight]\nduration_s = 1e9\n'),
        "seeds_absurd": ('name = "x"\nseeds = 1000000000\n[[scenario]]\nname = "s"\napplication = "tracking"\n'
                         'case = "outliers"\nestimators = ["KF"]\n'),
        "missing_flight": ('name = "x"\n[[scenario]]\nname = "s"\napplication = "attitude"\n'
                           'estimators = ["mekf"]\nflight = "no_such.toml"\n'),
        "garbage": "\x01\x02[[scenario]\n",
    }
    for name, text in c.pick(list(bad.items()), 2):
        f = c.file(f"suite/{name}.toml", text)
        out = c.root / f"suite/{name}.out"
        c.add(f"suite/{name}", ["{tool}", "compare", str(f), "-o", str(out), "--no-progress"], match=f.name,
              absent=out)
    good = c.file("suite/good.toml", 'name = "g"\nseeds = 1\n[[scenario]]\nname = "s"\napplication = "tracking"\n'
                  'case = "outliers"\nestimators = ["KF"]\n')
    as_file = c.file("suite/output_is_a_file", "x")
    for name, out in [("output_empty", ""), ("output_is_a_file", str(as_file)),
                      ("output_unwritable", "/proc/uavkf-out")]:
        c.add(f"suite/{name}", ["{tool}", "compare", str(good), "-o", out, "--no-progress"])


def ulog_cases(c, shared):
    wide = "wide:" + ";".join(f"uint8_t[200] f{i}" for i in range(300))
    amp = {
        # 1,000 subscriptions of one wide format in a few KB
        "subscriptions": ulog.header() + ulog.flag_bits() + ulog.fmt(wide)
        + b"".join(ulog.add_logged(i, "wide", multi_id=i % 256) for i in range(1000)),
        # rows of padding
        "padded_rows": ulog.header() + ulog.flag_bits()
        + ulog.fmt("pad:uint64_t timestamp;uint8_t[60000] _padding0") + ulog.add_logged(0, "pad")
        + b"".join(ulog.data(0, struct.pack("<Q", k) + bytes(60000)) for k in range(2)),
        # a 60 KB field name
        "long_field_name": ulog.header() + ulog.flag_bits()
        + ulog.fmt("t:uint64_t timestamp;float " + "n" * 60000) + ulog.add_logged(0, "t"),
        # formats nested ten deep, each an array of the next
        "nested": ulog.header() + ulog.flag_bits()
        + b"".join(ulog.fmt(f"n{i}:n{i + 1}[50] c") for i in range(10)) + ulog.fmt("n10:float x")
        + ulog.add_logged(0, "n0"),
        "sensor_combined": ulog.sensor_combined_log(),
        "declination_huge": ulog.sensor_combined_log().replace(
            struct.pack("<f", 2.5), struct.pack("<f", 3e38)),
    }
    for name, data in c.pick(list(amp.items()), 3):
        f = c.file(f"ulog/{name}.ulg", data)
        c.add(f"ulog/{name}", ["{tool}", "replay", str(f)], expect="any", match=f.name)
    # A file name that is not UTF-8 in the JSON output (bytes kept through surrogateescape).
    odd = c.root / os.fsdecode(b"ulog/name_\xff\xfe.ulg")
    odd.write_bytes(ulog.sensor_combined_log())
    c.add("ulog/non_utf8_name_json", ["{tool}", "replay", str(odd), "--json"], expect="ok")
    logs = sorted((shared / "px4_ulog").glob("*.ulg")) if shared else []
    for log in c.pick(logs[:2], 1):
        data = log.read_bytes()
        cuts = [17, 100, 1000, len(data) // 3, len(data) - 1]
        for cut in c.pick(cuts, 2):
            f = c.file(f"ulog/{log.stem}_cut{cut}.ulg", data[:cut])
            c.add(f"ulog/{log.stem}_cut{cut}", ["{tool}", "replay", str(f)], expect="any", match=f.name)
        for k in range(1 if c.quick else 8):
            b = bytearray(data)
            for _ in range(c.rng.randint(1, 20)):
                b[c.rng.randrange(len(b))] = c.rng.randrange(256)
            f = c.file(f"ulog/{log.stem}_flip{k}.ulg", bytes(b))
            c.add(f"ulog/{log.stem}_flip{k}", ["{tool}", "replay", str(f)], expect="any", match=f.name)


REPLAY_SET = {
    "imu_data.csv": "time_us,gyro_dt,del_ang_0,del_ang_1,del_ang_2,accel_dt,del_vel_0,del_vel_1,del_vel_2\n"
    + "".join(f"{1000000 + 4000 * k},0.004,0.0001,0,0,0.004,0,0,-0.0392\n" for k in range(500)),
    "baro_data.csv": "time_us,height\n" + "".join(f"{1000000 + 50000 * k},-58.5\n" for k in range(40)),
}


def csv_cases(c):
    def replay_set(name, files):
        d = c.dir(f"csv/{name}")
        for fname, text in {**REPLAY_SET, **files}.items():
            if text is not None:
                (d / fname).write_text(text)
        return d

    imu_head = REPLAY_SET["imu_data.csv"].split("\n", 1)[0]
    sets = {
        "valid": {},
        "long_line": {"imu_data.csv": imu_head + "\n" + "1" * 5_000_000 + "\n"},
        "plus_and_hex": {"baro_data.csv": "time_us,height\n+1000000,-0x1.8p+5\n1050000,-58.5\n"},
        "time_back": {"baro_data.csv": "time_us,height\n1000000,-58.5\n900000,-58.5\n"},
        "imu_gap": {"imu_data.csv": REPLAY_SET["imu_data.csv"] + "4296000000,0.004,0,0,0,0.004,0,0,-0.0392\n"},
        "baro_first_huge": {"baro_data.csv": "time_us,height\n1000000,3e38\n1050000,-58.5\n"},
        "baro_nan": {"baro_data.csv": "time_us,height\n1000000,nan\n1050000,-58.5\n"},
        "no_header": {"imu_data.csv": "1,2,3\n"},
    }
    for name, files in c.pick(list(sets.items()), 3):
        d = replay_set(name, files)
        c.add(f"csv/{name}", ["{tool}", "replay", str(d)], expect="any", match=name)
    d = replay_set("fifo", {"imu_data.csv": None})
    os.mkfifo(d / "imu_data.csv")
    c.add("csv/fifo", ["{tool}", "replay", str(d)], match="imu_data.csv")
    d = replay_set("dev_zero", {"imu_data.csv": None})
    (d / "imu_data.csv").symlink_to("/dev/zero")
    c.add("csv/dev_zero", ["{tool}", "replay", str(d)], match="imu_data.csv")


def hdf5_cases(c, shared):
    trials = sorted((shared / "broad").glob("*.hdf5")) if shared else []
    if not trials:
        return
    data = trials[0].read_bytes()
    variants = {"cut_half": data[: len(data) // 2], "cut_header": data[:4096]}
    for k in range(1 if c.quick else 6):
        b = bytearray(data)
        # flips inside the first 64 KB, where the superblock, object headers and extents are
        for _ in range(c.rng.randint(1, 8)):
            b[c.rng.randrange(65536)] = c.rng.randrange(256)
        variants[f"flip{k}"] = bytes(b)
    for name, blob in c.pick(list(variants.items()), 2):
        d = c.dir(f"hdf5/{name}")
        (d / "01_trial.hdf5").write_bytes(blob)
        c.add(f"hdf5/{name}", ["{tool}", "attitude-bench", "--broad", str(d)], expect="any", match="01_trial")


PYTHON_SCRIPTS = {
    # a view kept across re-assignment of the belief's covariance
    "view_after_assign": """
import numpy as np, uavkf
b = uavkf.Gaussian(np.zeros(2), np.eye(2))
v = b.cov
b.cov = np.eye(2) * 3
assert abs(v.sum() - 6.0) < 1e-12, v
""",
    # Q(dt) resizes the belief during predict
    "predict_resizes": """
import numpy as np, uavkf
b = uavkf.Gaussian(np.zeros(2), np.eye(2))
def Q(dt):
    b.cov = np.eye(5)
    return np.eye(2) * 0.1
uavkf.Kf(np.eye(2), Q).predict(b, 0.1)
""",
    # h(x) resizes the belief during update
    "update_resizes": """
import numpy as np, uavkf
b = uavkf.Gaussian(np.zeros(2), np.eye(2))
def h(x):
    b.mean = np.zeros(7)
    return x[:1]
uavkf.Ukf(lambda x, dt: x, lambda dt: np.eye(2)).update(b, h, np.zeros(1), np.eye(1))
""",
}


def python_cases(c):
    for name, text in c.pick(list(PYTHON_SCRIPTS.items()), 3):
        f = c.file(f"python/{name}.py", text)
        c.add(f"python/{name}", ["{python}", str(f)], expect="any", python=True)


def limit(gb):
    def apply():
        if gb:
            resource.setrlimit(resource.RLIMIT_AS, (int(gb * 2**30), int(gb * 2**30)))
        os.setsid()
    return apply


def run(case, args, env):
    argv = [a.replace("{tool}", args.tool).replace("{python}", args.python) for a in case.argv]
    start = time.monotonic()
    proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=limit(args.limit_gb), env=env)
    try:
        out, err = proc.communicate(timeout=args.timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        return f"hang (> {args.timeout} s)"
    err = err.decode(errors="replace")
    took = time.monotonic() - start
    if proc.returncode < 0:
        return f"killed by signal {-proc.returncode} ({took:.1f} s): {err[-300:]}"
    for bad in ("bad_alloc", "AddressSanitizer", "runtime error:", "terminate called", "Segmentation fault",
                "LeakSanitizer"):
        if bad in err:
            return f"'{bad}' in stderr: {err[-400:]}"
    if case.python:
        if proc.returncode not in (0, 1) or (proc.returncode == 1 and "Error" not in err):
            return f"exit {proc.returncode}: {err[-300:]}"
        return None
    if proc.returncode not in (0, 1):
        return f"exit {proc.returncode}: {err[-300:]}"
    if proc.returncode == 1:
        lines = [ln for ln in err.splitlines() if ln.startswith("uavkf: error: ")]
        if not lines:
            return f"exit 1 without 'uavkf: error: ': {err[-300:]}"
        if case.match and case.match not in lines[-1]:
            return f"the error does not name {case.match}: {lines[-1][:300]}"
        if len(lines[-1]) > 2000:
            return f"an error line of {len(lines[-1])} characters"
        if case.absent and case.absent.exists():
            return f"refused, but {case.absent} was written"
    elif case.expect == "error":
        return "exit 0, an error was expected"
    if case.expect == "ok" and proc.returncode != 0:
        return f"exit {proc.returncode}, a result was expected: {err[-300:]}"
    return None


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=pathlib.Path)
    parser.add_argument("--tool", required=True)
    parser.add_argument("--python", default="/usr/bin/python3")
    parser.add_argument("--pythonpath", help="where the uavkf package is (BUILD/python)")
    parser.add_argument("--shared", type=pathlib.Path, help="../shared/data (the real logs; skipped when absent)")
    parser.add_argument("--limit-gb", type=float, default=4.0, help="address-space limit; 0: none (ASan)")
    parser.add_argument("--timeout", type=float, default=60.0)
    parser.add_argument("--quick", action="store_true", help="a few cases of each kind")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    shared = args.shared if args.shared and args.shared.is_dir() else None
    if args.shared and not shared:
        print(f"corpus: {args.shared} not found: the real-log cases are skipped")
    shutil.rmtree(args.out, ignore_errors=True)
    c = Corpus(args.out.resolve(), args.quick)
    for build in (scenarios, suites, csv_cases, python_cases):
        build(c)
    ulog_cases(c, shared)
    hdf5_cases(c, shared)
    env = dict(os.environ)
    if args.pythonpath:
        env["PYTHONPATH"] = args.pythonpath + os.pathsep + env.get("PYTHONPATH", "")
    env.setdefault("ASAN_OPTIONS", "")
    # A sanitized tool: an allocation it cannot make throws std::bad_alloc (as under the
    # address-space limit of a Release tool) and 4 GB of RSS is the limit.
    env["ASAN_OPTIONS"] += ":allocator_may_return_null=1:detect_leaks=0:hard_rss_limit_mb=4096"
    failures = 0
    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        for case, verdict in zip(c.cases, pool.map(lambda k: run(k, args, env), c.cases)):
            if verdict:
                failures += 1
                print(f"FAIL {case.name}: {verdict}")
    print(f"corpus: {len(c.cases)} cases, {failures} failed (limit {args.limit_gb:g} GB, {args.timeout:g} s each)")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
