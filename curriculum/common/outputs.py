"""Output folders this project may replace, and how a run replaces one without losing it.

A folder a command writes (a demo dataset, a bc.py run) carries a marker file,
``MARKER`` = ``zero2robot-output.json``, naming what wrote it. A command replaces an
existing folder only if it is empty or carries the marker of the same kind; anything else
(a git checkout, ``.``, someone's notes) is refused with one line saying what is there.
Nor is an output made inside another one (a dataset inside a bc.py run, say): replacing
the outer one would delete it.

A run writes into a hidden staging sibling, ``.NAME.partial-PID-*``, which holds the marker
from its first moment and is locked (``fcntl.flock`` on the folder) for as long as its
process lives. Only a finished run is swapped in (two renames), so the folder always holds
all of the old outputs or all of the new ones. Ctrl-C, SIGTERM or an error removes the
staging folder; one left by a SIGKILL is recognised by its marker and its free lock, and
removed by the next run into the same place. A staging folder whose lock is held belongs
to a live run: it is never removed, and a second run into the same place is refused.
"""

import atexit
import errno
import fcntl
import json
import math
import os
import re
import shutil
import signal
import sys
import tempfile
import time
from pathlib import Path

MARKER = "zero2robot-output.json"
WRITER = "zero2robot"
# folder -> open descriptor holding its lock (this process's)
_HELD: dict[Path, int] = {}
_REPLACED: list[Path] = []  # --out folders this process's StagedOutputs will replace


def write_marker(folder: Path, kind: str) -> None:
    text = json.dumps({"written_by": WRITER, "kind": kind}) + "\n"
    (Path(folder) / MARKER).write_text(text, encoding="utf-8")


def is_ours(folder: Path, kind: str | None = None) -> bool:
    """True if ``folder`` carries this project's marker for ``kind`` (None: any kind)."""
    try:
        mark = json.loads((Path(folder) / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    if not (isinstance(mark, dict) and set(mark) == {"written_by", "kind"}):
        return False
    return mark["written_by"] == WRITER and (kind is None or mark["kind"] == kind)


def hold(folder: Path) -> None:
    """Lock ``folder`` for the life of this process (or until ``release``), so that no
    leftover-cleaning, here or in another process, takes it for a dead run's."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BaseException:
        os.close(fd)
        raise
    _HELD[Path(folder)] = fd


def release(folder: Path) -> None:
    """Drop this process's lock on ``folder`` (a no-op if it holds none)."""
    fd = _HELD.pop(Path(folder), None)
    if fd is not None:
        os.close(fd)


def in_use(folder: Path) -> bool:
    """True while a live process (this one included) holds ``folder``'s lock.

    The one rule for every leftover-cleaning in the project: a folder in use is never removed.
    The kernel drops a lock when its process dies, however it dies, so a free lock means the
    writer is gone (a pid could have been reused; a lock cannot outlive its process).
    """
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return False  # gone already, or not a folder we could lock
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True  # held (EWOULDBLOCK)
    finally:
        os.close(fd)  # closing also drops the lock taken just now
    return False


def remove_staging(staging: Path) -> None:
    """Release and remove a staging folder of this process."""
    shutil.rmtree(staging, ignore_errors=True)
    release(staging)


def describe(folder: Path) -> str:
    """A few words on what a folder holds, for a refusal message."""
    names = sorted(p.name for p in Path(folder).iterdir())
    if ".git" in names:
        return "a git repository (.git)"
    shown = ", ".join(names[:4]) + (", ..." if len(names) > 4 else "")
    return f"{len(names)} entries ({shown})"


def enclosing_output(path: Path, marked: bool = True) -> Path | None:
    """The output folder that ``path`` is or lies inside, if any: one a StagedOutput of this
    process will replace, or (``marked``) one with this project's marker, other than this
    process's own staging folders. Whatever lies inside it is deleted when it is replaced."""
    path = Path(path).absolute().resolve()
    for folder in _REPLACED:
        if path == folder or folder in path.parents:
            return folder
    own = {p.resolve() for p in _HELD}
    for folder in path.parents if marked else ():
        if folder not in own and is_ours(folder):
            return folder
    return None


def refuse_input_inside_output(path: Path, what: str) -> None:
    """Exit with one line if the input ``path`` lies inside an output this run replaces."""
    outer = enclosing_output(path, marked=False)
    if outer is not None:
        sys.exit(
            f"error: {what} {path} lies inside {outer}, which this run replaces when it "
            "finishes (deleting it): move it out or choose another --out"
        )


def refusal(out: Path, kind: str, holds: tuple[str, ...] = ()) -> str | None:
    """Why ``out`` may not be (re)placed by a ``kind`` output, or None if it may.

    ``holds``: files an output of this kind always has (a dataset's meta/info.json).
    """
    out = Path(out)
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        return f"{out} exists and is not a folder"
    outer = enclosing_output(out)
    if outer is not None:
        return (
            f"{out} lies inside {outer}, an output of this project that its next run "
            "replaces (deleting what is inside): choose a folder outside it"
        )
    if not out.exists() or not any(out.iterdir()):
        return None
    if is_ours(out, kind) and all((out / name).is_file() for name in holds):
        return None
    return (
        f"{out} holds {describe(out)}, not a {kind} this project wrote (no {MARKER}); "
        "refusing to replace it: choose another folder"
    )


def staging_folders(out: Path) -> list[Path]:
    out = Path(out).absolute()
    return sorted(p for p in out.parent.glob(f".{out.name}.partial-*") if p.is_dir())


def clean_stale_staging(out: Path, kind: str) -> None:
    """Remove staging folders that an earlier, killed run into ``out`` left behind
    (ours by their marker, dead by their free lock); a live run's is never touched."""
    for stale in staging_folders(out):
        if is_ours(stale, kind) and not in_use(stale):
            shutil.rmtree(stale, ignore_errors=True)


class Busy(OSError):
    """Another live process is writing the same output."""


def make_staging(out: Path, kind: str) -> Path:
    """A new, locked hidden sibling of ``out`` carrying the marker.

    Raises ``Busy`` if another live run is writing ``out``, OSError if it cannot be made.
    """
    out = Path(out).absolute()
    parent = out.parent
    if parent.exists() and not parent.is_dir():
        raise NotADirectoryError(f"{parent} is a file, not a folder")
    parent.mkdir(parents=True, exist_ok=True)
    clean_stale_staging(out, kind)
    prefix = f".{out.name}.partial-{os.getpid()}-"
    staging = Path(tempfile.mkdtemp(prefix=prefix, dir=parent))
    try:
        hold(staging)  # before the marker: a marked folder is always locked while live
        os.chmod(staging, 0o755)  # mkdtemp makes it private; outputs are for everyone
        write_marker(staging, kind)
        others = [s for s in staging_folders(out) if s != staging and in_use(s)]
        if others:
            pid = others[0].name.removeprefix(f".{out.name}.partial-").split("-")[0]
            raise Busy(
                f"another run (process {pid}) is writing {out} now; "
                "wait for it to finish or choose another folder"
            )
    except BaseException:
        remove_staging(staging)
        raise
    return staging


def swap_in(new: Path, out: Path) -> None:
    """Replace ``out`` by the folder ``new`` with two renames; on failure ``out`` is restored.

    Hand-written: the standard library has no atomic exchange of two folders.
    """
    out = Path(out).absolute()
    old = None
    if out.exists():
        old = out.with_name(f".{out.name}.old-{os.getpid()}-{time.time_ns()}")
        os.replace(out, old)
    try:
        os.replace(new, out)
    except BaseException:
        if old is not None:
            os.replace(old, out)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


# OSErrors that are the machine's state, not a bug: one line naming the path is enough.
ENVIRONMENT_ERRNOS = {
    errno.ENOSPC: "the disk is full",
    errno.EDQUOT: "the disk quota is used up",
    errno.EROFS: "the file system is read-only",
    errno.EACCES: "permission denied",
    errno.EPERM: "permission denied",
}


def environment_error(error: BaseException, where: Path | None = None) -> str | None:
    """One line for a full disk, a read-only or forbidden path, or too little memory, naming
    the path (the error's own, else ``where``) or the size; None for any other error (a bug:
    its traceback is wanted).
    Libraries wrap such errors in their own (datasets, pyarrow): the causes are read too."""
    seen = []
    while error is not None and error not in seen and len(seen) < 10:
        seen.append(error)
        error = error.__cause__ or error.__context__
    for error in seen:
        line = _environment_error(error, where)
        if line:
            return line
    return None


def _environment_error(error: BaseException, where: Path | None) -> str | None:
    if not isinstance(error, Exception):
        return None  # SystemExit, KeyboardInterrupt: said already
    if isinstance(error, OSError):
        why = ENVIRONMENT_ERRNOS.get(error.errno)
        if why is None and "No space left on device" in str(error):
            why = ENVIRONMENT_ERRNOS[errno.ENOSPC]  # pyarrow's IOError carries no errno
        if why is not None:
            where = error.filename or where
            return f"{why} (at {where})" if where else why
    text = str(error)
    if (
        isinstance(error, MemoryError)
        or "can't allocate memory" in text
        or "out of memory" in text
    ):
        # torch says "allocate 360000000000 bytes" (CPU) or "allocate 20.00 GiB" (CUDA)
        found = re.search(r"allocate (\d+) bytes|allocate ([\d.]+ [KMGT]iB)", text)
        size = ""
        if found:
            size = found[2] or f"{int(found[1]) / 2**30:.1f} GiB"
            size = f" (tried to allocate {size})"
        return f"out of memory{size}: choose smaller sizes"
    return None


def disk_full(folder: Path) -> str | None:
    """One line if ``folder``'s file system is (nearly) full: some writers (torch.save's C++
    stream) fail on a full disk with an error that carries no errno."""
    try:
        free = shutil.disk_usage(folder).free
    except OSError:
        return None
    if free >= 1 << 20:
        return None
    return f"{ENVIRONMENT_ERRNOS[errno.ENOSPC]} (at {folder}: {free} bytes free)"


def nonfinite(value, where: str = ""):
    """The first ``(key path, value)`` in parsed JSON that is NaN or infinite, or None."""
    if isinstance(value, float) and not math.isfinite(value):
        return where or "(top level)", value
    if isinstance(value, (dict, list)):
        for key, item in value.items() if isinstance(value, dict) else enumerate(value):
            found = nonfinite(item, f"{where}.{key}" if where else str(key))
            if found:
                return found
    return None


class StagedOutput:
    """A script's output folder, written in staging and swapped in by ``commit()``.

    Created before any expensive work, so a bad ``--out`` fails at once, with one line.
    Until ``commit()``, Ctrl-C or SIGTERM exits with one line and nothing at ``out`` changes;
    so does a full disk, a read-only path or too little memory, anywhere in the script (its
    ``sys.excepthook`` says which in one line; other errors keep their traceback). Inputs
    inside ``out`` are refused where they are read (``enclosing_output``), since the swap
    would delete them. ``commit()`` refuses a JSON file holding NaN or infinity.
    """

    def __init__(self, out: Path, kind: str, program: str):
        self.out, self.kind, self.program = Path(out), kind, program
        problem = refusal(self.out, kind)
        if problem is None:
            try:
                self.path = make_staging(self.out, kind)
            except Busy as error:
                problem = str(error)
            except OSError as error:
                problem = f"cannot write to {self.out} ({error.strerror or error})"
        if problem:
            sys.exit(f"{program}: error: --out {problem}")
        _REPLACED.append(self.out.absolute().resolve())
        atexit.register(self.abandon)
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, self._interrupted)
        self._previous_hook = sys.excepthook
        sys.excepthook = self._excepthook

    def _interrupted(self, signum, frame):
        sys.exit(f"\n{self.program}: interrupted; {self.out} left as it was")

    def _excepthook(self, kind, error, traceback):
        line = environment_error(error, self.out) or disk_full(self.path)
        if line is None:
            return self._previous_hook(kind, error, traceback)
        print(
            f"{self.program}: error: {line}; {self.out} left as it was", file=sys.stderr
        )

    def abandon(self) -> None:
        """Drop the staging folder (a no-op after ``commit``)."""
        remove_staging(self.path)

    def commit(self) -> Path:
        """Swap the finished outputs into place; returns the output folder."""
        for name in sorted(p.name for p in self.path.glob("*.json")):
            try:
                found = nonfinite(
                    json.loads((self.path / name).read_text(encoding="utf-8"))
                )
            except (OSError, ValueError):
                continue  # not ours to judge here; its writer reads it back
            if found:
                sys.exit(
                    f"{self.program}: error: {name}: {found[0]} is {found[1]} (not a finite "
                    f"number); {self.out} left as it was"
                )
        # the swap itself is not interrupted
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, signal.SIG_IGN)
        swap_in(self.path, self.out)
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(
                signum,
                signal.SIG_DFL
                if signum == signal.SIGTERM
                else signal.default_int_handler,
            )
        return self.out
