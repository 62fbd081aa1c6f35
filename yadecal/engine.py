"""The YADE installation: where it is, which version, and how to run a script with it.

yadecal runs a script with the Python interpreter named by YADE's launcher and YADE's
modules on PYTHONPATH, instead of `yade -n -x`: the launcher opens a Python console and
an info server listening on all interfaces, which hundreds of parallel runs would turn into
hundreds of open ports. The script and its results are the same either way.
"""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import signal
import subprocess
import threading
import time
from dataclasses import dataclass
from functools import cache
from pathlib import Path

SUPPORTED_VERSIONS = ("2023.02a",)
INSTALL_HINT = "install it with: apt-get update && apt-get install -y yade (Debian 12)"


class EngineError(RuntimeError):
    """YADE is missing or unusable; the message says how to fix it."""


@dataclass(frozen=True)
class YadeEngine:
    launcher: str
    interpreter: str
    module_dir: str
    version: str

    def argv(self, script: str) -> list[str]:
        return [self.interpreter, script]

    def environment(self, threads: int) -> dict[str, str]:
        env = dict(os.environ)
        env["PYTHONPATH"] = self.module_dir
        env["OMP_NUM_THREADS"] = str(threads)
        env.pop("DISPLAY", None)
        return env


@dataclass(frozen=True)
class RunOutcome:
    exit_code: int | None  # None when killed on timeout
    timed_out: bool
    wall_time_s: float


_LIVE: set[subprocess.Popen] = set()
_LIVE_LOCK = threading.Lock()


@cache
def find_engine(executable: str = "yade") -> YadeEngine:
    """Locate YADE from its launcher script (cached: every test of a session shares it)."""
    path = shutil.which(executable)
    if path is None:
        raise EngineError(f"YADE executable {executable!r} not found on PATH; {INSTALL_HINT}")
    launcher = os.path.realpath(path)
    try:
        text = Path(launcher).read_text(errors="replace")
    except OSError as err:
        raise EngineError(f"cannot read YADE launcher {launcher}: {err}") from err
    shebang = text.splitlines()[0] if text else ""
    module = re.search(r"sys\.path\.insert\(\s*1\s*,\s*'([^']+)'\s*\)", text)
    version = re.search(r"version,debugbuild=.*?,'([^']+)'", text)
    if not shebang.startswith("#!") or module is None or version is None:
        raise EngineError(f"{launcher} does not look like a YADE launcher; {INSTALL_HINT}")
    interpreter = shebang[2:].strip().split()[0]
    if version.group(1) not in SUPPORTED_VERSIONS:
        raise EngineError(
            f"YADE {version.group(1)} at {launcher} is not supported "
            f"(tested: {', '.join(SUPPORTED_VERSIONS)}); {INSTALL_HINT}"
        )
    if not Path(module.group(1), "yade", "__init__.py").exists():
        raise EngineError(f"YADE modules missing in {module.group(1)}; {INSTALL_HINT}")
    return YadeEngine(launcher, interpreter, module.group(1), version.group(1))


def run_script(
    engine: YadeEngine, script: Path, threads: int, timeout_s: float
) -> RunOutcome:
    """Run a script in its own directory and process group; stdout/stderr go to files there.

    On timeout the whole process group is killed so no YADE process is left running.
    """
    workdir = script.parent
    start = time.monotonic()
    with open(workdir / "stdout.txt", "wb") as out, open(workdir / "stderr.txt", "wb") as err:
        process = subprocess.Popen(
            engine.argv(script.name),
            cwd=workdir,
            stdout=out,
            stderr=err,
            stdin=subprocess.DEVNULL,
            env=engine.environment(threads),
            start_new_session=True,
            preexec_fn=_die_with_parent,
        )
        with _LIVE_LOCK:
            _LIVE.add(process)
        try:
            code = process.wait(timeout=timeout_s)
            return RunOutcome(code, False, time.monotonic() - start)
        except subprocess.TimeoutExpired:
            _kill_group(process)
            return RunOutcome(None, True, time.monotonic() - start)
        finally:
            with _LIVE_LOCK:
                _LIVE.discard(process)


def kill_all() -> None:
    """Kill every YADE process group this process started (on Ctrl-C or an error).

    They run in their own sessions, so a terminal's Ctrl-C does not reach them.
    """
    with _LIVE_LOCK:
        processes = list(_LIVE)
    for process in processes:
        _kill_group(process)


def _die_with_parent() -> None:
    """Linux: the kernel kills the YADE process if yadecal dies, even by SIGKILL.

    Without this, a killed yadecal would leave YADE processes (in their own sessions)
    writing into run directories that the resumed command is about to redo.
    """
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)


_PR_SET_PDEATHSIG = 1


def _kill_group(process: subprocess.Popen) -> None:
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.wait()
