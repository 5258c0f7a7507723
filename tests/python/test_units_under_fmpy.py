"""Each unit on its own with prescribed inputs, run twice: by fmpy (its FMU2Slave, a loop
written here) and by the Rust import layer (`vbww simulate`). Same seeds, same inputs, the
same calls in the same order: the outputs must agree bit for bit (issue 3: the environment
with prescribed bridge motion; issue 5: the fleet with prescribed deck motion and wind;
and the bridge with prescribed wheel and wind loads).

Time convention (INTERFACE.md): the inputs set before doStep(t_k, h) are the values at
t_{k+1}; both loops follow it, and the CSV row at t_0 is set before initialisation.
"""

import subprocess

import numpy as np
import pytest

from conftest import LoggedSlave

STEP = 0.01
STOP = 2.0
TIMES = np.arange(round(STOP / STEP) + 1) * STEP


MOTION_AMPLITUDE = {"v": 0.05, "w": 0.1, "rx": 0.002}


def motion_field(field):
    """`vdot` -> ("v", 1), `vddot` -> ("v", 2), `rx` -> ("rx", 0); None for other fields."""
    for root in MOTION_AMPLITUDE:
        for derivatives, suffix in enumerate(("", "dot", "ddot")):
            if field == root + suffix:
                return root, derivatives
    return None


def prescribed(names, times):
    """Smooth, distinct signals per input: a sinusoid whose frequency and phase depend on
    the variable; a rate (`.vdot`, `.vddot`) is the derivative of its displacement's
    sinusoid, so the prescribed motion is consistent."""
    columns = {}
    signal_of = {}  # (point, displacement) -> index of its sinusoid
    for n, name in enumerate(names):
        point, _, field = name.rpartition(".")
        motion = motion_field(field)
        key = (point, motion[0]) if motion else (point, field)
        m = signal_of.setdefault(key, len(signal_of))
        omega = 0.8 + 0.05 * (m % 17)
        phase = 0.3 * m
        if motion:
            root, d = motion
            signal = MOTION_AMPLITUDE[root] * omega**d * np.sin(omega * times + phase + d * np.pi / 2)
        elif field == "x":
            signal = 200.0 + 7.5 * m + 15.0 * times  # wheels moving along the deck
        elif field == "y":
            signal = np.full_like(times, 8.0 + 4.0 * (m % 2))
        elif field == "Fz":
            signal = -20e3 * (1.0 + 0.1 * np.sin(omega * times + phase))
        elif field == "Fy":
            signal = 1e3 * np.sin(omega * times + phase)
        elif field == "Mx":
            signal = 5e4 * np.sin(omega * times + phase)
        elif field == "windU":
            signal = 12.0 + np.sin(omega * times + phase)
        elif field == "windW":
            signal = 0.5 * np.sin(omega * times + phase)
        else:
            signal = np.sin(omega * times + phase)
        columns[name] = signal
    return columns


def write_csv(path, columns):
    names = list(columns)
    with open(path, "w") as f:
        f.write("time," + ",".join(names) + "\n")
        for k, t in enumerate(TIMES):
            f.write(repr(float(t)) + "," + ",".join(repr(float(columns[n][k])) for n in names) + "\n")


def fmpy_run(unit, columns, parameters):
    s = LoggedSlave(unit, logging_on=False)
    try:
        md = s.md
        outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
        out_vr = [s.vr[n] for n in outputs]
        in_names = list(columns)
        in_vr = [s.vr[n] for n in in_names]
        rows = np.array([columns[n] for n in in_names]).T  # (time, input)
        slave = s.slave
        slave.setupExperiment(startTime=0.0, stopTime=STOP)
        for name, value in parameters.items():
            var = next(v for v in md.modelVariables if v.name == name)
            if var.type == "Integer":
                slave.setInteger([s.vr[name]], [int(value)])
            elif var.type == "Boolean":
                slave.setBoolean([s.vr[name]], [value == "true"])
            elif var.type == "String":
                slave.setString([s.vr[name]], [value])
            else:
                slave.setReal([s.vr[name]], [float(value)])
        slave.setReal(in_vr, list(rows[0]))
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        result = [slave.getReal(out_vr)]
        for k in range(len(TIMES) - 1):
            slave.setReal(in_vr, list(rows[k + 1]))
            slave.doStep(currentCommunicationPoint=k * STEP, communicationStepSize=STEP)
            result.append(slave.getReal(out_vr))
        slave.terminate()
        return outputs, np.array(result)
    finally:
        s.close()


def rust_run(binary, unit, csv, parameters, out):
    from conftest import fmu_path

    command = [str(binary), "simulate", str(fmu_path(unit)), "--stop", str(STOP), "--step", str(STEP),
               "--input", str(csv), "--out", str(out)]
    for name, value in parameters.items():
        command += ["--set", f"{name}={value}"]
    done = subprocess.run(command, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    header = out.read_text().splitlines()[0].split(",")
    data = np.loadtxt(out, delimiter=",", skiprows=1, ndmin=2)
    return header[1:], data[:, 0], data[:, 1:]


def inputs_of(unit, keep):
    s = LoggedSlave(unit, logging_on=False)
    try:
        return [v.name for v in s.md.modelVariables if v.causality == "input" and keep(v.name)]
    finally:
        s.close()


CASES = {
    # Prescribed bridge motion at every deck, pile and tower load point; no vehicles on the deck.
    "environment": (lambda n: not n.startswith("vehicle["), {"U": "20", "windSeed": "4", "waveSeed": "5"}),
    # Prescribed deck motion under every wheel, and the wind at every vehicle.
    "fleet": (lambda n: True, {"seed": "6", "roadClass": "3"}),
    # Prescribed wheel positions and forces, and wind/wave loads at every load point.
    "bridge": (lambda n: True, {}),
}


@pytest.mark.parametrize("unit", list(CASES))
def test_fmpy_and_the_rust_import_layer_give_the_same_bits(unit, vbww_binary, tmp_path):
    keep, parameters = CASES[unit]
    names = inputs_of(unit, keep)
    assert names, f"{unit} has inputs"
    columns = prescribed(names, TIMES)
    csv = tmp_path / "inputs.csv"
    write_csv(csv, columns)
    outputs, by_fmpy = fmpy_run(unit, columns, parameters)
    header, times, by_rust = rust_run(vbww_binary, unit, csv, parameters, tmp_path / "rust.csv")
    assert header == outputs
    assert np.array_equal(times, TIMES)
    assert by_fmpy.shape == by_rust.shape == (len(TIMES), len(outputs))
    moving = np.ptp(by_fmpy, axis=0) > 0
    print(f"{unit}: {len(names)} prescribed inputs, {len(outputs)} outputs ({moving.sum()} varying), "
          f"{len(TIMES) - 1} steps; max |fmpy - rust| = {np.max(np.abs(by_fmpy - by_rust)):.3e}")
    assert moving.sum() > len(outputs) // 2, "the prescribed inputs drive the unit"
    assert np.array_equal(by_fmpy, by_rust), "fmpy and the Rust import layer differ"
