"""(Not named linuxcnc.py: the driver beside it imports LinuxCNC's module of that name.)

Run a configuration ``pkmcheck linuxcnc --sim`` wrote in LinuxCNC itself, headless.

The configuration is used as written, with two additions the tests need: its display is
``linuxcnc_driver.py`` (homes, runs one program, records errors) and one more HAL file
samples, every servo period, the commanded world position (``axis.L.pos-cmd``), the
inverse kinematics of it (``joint.N.coarse-pos-cmd``), the joint commands after
LinuxCNC's cubic interpolator (``joint.N.pos-cmd``) and the line being executed
(``motion.program-line``). ``halsampler`` prints six decimals,
so each pin is scaled by 1000 first (nm resolution on mm values).

LinuxCNC allows one instance per machine (its launcher kills the previous one by name and
cleans up through /tmp/linuxcnc.lock): runs are serialised by a file lock. As root, the
realtime process runs as ``nobody`` (``RTAPI_UID``). Under libfaketime (``faketime -f
"+0 x10"``) a run takes a tenth of its time with the same trajectory.
"""

from __future__ import annotations

import fcntl
import json
import os
import pwd
import shutil
import signal
import subprocess
from collections.abc import Iterator, Sequence
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
import numpy.typing as npt

from pkmcheck.kinematics.machine import MachineDescription
from pkmcheck.mechanisms.parsed import machine_of
from pkmcheck.zone import resolve_machine
from tests.support.references import require

__all__ = ["JOINT_TOL_MM", "Run", "assert_run_is_pkmchecks", "available",
           "install_kinematics", "require_linuxcnc", "run_certified", "run_program",
           "set_ini", "sim_configs"]

FloatArray = npt.NDArray[np.float64]

LINUXCNC = "/usr/bin/linuxcnc"
HALCOMPILE = "/usr/bin/halcompile"
FAKETIME = "/usr/bin/faketime"
DRIVER = Path(__file__).with_name("linuxcnc_driver.py")
LOCK = "/tmp/pkmcheck-linuxcnc-tests.lock"
#: The factor the pins are scaled by before sampling (halsampler's six decimals).
SCALE = 1000.0
#: pkmcheck and LinuxCNC agree on every joint to this, mm (halsampler's resolution after
#: the 1000x scaling is 1e-9 mm).
JOINT_TOL_MM = 1e-6
#: Longest run, s (wall clock), launcher and shutdown included.
RUN_TIMEOUT_S = 120.0

_RECORD_HAL = """\
# added by the tests: sample the world command, its IK and the interpolated joints
loadrt scale count=9
loadrt sampler depth=100000 cfg=fffffffffs
setp sampler.0.enable 0
{lines}
net rec-line motion.program-line => sampler.0.pin.9
addf sampler.0 servo-thread
"""
_PINS = (
    "axis.x.pos-cmd", "axis.y.pos-cmd", "axis.z.pos-cmd",
    "joint.0.coarse-pos-cmd", "joint.1.coarse-pos-cmd", "joint.2.coarse-pos-cmd",
    "joint.0.pos-cmd", "joint.1.pos-cmd", "joint.2.pos-cmd",
)


MODULES = "/usr/lib/linuxcnc/modules"


def available() -> bool:
    """Whether LinuxCNC, halcompile and libfaketime are installed."""
    return all(os.path.exists(p) for p in (LINUXCNC, HALCOMPILE, FAKETIME))


def require_linuxcnc() -> None:
    """Skip (locally) or fail (in CI) without LinuxCNC, or where the kinematics module
    cannot be installed (``halcompile --install`` writes LinuxCNC's module folder)."""
    require(available(), "LinuxCNC with halcompile and libfaketime",
            "apt-get install linuxcnc-uspace linuxcnc-uspace-dev faketime")
    require(os.access(MODULES, os.W_OK), f"write access to {MODULES}",
            "run the LinuxCNC tests as root, as CI does")


@cache
def _installed(source: str) -> None:
    """``halcompile --install`` of one kinematics source text (once per session)."""
    # the module's name opens its source: "/* NAME: LinuxCNC kinematics of ..."
    name = source.split("\n", 1)[0].removeprefix("/* ").split(":", 1)[0]
    build = Path(f"/tmp/pkmcheck-kins-build-{os.getpid()}")
    build.mkdir(exist_ok=True)
    (build / f"{name}.c").write_text(source)
    subprocess.run([HALCOMPILE, "--install", f"{name}.c"], cwd=build, check=True,
                   capture_output=True, timeout=120)
    shutil.rmtree(build, ignore_errors=True)


def install_kinematics(config: Path) -> None:
    """Build and install the kinematics module whose source is in ``config``."""
    (source,) = config.glob("pkm*kins.c")
    _installed(source.read_text())


@contextmanager
def _one_linuxcnc() -> Iterator[None]:
    with open(LOCK, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


@dataclass(frozen=True)
class Run:
    """What one run recorded.

    Attributes
    ----------
    result
        The driver's JSON: ``errors`` (LinuxCNC's operator errors), ``homed``,
        ``finished``, ``home_position``, ``final_position``, ``overruns``...
    tags : (K,)
        The sampler's sample numbers (consecutive when nothing was lost).
    world, coarse, joints : (K, 3)
        ``axis.L.pos-cmd``, ``joint.N.coarse-pos-cmd``, ``joint.N.pos-cmd``, mm.
    line : (K,)
        ``motion.program-line``: the source line of the motion being executed.
    output
        The launcher's stdout and stderr.
    """

    result: dict[str, object]
    tags: npt.NDArray[np.int64]
    world: FloatArray
    coarse: FloatArray
    joints: FloatArray
    output: str
    line: npt.NDArray[np.int64]


def _prepare(config: Path, work: Path, axis_limit: float | None, speed: int) -> Path:
    """A copy of the INI with the driver as display and the recording HAL file added
    (``axis_limit``: X and Y limits widened to ``±axis_limit``; the task's wait for the
    motion controller counted in fake seconds, ``speed`` times longer)."""
    ini = (config / "pkmcheck.ini").read_text()
    section = ""
    lines = []
    for k, pin in enumerate(_PINS):
        lines += [f"setp scale.{k}.gain {SCALE}", f"addf scale.{k} servo-thread",
                  f"net rec{k} {pin} => scale.{k}.in",
                  f"net rec{k}-scaled scale.{k}.out => sampler.0.pin.{k}"]
    (config / "record.hal").write_text(_RECORD_HAL.format(lines="\n".join(lines)))
    out = []
    for line in ini.splitlines():
        if line.startswith("["):
            section = line
        if axis_limit is not None and section in ("[AXIS_X]", "[AXIS_Y]"):
            if line.startswith("MIN_LIMIT = "):
                line = f"MIN_LIMIT = {-axis_limit}"
            elif line.startswith("MAX_LIMIT = "):
                line = f"MAX_LIMIT = {axis_limit}"
        if line.startswith("DISPLAY = "):
            line = f"DISPLAY = {DRIVER}"
        if line.startswith("COMM_TIMEOUT = "):
            line = f"COMM_TIMEOUT = {float(line.split('=')[1]) * speed}"
        out.append(line)
        if line.startswith("HALFILE = sim.hal"):
            out.append("HALFILE = record.hal")
    path = config / "test.ini"
    path.write_text("\n".join(out) + "\n")
    work.mkdir(parents=True, exist_ok=True)
    return path


def run_program(config: Path, program: Path, work: Path, *, speed: int = 10,
                axis_limit: float | None = None, reset_interpreter: bool = False) -> Run:
    """Start LinuxCNC on ``config``, run ``program`` to its end, stop; what it recorded.

    ``speed``: libfaketime's clock rate (1: real time); ``axis_limit``: widen the X and
    Y axis limits to ``±axis_limit`` mm, so that only the joint limits guard the table;
    ``reset_interpreter``: reset LinuxCNC's interpreter once the machine is on.
    """
    ini = _prepare(config, work, axis_limit, speed)
    result_path, samples_path = work / "result.json", work / "samples.txt"
    for p in (result_path, samples_path):
        p.unlink(missing_ok=True)
    env = dict(os.environ)
    env.update({
        "RUNTESTS": "1",
        "PKM_PROGRAM": str(program),
        "PKM_RESULT": str(result_path),
        "PKM_SAMPLES": str(samples_path),
        # a socket the unprivileged realtime process can create: in /tmp itself
        "RTAPI_FIFO_PATH": f"/tmp/pkmcheck-rtapi-{os.getpid()}",
    })
    if reset_interpreter:
        env["PKM_RESET_INTERPRETER"] = "1"
    if os.geteuid() == 0:
        env["RTAPI_UID"] = str(pwd.getpwnam("nobody").pw_uid)
    for name in ("LD_PRELOAD", "FAKETIME", "FAKETIME_SHARED"):
        env.pop(name, None)
    command = [LINUXCNC, str(ini)]
    if speed != 1:
        # The faketime wrapper owns libfaketime's shared start time for the whole run.
        # Preloaded into the launcher directly, the launcher (a shell script) owns it,
        # and a subshell of it that exits removes it: now and then a later process of
        # LinuxCNC then fails to start (3 runs in about 60).
        command = [FAKETIME, "-f", f"+0 x{speed}", *command]
    with _one_linuxcnc():
        proc = subprocess.Popen(command, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, stdin=subprocess.DEVNULL,
                                start_new_session=True)
        try:
            output, _ = proc.communicate(timeout=RUN_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            output = "(timed out)"
        finally:
            # what is left of this run (LinuxCNC's own clean-up misses the io process
            # when the task failed to start): its process group, none other
            with suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    if not result_path.exists():
        raise AssertionError(f"LinuxCNC did not run the driver:\n{output[-4000:]}")
    result = json.loads(result_path.read_text())
    rows = [r.split() for r in samples_path.read_text().splitlines() if r.strip()]
    width = 2 + len(_PINS)  # the tag, the scaled pins, the program line
    data = np.array([[float(v) for v in r] for r in rows if len(r) == width])
    data = data.reshape(-1, width)
    vals = data[:, 1:-1] / SCALE
    return Run(result, data[:, 0].astype(np.int64), vals[:, 0:3], vals[:, 3:6], vals[:, 6:9],
               output, data[:, -1].astype(np.int64))


def set_ini(config: Path, values: dict[str, dict[str, float]]) -> None:
    """Set keys of the configuration's ``pkmcheck.ini`` in place: ``{"[JOINT_0]":
    {"MAX_VELOCITY": 100.0}}`` replaces that section's ``MAX_VELOCITY = ...`` line."""
    ini = config / "pkmcheck.ini"
    section, out = "", []
    for line in ini.read_text().splitlines():
        if line.startswith("["):
            section = line
        key = line.split(" = ", 1)[0]
        if " = " in line and key in values.get(section, {}):
            line = f"{key} = {values[section][key]}"
        out.append(line)
    ini.write_text("\n".join(out) + "\n")


def assert_run_is_pkmchecks(run: Run, machine: MachineDescription) -> None:
    """No error, nothing lost, and LinuxCNC's joints are pkmcheck's kinematics: every
    sample's ``joint.N.coarse-pos-cmd`` is pkmcheck's inverse kinematics of the sampled
    ``axis.L.pos-cmd`` (planar: joint 2 is the Z slide, ``ρ₃ = z``; spatial: three
    coupled joints), the joint commands its cubic interpolation, inside the limits."""
    # LinuxCNC's own words first: the console's tail alone hid which error it was
    assert run.result["errors"] == [], f"{run.result['errors']}\n{run.output[-3000:]}"
    assert run.result["homed"] and run.result["finished"]
    assert run.result["overruns"] == 0
    assert len(run.tags) > 500
    assert (np.diff(run.tags) == 1).all()  # every servo period, none lost
    m = machine_of(resolve_machine(machine))
    joints, ok = m.mechanism.inverse_kinematics(m.to_table(run.world))
    assert ok.all()
    if m.spatial is None:
        joints = np.column_stack([joints, run.world[:, 2]])
    assert np.abs(joints - run.coarse).max() <= JOINT_TOL_MM
    # the joints commanded: LinuxCNC's cubic interpolation of the IK outputs c,
    # joint[k] = (c[k-3] + 4 c[k-2] + c[k-1]) / 6
    c = run.coarse
    cubic = (c[:-3] + 4 * c[1:-2] + c[2:-1]) / 6
    assert np.abs(cubic - run.joints[3:]).max() <= JOINT_TOL_MM
    for n, (lo, hi) in enumerate(m.limits):
        assert lo <= run.joints[:, n].min() and run.joints[:, n].max() <= hi


def sim_configs(base: Path, specs: Sequence[str], *extra: str) -> dict[str, Path]:
    """The ``pkmcheck linuxcnc --sim`` configuration of each machine of ``specs`` (with
    the ``extra`` options) in a folder of ``base``, its kinematics module installed."""
    from pkmcheck.cli.main import main

    require_linuxcnc()
    out = {}
    for k, spec in enumerate(specs):
        cfg = base / f"cfg{k}"
        assert main(["linuxcnc", "--machine", spec, "--out", str(cfg), "--sim", *extra]) == 0
        install_kinematics(cfg)
        out[spec] = cfg
    return out


def run_certified(config: Path, machine: MachineDescription, text: str, work: Path) -> Run:
    """Run a program pkmcheck certifies on ``machine`` (asserted) in its configuration,
    and hold the run to pkmcheck's kinematics (:func:`assert_run_is_pkmchecks`)."""
    from pkmcheck.pipeline import check_program

    assert check_program(text, machine).report.ok  # pkmcheck certifies it
    program = work / "program.ngc"
    program.write_text(text)
    run = run_program(config, program, work / "run")
    assert_run_is_pkmchecks(run, machine)
    return run
