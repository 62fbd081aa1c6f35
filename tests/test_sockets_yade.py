"""A real yadecal run opens no listening socket, and killing it leaves no YADE process.

YADE's `yade` launcher would open an info server on all interfaces; yadecal runs the script
with YADE's interpreter instead. The check reads /proc/net/tcp{,6} for sockets in LISTEN
state and maps their inodes to the processes of the run through /proc/PID/fd.
"""

from __future__ import annotations

import ipaddress
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from tests.conftest import ROOT, TINY

pytestmark = pytest.mark.yade

LISTEN = "0A"


def _address(hex_address: str) -> str:
    ip, port = hex_address.split(":")
    raw = bytes.fromhex(ip)
    # /proc/net stores the address as 32-bit words in host (little-endian) order.
    raw = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
    return f"{ipaddress.ip_address(raw)}:{int(port, 16)}"


def listening_inodes() -> dict[int, str]:
    """Inode -> 'tcp 0.0.0.0:port' of every TCP socket in LISTEN state, IPv4 and IPv6."""
    found = {}
    for table in ("tcp", "tcp6"):
        path = Path("/proc/net") / table
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] == LISTEN:
                found[int(fields[9])] = f"{table} {_address(fields[1])}"
    return found


def socket_inodes(pid: int) -> set[int]:
    inodes = set()
    try:
        entries = list(Path(f"/proc/{pid}/fd").iterdir())
    except OSError:  # the process is gone
        return inodes
    for entry in entries:
        try:
            target = os.readlink(entry)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(int(target[len("socket:["):-1]))
    return inodes


def listening_sockets(pids) -> dict[int, list[str]]:
    """The listening sockets each of these processes holds (processes without any left out)."""
    listening = listening_inodes()
    found = {}
    for pid in pids:
        held = sorted(listening[inode] for inode in socket_inodes(pid) if inode in listening)
        if held:
            found[pid] = held
    return found


def _stat(pid: int) -> tuple[str, int, int] | None:
    """(state, parent pid, start time) of a process, None when it does not exist."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2:].split()
    return fields[0], int(fields[1]), int(fields[19])


def descendants(root: int) -> set[int]:
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and (stat := _stat(int(entry.name))) is not None:
            children.setdefault(stat[1], []).append(int(entry.name))
    found, todo = set(), [root]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def alive(pid: int, start_time: int) -> bool:
    """Running (not a zombie) and the same process, not a later one with its pid."""
    stat = _stat(pid)
    return stat is not None and stat[0] != "Z" and stat[2] == start_time


LISTENER = textwrap.dedent("""
    import socket, sys, time
    plain = socket.socket()                    # a socket that never listens
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()
    ports = [server.getsockname()[1]]
    try:
        server6 = socket.socket(socket.AF_INET6)
        server6.bind(("::", 0))
        server6.listen()
        ports.append(server6.getsockname()[1])
    except OSError:
        pass
    print(*ports, flush=True)
    time.sleep(120)
""")


def check_detection_finds_a_listening_grandchild() -> None:
    """Control: the check can fail. A python -c grandchild listens; it is found."""
    parent_code = (
        "import subprocess, sys; "
        f"subprocess.run([sys.executable, '-c', {LISTENER!r}])"
    )
    parent = subprocess.Popen([sys.executable, "-c", parent_code], stdout=subprocess.PIPE,
                              text=True, start_new_session=True)
    try:
        ports = [int(port) for port in parent.stdout.readline().split()]
        assert ports, "the listener did not start"
        tree = {parent.pid} | descendants(parent.pid)
        found = listening_sockets(tree)
        assert parent.pid not in found
        assert len(found) == 1, found
        (sockets,) = found.values()
        assert len(sockets) == len(ports)  # the plain socket is not counted
        assert sorted(int(s.rsplit(":", 1)[1]) for s in sockets) == sorted(ports)
        assert any(s.startswith("tcp 127.0.0.1:") for s in sockets)
    finally:
        os.killpg(parent.pid, signal.SIGKILL)
        parent.wait()


def test_real_run_listens_nowhere_and_leaves_no_yade_behind(tmp_path):
    check_detection_finds_a_listening_grandchild()
    out = tmp_path / "out"
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    with open(tmp_path / "stdout.txt", "wb") as stdout, \
            open(tmp_path / "stderr.txt", "wb") as stderr:
        run = subprocess.Popen(
            [sys.executable, "-m", "yadecal", "shear", str(TINY), "--normal-stress", "2e4",
             "--out", str(out)],
            cwd=ROOT, env=env, stdout=stdout, stderr=stderr, stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
    yade: dict[int, tuple[int, Path, float]] = {}  # pid -> start time, cwd, first seen
    found: dict[int, list[str]] = {}
    samples_with_yade = 0
    try:
        # Watch the sample preparation, then the test itself for a few seconds: it has far
        # longer still to run, so a YADE process that outlives yadecal cannot end by itself
        # within the short grace period below.
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and run.poll() is None:
            tree = descendants(run.pid)
            for pid in tree:
                if pid not in yade and "shear.py" in cmdline(pid):
                    try:
                        cwd = Path(os.readlink(f"/proc/{pid}/cwd"))
                    except OSError:
                        continue
                    if (stat := _stat(pid)) is not None:
                        yade[pid] = (stat[2], cwd, time.monotonic())
            running = [pid for pid, (start, _, _) in yade.items() if alive(pid, start)]
            samples_with_yade += bool(running)
            found.update(listening_sockets({run.pid} | tree))
            if any(yade[pid][1].parent.name == "tests"
                   and time.monotonic() - yade[pid][2] > 3 for pid in running):
                break
            time.sleep(0.2)
        assert run.poll() is None, (
            f"yadecal ended (exit {run.returncode}) before its test could be watched: "
            + (tmp_path / "stderr.txt").read_text()[-2000:]
        )
        assert yade, "no YADE process appeared"
        assert samples_with_yade >= 10
        # They are the run's YADE processes: each runs in a run directory of the store.
        assert all(cwd.is_relative_to(out / "runs") for _, cwd, _ in yade.values()), yade
        killed = {pid: (start, cwd) for pid, (start, cwd, _) in yade.items()
                  if alive(pid, start)}
        assert killed
    finally:
        # yadecal alone is in this process group; its YADE children run in sessions of their
        # own and must die with it (PR_SET_PDEATHSIG), not run on as orphans.
        os.killpg(run.pid, signal.SIGKILL)
        run.wait()
    assert found == {}, f"listening sockets held by the run: {found}"
    grace = time.monotonic() + 2
    while time.monotonic() < grace and any(alive(p, s) for p, (s, _) in killed.items()):
        time.sleep(0.05)
    left = {pid: cmdline(pid) for pid, (start, _) in killed.items() if alive(pid, start)}
    assert left == {}, f"YADE processes left after yadecal was killed: {left}"
    for _, cwd in killed.values():  # killed mid-run, not finished
        assert not (cwd / "scene.json").exists() and not (cwd / "result.json").exists()
    strays = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cwd = Path(os.readlink(entry / "cwd"))
        except OSError:
            continue
        if cwd.is_relative_to(tmp_path):
            strays.append((entry.name, cmdline(int(entry.name))))
    assert strays == [], strays
