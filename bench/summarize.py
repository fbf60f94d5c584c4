#!/usr/bin/python3
"""Summarise a uavkf_bench JSON run as a markdown table for the README.

Reads build/bench/results.json (as written by `make bench`, i.e. with
--benchmark_repetitions=5 --benchmark_report_aggregates_only=true
--benchmark_out_format=json) and prints the median ns/step of every benchmark, then the two
targets the project tracks (issue 20), each as measured / target:

  * KF/fixed/<size> / Baseline/handwritten_kf/<size> <= 1.25 at n4_m2 and n6_m3 (the
    baseline is ../shared/perf/hand_kf.hpp's tuned form),
  * Attitude/MEKF/9D / Attitude/Madgwick/9D <= 3, Attitude/UKF/9D / Attitude/MEKF/9D <= 2,
  * KF/dynamic/n6_m3 / KF/fixed/n6_m3 <= 2,
  * INS/gnss_update and INS/mag_heading_update <= 1 us each.

The ratios against mherb/kalman are measured by ../shared/perf/bench_side_by_side.cpp, not
here (mherb/kalman is not a dependency of the project).

Usage: /usr/bin/python3 bench/summarize.py [results.json] [--real]
Times are CPU time by default (robust when the machine is shared); --real uses wall time.
A run without repetitions (no median aggregate) falls back to the single measurement.
Standard library only.
"""
import json
import re
import sys

# (numerator, denominator, target ratio): both from the same run.
RATIO_TARGETS = [
    ("KF/fixed/n4_m2", "Baseline/handwritten_kf/n4_m2", 1.25),
    ("KF/fixed/n6_m3", "Baseline/handwritten_kf/n6_m3", 1.25),
    ("Attitude/MEKF/9D", "Attitude/Madgwick/9D", 3.0),
    ("Attitude/UKF/9D", "Attitude/MEKF/9D", 2.0),
    ("KF/dynamic/n6_m3", "KF/fixed/n6_m3", 2.0),
]
# (benchmark, target ns per step).
ABSOLUTE_TARGETS = [("INS/gnss_update", 1000.0), ("INS/mag_heading_update", 1000.0)]
TO_NS = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}


def load(path, field):
    """Returns ({name: ns_per_step}, context, used_medians), preferring the median aggregate."""
    with open(path, encoding="utf-8") as f:
        data = json.load(f)
    medians, singles = {}, {}
    for b in data.get("benchmarks", []):
        if b.get("error_occurred"):
            continue
        name = b.get("run_name", b["name"])
        ns = b[field] * TO_NS[b.get("time_unit", "ns")]
        if b.get("run_type") == "aggregate":
            if b.get("aggregate_name") == "median":
                medians[name] = ns
        else:
            singles.setdefault(name, ns)  # first repetition when not aggregated
    used_medians = bool(medians)
    for name, ns in singles.items():
        medians.setdefault(name, ns)
    return medians, data.get("context", {}), used_medians


# Row order of the table (the binary may run the benchmarks interleaved in random order).
ORDER = ["KF/fixed/n", "KF/dynamic/n", "Baseline/handwritten_kf/n", "Baseline/handwritten_kf_dynamic/",
         "KF/constant_velocity/", "KF/fixed/n6_m3/", "KF/fixed_sequential/", "KF/dynamic/n6_m3/",
         "Baseline/handwritten_kf/n6_m3/", "EKF/", "IEKF", "UKF/", "SR-UKF/", "Policy/KF/",
         "Policy/UKF/", "Attitude/", "INS/", "FDI/"]


def sort_key(name):
    # longest matching prefix decides the group; sizes sort numerically inside a group
    group = max((i for i, p in enumerate(ORDER) if name.startswith(p)),
                key=lambda i: len(ORDER[i]), default=len(ORDER))
    return (group, [int(v) for v in re.findall(r"\d+", name)], name)


def fmt(ns):
    return f"{ns:,.0f}" if ns >= 100 else f"{ns:.1f}"


def verdict(ratio, target):
    return "meets" if ratio <= target else "misses"


def main(argv):
    args = [a for a in argv[1:] if not a.startswith("--")]
    field = "real_time" if "--real" in argv else "cpu_time"
    path = args[0] if args else "build/bench/results.json"
    try:
        times, ctx, used_medians = load(path, field)
    except (OSError, ValueError, KeyError) as e:
        sys.exit(f"{path}: cannot read benchmark results ({e}); run `make bench` first")
    if not times:
        sys.exit(f"{path}: no successful benchmarks")

    kind = "CPU" if field == "cpu_time" else "wall"
    reps = "median of the repetitions" if used_medians else "single run, no repetitions"
    print(f"uavkf_bench, {ctx.get('num_cpus', '?')} x {ctx.get('mhz_per_cpu', '?')} MHz, "
          f"{ctx.get('library_build_type', '?')} libbenchmark; {kind} time, {reps}.")
    print()
    print("| benchmark | ns/step |")
    print("|---|---:|")
    for name, ns in sorted(times.items(), key=lambda kv: sort_key(kv[0])):
        print(f"| `{name}` | {fmt(ns)} |")
    print()

    print("| target | measured | target | verdict |")
    print("|---|---:|---:|---|")
    for num, den, target in RATIO_TARGETS:
        a, b = times.get(num), times.get(den)
        if a and b:
            r = a / b
            print(f"| {num} / {den} | {r:.2f}x | <= {target:g}x | {verdict(r, target)} |")
        else:
            print(f"| {num} / {den} | not run | <= {target:g}x | — |")
    for name, target in ABSOLUTE_TARGETS:
        t = times.get(name)
        cell = f"{fmt(t)} ns" if t else "not run"
        print(f"| {name} | {cell} | <= {fmt(target)} ns | {verdict(t, target) if t else '—'} |")
    # Context, no target: the dynamic and hand-written ratios at every size.
    sizes = sorted({m.group(1) for n in times if (m := re.fullmatch(r"KF/fixed/(n\d+_m\d+)", n))},
                   key=lambda s: [int(v) for v in re.findall(r"\d+", s)])
    for size in sizes:
        ours, base = times.get(f"KF/fixed/{size}"), times.get(f"Baseline/handwritten_kf/{size}")
        dyn, bdyn = times.get(f"KF/dynamic/{size}"), times.get(f"Baseline/handwritten_kf_dynamic/{size}")
        if ours and base and size not in ("n4_m2", "n6_m3"):
            print(f"| (context) KF/fixed/{size} / Baseline/handwritten_kf/{size} | {ours / base:.2f}x | | |")
        if ours and dyn and size != "n6_m3":
            print(f"| (context) KF/dynamic/{size} / KF/fixed/{size} | {dyn / ours:.2f}x | | |")
        if bdyn and base:
            print(f"| (context) Baseline/handwritten_kf_dynamic/{size} / Baseline/handwritten_kf/{size} | "
                  f"{bdyn / base:.2f}x | | |")

    # Each correction policy's cost over the standard update with the same filter, same run.
    policies = sorted(n for n in times if re.fullmatch(r"Policy/\w+/\w+", n))
    if policies:
        print()
        print("| policy | KF ns/step | x standard | UKF ns/step | x standard |")
        print("|---|---:|---:|---:|---:|")
        names = sorted({n.split("/")[2] for n in policies}, key=lambda p: (p != "standard", p))
        for p in names:
            cells = []
            for f in ("KF", "UKF"):
                t, std = times.get(f"Policy/{f}/{p}"), times.get(f"Policy/{f}/standard")
                cells += [fmt(t), f"{t / std:.2f}x"] if t and std else ["—", "—"]
            print(f"| {p} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main(sys.argv)
