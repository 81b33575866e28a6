"""A real single-node SLURM cluster for the tests: install, configure, start, stop.

Usable two ways:

* from pytest, through the session-scoped ``slurm_cluster`` fixture of ``tests/test_slurm_*.py``
  (which reuses a cluster already named by ``SLURM_CONF``, else starts one in a temporary folder
  and stops it at the end of the session, also when tests fail);
* as a script (``.ci/run``, or by hand)::

      python tests/slurm_cluster.py start   # install if needed, start, print `export SLURM_CONF=...`
      eval "$(python tests/slurm_cluster.py env)"
      python tests/slurm_cluster.py stop    # cancel the cluster's jobs, stop its daemons
      python tests/slurm_cluster.py probe OUT hold|exit3|quick   # a stand-in job process

  The script's cluster lives in ``$ADP_SLURM_DIR`` (default ``/tmp/adp-slurm``); ``start`` on a
  running cluster does nothing, ``stop`` on a stopped one does nothing.

Debian's ``slurm-wlm`` and ``munge`` are installed with apt-get when absent (``apt-get update``
once, then ``apt-get install -y``; root or passwordless sudo needed).  Everything else lives in
the cluster folder: slurm.conf, the munge key and socket, the controller's state, the daemons'
pid and log files, and the job-completion log (``jobcomp.log``, read by ``sacct -c``).  The
daemons run without systemd, each on ports picked free at start, so a test cluster never clashes
with another one on the machine.  Stopping cancels the cluster's jobs, stops the daemons by the
pids in their pid files, then kills any process still carrying this cluster's ``SLURM_CONF`` in its
environment (job steps outlive slurmd by design); nothing is ever killed by name.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import pwd
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")

DEFAULT_DIR = Path(os.environ.get("ADP_SLURM_DIR", "/tmp/adp-slurm"))
PARTITION = "debug"
PACKAGES = ("slurm-wlm", "munge")
# The daemons and client commands this helper needs, by package.
NEEDED = {"slurmctld": "slurm-wlm", "slurmd": "slurm-wlm", "sbatch": "slurm-wlm", "munged": "munge"}
_DAEMONS = ("slurmd", "slurmctld", "munged")  # stop order: node, controller, then authentication


MARKER = "# Single-node test cluster written by tests/slurm_cluster.py; do not edit."


class ClusterError(RuntimeError):
    """The cluster could not be installed, configured, started or stopped; says why."""


def _run(
    argv: list[str],
    *,
    env: Mapping[str, str] | None = None,
    timeout: float = 60.0,
    check: bool = True,
) -> subprocess.CompletedProcess[str]:
    try:
        proc = subprocess.run(
            argv,
            env=dict(env) if env is not None else None,
            capture_output=True,
            text=True,
            timeout=timeout,
            check=False,
        )
    except FileNotFoundError:
        raise ClusterError(f"{argv[0]}: command not found") from None
    except subprocess.TimeoutExpired:
        raise ClusterError(f"{' '.join(argv)}: no answer within {timeout:.0f} s") from None
    if check and proc.returncode != 0:
        raise ClusterError(
            f"{' '.join(argv)} failed with exit code {proc.returncode}: "
            f"{(proc.stderr or proc.stdout).strip()}"
        )
    return proc


def _as_root(argv: list[str]) -> list[str]:
    if os.geteuid() == 0:
        return argv
    if shutil.which("sudo") is None:
        raise ClusterError(f"{argv[0]} needs root, and sudo is not available")
    return ["sudo", "-n", *argv]


def install_packages() -> None:
    """Install slurm-wlm and munge with apt-get when one of their programs is missing."""
    missing = sorted({pkg for prog, pkg in NEEDED.items() if _which(prog) is None})
    if not missing:
        return
    if shutil.which("apt-get") is None:
        raise ClusterError(f"SLURM is not installed and there is no apt-get to install {missing}")
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    print(f"[slurm_cluster] apt-get install {' '.join(PACKAGES)}", file=sys.stderr)
    _run(_as_root(["apt-get", "update", "-qq"]), env=env, timeout=600)
    _run(_as_root(["apt-get", "install", "-y", "-qq", *PACKAGES]), env=env, timeout=900)
    still = [prog for prog in NEEDED if _which(prog) is None]
    if still:
        raise ClusterError(f"after installing {PACKAGES}, still missing: {still}")


def _which(program: str) -> str | None:
    # The daemons live in /usr/sbin, which a non-login PATH may lack.
    return shutil.which(program) or shutil.which(program, path="/usr/sbin:/sbin")


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("", 0))
        return int(s.getsockname()[1])


def _pid_alive(pid: int, name: str) -> bool:
    """True if ``pid`` runs and its command line names ``name`` (guards against reused pids)."""
    try:
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    if stat.rsplit(")", 1)[-1].split()[0] == "Z":
        return False
    return name.encode() in cmdline


class SlurmCluster:
    """One single-node cluster whose files all live under ``root``."""

    def __init__(self, root: str | Path = DEFAULT_DIR) -> None:
        self.root = Path(root).resolve()

    def __repr__(self) -> str:
        return f"SlurmCluster({str(self.root)!r})"

    # -- paths -----------------------------------------------------------------------------------

    @property
    def conf_path(self) -> Path:
        return self.root / "slurm.conf"

    @property
    def munge_dir(self) -> Path:
        return self.root / "munge"

    @property
    def munge_socket(self) -> Path:
        return self.root / "munge-run" / "munge.socket"

    @property
    def jobcomp_path(self) -> Path:
        """The filetxt job-completion log (``sacct -c`` reads it)."""
        return self.root / "jobcomp.log"

    @property
    def log_dir(self) -> Path:
        return self.root / "log"

    def pid_path(self, daemon: str) -> Path:
        # munged runs as the munge user and writes its pid file into its own folder.
        folder = self.munge_socket.parent if daemon == "munged" else self.root
        return folder / f"{daemon}.pid"

    @property
    def env(self) -> dict[str, str]:
        """What clients (sbatch, squeue, ``adp submit``) need in their environment."""
        return {"SLURM_CONF": str(self.conf_path)}

    def client_env(self) -> dict[str, str]:
        """``os.environ`` with this cluster's SLURM_CONF and the daemons' folder on PATH."""
        path = os.environ.get("PATH", "/usr/bin:/bin")
        if "/usr/sbin" not in path.split(":"):
            path += ":/usr/sbin"
        return {**os.environ, "PATH": path, **self.env}

    # -- state -----------------------------------------------------------------------------------

    def _pid(self, daemon: str) -> int | None:
        try:
            return int(self.pid_path(daemon).read_text().split()[0])
        except (OSError, ValueError, IndexError):
            return None

    def daemon_running(self, daemon: str) -> bool:
        pid = self._pid(daemon)
        return pid is not None and _pid_alive(pid, daemon)

    def running(self) -> bool:
        """All three daemons are up and the node answers as idle, mixed or allocated."""
        if not all(self.daemon_running(d) for d in _DAEMONS) or not self.conf_path.is_file():
            return False
        return self.node_state() in {"idle", "mixed", "allocated", "completing"}

    def node_state(self) -> str | None:
        try:
            proc = _run(
                ["sinfo", "-h", "-N", "-o", "%T"], env=self.client_env(), timeout=10, check=False
            )
        except ClusterError:
            return None
        lines = proc.stdout.split()
        return lines[0].rstrip("*~#$@").lower() if proc.returncode == 0 and lines else None

    # -- start -----------------------------------------------------------------------------------

    def start(self, timeout: float = 60.0) -> None:
        """Install if needed, write the configuration, start the daemons, wait for an idle node.

        Does nothing when this cluster is already running; clears a half-started one first.
        """
        install_packages()
        if self.running():
            return
        self.stop()
        for sub in ("state", "spool", "log", "munge-run"):
            shutil.rmtree(self.root / sub, ignore_errors=True)
        for sub in ("state", "spool", "log"):
            (self.root / sub).mkdir(parents=True, exist_ok=True)
        self.jobcomp_path.unlink(missing_ok=True)
        self._start_munge()
        self._write_conf()
        env = self.client_env()
        _run([_require("slurmctld"), "-f", str(self.conf_path)], env=env)
        _run([_require("slurmd"), "-f", str(self.conf_path)], env=env)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.node_state() == "idle":
                return
            time.sleep(0.2)
        logs = "\n".join(self._log_tail(self.log_dir / f"{d}.log") for d in ("slurmctld", "slurmd"))
        self.stop()
        raise ClusterError(f"the node did not become idle within {timeout:.0f} s\n{logs}")

    def _start_munge(self) -> None:
        try:
            munge = pwd.getpwnam("munge")
        except KeyError:
            raise ClusterError(
                "the munge user does not exist (is the munge package installed?)"
            ) from None
        # munged refuses a key that others can read, in a folder others can write.
        self.munge_dir.mkdir(mode=0o700, parents=True, exist_ok=True)
        key = self.munge_dir / "munge.key"
        if not key.is_file():
            key.write_bytes(os.urandom(1024))
        run_dir = self.munge_socket.parent
        run_dir.mkdir(mode=0o755, exist_ok=True)
        for path, mode in ((self.munge_dir, 0o700), (key, 0o400), (run_dir, 0o755)):
            os.chown(path, munge.pw_uid, munge.pw_gid)
            os.chmod(path, mode)
        argv = [
            _require("munged"),
            f"--key-file={key}",
            f"--seed-file={self.munge_dir / 'munged.seed'}",
            f"--socket={self.munge_socket}",
            f"--pid-file={self.pid_path('munged')}",
            f"--log-file={run_dir / 'munged.log'}",
        ]
        self.root.chmod(0o755)  # munge must reach its folders inside
        _run(_as_root(["runuser", "-u", "munge", "--", *argv]))
        deadline = time.monotonic() + 10
        while not self.munge_socket.exists():
            if time.monotonic() > deadline:
                raise ClusterError(
                    f"munged did not start\n{self._log_tail(run_dir / 'munged.log')}"
                )
            time.sleep(0.05)

    def _write_conf(self) -> None:
        host = socket.gethostname().split(".")[0]
        memory = _real_memory()
        cpus = os.cpu_count() or 1
        r = self.root
        lines = [
            MARKER,
            "ClusterName=adptest",
            f"SlurmctldHost={host}",
            f"SlurmctldPort={_free_port()}",
            f"SlurmdPort={_free_port()}",
            "SlurmUser=root",
            "SlurmdUser=root",
            "AuthType=auth/munge",
            "CredType=cred/munge",
            f"AuthInfo=socket={self.munge_socket}",
            f"StateSaveLocation={r / 'state'}",
            f"SlurmdSpoolDir={r / 'spool'}",
            f"SlurmctldPidFile={self.pid_path('slurmctld')}",
            f"SlurmdPidFile={self.pid_path('slurmd')}",
            f"SlurmctldLogFile={self.log_dir / 'slurmctld.log'}",
            f"SlurmdLogFile={self.log_dir / 'slurmd.log'}",
            "ProctrackType=proctrack/linuxproc",
            "TaskPlugin=task/none",
            "MpiDefault=none",
            "SwitchType=switch/none",
            "AccountingStorageType=accounting_storage/none",
            "JobAcctGatherType=jobacct_gather/none",
            "JobCompType=jobcomp/filetxt",
            f"JobCompLoc={self.jobcomp_path}",
            "SelectType=select/cons_tres",
            "SelectTypeParameters=CR_Core",
            "DependencyParameters=kill_invalid_depend",
            "ReturnToService=2",
            # Finished jobs stay visible to squeue/scontrol for the whole test session.
            "MinJobAge=3600",
            # Seconds between SIGTERM and SIGKILL on cancel; short, so tests end quickly.
            "KillWait=5",
            f"NodeName={host} CPUs={cpus} RealMemory={memory} State=UNKNOWN",
            f"PartitionName={PARTITION} Nodes=ALL Default=YES MaxTime=INFINITE State=UP",
        ]
        self.conf_path.write_text("\n".join(lines) + "\n")

    # -- stop ------------------------------------------------------------------------------------

    def stop(self, timeout: float = 20.0) -> None:
        """Cancel the cluster's jobs, stop its daemons, kill leftover job processes."""
        env = self.client_env()
        if self.daemon_running("slurmctld") and self.conf_path.is_file():
            with contextlib.suppress(ClusterError):
                _run(
                    ["scancel", "--full", "--user", pwd.getpwuid(os.geteuid()).pw_name],
                    env=env,
                    timeout=10,
                    check=False,
                )
                deadline = time.monotonic() + timeout / 2
                while time.monotonic() < deadline:
                    out = _run(["squeue", "-h", "-o", "%i"], env=env, timeout=10, check=False)
                    if out.returncode != 0 or not out.stdout.strip():
                        break
                    time.sleep(0.2)
        for daemon in _DAEMONS:
            self._stop_daemon(daemon, timeout)
        self._kill_leftovers()

    def _stop_daemon(self, daemon: str, timeout: float) -> None:
        pid = self._pid(daemon)
        if pid is None or not _pid_alive(pid, daemon):
            return
        os.kill(pid, signal.SIGTERM)
        deadline = time.monotonic() + timeout
        while _pid_alive(pid, daemon):
            if time.monotonic() > deadline:
                os.kill(pid, signal.SIGKILL)
                break
            time.sleep(0.05)

    def _kill_leftovers(self) -> None:
        # Job steps outlive slurmd by design.  They are recognised exactly: slurmstepd inherits
        # slurmd's environment (this cluster's SLURM_CONF), the job's processes have SLURM_JOB_ID
        # besides the submitter's SLURM_CONF.  This process and its ancestors are never touched.
        marker = f"SLURM_CONF={self.conf_path}".encode()
        spared = _ancestors()
        for entry in Path("/proc").iterdir():
            if not entry.name.isdigit() or int(entry.name) in spared:
                continue
            try:
                environ = (entry / "environ").read_bytes().split(b"\0")
                cmdline = (entry / "cmdline").read_bytes()
            except OSError:
                continue
            if marker not in environ:
                continue
            is_step = cmdline.startswith(b"slurmstepd")
            in_job = any(v.startswith(b"SLURM_JOB_ID=") for v in environ)
            if is_step or in_job:
                with contextlib.suppress(ProcessLookupError, PermissionError):
                    os.kill(int(entry.name), signal.SIGKILL)

    @staticmethod
    def _log_tail(path: Path, lines: int = 15) -> str:
        try:
            tail = path.read_text(errors="replace").splitlines()[-lines:]
        except OSError:
            return f"({path}: no log)"
        return f"--- {path}\n" + "\n".join(tail)


def _ancestors() -> set[int]:
    """This process and its parents up to init."""
    found, pid = set(), os.getpid()
    while pid > 1 and pid not in found:
        found.add(pid)
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
            pid = int(stat.rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            break
    return found


def _require(program: str) -> str:
    found = _which(program)
    if found is None:
        raise ClusterError(f"{program} not found (install {NEEDED.get(program, 'slurm-wlm')})")
    return found


def _real_memory() -> int:
    out = _run([_require("slurmd"), "-C"], timeout=30).stdout
    for token in out.split():
        if token.startswith("RealMemory="):
            return int(token.split("=", 1)[1])
    raise ClusterError(f"slurmd -C printed no RealMemory: {out.strip()!r}")


def existing_cluster() -> SlurmCluster | None:
    """The test cluster named by SLURM_CONF (one this helper wrote) if it runs, else None."""
    conf = os.environ.get("SLURM_CONF")
    if not conf:
        return None
    try:
        first = Path(conf).read_text().splitlines()[0]
    except (OSError, IndexError):
        return None
    cluster = SlurmCluster(Path(conf).parent)
    return cluster if first == MARKER and cluster.running() else None


def wait_until(
    probe: Callable[[], T | None], timeout: float, what: str, interval: float = 0.2
) -> T:
    """Call ``probe`` until it returns something true, and return that; fail after ``timeout``."""
    deadline = time.monotonic() + timeout
    while True:
        value = probe()
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout:.0f} s waiting for {what}")
        time.sleep(interval)


def send_time_limit_signal(job_id: str, signal_name: str = "USR1") -> None:
    """Send what ``--signal=B:<sig>@<s>`` sends before the time limit: the signal, to the batch
    shell only, now (a real time limit takes minutes, and SLURM checks it once a minute)."""
    _run(["scancel", f"--signal={signal_name}", "--batch", job_id], timeout=30)


def release_requeued(job_id: str) -> None:
    """Let a requeued job start at once: SLURM holds one back for about 120 s (BeginTime)."""
    _run(["scontrol", "update", f"jobid={job_id}", "starttime=now"], timeout=30)


class _Session:
    """The cluster shared by every module of one test session."""

    cluster: SlurmCluster | None = None
    owned = False  # started here, so stopped here
    users = 0
    old_conf: str | None = None


def session_cluster() -> Iterator[SlurmCluster]:
    """Body of the ``slurm_cluster`` fixture: one cluster per test session, shared by modules.

    Reuses a running test cluster named by SLURM_CONF (left running); otherwise starts one in a
    fresh /tmp folder (not pytest's tmp_path: munged must traverse every parent folder) and
    stops it, removing the folder, when the last user's teardown runs, also after failures.
    SLURM_CONF is set in os.environ meanwhile, so subprocesses and cluster/ find the cluster.
    """
    if _Session.cluster is None:
        reused = existing_cluster()
        if reused is not None:
            _Session.cluster, _Session.owned = reused, False
        else:
            fresh = SlurmCluster(tempfile.mkdtemp(prefix="adp-slurm-"))
            try:
                fresh.start()
            except BaseException:
                fresh.stop()
                shutil.rmtree(fresh.root, ignore_errors=True)
                raise
            _Session.cluster, _Session.owned = fresh, True
            _Session.old_conf = os.environ.get("SLURM_CONF")
            os.environ["SLURM_CONF"] = str(fresh.conf_path)
    cluster = _Session.cluster
    _Session.users += 1
    try:
        yield cluster
    finally:
        _Session.users -= 1
        if _Session.users == 0:
            if _Session.owned:
                cluster.stop()
                shutil.rmtree(cluster.root, ignore_errors=True)
                if _Session.old_conf is None:
                    os.environ.pop("SLURM_CONF", None)
                else:
                    os.environ["SLURM_CONF"] = _Session.old_conf
            _Session.cluster, _Session.owned, _Session.old_conf = None, False, None


try:
    import pytest
except ImportError:  # the script works without pytest
    pass
else:

    @pytest.fixture(scope="session", name="slurm_cluster")
    def slurm_cluster_fixture() -> Iterator[SlurmCluster]:
        """A running single-node cluster, session-scoped; tests using it are marked ``slurm``.

        Import it into a test module with ``from slurm_cluster import slurm_cluster_fixture``.
        """
        if os.geteuid() != 0:
            pytest.skip("the SLURM test cluster runs its daemons as root")
        yield from session_cluster()


@contextlib.contextmanager
def running_cluster(root: str | Path) -> Iterator[SlurmCluster]:
    """Start a cluster in ``root`` and stop it on exit, however the block ends."""
    cluster = SlurmCluster(root)
    try:
        cluster.start()
        yield cluster
    finally:
        cluster.stop()


def probe(out_dir: Path, mode: str) -> int:
    """A stand-in job process for the tests of the job scripts' signal handling.

    Appends what happens to ``out_dir/<ADP_ACTOR_ID or "learner">.log`` (``started``,
    ``got SIGUSR1``, ...; with SLURM_RESTART_COUNT) and exits: ``hold`` waits for a signal, then
    exits 0 (what a training process does after saving its state); ``exit3`` exits 3 at once;
    ``quick`` exits 0 at once.  A requeued run (restart count above 0) exits 0 at once.
    """
    name = os.environ.get("ADP_ACTOR_ID", "learner")
    restart = os.environ.get("SLURM_RESTART_COUNT", "0")

    def log(message: str) -> None:
        with open(out_dir / f"{name}.log", "a") as handle:
            handle.write(f"restart {restart}: {message}\n")

    def on_signal(signum: int, _frame: object) -> None:
        log(f"got {signal.Signals(signum).name}")
        sys.exit(0)

    for sig in (signal.SIGUSR1, signal.SIGUSR2, signal.SIGTERM):
        signal.signal(sig, on_signal)
    log("started")
    if mode == "exit3":
        return 3
    if mode == "quick" or restart != "0":
        return 0
    time.sleep(120)
    log("no signal came")
    return 9


def main(argv: list[str] | None = None) -> int:
    if argv is None:
        argv = sys.argv[1:]
    if argv[:1] == ["probe"]:
        return probe(Path(argv[1]), argv[2])
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "action",
        choices=("start", "stop", "env", "status"),
        help="start (install if needed), stop, print the client environment, "
        "or report whether the cluster runs",
    )
    parser.add_argument(
        "--dir",
        type=Path,
        default=DEFAULT_DIR,
        help=f"folder of the cluster's files (default {DEFAULT_DIR}, or $ADP_SLURM_DIR)",
    )
    args = parser.parse_args(argv)
    cluster = SlurmCluster(args.dir)
    try:
        if args.action == "start":
            cluster.start()
            print(f"export SLURM_CONF={cluster.conf_path}")
        elif args.action == "stop":
            cluster.stop()
        elif args.action == "env":
            if not cluster.running():
                print(f"slurm_cluster: no cluster runs in {cluster.root}", file=sys.stderr)
                return 1
            print(f"export SLURM_CONF={cluster.conf_path}")
        else:
            up = cluster.running()
            print(f"{cluster.root}: {'running' if up else 'stopped'}")
            return 0 if up else 1
    except ClusterError as exc:
        print(f"slurm_cluster: error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
