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
import atexit
import contextlib
import fcntl
import os
import pwd
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")

DEFAULT_DIR = Path(os.environ.get("ADP_SLURM_DIR", "/tmp/adp-slurm"))
PARTITION = "debug"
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


def install_packages(needed: Mapping[str, str] = NEEDED) -> None:
    """Install, with apt-get, the Debian package of every program of ``needed`` (program ->
    package) that is missing; nothing when all are there."""
    missing = sorted({pkg for prog, pkg in needed.items() if _which(prog) is None})
    if not missing:
        return
    apt_get_install(missing)
    still = [prog for prog in needed if _which(prog) is None]
    if still:
        raise ClusterError(f"after installing {missing}, still missing: {still}")


APT_LOCK = Path(tempfile.gettempdir()) / "adp-tests-apt.lock"
"""The lock that lets one test process at a time run apt-get (see :func:`apt_get_install`)."""


def apt_get_install(packages: Sequence[str]) -> None:
    """``apt-get update`` and ``apt-get install`` the Debian ``packages`` not installed yet,
    one test process at a time: the workers of a parallel test run (pytest-xdist) install
    what their tests need at the same moment, and apt-get refuses to start while another one
    holds its locks.  Each waits for :data:`APT_LOCK`, then installs only what is still
    missing (an earlier holder may have installed it)."""
    if shutil.which("apt-get") is None:
        raise ClusterError(
            f"{list(packages)} are not installed and there is no apt-get to install them"
        )
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    # An apt-get outside the tests holds dpkg's lock for a while: wait for it, do not fail.
    lock = ["-o", "DPkg::Lock::Timeout=600"]
    fd = os.open(APT_LOCK, os.O_RDONLY | os.O_CREAT, 0o644)  # read-only: anyone may lock it
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)  # released when fd is closed
        missing = [p for p in packages if not _deb_installed(p)]
        if not missing:
            return
        print(f"[slurm_cluster] apt-get install {' '.join(missing)}", file=sys.stderr)
        _run(_as_root(["apt-get", *lock, "update", "-qq"]), env=env, timeout=900)
        _run(_as_root(["apt-get", *lock, "install", "-y", "-qq", *missing]), env=env, timeout=1200)
    finally:
        os.close(fd)


def _deb_installed(package: str) -> bool:
    """dpkg has ``package`` installed (not merely known, or removed with its files kept)."""
    try:
        done = subprocess.run(
            ["dpkg-query", "-W", "-f=${Status}", package],
            capture_output=True, text=True, timeout=60, check=False,
        )  # fmt: skip
    except (OSError, subprocess.TimeoutExpired):
        return False
    return done.returncode == 0 and done.stdout.split()[-1:] == ["installed"]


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
    """One single-node cluster whose files all live under ``root``.

    The steps that depend on the nodes (their slurm.conf lines, starting, checking and stopping
    their slurmd) are methods that ``tests/multinode_cluster.py`` overrides; everything else
    (munge, the controller, the configuration's common part, stopping jobs and daemons by pid)
    is shared.
    """

    CLUSTER_NAME = "adptest"
    NEEDED: Mapping[str, str] = NEEDED
    MARKER = MARKER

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
        """All daemons are up and every node answers as idle, mixed or allocated."""
        if not self.conf_path.is_file() or not self._daemons_running():
            return False
        states = self.node_states()
        up = {"idle", "mixed", "allocated", "completing"}
        return bool(states) and all(s in up for s in states.values())

    def _daemons_running(self) -> bool:
        return all(self.daemon_running(d) for d in _DAEMONS)

    def node_states(self) -> dict[str, str]:
        """Each node's state as sinfo reports it (lower case, flags such as ``*`` dropped);
        empty when sinfo cannot be asked."""
        try:
            proc = _run(
                ["sinfo", "-h", "-N", "-o", "%N %T"],
                env=self.client_env(),
                timeout=10,
                check=False,
            )
        except ClusterError:
            return {}
        if proc.returncode != 0:
            return {}
        states = {}
        for line in proc.stdout.splitlines():
            name, _, state = line.strip().partition(" ")
            if name:
                states[name] = state.strip().rstrip("*~#$@").lower()
        return states

    def node_state(self) -> str | None:
        """The state of the (first) node, None when sinfo cannot be asked."""
        states = self.node_states()
        return next(iter(states.values())) if states else None

    # -- start -----------------------------------------------------------------------------------

    def start(self, timeout: float = 60.0) -> None:
        """Install if needed, write the configuration, start the daemons, wait for an idle node.

        Does nothing when this cluster is already running; clears a half-started one first.
        """
        install_packages(self.NEEDED)
        if self.running():
            return
        self.stop()
        for sub in ("state", "spool", "log", "munge-run"):
            shutil.rmtree(self.root / sub, ignore_errors=True)
        for sub in ("state", "spool", "log"):
            (self.root / sub).mkdir(parents=True, exist_ok=True)
        self.jobcomp_path.unlink(missing_ok=True)
        try:
            self._prepare()
            self._start_munge()
            self._write_conf()
            env = self.client_env()
            _run([_require("slurmctld"), "-f", str(self.conf_path)], env=env)
            self._start_nodes()
        except BaseException:
            self.stop()
            raise
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            states = self.node_states()
            if states and all(s == "idle" for s in states.values()):
                return
            time.sleep(0.2)
        logs = "\n".join(self._log_tail(path) for path in self._log_files())
        self.stop()
        raise ClusterError(f"the nodes did not become idle within {timeout:.0f} s\n{logs}")

    def _prepare(self) -> None:
        """Anything the nodes need before the daemons start (nothing on one node)."""

    def _start_nodes(self) -> None:
        """Start the node daemons (here one ``slurmd``, daemonising itself)."""
        _run([_require("slurmd"), "-f", str(self.conf_path)], env=self.client_env())

    def _log_files(self) -> list[Path]:
        return [self.log_dir / f"{d}.log" for d in ("slurmctld", "slurmd")]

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
        lines = [*self._common_conf_lines(), *self._node_conf_lines()]
        self.conf_path.write_text("\n".join(lines) + "\n")

    def _controller_host(self) -> str:
        """The SlurmctldHost value: this machine's short host name."""
        return host_name()

    def _node_conf_lines(self) -> list[str]:
        """The lines that describe the node(s): ports, slurmd's files, NodeName, partition."""
        host = host_name()
        cpus = os.cpu_count() or 1
        return [
            f"SlurmdPort={_free_port()}",
            f"SlurmdSpoolDir={self.root / 'spool'}",
            f"SlurmdPidFile={self.pid_path('slurmd')}",
            f"SlurmdLogFile={self.log_dir / 'slurmd.log'}",
            f"NodeName={host} CPUs={cpus} RealMemory={_real_memory()} State=UNKNOWN",
            f"PartitionName={PARTITION} Nodes=ALL Default=YES MaxTime=INFINITE State=UP",
        ]

    def _common_conf_lines(self) -> list[str]:
        r = self.root
        return [
            self.MARKER,
            f"ClusterName={self.CLUSTER_NAME}",
            f"SlurmctldHost={self._controller_host()}",
            f"SlurmctldPort={_free_port()}",
            "SlurmUser=root",
            "SlurmdUser=root",
            "AuthType=auth/munge",
            "CredType=cred/munge",
            f"AuthInfo=socket={self.munge_socket}",
            f"StateSaveLocation={r / 'state'}",
            f"SlurmctldPidFile={self.pid_path('slurmctld')}",
            f"SlurmctldLogFile={self.log_dir / 'slurmctld.log'}",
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
        ]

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
        self._stop_nodes(timeout)
        for daemon in ("slurmctld", "munged"):
            self._stop_daemon(daemon, timeout)
        self._kill_leftovers()
        self._after_stop()

    def _stop_nodes(self, timeout: float) -> None:
        self._stop_daemon("slurmd", timeout)

    def _after_stop(self) -> None:
        """What the nodes leave to clean up once every daemon is gone (nothing on one node)."""

    def _stop_daemon(self, daemon: str, timeout: float) -> None:
        stop_pid(self._pid(daemon), daemon, timeout)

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


def host_name() -> str:
    """This machine's short host name."""
    return socket.gethostname().split(".")[0]


def stop_pid(pid: int | None, name: str, timeout: float = 20.0) -> None:
    """SIGTERM ``pid`` if it runs ``name``, SIGKILL after ``timeout`` s; wait until it is gone."""
    if pid is None or not _pid_alive(pid, name):
        return
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGTERM)
    deadline, killed = time.monotonic() + timeout, False
    while _pid_alive(pid, name):
        if time.monotonic() > deadline:
            if killed:
                raise ClusterError(f"{name} (pid {pid}) survived SIGKILL for {timeout:.0f} s")
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
            deadline, killed = time.monotonic() + timeout, True
        time.sleep(0.05)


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


class ClusterSession:
    """The cluster of one kind shared by every module of one test session.

    ``acquire`` is the body of a session-scoped fixture: it reuses a running test cluster that
    ``existing`` finds (left running), or starts ``make(fresh /tmp folder)`` (not pytest's
    tmp_path: munged must traverse every parent folder) and stops it, removing the folder, when
    the last user's teardown runs, also after failures, and at interpreter exit if the
    teardown never ran (an interrupted session).  With ``export_conf`` SLURM_CONF is set in
    os.environ meanwhile, so subprocesses and cluster/ find the cluster.
    """

    def __init__(
        self,
        make: Callable[[Path], SlurmCluster],
        existing: Callable[[], SlurmCluster | None],
        prefix: str,
        *,
        export_conf: bool,
    ) -> None:
        self.make, self.existing, self.prefix = make, existing, prefix
        self.export_conf = export_conf
        self.cluster: SlurmCluster | None = None
        self.owned = False  # started here, so stopped here
        self.users = 0
        self.old_conf: str | None = None
        self._atexit = False

    def acquire(self) -> Iterator[SlurmCluster]:
        if self.cluster is None:
            reused = self.existing()
            if reused is not None:
                self.cluster, self.owned = reused, False
            else:
                fresh = self.make(Path(tempfile.mkdtemp(prefix=self.prefix)))
                if not self._atexit:
                    atexit.register(self.release_all)
                    self._atexit = True
                try:
                    fresh.start()
                except BaseException:
                    fresh.stop()
                    shutil.rmtree(fresh.root, ignore_errors=True)
                    raise
                self.cluster, self.owned = fresh, True
                if self.export_conf:
                    self.old_conf = os.environ.get("SLURM_CONF")
                    os.environ["SLURM_CONF"] = str(fresh.conf_path)
        cluster = self.cluster
        self.users += 1
        try:
            yield cluster
        finally:
            self.users -= 1
            if self.users == 0:
                self.release_all()

    def release_all(self) -> None:
        """Stop the cluster this session started (if any); safe to call twice."""
        cluster, owned = self.cluster, self.owned
        self.cluster, self.owned, self.users = None, False, 0
        if cluster is None or not owned:
            return
        try:
            cluster.stop()
        finally:
            shutil.rmtree(cluster.root, ignore_errors=True)
            if self.export_conf:
                if self.old_conf is None:
                    os.environ.pop("SLURM_CONF", None)
                else:
                    os.environ["SLURM_CONF"] = self.old_conf
                self.old_conf = None


_SESSION = ClusterSession(SlurmCluster, existing_cluster, "adp-slurm-", export_conf=True)


def session_cluster() -> Iterator[SlurmCluster]:
    """Body of the ``slurm_cluster`` fixture: one single-node cluster per test session.

    Reuses a running test cluster named by SLURM_CONF (left running); otherwise starts one
    and stops it at the end of the session (see :class:`ClusterSession`).
    """
    yield from _SESSION.acquire()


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


JOB_SIGNALS = (signal.SIGTERM, signal.SIGHUP, signal.SIGUSR1, signal.SIGUSR2)
"""The signals SLURM and the job scripts send.  A process inherits its starter's ignored and
blocked signals, and a shell cannot trap a signal that was ignored or blocked when it started:
its trap then never runs, and a job shell waits for its processes for ever."""


def as_slurmstepd_starts_it() -> None:
    """A ``preexec_fn`` for a job script run without SLURM: the job signals at their default
    action and unblocked, as slurmstepd starts a batch script, whatever the test process (the
    tests before) made of them (conftest's guard names a test that leaves one so)."""
    for s in JOB_SIGNALS:
        signal.signal(s, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, JOB_SIGNALS)


def signal_state(pid: int) -> str:
    """The blocked, ignored and caught signal masks of a process, from /proc."""
    try:
        lines = Path(f"/proc/{pid}/status").read_text().splitlines()
    except OSError as exc:
        return f"unreadable ({exc})"
    return "; ".join(x for x in lines if x.startswith(("SigBlk", "SigIgn", "SigCgt")))


def catches(pid: int, sig: signal.Signals) -> bool:
    """Whether the process has a handler (a shell: a trap) for the signal and does not block
    it, from /proc."""
    masks = {}
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        key, _, value = line.partition(":")
        if key in ("SigCgt", "SigBlk"):
            masks[key] = bool(int(value.strip(), 16) >> (sig - 1) & 1)
    return masks.get("SigCgt", False) and not masks.get("SigBlk", True)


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
