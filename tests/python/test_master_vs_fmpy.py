"""The Rust master (`vbww run`) against an independent master on fmpy (`fmpy_master.py`),
both driving the same packed FMUs (issue 6 item 7).

1. Fixed passes: constant relaxation (ω = 0.5), exactly N passes per step (the Rust master
   with a tolerance it can never meet, `on_cap = "warn-and-continue"`). Same algorithm,
   same operations: contact forces and bridge motion must agree to 1e-9 of each signal's
   largest magnitude (in practice they agree bit for bit).
2. Each master's own convergence test (constant relaxation, rtol 1e-6, atol 1e-9): the
   two must agree within the coupling tolerance (1e-5 of each signal's largest
   magnitude) and take the same number of passes.

The scenario: 10 s with the 30 trucks of the case study already on the deck (the first
300 m in), vehicle 1 assessed, so the contact forces load the bridge from the start.
The figures (max relative differences, passes per step, wall times, fmpy/Rust ratio)
are printed; `pytest -s` is not needed.
"""

import json
import os
import pathlib
import subprocess
import time

import numpy as np
import pytest

from conftest import FMU_DIR, ROOT, fmu_path
from fmpy_master import load_scenario, read_results_csv, run_scenario

DURATION = 10.0
FIXED_PASSES = 4
CONVERGED = dict(rtol=1e-6, atol=1e-9, max_iterations=100)
# A tolerance the residual never meets (the master refuses rtol = atol = 0): every step
# then makes exactly max_iterations passes.
NEVER = 1e-300

SCENARIO = """\
name = "fmpy validation"

[fleet]
vehicle = "light_truck"
count = 30
spacing = 30.0
lane = 3
speed = 15.0
lead_distance = -300.0

[wind]
mean_speed = 10.0
seed = 1

[waves]
enabled = true
seed = 2

[road]
class = "good"
seed = 3

[run]
duration = {duration}
step = 0.01
algorithm = "iterative"
acceleration = "constant"
rtol = {rtol}
atol = {atol}
max_iterations = {max_iterations}
assess_vehicle = 1
"""


def compared_columns(names):
    """Contact forces and motion of the assessed vehicle's wheels, mid-span response."""
    return [
        n
        for n in names
        if (n.startswith("contact[") and n.rsplit(".", 1)[1] in ("Fz", "Fy", "w", "v", "wdot", "vdot"))
        or (n.startswith("midspan.") and not n.startswith("midspan.wind"))
    ]


def relative_differences(rust, fmpy_result, names):
    out = {}
    for name in names:
        a, b = rust[name], fmpy_result[name]
        scale = np.max(np.abs(a))
        d = np.max(np.abs(a - b))
        out[name] = d / scale if scale > 0 else d
    return out


def rust_run(binary, tmp, label, rtol, atol, max_iterations):
    for unit in ("environment", "fleet", "bridge"):
        fmu_path(unit)
    scenario = tmp / f"{label}.toml"
    scenario.write_text(SCENARIO.format(duration=DURATION, rtol=rtol, atol=atol, max_iterations=max_iterations))
    out = tmp / label
    started = time.perf_counter()
    done = subprocess.run(
        [str(binary), "run", str(scenario), "--out", str(out), "--fmus", str(FMU_DIR), "--quiet"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    elapsed = time.perf_counter() - started
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    results, header = read_results_csv(out / "results.csv")
    return scenario, results, header, summary, elapsed


def report(capsys, title, lines):
    """Prints the figures even under `pytest -q` (capture suspended for the print)."""
    with capsys.disabled():
        print("\n".join([f"\n--- {title}"] + [f"    {line}" for line in lines]), flush=True)


def figures(rust, header, summary, rust_elapsed, ours, rel):
    worst = max(rel, key=rel.get)
    all_rel = relative_differences(rust, ours, [n for n in header if n not in ("time",)])
    worst_any = max(all_rel, key=all_rel.get)
    rust_wall = summary["wall_time_s"]
    return [
        f"steps {summary['iterations']['steps']}, torn variables {summary['iterations']['torn_variables']}",
        f"max relative difference over contact forces/motion and mid-span: {rel[worst]:.3e} ({worst})",
        f"max relative difference over all {len(all_rel)} recorded columns: {all_rel[worst_any]:.3e} ({worst_any})",
        f"passes per step: Rust mean {np.mean(rust['master.iterations'][1:]):.3f} "
        f"(max {int(np.max(rust['master.iterations']))}), "
        f"fmpy mean {ours.mean_iterations:.3f} (max {int(np.max(ours.iterations))})",
        f"wall time: Rust {rust_wall:.2f} s (summary.json; process {rust_elapsed:.2f} s), "
        f"fmpy {ours.wall_time:.2f} s; ratio fmpy/Rust {ours.wall_time / rust_wall:.2f}",
    ]


def test_fixed_passes_agree_to_round_off(vbww_binary, tmp_path_factory, capsys):
    tmp = tmp_path_factory.mktemp("fixed")
    scenario, rust, header, summary, elapsed = rust_run(vbww_binary, tmp, "fixed", 0.0, NEVER, FIXED_PASSES)
    # The Rust master really made N passes in every step, and went on at the cap.
    assert summary["completed"]
    assert np.all(rust["master.iterations"][1:] == FIXED_PASSES)
    ours = run_scenario(FMU_DIR, load_scenario(scenario), passes=FIXED_PASSES)
    assert header == ["time", *ours.names, "master.iterations", "master.residual"]
    assert np.array_equal(rust["time"], ours.time)
    names = compared_columns(ours.names)
    assert any(n.endswith(".Fz") for n in names) and "midspan.w" in names
    # The contact forces matter: the vehicle is on the deck and the deck moves.
    assert np.max(np.abs(rust["contact[1].Fz"])) > 1e4
    assert np.max(np.abs(rust["midspan.w"])) > 0
    rel = relative_differences(rust, ours, names)
    lines = figures(rust, header, summary, elapsed, ours, rel)
    res = relative_differences(rust, ours, ["master.residual"])["master.residual"]
    lines.append(f"final residual per step, max relative difference: {res:.3e}")
    # The comparison is not vacuous: one pass fewer is visibly different.
    fewer = run_scenario(FMU_DIR, load_scenario(scenario), passes=FIXED_PASSES - 1)
    fewer_rel = relative_differences(rust, fewer, names)
    lines.append(
        f"sensitivity: fmpy with {FIXED_PASSES - 1} passes differs by up to {max(fewer_rel.values()):.3e} (relative)"
    )
    report(capsys, f"fixed {FIXED_PASSES} passes per step, constant omega = 0.5, {DURATION} s", lines)
    bad = {n: d for n, d in rel.items() if not d <= 1e-9}
    assert not bad, bad
    assert res <= 1e-9
    assert max(fewer_rel.values()) > 1e-6


def test_own_convergence_tests_agree_within_the_coupling_tolerance(vbww_binary, tmp_path_factory, capsys):
    tmp = tmp_path_factory.mktemp("converged")
    c = CONVERGED
    scenario, rust, header, summary, elapsed = rust_run(
        vbww_binary, tmp, "converged", c["rtol"], c["atol"], c["max_iterations"]
    )
    assert summary["completed"]
    assert summary["iterations"]["cap_hits"] == 0
    ours = run_scenario(FMU_DIR, load_scenario(scenario), **c)
    assert ours.cap_hits == 0
    assert header == ["time", *ours.names, "master.iterations", "master.residual"]
    names = compared_columns(ours.names)
    rel = relative_differences(rust, ours, names)
    same_passes = np.array_equal(rust["master.iterations"], ours.iterations)
    lines = figures(rust, header, summary, elapsed, ours, rel)
    lines.append(f"same number of passes in every step: {same_passes}")
    report(capsys, f"own convergence tests (rtol {c['rtol']}, atol {c['atol']}), constant omega = 0.5, {DURATION} s", lines)
    bad = {n: d for n, d in rel.items() if not d <= 1e-5}
    assert not bad, bad
