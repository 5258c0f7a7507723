"""The SSP archive `vbww run` writes is valid SSP 1.0 (fmpy validates it against the
standard's schema) and runs in fmpy's own SSP master (fixed-step Jacobi, no rollback:
the units run loosely coupled, stably, at the default step), in a container that
fmu-manipulation-toolbox builds from it, and in libcosim (issue 11 item 5)."""

import math
import os
import pathlib
import subprocess
import sys

import numpy as np
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import read_ssd

from test_master_c_api import ROOT, vbww

SCENARIO = """
name = "ssp"
[fleet]
vehicle = "light_truck"
count = 30
spacing = 30.0
lane = 3
speed = 15.0
lead_distance = -300.0
[run]
duration = 1.0
assess_vehicle = 1
"""


def test_written_ssp_validates_and_runs_in_fmpy(tmp_path):
    fmus = pathlib.Path(os.environ.get("VBWW_FMU_DIR", ROOT / "fmus"))
    (tmp_path / "s.toml").write_text(SCENARIO)
    out = tmp_path / "out"
    subprocess.run([str(vbww()), "run", str(tmp_path / "s.toml"), "--out", str(out), "--quiet", "--fmus", str(fmus)], check=True)
    ssd = read_ssd(str(out / "system.ssp"), validate=True)
    assert [e.name for e in ssd.system.elements] == ["environment", "fleet", "bridge"]
    assert len(ssd.system.connections) > 1000
    result = simulate_ssp(str(out / "system.ssp"), stop_time=1.0, step_size=0.01)
    assert len(result) == 100
    fz = result["bridge.contact[1].Fz"]
    assert np.all(np.isfinite(fz))
    # A light truck's front wheel carries about a quarter of its weight (PHYSICS.md 2.1).
    assert 15e3 < -fz[-1] < 30e3
    # fmpy's SSP master ignores parameter bindings (FMI-NOTES.md), so the fleet starts at its
    # packed default, 150 m before the bridge: the wheels are still on the approach ...
    assert np.all(result["bridge.contact[1].w"] == 0.0)
    # ... while the wind already moves the deck, through the environment-bridge connections.
    w = result["bridge.deck[42].w"]
    assert np.all(np.isfinite(w)) and np.max(np.abs(w)) > 0.0


# --- other SSP tools (issue 11 item 5) ---------------------------------------------------

# The paper case for 10 s from a static start (no spin-up: a container cannot spin up), with
# the master's Jacobi coupling, which is what a container's parallel mode does. Vehicle 15
# is 570 m before the deck, the first one 150 m: the packed fleet's default start, so the
# container, which applies no parameter bindings, drives the same fleet.
CONTAINER_CASE = """
name = "container"
[fleet]
vehicle = "light_truck"
count = 30
spacing = 30.0
lane = 3
speed = 15.0
lead_distance = 150.0
[wind]
mean_speed = 10.0
[run]
duration = 10.0
algorithm = "jacobi"
spin_up = 0.0
assess_vehicle = 15
"""


def vbww_run(tmp_path, scenario, *extra):
    fmus = pathlib.Path(os.environ.get("VBWW_FMU_DIR", ROOT / "fmus"))
    (tmp_path / "s.toml").write_text(scenario)
    out = tmp_path / "out"
    subprocess.run([str(vbww()), "run", str(tmp_path / "s.toml"), "--out", str(out), "--quiet", "--fmus", str(fmus), *extra],
                   check=True, capture_output=True)
    return out


def in_own_process(code: str, out: pathlib.Path) -> np.ndarray:
    """Runs `code` (which writes the array `result` to `out`/result.npy) in a fresh Python:
    a container loads the three unit libraries again, and a third-party importer that crashes
    on that must not take the test session with it."""
    script = out / "third_party.py"
    script.write_text("import numpy as np\n" + code + "\nnp.save(OUT / 'result.npy', result)\n")
    run = subprocess.run([sys.executable, "-c", f"import pathlib; OUT = pathlib.Path({str(out)!r}); "
                          f"exec(open({str(script)!r}).read())"], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, f"exit {run.returncode}: {run.stdout[-2000:]}{run.stderr[-4000:]}"
    return np.load(out / "result.npy")


def test_container_built_from_the_ssp_agrees_with_vbww(tmp_path):
    from fmpy import read_model_description
    from fmu_manipulation_toolbox.assembly import Assembly

    out = vbww_run(tmp_path, CONTAINER_CASE)
    # No step size given: the container takes it from the SSD's default experiment.
    assembly = Assembly("system.ssp", fmu_directory=out)
    assembly.make_fmu()
    container = out / "system.fmu"
    outputs = [v.name for v in read_model_description(str(container)).modelVariables if v.causality == "output"]
    # The recorded variables are the system's outputs.
    assert "midspan.w" in outputs and "vehicle[15].a_vs" in outputs, outputs[:10]
    theirs = in_own_process(
        "from fmpy import simulate_fmu\n"
        f"r = simulate_fmu({str(container)!r}, start_time=0.0, stop_time=10.0, step_size=0.01, "
        "output_interval=0.01, output=['midspan.w'])\n"
        "result = np.asarray(r['midspan.w'])", out)
    ours = np.genfromtxt(out / "results.csv", delimiter=",", names=True, deletechars="")["midspan.w"]
    assert len(ours) == len(theirs) == 1001
    span = ours.max() - ours.min()
    start = abs(ours[0] - theirs[0]) / span
    worst = np.max(np.abs(ours - theirs)) / span
    deflection = abs(ours[0])
    of_deflection = abs(ours[0] - theirs[0]) / deflection
    print(f"\ncontainer vs vbww run, midspan.w over 10 s: range {span:.4e} m; difference at t = 0 "
          f"{start:.2e} of it, at most {worst:.2e}; {of_deflection:.2e} of the deflection at t = 0 "
          f"({deflection:.4e} m)")
    # The container initialises each unit once, in order, without the values its inputs get
    # from the loop: the environment's loads at t = 0 miss the self-excited load on the deck's
    # deflection at t = 0, which vbww's exchange iterates to (the next test shows that this is
    # all: without self-excited forces both start alike). That load is the aerodynamic
    # stiffness times the deflection, so the start differs by a fraction of the deflection
    # that grows with U²: measured 0.71 % at U = 10 m/s (seed 1; 5.2e-5 m of 7.4e-3 m). It
    # was bounded by the 10 s record's range before (2e-3 of it), which depends on the seed's
    # turbulence, not on this mechanism: the wind field's change of 2026-12-22 (smooth in U)
    # gave the same seed another realisation, a smaller range, and 2.8e-3 of it.
    assert of_deflection < 1e-2
    # From there on the container steps as the master does: the difference is the start's,
    # decaying, and no more.
    assert worst <= start * 1.05 + 1e-4, (start, worst)


def test_the_start_differs_only_by_the_self_excited_load_on_the_static_deflection(tmp_path):
    # Without self-excited forces the environment's loads do not depend on the motion, the
    # exchange's fixed point is one pass, and the container (which keeps self-excited forces
    # on: it applies no bindings, but the deck is at rest in its single pass) starts exactly
    # where vbww does.
    from fmu_manipulation_toolbox.assembly import Assembly

    out = vbww_run(tmp_path, CONTAINER_CASE.replace("mean_speed = 10.0", "mean_speed = 10.0\nself_excited = false"))
    Assembly("system.ssp", fmu_directory=out).make_fmu()
    theirs = in_own_process(
        "from fmpy import simulate_fmu\n"
        f"r = simulate_fmu({str(out / 'system.fmu')!r}, start_time=0.0, stop_time=0.02, step_size=0.01, "
        "output_interval=0.01, output=['midspan.w'])\n"
        "result = np.asarray(r['midspan.w'])", out)
    ours = np.genfromtxt(out / "results.csv", delimiter=",", names=True, deletechars="")["midspan.w"]
    assert ours[0] == theirs[0]


def test_libcosim_loads_the_system_without_a_step_size_and_runs_it(tmp_path):
    out = vbww_run(tmp_path, CONTAINER_CASE.replace("duration = 10.0", "duration = 1.0"))
    # libcosim requires both ends of every connection to be components: it reads the system
    # without the boundary connections that expose the recorded outputs.
    w, time_ns, slaves = in_own_process(
        "from libcosimpy.CosimExecution import CosimExecution\n"
        "from libcosimpy.CosimObserver import CosimObserver\n"
        f"execution = CosimExecution.from_ssp_file(ssp_path={str(out / 'libcosim.ssd')!r})\n"
        "observer = CosimObserver.create_last_value()\n"
        "execution.add_observer(observer=observer)\n"
        "assert execution.simulate_until(target_time=int(1e9))\n"
        "slaves = {s.name.decode(): s.index for s in execution.slave_infos()}\n"
        "refs = {v.name.decode(): v.reference for v in execution.slave_variables(slaves['bridge'])}\n"
        "w = observer.last_real_values(slave_index=slaves['bridge'], variable_references=[refs['midspan.w']])[0]\n"
        "result = np.array([w, execution.status().current_time, execution.num_slaves()], dtype=float)", out)
    assert slaves == 3 and time_ns == 1e9
    ours = np.genfromtxt(out / "results.csv", delimiter=",", names=True, deletechars="")["midspan.w"]
    # libcosim's fixed-step algorithm steps every unit with the others' values at t (Jacobi),
    # its 0.01 s step came from the SSD's default experiment, and its initialisation passes
    # values along the connections in Initialization Mode as vbww's exchange does (measured:
    # 4e-6 of the value apart after 1 s; its exchange stops at its own tolerance).
    print(f"\nlibcosim vs vbww run at 1 s: midspan.w {w:.6e} vs {ours[-1]:.6e} m")
    assert math.isfinite(w) and abs(w - ours[-1]) < 1e-4 * abs(ours[-1])
