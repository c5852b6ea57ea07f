"""A run's keeper: `python -I tools/supervise.py COMMAND...` runs COMMAND and makes sure
nothing it started outlives it, or outlives the `tools results` that started this.

    tools results ──(a pipe: this process's stdin)──> supervise.py ──> the run
                                                                        └── what it
                                                                            starts

The run gets its own process group (and session). The keeper ends that group, and on
Linux every process the run left behind (the keeper is their subreaper, so a daemon
that called setsid and whose parent exited is still found), with SIGTERM and, after
GRACE_S, SIGKILL:

- when the run ends: so a run does not return while a process it forked lives on
  (and writes into its --out after the results were landed);
- when the keeper gets SIGTERM, SIGHUP or SIGINT (`tools results` stopping its runs, a
  closed terminal, Ctrl-C);
- when `tools results` dies, however it dies (SIGKILL included): it holds the write end
  of the pipe on the keeper's stdin, which the kernel closes when it goes, and the
  keeper reads end-of-file.

The keeper exits as the run did: its exit status, or the signal that ended it. It
imports nothing from the project (`-I`: no PYTHONPATH, no site of the user), so it runs
the same from any checkout and on a Ray worker (tools/cluster.py).
"""

import os
import select
import signal
import stat
import subprocess
import sys
import time

GRACE_S = 10.0  # a run's processes get this long after SIGTERM before SIGKILL
POLL_S = 0.05
PR_SET_CHILD_SUBREAPER = 36  # <linux/prctl.h>


def main(argv: list[str]) -> int:
    if not argv:
        sys.exit("supervise.py: usage: python -I tools/supervise.py COMMAND...")
    stopping = []

    def stop(signum, _frame) -> None:
        stopping.append(signum)

    for signum in (signal.SIGTERM, signal.SIGHUP, signal.SIGINT):
        signal.signal(signum, stop)
    subreaper()
    run = subprocess.Popen(argv, stdin=subprocess.DEVNULL, start_new_session=True)
    watched = watched_pipe()
    while run.poll() is None and not stopping:
        if watched is None:
            time.sleep(POLL_S)
            continue
        try:
            readable, _, _ = select.select([watched], [], [], POLL_S)
        except InterruptedError:
            continue
        if readable and not os.read(watched, 4096):
            note("the command that started the run is gone; ending the run")
            stopping.append(signal.SIGTERM)
    ended = end_all(run)
    if ended and not stopping:
        note(
            f"the run exited, leaving {len(ended)} process(es) running: ended"
            f" {', '.join(ended)}"
        )
    code = run.wait()
    if stopping:
        return 128 + stopping[0]
    if code < 0:  # ended by a signal: so is the keeper, for the caller to see
        signal.signal(-code, signal.SIG_DFL)
        os.kill(os.getpid(), -code)
        return 128 - code  # the shell's way of saying it, should the signal not end us
    return code


def watched_pipe() -> int | None:
    """Stdin, if it is the pipe from the command that started this (whose end-of-file
    says that command is gone); None otherwise (a terminal, /dev/null, closed)."""
    try:
        return 0 if stat.S_ISFIFO(os.fstat(0).st_mode) else None
    except OSError:
        return None


def subreaper() -> None:
    """On Linux, become the subreaper of what the run starts: a process whose parent
    exits is then this one's child, not init's, and `end_all` finds it."""
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)


def end_all(run: subprocess.Popen) -> list[str]:
    """End the run's process group and every process left below this one: SIGTERM
    once to each, SIGKILL to what is there after GRACE_S; return once none is left.
    Returns 'PID (NAME)' for each process other than the run's own that was ended."""
    deadline, termed, killed, ended = time.monotonic() + GRACE_S, set(), set(), []
    while True:
        reap(run)
        left = [pid for pid in group(run.pid) | children() if alive(pid)]
        if not left:
            return ended
        late = time.monotonic() > deadline
        for pid in left:
            if pid in killed or (pid in termed and not late):
                continue
            if pid != run.pid and pid not in termed:
                ended.append(f"{pid} ({name(pid)})")
            try:
                os.kill(pid, signal.SIGKILL if late else signal.SIGTERM)
            except ProcessLookupError:
                continue
            (killed if late else termed).add(pid)
        time.sleep(POLL_S)


def group(pgid: int) -> set[int]:
    """The processes of process group PGID (Linux: from /proc; elsewhere the group is
    signalled as a whole and stands for itself)."""
    if not os.path.isdir("/proc/self"):
        try:
            os.killpg(pgid, 0)
        except (ProcessLookupError, PermissionError):
            return set()
        return {-pgid}
    found = set()
    for entry in os.listdir("/proc"):
        if entry.isdigit() and stat_field(int(entry), 2) == pgid:
            found.add(int(entry))
    return found


def children() -> set[int]:
    """This process's children (Linux; the orphans it reaps as their subreaper)."""
    if not os.path.isdir("/proc/self"):
        return set()
    me = os.getpid()
    return {
        int(entry)
        for entry in os.listdir("/proc")
        if entry.isdigit() and stat_field(int(entry), 1) == me
    }


def stat_fields(pid: int) -> list[bytes] | None:
    """/proc/PID/stat's fields after the name (state, ppid, pgrp, ...), or None if
    the process is gone."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as file:
            return file.read().rsplit(b")", 1)[1].split()
    except OSError:
        return None


def stat_field(pid: int, index: int) -> int | None:
    """ppid (1) or pgrp (2) of PID, or None if it is gone."""
    fields = stat_fields(pid)
    return None if fields is None else int(fields[index])


def alive(pid: int) -> bool:
    """Whether PID (a -PGID: that group) still runs; a zombie does not."""
    if pid < 0:
        return True
    fields = stat_fields(pid)
    return fields is not None and fields[0] not in (b"Z", b"X")


def reap(run: subprocess.Popen) -> None:
    """Collect the run's status (kept for run.wait) and every other child that has
    exited (orphans this process inherited as their subreaper)."""
    run.poll()
    for pid in children() - {run.pid}:
        try:
            os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:
            pass


def name(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/comm") as file:
            return file.read().strip()
    except OSError:
        return "?"


def note(line: str) -> None:
    print(f"supervise.py: {line}", file=sys.stderr, flush=True)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
