"""`python -m tools results --cluster ADDRESS`: the declared runs as tasks on an
existing Ray cluster.

Each run is one Ray task asking for its declaration's `cpus:` (default 1). The task runs
the same command line as a local run, `python SCRIPT FLAGS --out TEMP`, in a copy of the
caller's checkout that Ray ships to the worker (a working_dir made of the repo's tracked
files, as they are on disk; outputs/, .venv and _build left out, except the demo dataset
the runs train on), so a worker never runs code of its own and trains on the caller's
demos. The task sends the run's --out back as a tar; the caller unpacks it where a local
run would have left it and lands it through the same commit (tools/runs.py: the same
checks, the same Transaction, the same provenance writer). Provenance gets the worker's
packages and machine, and `ran_on`, which no check reads.

Unlike a local run, a failed run does not stop the others: a cluster's runs are long and
were paid for, so every run that succeeded lands and each failed one is one error line.

This is the only module that imports ray (the optional extra `cluster`), and only when
called.
"""

import io
import ipaddress
import os
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import tarfile
import tempfile
import threading
import time
import zipfile
from pathlib import Path

from tools.errors import UserError
from tools.landing import Run, commit
from tools.runs import print_log_tail, run_environment, say

INSTALL = "pip install -e .[cluster]"
# Never shipped: made by runs, installs and builds, and large (tracked files there are
# rare).
NOT_SHIPPED = ("outputs", ".venv", "_build")
# Except the one output the reference runs read: `make demos`'s dataset, which every
# chapter's runs train on (a few MB). Shipped when it exists, so a worker trains on the
# caller's demos.
SHIPPED_INPUTS = ("outputs/pusht-demos",)
# to open the head's port; Ray itself retries a dead address for minutes
CONNECT_TIMEOUT_S = 10
# For Ray to join a cluster at an address that answers: ray.init has no time limit of
# its own.
INIT_DEADLINE_S = 20
# a cancelled run gets this long to stop before its worker is killed
CANCEL_GRACE_S = 10


def rerun_on_cluster(
    root: Path, runs: list[Run], workdir: Path, *, address: str
) -> int:
    ray = import_ray(address)
    checkout = ship(root, runs, workdir / "checkout.zip")
    connect(ray, address, checkout)
    try:
        refuse_too_big(ray, runs)
        failed = execute(ray, runs, workdir, address)
    finally:
        ray.shutdown()
    for run, message in failed:
        print_log_tail(run)
        print(
            f"error: {run.label}: {message} (full log: {run.log}); not written",
            file=sys.stderr,
        )
    landed = [run for run in runs if all(run is not r for r, _ in failed)]
    if landed:
        # raises UserError (nothing written) if an output is unusable
        commit(root, landed, None)
    if not failed:
        shutil.rmtree(workdir, ignore_errors=True)
    return 1 if failed else 0


def import_ray(address: str):
    host = address.rsplit(":", 1)[0].strip("[]")
    if host == "localhost" or is_loopback(host):
        # Ray replaces a loopback address by the machine's network address, where a head
        # bound to 127.0.0.1 does not listen; this setting keeps it (it must be set
        # before the import).
        os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    try:
        import ray
    except ImportError:
        raise UserError(
            "--cluster", None, f"needs Ray, which is not installed; fix: {INSTALL}"
        ) from None
    return ray


def is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def tracked_files(root: Path) -> list[str]:
    """The repo's files git tracks, as repo paths, less NOT_SHIPPED and files deleted on
    disk."""
    try:
        listed = subprocess.run(
            ["git", "ls-files", "-z", "--cached"],
            cwd=root,
            capture_output=True,
            check=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError) as error:
        detail = getattr(error, "stderr", b"") or str(error).encode()
        raise UserError(
            root,
            None,
            "--cluster ships the repo's tracked files, but `git ls-files` failed here"
            f" ({detail.decode(errors='replace').strip().splitlines()[0]}); nothing"
            " was run",
        ) from None
    names = sorted({name.decode() for name in listed.split(b"\0") if name})
    return [
        name
        for name in names
        if name.split("/")[0] not in NOT_SHIPPED and (root / name).is_file()
    ]


def ship(root: Path, runs: list[Run], zip_path: Path) -> Path:
    """A zip of the tracked files for Ray's working_dir. Every file a run's provenance
    will name must be in it, or the cluster would run something else than what is
    recorded."""
    files = tracked_files(root)
    shipped = set(files)
    for run in runs:
        for name in [run.script, *run.uses, *run.code, *run.data]:
            if name not in shipped:
                raise UserError(
                    name,
                    None,
                    f"run {run.label} needs it, but git does not track it, so the"
                    " cluster would not get it (--cluster ships the tracked files);"
                    " fix: git add it; nothing was run",
                )
    inputs = sorted(
        path.relative_to(root).as_posix()
        for folder in SHIPPED_INPUTS
        for path in (root / folder).rglob("*")
        if path.is_file()
    )
    # Fixed dates and sorted names: the same checkout makes the same zip, which Ray
    # caches.
    with zipfile.ZipFile(zip_path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name in [*files, *inputs]:
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.external_attr = ((root / name).stat().st_mode & 0o777 | 0o100000) << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, (root / name).read_bytes())
    return zip_path


def connect(ray, address: str, checkout: Path) -> None:
    """Join the cluster at ADDRESS with the shipped checkout; one line if it cannot be
    reached."""
    if address != "auto":
        host, _, port = address.rpartition(":")
        if not (host and port.isdigit()):
            raise UserError(
                "--cluster", None, f"{address!r} is not HOST:PORT (or auto)"
            )
        # Ray would retry an address nobody answers at for minutes; a socket says it now
        try:
            socket.create_connection(
                (host.strip("[]"), int(port)), CONNECT_TIMEOUT_S
            ).close()
        except OSError as error:
            raise UserError(
                "--cluster",
                None,
                f"no Ray cluster answers at {address} ({error.strerror or error});"
                " start one with `ray start --head`, or check the address; nothing"
                " was run",
            ) from None

    # Ray's C++ side logs every retry of a connection to stderr, and the outcome reaches
    # us as an exception (or as the deadline): stderr is set aside while Ray connects.
    stderr = os.dup(2)

    # ray.init blocks in C++, where neither an exception nor Ctrl-C reaches
    def give_up() -> None:
        os.write(
            stderr,
            f"error: --cluster: {address} answers, but no Ray cluster joined within "
            f"{INIT_DEADLINE_S} s (is it a Ray head's port?); nothing was run\n".encode(),
        )
        shutil.rmtree(checkout.parent, ignore_errors=True)
        os._exit(1)  # nothing was run or written

    watchdog = threading.Timer(INIT_DEADLINE_S, give_up)
    watchdog.daemon = True
    watchdog.start()
    sys.stderr.flush()
    noise = tempfile.TemporaryFile()
    os.dup2(noise.fileno(), 2)
    try:
        ray.init(
            address=address,
            runtime_env={"working_dir": str(checkout)},
            log_to_driver=False,  # a run's output goes to its log, as locally
            logging_level="ERROR",
        )
    except KeyboardInterrupt:
        raise UserError("results", None, "interrupted; nothing was run") from None
    # Ray raises many kinds here (ConnectionError, RuntimeError, ...)
    except Exception as error:
        raise UserError(
            "--cluster",
            None,
            f"cannot use the Ray cluster at {address}: {first_line(error)}; nothing"
            " was run",
        ) from None
    finally:
        watchdog.cancel()
        os.dup2(stderr, 2)
        os.close(stderr)
        noise.close()


def refuse_too_big(ray, runs: list[Run]) -> None:
    """A run asking more CPUs than any node has would wait for ever: refused before
    anything runs."""
    largest = max(
        (node["Resources"].get("CPU", 0) for node in ray.nodes() if node.get("Alive")),
        default=0,
    )
    for run in runs:
        if run.cpus > largest:
            raise UserError(
                run.chapter.rel,
                None,
                f"run {run.name} asks for cpus: {run.cpus}, but the largest node of the"
                f" cluster has {largest:g}; nothing was run",
            )


def execute(ray, runs: list[Run], workdir: Path, address: str) -> list[tuple[Run, str]]:
    """Submit every run, then collect each as it finishes. Ctrl-C cancels the runs still
    going."""
    # a run that died is reported, not run twice
    task = ray.remote(max_retries=0)(run_here)
    going = {}
    for run in runs:
        base = workdir / run.chapter.slug / run.name
        run.out, run.log = base / "out", base / "run.log"
        base.mkdir(parents=True)
        going[task.options(num_cpus=run.cpus).remote(run.script, run.flags)] = run
    say(
        f"results: {len(runs)} run(s) on the Ray cluster at {address}; logs under"
        f" {workdir}"
    )
    for run in runs:
        say(f"[submitted] {run.label}: {command(run)} (cpus: {run.cpus})")
    failed, done = [], 0
    try:
        while going:
            ready, _ = ray.wait(list(going), num_returns=1, timeout=0.5)
            for ref in ready:
                run = going.pop(ref)
                done += 1
                problem = collect(ray, ref, run)
                if problem:
                    failed.append((run, problem))
                    say(f"[FAILED {done}/{len(runs)}] {run.label}")
                else:
                    say(f"[done {done}/{len(runs)}] {run.label} in {run.wall_s:.1f} s")
    except KeyboardInterrupt:
        cancel(ray, going)
        raise UserError(
            "results",
            None,
            "interrupted; the cluster's runs were cancelled; nothing written",
        ) from None
    return failed


def collect(ray, ref, run: Run) -> str | None:
    """Unpack a finished task's log and --out where a local run leaves them; what
    failed, if any."""
    try:
        result = ray.get(ref)
    except ray.exceptions.RayError as error:
        run.log.write_text("(no log: the run did not finish on the cluster)\n")
        if isinstance(
            error, ray.exceptions.WorkerCrashedError | ray.exceptions.NodeDiedError
        ):
            return (
                f"the Ray worker running `{command(run)}` died before the run finished"
            )
        return f"`{command(run)}` failed on the cluster: {first_line(error)}"
    run.log.write_bytes(result["log"])
    run.wall_s = result["wall_s"]
    if result["returncode"] != 0:
        return (
            f"`{command(run)}` exited with status {result['returncode']} on the cluster"
        )
    try:
        with tarfile.open(fileobj=io.BytesIO(result["out"])) as archive:
            # nothing outside run.out, no odd files
            archive.extractall(run.out, filter="data")
    except (tarfile.TarError, OSError) as error:
        return (
            f"`{command(run)}` left an --out that cannot be brought back"
            f" ({first_line(error)})"
        )
    if not (run.out / "metrics.json").is_file():
        return f"`{command(run)}` wrote no metrics.json to its --out"
    run.imports = run.out.parent / "imports"
    run.imports.mkdir()
    for name, report in result["imports"].items():
        (run.imports / Path(name).name).write_bytes(report)
    run.ran_in = result["checkout"]
    run.remote = {
        "packages": result["packages"],
        "machine": result["machine"],
        "ran_on": {
            "engine": "ray",
            "ray": ray.__version__,
            "node": result["node"][:16],
        },
    }
    return None


def cancel(ray, going: dict) -> None:
    """Cancel the runs (a KeyboardInterrupt in each task, which stops its run); kill
    what lingers."""
    for ref in going:
        ray.cancel(ref)
    _, lingering = ray.wait(list(going), num_returns=len(going), timeout=CANCEL_GRACE_S)
    for ref in lingering:
        ray.cancel(ref, force=True)
    for run in going.values():
        print(f"[cancelled] {run.label}", flush=True)


def command(run: Run) -> str:
    return shlex.join(["python", run.script, *run.flags, "--out", "TEMP"])


def first_line(error: BaseException) -> str:
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    return lines[0] if lines else type(error).__name__


# --- on the worker --------------------------------------------------------------------


def run_here(script: str, flags: list[str]) -> dict:
    """The Ray task: the run's command line in the shipped checkout (the task's working
    directory), its --out in a temp folder; returns the exit status, the log, the --out
    as a tar, and what it ran on."""
    import ray

    from tools.provenance import machine, package_versions

    base = Path(tempfile.mkdtemp(prefix="zero2robot-run-"))
    try:
        out, log, imports = base / "out", base / "run.log", base / "imports"
        out.mkdir()
        imports.mkdir()
        started = time.monotonic()
        with log.open("wb") as handle:
            # Under its keeper, as a local run (tools/supervise.py): nothing the run
            # starts outlives it, a cancel or this worker (whose death the keeper sees
            # as the end of its stdin, and by PR_SET_PDEATHSIG).
            process = subprocess.Popen(
                [
                    sys.executable,
                    "-I",
                    str(Path(__file__).with_name("supervise.py")),
                    sys.executable,
                    script,
                    *flags,
                    "--out",
                    str(out),
                ],
                stdin=subprocess.PIPE,
                stdout=handle,
                stderr=subprocess.STDOUT,
                start_new_session=True,
                preexec_fn=die_with_parent,
                # the shipped checkout's code, whatever this worker's venv installs
                env=run_environment(Path.cwd(), imports),
            )
        try:
            # Short waits: ray.cancel raises KeyboardInterrupt between two steps of
            # Python, which one long wait would never reach.
            while (returncode := process.poll()) is None:
                time.sleep(0.1)
        except BaseException:
            process.send_signal(signal.SIGTERM)
            process.wait()
            raise
        finally:
            process.stdin.close()
        return {
            "returncode": returncode,
            "wall_s": time.monotonic() - started,
            "log": log.read_bytes(),
            "out": tar(out) if returncode == 0 else b"",
            # which file each module came from, and the checkout they should be in
            "imports": {p.name: p.read_bytes() for p in imports.glob("*.json")},
            "checkout": str(Path.cwd().resolve()),
            "packages": package_versions(),
            "machine": machine(),
            "node": ray.get_runtime_context().get_node_id(),
        }
    finally:
        shutil.rmtree(base, ignore_errors=True)


def die_with_parent() -> None:
    """In the run's keeper before it starts: SIGTERM when the worker dies (Linux), so a
    killed worker leaves no run behind (its stdin's end says so too)."""
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGTERM)  # 1: PR_SET_PDEATHSIG


def tar(folder: Path) -> bytes:
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w") as archive:
        for path in sorted(folder.rglob("*")):
            archive.add(
                path, arcname=path.relative_to(folder).as_posix(), recursive=False
            )
    return buffer.getvalue()
