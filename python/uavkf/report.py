"""The HTML report of a comparison campaign (``uavkf compare`` / ``uavkf demo``) or of one
identification (``uavkf identify CONFIG -o DIR``).

    python3 -m uavkf.report DIR [-o FILE]

Reads DIR/results.json and the traces in DIR/traces/ and writes one self-contained HTML file
(the plots are PNGs inlined as data URIs): per scenario the comparison table, the estimate
against the truth, the errors with their ±3σ bounds, and NEES / NIS per step against the
per-step 95% chi-square interval; for an identification scenario, each parameter's
convergence (estimate ± 2σ against time, the truth dashed) instead of the estimates and
errors; for a control scenario, the reference with each row's true and estimated path (north
against east) and the tracking and estimate errors over time. A DIR with identification.json
and no results.json gets the convergence page of that one identification. The plots are drawn by matplotlib (Agg backend).
"""
import argparse
import base64
import html
import io
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

# Consistency verdicts, the rules `uavkf compare` prints them by (apps/uavkf/compare_command.cpp).
CONSISTENT_INSIDE = 0.85
OVERCONFIDENT = 1.5


def _array(values):
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def _png(fig):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _img(data, alt):
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'


def load_traces(results_dir, scenario):
    """{estimator name: trace dict} for the estimators of a scenario that have a trace."""
    traces = {}
    for e in scenario["estimators"]:
        path = os.path.join(results_dir, "traces", scenario["slug"], e["slug"] + ".json")
        if os.path.exists(path):
            with open(path, encoding="utf-8") as f:
                traces[e["name"]] = json.load(f)
    return traces


def _wrap_degrees(e, component):
    # Yaw errors wrap at ±180°.
    return (e + 180.0) % 360.0 - 180.0 if component.startswith("yaw") else e


def estimate_figure(scenario, traces):
    names = list(traces)
    components = traces[names[0]]["components"]
    fig, axes = plt.subplots(len(components), 1, figsize=(9, 2.2 * len(components)), sharex=True, squeeze=False)
    for c, label in enumerate(components):
        ax = axes[c][0]
        first = traces[names[0]]
        ax.plot(_array(first["t_s"]), _array(first["truth"][c]), color="black", lw=2.0, label="truth")
        for name in names:
            t = traces[name]
            ax.plot(_array(t["t_s"]), _array(t["estimate"][c]), lw=0.9, label=name)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[-1][0].set_xlabel("time (s)")
    axes[0][0].legend(fontsize=7, ncol=4, loc="best", framealpha=0.8)
    fig.suptitle(f"{scenario['name']}: estimate against truth (seed 1)", y=1.02 + 0.04 * (len(names) > 8))
    return _png(fig)


def error_figure(scenario, traces):
    names = list(traces)
    components = traces[names[0]]["components"]
    fig, axes = plt.subplots(len(components), 1, figsize=(9, 2.2 * len(components)), sharex=True, squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for c, label in enumerate(components):
        ax = axes[c][0]
        for i, name in enumerate(names):
            t = traces[name]
            time = _array(t["t_s"])
            err = _wrap_degrees(_array(t["estimate"][c]) - _array(t["truth"][c]), label)
            color = colors[i % len(colors)]
            ax.plot(time, err, color=color, lw=0.9, label=name)
            sigma = _array(t["sigma"][c])
            if np.isfinite(sigma).any():
                ax.plot(time, 3 * sigma, color=color, lw=0.6, ls="--")
                ax.plot(time, -3 * sigma, color=color, lw=0.6, ls="--")
        ax.set_ylabel("error, " + label)
        ax.grid(alpha=0.3)
    axes[-1][0].set_xlabel("time (s)")
    axes[0][0].legend(fontsize=7, ncol=4, loc="best", framealpha=0.8)
    fig.suptitle(f"{scenario['name']}: errors with ±3σ (dashed)", y=1.02 + 0.04 * (len(names) > 8))
    return _png(fig)


def consistency_figure(scenario, traces):
    """NEES (and NIS where the estimators report it) per step, log scale, with the per-step
    95% chi-square interval; None when no estimator has either."""
    series = [("NEES", "nees", scenario["nees_dof"], scenario["nees_step_interval"]),
              ("NIS", "nis", scenario["nis_dof"], scenario["nis_step_interval"])]
    shown = [s for s in series if any(np.isfinite(_array(t[s[1]])).any() for t in traces.values())]
    if not shown:
        return None
    fig, axes = plt.subplots(len(shown), 1, figsize=(9, 2.6 * len(shown)), sharex=True, squeeze=False)
    for row, (title, key, dof, interval) in enumerate(shown):
        ax = axes[row][0]
        for name, t in traces.items():
            v = _array(t[key])
            if np.isfinite(v).any():
                ax.semilogy(_array(t["t_s"]), np.clip(v, 1e-4, None), lw=0.8, label=name)
        lo, hi = interval
        ax.axhline(lo, color="black", ls="--", lw=1.0)
        ax.axhline(hi, color="black", ls="--", lw=1.0, label="95% interval")
        ax.axhline(dof, color="black", lw=0.6, alpha=0.5)
        ax.set_ylabel(f"{title} (dof {dof})")
        ax.grid(alpha=0.3, which="both")
    axes[-1][0].set_xlabel("time (s)")
    axes[0][0].legend(fontsize=7, ncol=4, loc="best", framealpha=0.8)
    fig.suptitle(f"{scenario['name']}: consistency per step (seed 1)", y=1.04)
    return _png(fig)


def convergence_figure(title, components, runs, truths):
    """One panel per parameter: each run's estimate with its ±2σ band against time, the truth
    dashed. runs: {name: (t, estimates[component][step], sigmas[component][step])};
    truths: one value (or None) per component."""
    runs = {name: run for name, run in runs.items() if len(run[0])}  # a batch fit has no history
    fig, axes = plt.subplots(len(components), 1, figsize=(9, 1.9 * len(components)), sharex=True, squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for c, label in enumerate(components):
        ax = axes[c][0]
        for i, (name, (t, est, sig)) in enumerate(runs.items()):
            color = colors[i % len(colors)]
            time, x, s = _array(t), _array(est[c]), _array(sig[c])
            ax.plot(time, x, color=color, lw=1.0, label=name)
            if np.isfinite(s).any():
                ax.fill_between(time, x - 2 * s, x + 2 * s, color=color, alpha=0.15, lw=0)
        if truths[c] is not None:
            ax.axhline(truths[c], color="black", ls="--", lw=1.2, label="truth")
        # The band of a diffuse prior would flatten the converged part: show the estimates' range.
        values = np.concatenate([_array(est[c]) for _, est, _ in runs.values()]
                                + [np.array([truths[c]], dtype=float) if truths[c] is not None else np.array([])])
        values = values[np.isfinite(values)]
        if values.size:
            lo, hi = np.percentile(values, [2, 100])
            pad = 0.25 * (hi - lo) if hi > lo else 0.1 * abs(hi) + 1e-12
            ax.set_ylim(lo - pad, hi + pad)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1][0].set_xlabel("time (s)")
    axes[0][0].legend(fontsize=7, ncol=5, loc="best", framealpha=0.8)
    fig.tight_layout()
    fig.suptitle(title, y=1.01)
    return _png(fig)


def trace_convergence_figure(scenario, traces):
    # A batch fit's trace has no history: the truths come from one that has.
    first = next((t for t in traces.values() if len(t["t_s"])), next(iter(traces.values())))
    truths = [_array(v)[0] if len(v) else None for v in first["truth"]]
    runs = {name: (t["t_s"], t["estimate"], t["sigma"]) for name, t in traces.items()}
    return convergence_figure(f"{scenario['name']}: parameter convergence, estimate ± 2σ (seed 1)",
                              first["components"], runs, truths)


def _has_estimate(trace):
    """Whether a control row's fed position differs from the truth (not a truth-fed row)."""
    diff = [np.abs(_array(e) - _array(t)) for e, t in zip(trace["estimate"], trace["truth"])]
    return any(np.nanmax(d, initial=0.0) > 1e-9 for d in diff)


def control_path_figure(scenario, traces):
    """A closed-loop scenario's paths, north against east: the reference (dashed black) and
    per row the true path (solid) and the fed, estimated one (dotted, same colour; none for a
    row fed the truth)."""
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, ax = plt.subplots(figsize=(8, 7))
    first = next(iter(traces.values()))
    ax.plot(_array(first["reference"][1]), _array(first["reference"][0]), color="black", ls="--", lw=1.6,
            label="reference")
    for i, (name, t) in enumerate(traces.items()):
        color = colors[i % len(colors)]
        ax.plot(_array(t["truth"][1]), _array(t["truth"][0]), color=color, lw=1.0, label=f"{name}: truth")
        if _has_estimate(t):
            ax.plot(_array(t["estimate"][1]), _array(t["estimate"][0]), color=color, lw=0.8, ls=":",
                    label=f"{name}: estimate")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="best", framealpha=0.8)
    fig.suptitle(f"{scenario['name']}: reference, true and estimated path (seed 1)")
    return _png(fig)


def control_error_figure(scenario, traces):
    """Per row over time: the tracking error |p_true − p_ref| and the estimate's error
    |p_fed − p_true| fed to the controller."""
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, axes = plt.subplots(2, 1, figsize=(9, 5.2), sharex=True)
    for i, (name, t) in enumerate(traces.items()):
        color = colors[i % len(colors)]
        time = _array(t["t_s"])
        truth, est, ref = ([_array(c) for c in t[k]] for k in ("truth", "estimate", "reference"))
        axes[0].plot(time, np.sqrt(sum((a - b) ** 2 for a, b in zip(truth, ref))), color=color, lw=0.9,
                     label=name)
        if _has_estimate(t):
            axes[1].plot(time, np.sqrt(sum((a - b) ** 2 for a, b in zip(est, truth))), color=color, lw=0.9,
                         label=name)
    axes[0].set_ylabel("tracking error (m)")
    axes[1].set_ylabel("estimate error (m)")
    axes[1].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=3, loc="best", framealpha=0.8)
    fig.suptitle(f"{scenario['name']}: tracking error and the fed estimate's error (seed 1)")
    return _png(fig)


FDI_FIGURES = [("detection_delay_s", "delay (s)"), ("false_alarms_per_hour", "false alarms / h"),
               ("missed_detection_rate", "missed"), ("isolation_accuracy", "isolated")]


def roc_figure(scenario):
    """Detection probability against the measured false-alarm rate, one curve per test, its
    points the thresholds' design rates; None without ROC points."""
    # The design rates are the keys' suffixes (apps/uavkf/fdi_cases.hpp), in increasing order.
    rates = sorted({k[len("roc_design_"):] for e in scenario["estimators"] for k in e.get("extra", {})
                    if k.startswith("roc_design_")}, key=float)
    fig, ax = plt.subplots(figsize=(7, 4))
    drawn = False
    for e in scenario["estimators"]:
        x = e.get("extra", {})
        fa = _array([x.get("roc_false_alarms_" + r) for r in rates])
        pd = _array([x.get("roc_detection_" + r) for r in rates])
        ok = np.isfinite(fa) & np.isfinite(pd)
        if not ok.any():
            continue
        drawn = True
        ax.plot(np.maximum(fa[ok], 0.05), pd[ok], marker="o", lw=1.2, label=e["name"])
    if not drawn:
        plt.close(fig)
        return None
    ax.set_xscale("log")
    ax.set_xlabel("false alarms per flight hour, every channel (measured; 0 drawn at 0.05)")
    ax.set_ylabel("detection probability")
    ax.set_ylim(-0.05, 1.05)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.suptitle(f"{scenario['name']}: ROC, thresholds at {', '.join(rates)} false alarms / h")
    return _png(fig)


def fdi_table(scenario):
    head = "<tr><th>test</th>" + "".join(f"<th>{label}</th>" for _, label in FDI_FIGURES) + "</tr>"
    rows = []
    for e in scenario["estimators"]:
        x = e.get("extra", {})
        rows.append(f"<tr><td>{html.escape(e['name'])}</td>"
                    + "".join(f"<td>{_cell(x.get(key))}</td>" for key, _ in FDI_FIGURES) + "</tr>")
    return f"<table>{head}{''.join(rows)}</table>"


def rmse_figure(scenario):
    est = [e for e in scenario["estimators"] if e["rmse"] is not None]
    if not est:
        return None
    fig, ax = plt.subplots(figsize=(9, 0.35 * len(est) + 1.0))
    names = [e["name"] for e in est]
    ax.barh(names, [e["rmse"] for e in est], color="#4c72b0")
    ax.invert_yaxis()
    ax.set_xlabel(scenario["rmse_label"])
    ax.grid(alpha=0.3, axis="x")
    fig.suptitle(f"{scenario['name']}: accuracy over {est[0]['seeds']} seeds")
    return _png(fig)


def _cell(v, digits=3):
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{digits}g}"


def _ns(v):
    return "n/a" if v is None else f"{v:,.0f}"


def verdict(e, dof):
    if e.get("covariance_failures", 0) > 0:
        return "diverged"
    if e["nees"] is None:
        return "no covariance"
    ratio = e["nees"] / dof
    if ratio > OVERCONFIDENT:
        return "overconfident"
    if ratio < 1.0 / OVERCONFIDENT:
        return "pessimistic"
    return "consistent" if (e["nees_inside"] or 0.0) >= CONSISTENT_INSIDE else "inconsistent"


def table(scenario):
    n, m = scenario["nees_dof"], scenario["nis_dof"]
    head = ("<tr><th>estimator</th><th>family</th><th>RMSE</th>"
            f"<th>NEES/{n}</th><th>in 95%</th><th>NIS/{m}</th><th>ns/step</th><th>rejected</th>"
            "<th>consistency</th></tr>")
    best = min((e["rmse"] for e in scenario["estimators"] if e["rmse"] is not None), default=None)
    rows = []
    for e in scenario["estimators"]:
        cls = ' class="best"' if e["rmse"] is not None and e["rmse"] == best else ""
        inside = "n/a" if e["nees_inside"] is None else f"{100 * e['nees_inside']:.0f}%"
        nees = None if e["nees"] is None else e["nees"] / n
        nis = None if e["nis"] is None else e["nis"] / m
        rows.append(f"<tr{cls}><td>{html.escape(e['name'])}</td><td>{html.escape(e['family'])}</td>"
                    f"<td>{_cell(e['rmse'])}</td><td>{_cell(nees)}</td><td>{inside}</td><td>{_cell(nis)}</td>"
                    f"<td>{_ns(e['ns_per_step'])}</td><td>{e['rejected']}</td><td>{verdict(e, n)}</td></tr>")
    return f"<table>{head}{''.join(rows)}</table>"


PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ font-family: sans-serif; max-width: 1000px; margin: 2em auto; color: #222; }}
table {{ border-collapse: collapse; margin: 0.5em 0 1em; font-size: 0.9em; }}
th, td {{ border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: right; }}
th:first-child, td:first-child, td:nth-child(2) {{ text-align: left; }}
tr.best td {{ background: #e6f2e6; }}
img {{ max-width: 100%; display: block; margin: 0.5em 0; }}
.meta {{ color: #666; font-size: 0.9em; }}
</style></head>
<body data-images="pending">
<h1>{title}</h1>
<p class="meta">{meta}</p>
{toc}
{sections}
<script>
// How many of the page's images decoded (the report test reads this attribute).
window.addEventListener("load", function () {{
  var images = document.images, ok = 0;
  for (var i = 0; i < images.length; ++i) if (images[i].complete && images[i].naturalWidth > 0) ++ok;
  document.body.setAttribute("data-images", ok + "/" + images.length);
}});
</script>
</body></html>
"""


def _data_source(scenario):
    if scenario["case"]:
        return f'; case: {html.escape(scenario["case"])}'
    if scenario.get("identification_config"):
        return f'; config: {html.escape(scenario["identification_config"])}'
    return f'; flight: {html.escape(scenario["flight"])}'


def write_identification_report(results_dir, output=None):
    """The page of one identification (DIR/identification.json of ``uavkf identify -o DIR``):
    the parameter table and the convergence plot. Returns its path."""
    with open(os.path.join(results_dir, "identification.json"), encoding="utf-8") as f:
        ident = json.load(f)
    output = output or os.path.join(results_dir, "report.html")
    params, history = ident["parameters"], ident["history"]
    names = history["parameters"]
    rows = []
    for name in names:
        p = params[name]
        truth = p["truth"]
        error = "n/a" if truth is None else f"{100 * (p['estimate'] / truth - 1):+.2f}%"
        z = "n/a" if truth is None or not p["sigma"] else f"{(p['estimate'] - truth) / p['sigma']:+.2f}"
        rows.append(f"<tr><td>{html.escape(name)}</td><td>{_cell(p['estimate'], 5)}</td><td>{_cell(p['sigma'])}</td>"
                    f"<td>{_cell(truth, 5)}</td><td>{error}</td><td>{z}</td></tr>")
    head = "<tr><th>parameter</th><th>estimate</th><th>σ</th><th>truth</th><th>error</th><th>error/σ</th></tr>"
    estimates = [list(col) for col in zip(*history["estimate"])] if history["estimate"] else [[] for _ in names]
    sigmas = [list(col) for col in zip(*history["sigma"])] if history["sigma"] else [[] for _ in names]
    sections = [f"<table>{head}{''.join(rows)}</table>"]
    if history["t_s"]:
        figure = convergence_figure(f"{ident['model']} by {ident['method']}: parameter convergence, estimate ± 2σ",
                                    names, {ident["method"]: (history["t_s"], estimates, sigmas)},
                                    [params[n]["truth"] for n in names])
        sections.append(_img(figure, "parameter convergence"))
    meta = (f"<code>uavkf identify</code> of {html.escape(ident['source'])} (seed {ident['seed']}): "
            f"{ident['samples']} samples, {ident['skipped']} refused, {ident['cost_s']:.3f} s of estimation.")
    page = PAGE.format(title=f"uavkf identification: {html.escape(ident['model'])} by {html.escape(ident['method'])}",
                       meta=meta, toc="", sections="\n".join(sections))
    with open(output, "w", encoding="utf-8") as f:
        f.write(page)
    return output


def write_report(results_dir, output=None):
    """Writes the report and returns its path."""
    if (not os.path.exists(os.path.join(results_dir, "results.json"))
            and os.path.exists(os.path.join(results_dir, "identification.json"))):
        return write_identification_report(results_dir, output)
    with open(os.path.join(results_dir, "results.json"), encoding="utf-8") as f:
        results = json.load(f)
    output = output or os.path.join(results_dir, "report.html")
    sections, toc = [], []
    for i, s in enumerate(results["scenarios"]):
        anchor = f"s{i}"
        toc.append(f'<li><a href="#{anchor}">{html.escape(s["name"])}</a> ({s["application"]}, {s["condition"]})</li>')
        parts = [f'<h2 id="{anchor}">{html.escape(s["name"])}</h2>',
                 f'<p class="meta">{html.escape(s["application_description"])}; condition: {s["condition"]}'
                 + _data_source(s)
                 + f'. RMSE: {html.escape(s["rmse_label"])}.</p>',
                 table(s)]
        if s["application"] == "fdi":
            parts.append(fdi_table(s))
            roc = roc_figure(s)
            if roc:
                parts.append(_img(roc, s["name"] + " ROC"))
        bars = rmse_figure(s)
        if bars:
            parts.append(_img(bars, s["name"] + " accuracy"))
        traces = load_traces(results_dir, s)
        if traces and s["application"] == "identification":
            parts.append(_img(trace_convergence_figure(s, traces), s["name"] + " convergence"))
        elif traces and s["application"] == "control":
            traces = {name: t for name, t in traces.items() if t.get("reference")}
            if traces:
                parts.append(_img(control_path_figure(s, traces), s["name"] + " paths"))
                parts.append(_img(control_error_figure(s, traces), s["name"] + " tracking errors"))
        elif traces:
            parts.append(_img(estimate_figure(s, traces), s["name"] + " estimates"))
            parts.append(_img(error_figure(s, traces), s["name"] + " errors"))
            nees = consistency_figure(s, traces)
            if nees:
                parts.append(_img(nees, s["name"] + " consistency"))
        sections.append("\n".join(parts))
    meta = (f"Suite '{html.escape(results['suite'])}'. Made by <code>uavkf compare</code> (or <code>uavkf demo</code>);"
            " NEES/n and NIS/m are means over the dimensions (1 if consistent); 'in 95%': steps whose NEES lies"
            " inside the per-step 95% chi-square interval (95% if consistent). ns/step: wall time while the"
            " campaign ran on all its threads (for clean figures: <code>make bench</code>).")
    page = PAGE.format(title=f"uavkf comparison: {html.escape(results['suite'])}", meta=meta,
                       toc="<h2>Contents</h2><ul>" + "".join(toc) + "</ul>",
                       sections="\n".join(sections))
    with open(output, "w", encoding="utf-8") as f:
        f.write(page)
    return output


def markdown(results_dir):
    """The comparison tables as Markdown (the README's results section is this output)."""
    with open(os.path.join(results_dir, "results.json"), encoding="utf-8") as f:
        results = json.load(f)
    lines = []
    for s in results["scenarios"]:
        n, m = s["nees_dof"], s["nis_dof"]
        where = (f"case `{s['case']}`" if s["case"]
                 else f"config `{os.path.basename(s['identification_config'])}`" if s.get("identification_config")
                 else f"flight `{os.path.basename(s['flight'])}`")
        lines += ["", f"**{s['name']}** ({s['application']}, {s['condition']}, {where}; "
                  f"{s['rmse_label']}, {s['estimators'][0]['seeds']} seeds)", "",
                  f"| estimator | family | RMSE | NEES/{n} | in 95% | NIS/{m} | ns/step | consistency |",
                  "|---|---|---:|---:|---:|---:|---:|---|"]
        for e in s["estimators"]:
            inside = "n/a" if e["nees_inside"] is None else f"{100 * e['nees_inside']:.0f}%"
            nees = None if e["nees"] is None else e["nees"] / n
            nis = None if e["nis"] is None else e["nis"] / m
            lines.append(f"| {e['name']} | {e['family']} | {_cell(e['rmse'])} | {_cell(nees)} | {inside} | "
                         f"{_cell(nis)} | {_ns(e['ns_per_step'])} | {verdict(e, n)} |")
    return "\n".join(lines).lstrip("\n") + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python3 -m uavkf.report", description=__doc__.splitlines()[0])
    parser.add_argument("results_dir", help="the folder `uavkf compare` (or `uavkf identify -o`) wrote")
    parser.add_argument("-o", "--output", help="the HTML file (default: DIR/report.html)")
    parser.add_argument("--markdown", action="store_true", help="print the tables as Markdown instead")
    args = parser.parse_args(argv)
    try:
        if args.markdown:
            sys.stdout.write(markdown(args.results_dir))
            return 0
        path = write_report(args.results_dir, args.output)
    except (OSError, KeyError, ValueError) as e:
        print(f"uavkf.report: {args.results_dir}: {e}", file=sys.stderr)
        return 1
    print(f"report written to {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
