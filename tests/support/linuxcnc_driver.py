#!/usr/bin/python3
"""A headless LinuxCNC "display" for the tests: runs one program and records it.

LinuxCNC's launcher starts it as ``DRIVER -ini INI`` with /usr/bin/python3 (LinuxCNC's
Python modules exist for that interpreter only, so this file uses nothing of pkmcheck
and no third-party package). What to run comes from the environment:

- ``PKM_PROGRAM``: the G-code file; ``PKM_RESULT``: where to write the JSON result;
- ``PKM_SAMPLES``: where ``halsampler`` writes the sampled pins (channel 0);
- ``PKM_RESET_INTERPRETER``: if set, reset the interpreter before opening the program.

It resets the estop, turns the machine on, homes, opens the program in auto mode with
``motion.feed-inhibit`` held until the queue stops growing (motion may start before the
program is queued, and the tests compare whole runs), runs it until the interpreter is
idle, and records the operator errors LinuxCNC raised. LinuxCNC stops when it returns.
"""

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable

import linuxcnc

#: Longest wait for each step, s of LinuxCNC's clock (libfaketime's: ten times faster)
TIMEOUT_S = 600.0


def halcmd(*words: str) -> str:
    return subprocess.run(["halcmd", *words], check=True, capture_output=True,
                          text=True).stdout.strip()


def main() -> dict[str, object]:
    errors_seen: list[str] = []
    result: dict[str, object] = {"errors": errors_seen, "homed": False, "finished": False}
    stat, command, errors = linuxcnc.stat(), linuxcnc.command(), linuxcnc.error_channel()

    def poll_errors() -> None:
        while True:
            err = errors.poll()
            if not err:
                return
            errors_seen.append(err[1].strip())

    def wait(what: str, test: Callable[[], bool], timeout: float = TIMEOUT_S) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            stat.poll()
            poll_errors()
            if test():
                return True
            time.sleep(0.01)
        errors_seen.append(f"driver: timed out waiting for {what}")
        return False

    sampler: subprocess.Popen[bytes] | None = None
    try:
        wait("the task", lambda: stat.task_state != 0)
        command.state(linuxcnc.STATE_ESTOP_RESET)
        command.state(linuxcnc.STATE_ON)
        wait("machine on", lambda: stat.task_state == linuxcnc.STATE_ON)
        command.mode(linuxcnc.MODE_MANUAL)
        command.wait_complete()
        command.home(-1)
        if not wait("homing", lambda: all(stat.homed[:stat.joints])):
            return result
        result["homed"] = True
        result["home_position"] = list(stat.position[:3])
        with open(os.environ["PKM_SAMPLES"], "w") as out:
            sampler = subprocess.Popen(["halsampler", "-t", "-c", "0"], stdout=out)
            halcmd("setp", "motion.feed-inhibit", "1")
            command.mode(linuxcnc.MODE_AUTO)
            command.wait_complete()
            if os.environ.get("PKM_RESET_INTERPRETER"):
                # runs the INI's start-up code again, now that the machine is on
                command.reset_interpreter()
                command.wait_complete()
            command.program_open(os.environ["PKM_PROGRAM"])
            command.wait_complete()
            halcmd("setp", "sampler.0.enable", "1")
            command.auto(linuxcnc.AUTO_RUN, 0)
            # the queue is full or the program read when its length stops changing
            last, steady, deadline = -1, 0, time.monotonic() + TIMEOUT_S
            while steady < 20 and time.monotonic() < deadline:
                stat.poll()
                poll_errors()
                steady = steady + 1 if stat.queue == last else 0
                last = stat.queue
                time.sleep(0.01)
            result["queued"] = last
            halcmd("setp", "motion.feed-inhibit", "0")
            wait("the program's start", lambda: stat.interp_state != linuxcnc.INTERP_IDLE,
                 timeout=5.0)
            ended = wait("the program's end", lambda: stat.interp_state == linuxcnc.INTERP_IDLE
                         and stat.queue == 0 and stat.inpos)
            halcmd("setp", "sampler.0.enable", "0")
            wait("the sampler's fifo", lambda: int(halcmd("getp", "sampler.0.curr-depth")) == 0,
                 timeout=10.0)
            time.sleep(0.2)
            result["overruns"] = int(halcmd("getp", "sampler.0.overruns"))
            result["finished"] = ended and stat.task_state == linuxcnc.STATE_ON
            result["final_position"] = list(stat.position[:3])
            result["motion_line"] = stat.motion_line
    except Exception as exc:  # the test reads the reason from the result
        errors_seen.append(f"driver: {type(exc).__name__}: {exc}")
    finally:
        if sampler is not None:
            sampler.send_signal(signal.SIGTERM)
            sampler.wait(timeout=10)
        poll_errors()
        with open(os.environ["PKM_RESULT"], "w") as f:
            json.dump(result, f)
    return result


if __name__ == "__main__":
    main()
    sys.exit(0)
