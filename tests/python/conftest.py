"""Shared fixtures for the fmpy-driven tests: where the packed FMUs are, and an FMU2Slave
whose log messages are captured per instance."""

import json
import os
import pathlib
import shutil
import subprocess
import tempfile
from ctypes import byref

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
)
from fmpy.fmi1 import calloc, free

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMU_DIR = pathlib.Path(os.environ.get("VBWW_FMU_DIR", ROOT / "fmus"))


def fmu_path(name: str) -> pathlib.Path:
    path = FMU_DIR / f"{name}.fmu"
    if not path.exists():
        pytest.fail(f"{path} is missing: run `cargo run --release -p vbww -- pack` first")
    return path


class LoggedSlave:
    """An FMU2Slave that records the messages its instance logs."""

    def __init__(self, name: str, instance_name: str = "instance", logging_on: bool = True):
        self.path = fmu_path(name)
        self.unzipdir = extract(str(self.path), tempfile.mkdtemp(prefix="vbww-fmpy-"))
        self.md = read_model_description(str(self.path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages = []

        def logger(env, instance, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))

        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(byref(self.callbacks))
        self.slave = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        self.slave.instantiate(callbacks=self.callbacks, loggingOn=logging_on)

    def init(self, start=0.0, stop=None, **parameters):
        s = self.slave
        s.setupExperiment(startTime=start, stopTime=stop)
        for name, value in parameters.items():
            if isinstance(value, bool):
                s.setBoolean([self.vr[name]], [value])
            elif isinstance(value, int):
                s.setInteger([self.vr[name]], [value])
            else:
                s.setReal([self.vr[name]], [float(value)])
        s.enterInitializationMode()
        s.exitInitializationMode()
        return self

    def get(self, *names):
        return self.slave.getReal([self.vr[n] for n in names])

    def set(self, **values):
        self.slave.setReal([self.vr[n] for n in values], [float(v) for v in values.values()])

    def errors(self):
        return [m for (status, _, m) in self.messages if status >= 3]

    def close(self):
        try:
            self.slave.freeInstance()
        finally:
            shutil.rmtree(self.unzipdir, ignore_errors=True)


@pytest.fixture
def logged_slave():
    made = []

    def make(name, **kw):
        s = LoggedSlave(name, **kw)
        made.append(s)
        return s

    yield make
    for s in made:
        s.close()


@pytest.fixture(scope="session")
def vbww_binary():
    """The `vbww` binary: $VBWW_BIN, or built once here (cargo honours CARGO_TARGET_DIR)."""
    given = os.environ.get("VBWW_BIN")
    if given:
        return pathlib.Path(given)
    try:
        build = subprocess.run(
            ["cargo", "build", "--release", "-q", "-p", "vbww", "--message-format=json"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=True,
        )
    except FileNotFoundError:
        pytest.skip("cargo is not available and VBWW_BIN is not set")
    for line in build.stdout.splitlines():
        message = json.loads(line)
        if message.get("reason") == "compiler-artifact" and message.get("executable"):
            if message["target"]["name"] == "vbww":
                return pathlib.Path(message["executable"])
    pytest.fail("cargo build did not report the vbww executable")
