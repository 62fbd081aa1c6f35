"""A single-node Slurm on localhost for the tests marked `slurm`: Debian's slurmctld, slurmd
and munge, started by hand (there is no systemd here) with their config, state and logs in
one directory, and stopped again by their pid files.

    python3 -m tests.local_slurm install     # apt-get install the packages, start nothing
    python3 -m tests.local_slurm start DIR   # prints the SLURM_CONF to export
    python3 -m tests.local_slurm stop DIR

It needs root (the daemons run as root, munged as the munge user) and the packages
slurmctld, slurmd, slurm-client and munge; `missing()` says which of those is absent, for a
skip with its reason.
"""

from __future__ import annotations

import argparse
import os
import pwd
import shutil
import signal
import socket
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

PACKAGES = ("slurmctld", "slurmd", "slurm-client", "munge")
POLICY = Path("/usr/sbin/policy-rc.d")
DAEMONS = ("slurmctld", "slurmd", "munged")
CLIENTS = ("sbatch", "squeue", "scancel", "sinfo")
MUNGE_DIR = Path("/run/munge")
MUNGE_PID = MUNGE_DIR / "munged.pid"
START_TIMEOUT_S = 30.0


def missing() -> str | None:
    """Why a local Slurm cannot start here, or None."""
    absent = [name for name in DAEMONS + CLIENTS if shutil.which(name) is None]
    if absent:
        return (f"Slurm is not installed ({', '.join(absent)} not on PATH): apt-get install -y "
                f"slurmctld slurmd slurm-client munge")
    if os.geteuid() != 0:
        return "a local Slurm needs root to start its daemons"
    return None


def install() -> None:
    """apt-get install the packages without starting their services: with no systemd,
    dpkg would run their init scripts against a Slurm that has no config yet. A
    policy-rc.d that denies every start does that; one the machine has is left alone."""
    temporary = not POLICY.exists()
    if temporary:
        POLICY.write_text("#!/bin/sh\nexit 101\n")
        POLICY.chmod(0o755)
    try:
        subprocess.run(["apt-get", "install", "-y", "--no-install-recommends", *PACKAGES],
                       check=True, env=os.environ | {"DEBIAN_FRONTEND": "noninteractive"})
    finally:
        if temporary:
            POLICY.unlink()


def _node() -> tuple[int, int]:
    """CPUs and memory (MB) of this machine, as slurmd reports them."""
    fields = dict(item.split("=", 1) for item in
                  subprocess.run(["slurmd", "-C"], capture_output=True, text=True,
                                 check=True).stdout.split() if "=" in item)
    return int(fields["CPUs"]), int(fields["RealMemory"])


def slurm_conf(root: Path, host: str) -> str:
    cpus, memory = _node()
    usable = int(memory * 0.9)  # a node claiming more than slurmd finds is drained
    return "\n".join([
        "ClusterName=yadecal",
        f"SlurmctldHost={host}(127.0.0.1)",
        "SlurmUser=root",
        "SlurmdUser=root",
        "AuthType=auth/munge",
        f"StateSaveLocation={root / 'state'}",
        f"SlurmdSpoolDir={root / 'spool'}",
        f"SlurmctldPidFile={root / 'slurmctld.pid'}",
        f"SlurmdPidFile={root / 'slurmd.pid'}",
        f"SlurmctldLogFile={root / 'slurmctld.log'}",
        f"SlurmdLogFile={root / 'slurmd.log'}",
        "ProctrackType=proctrack/linuxproc",
        "TaskPlugin=task/none",
        "SelectType=select/cons_tres",
        "SelectTypeParameters=CR_Core_Memory",
        f"DefMemPerCPU={usable // cpus}",  # without it a job takes the whole node
        "SchedulerParameters=batch_sched_delay=0",
        "ReturnToService=2",
        "MailProg=/bin/true",
        "JobAcctGatherType=jobacct_gather/none",
        "MinJobAge=300",  # finished jobs stay visible to squeue for the tests' checks
        f"NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory={usable} State=UNKNOWN",
        f"PartitionName=debug Nodes={host} Default=YES MaxTime=INFINITE State=UP",
        "",
    ])


def _alive(pid_file: Path) -> bool:
    try:
        os.kill(int(pid_file.read_text().split()[0]), 0)
    except (OSError, ValueError):
        return False
    return True


def _start_munge() -> None:
    """munged as the munge user, unless one runs already (the machine's own)."""
    if _alive(MUNGE_PID):
        return
    user = pwd.getpwnam("munge")
    MUNGE_DIR.mkdir(parents=True, exist_ok=True)
    os.chown(MUNGE_DIR, user.pw_uid, user.pw_gid)
    subprocess.run(["runuser", "-u", "munge", "--", "munged", f"--pid-file={MUNGE_PID}"],
                   check=True)


@dataclass
class LocalSlurm:
    root: Path

    @property
    def conf(self) -> Path:
        return self.root / "slurm.conf"

    def env(self) -> dict[str, str]:
        return {"SLURM_CONF": str(self.conf)}

    def run(self, *command: str) -> str:
        return subprocess.run(command, capture_output=True, text=True, check=True,
                              env=os.environ | self.env()).stdout

    def start(self) -> LocalSlurm:
        host = socket.gethostname().split(".")[0]
        for name in ("state", "spool"):
            (self.root / name).mkdir(parents=True, exist_ok=True)
        self.conf.write_text(slurm_conf(self.root, host))
        _start_munge()
        environment = os.environ | self.env()
        subprocess.run(["slurmctld", "-c", "-f", str(self.conf)], check=True, env=environment)
        subprocess.run(["slurmd", "-f", str(self.conf)], check=True, env=environment)
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline:
            try:
                if self.run("sinfo", "-h", "-o", "%t").strip() == "idle":
                    return self
            except subprocess.CalledProcessError:
                pass
            time.sleep(0.5)
        self.stop()
        raise RuntimeError(f"the local Slurm's node did not become idle within "
                           f"{START_TIMEOUT_S:.0f} s; see {self.root}/slurm*.log")

    def jobs(self) -> list[tuple[str, str]]:
        """(job id, state) of every job the controller still knows."""
        rows = self.run("squeue", "-h", "-a", "-t", "all", "-o", "%i %T").split("\n")
        return [tuple(row.split()) for row in rows if row.strip()]

    def stop(self) -> None:
        """Cancel every job, then stop slurmd and slurmctld by their pid files."""
        try:
            self.run("scancel", "--full", "-u", "root")
        except (subprocess.CalledProcessError, OSError):
            pass
        for name in ("slurmd.pid", "slurmctld.pid"):
            pid_file = self.root / name
            if not _alive(pid_file):
                continue
            pid = int(pid_file.read_text().split()[0])
            os.kill(pid, signal.SIGTERM)
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline and _alive(pid_file):
                time.sleep(0.1)


def main() -> None:
    parser = argparse.ArgumentParser(description="start or stop a single-node Slurm")
    parser.add_argument("action", choices=("install", "start", "stop"))
    parser.add_argument("directory", type=Path, nargs="?")
    args = parser.parse_args()
    if args.action == "install":
        install()
        return
    if args.directory is None:
        parser.error(f"{args.action} needs the DIRECTORY of the Slurm's config and state")
    slurm = LocalSlurm(args.directory.absolute())
    if args.action == "start":
        reason = missing()
        if reason:
            raise SystemExit(reason)
        slurm.start()
        print(f"export SLURM_CONF={slurm.conf}")
    else:
        slurm.stop()


if __name__ == "__main__":
    main()
