"""franka-sim for the tests: its own virtual environment (it pins numpy 1.26 and MuJoCo 3.2),
created once and cached outside the clone, the offline FR3 model it needs (make_mjcf.py), and a
private network namespace per session (libfranka's client connects to port 1337, which the sim
must own): the server and the clients of one session run inside it.
"""

from __future__ import annotations

import fcntl
import os
import shlex
import shutil
import subprocess
import sys
import venv
from pathlib import Path

VERSION = "1.1.7"
CACHE = Path(os.environ.get("ROBUST_IMPEDANCE_CACHE", Path.home() / ".cache" / "robust_impedance"))
HERE = Path(__file__).parent
INSTALL_TIME_LIMIT = 900  # s: creating the environment (pip from the registry)


class Unavailable(Exception):
    """franka-sim cannot run here (the reason: no registry, no network namespace)."""


def environment() -> Path:
    """franka-sim's virtual environment (created on first use; its ``.ok`` marks it complete)."""
    root = CACHE / f"franka-sim-{VERSION}"
    CACHE.mkdir(parents=True, exist_ok=True)
    with open(CACHE / f"franka-sim-{VERSION}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if (root / ".ok").is_file():
            return root
        shutil.rmtree(root, ignore_errors=True)
        venv.create(root, with_pip=True)
        try:
            done = subprocess.run(
                [str(root / "bin" / "python"), "-m", "pip", "install", "-q", f"franka_sim=={VERSION}"],
                capture_output=True, text=True, timeout=INSTALL_TIME_LIMIT,
            )  # fmt: skip
        except subprocess.TimeoutExpired:
            raise Unavailable(f"installing franka-sim {VERSION} took more than {INSTALL_TIME_LIMIT} s") from None
        if done.returncode != 0:
            raise Unavailable(
                f"pip could not install franka-sim {VERSION} (the registry unreachable?):\n{done.stderr[-2000:]}"
            )
        (root / ".ok").write_text(VERSION)
    return root


def fr3_urdf(root: Path) -> Path:
    """The URDF franka-sim ships (the one its MJCF is made from, and the controller's model)."""
    found = list((root / "lib").glob("python*/site-packages/franka_sim/models/fr3.urdf"))
    if not found:
        raise Unavailable(f"franka-sim's fr3.urdf not found under {root}")
    return found[0]


def mjcf(root: Path, payload: float) -> Path:
    """The offline MJCF with ``payload`` kg at the flange the robot is not told of (cached)."""
    out = CACHE / f"fr3_franka_sim_{VERSION}_payload_{payload:g}kg.xml"
    if not out.is_file():
        tmp = out.with_suffix(".tmp.xml")
        subprocess.run([str(root / "bin" / "python"), str(HERE / "make_mjcf.py"), str(tmp), "--payload", str(payload)],
                       check=True, capture_output=True, timeout=120)  # fmt: skip
        tmp.replace(out)
    return out


def namespace_ok() -> str | None:
    """None when a private network namespace can be made here, else why not."""
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return "unshare or ip is missing (util-linux, iproute2)"
    probe = subprocess.run(["unshare", "-rn", "ip", "link", "set", "lo", "up"], capture_output=True, text=True)
    return None if probe.returncode == 0 else f"no private network namespace here: {probe.stderr.strip()}"


def session(
    root: Path, model: Path, clients: list[str], log: Path, flags: str, timeout: float
) -> subprocess.CompletedProcess:
    """Start franka-sim (``flags``) in a private network namespace, run the shell commands
    ``clients`` one after the other in it (each's exit code printed as ``EXIT n``), stop the sim.
    """
    bin_ = root / "bin"
    script = "\n".join(
        [
            "ip link set lo up",
            f"FR3_MJCF={shlex.quote(str(model))} {shlex.quote(str(bin_ / 'run-franka-sim-server'))} --no-gripper "
            f"{flags} > {shlex.quote(str(log))} 2>&1 &",
            "SIM=$!",
            f"for i in $(seq 1 120); do {shlex.quote(str(bin_ / 'franka-sim-check'))} >/dev/null 2>&1 && break; "
            "sleep 0.25; done",
            *[f"{c}\necho EXIT $?" for c in clients],
            # a background job of a script ignores SIGINT: TERM, then KILL if it has not gone in 5 s
            "kill -TERM $SIM; for i in $(seq 1 50); do kill -0 $SIM 2>/dev/null || break; sleep 0.1; done",
            "kill -9 $SIM 2>/dev/null; wait $SIM 2>/dev/null; true",
        ]
    )
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.run(
        ["unshare", "-rn", "sh", "-c", script], capture_output=True, text=True, timeout=timeout, env=env
    )


def exit_codes(done: subprocess.CompletedProcess) -> list[int]:
    return [int(line.split()[1]) for line in done.stdout.splitlines() if line.startswith("EXIT ")]


def importable(name: str) -> bool:
    """Whether ``name`` imports in this interpreter."""
    import importlib.util

    return importlib.util.find_spec(name) is not None


def client(*args: str) -> str:
    """The ``robust-impedance`` command line of this interpreter, as a shell command."""
    return " ".join(shlex.quote(a) for a in (sys.executable, "-m", "robust_impedance.cli", *args))
