"""Output folders this project may replace, and the one way a folder is replaced whole.

A folder a command writes (a demo dataset, a bc.py run) carries a marker file,
``MARKER`` = ``zero2robot-output.json``, naming what wrote it. A command replaces an
existing folder only if it is empty or carries the marker of the same kind; anything
else (a git checkout, ``.``, someone's notes) is refused with one line saying what is
there. Nor is an output made inside another one (a dataset inside a bc.py run, say):
replacing the outer one would delete it.

``Staging`` is the one way to replace a folder NAME, for the scripts (``StagedOutput``)
and for the tools (tools/writer.py) alike. The new version is built in a hidden sibling,
the staging folder ``.NAME.partial-PID-*``, which holds the marker from its first moment
and is locked (``fcntl.flock`` on the folder) for as long as its process lives. It holds
``new`` (the folder being built) and, during the swap, ``old`` (NAME's previous
content), so a run leaves no other name. Only a finished version is swapped in (two
renames): NAME always holds all of the old version or all of the new one.

The one rule for leftovers (``clean_leftovers``): a staging folder is removed only if it
carries the marker (the project made it) and its process is gone (its lock is free and
the pid in its name is no live process); one that holds ``old`` while NAME is missing is
the last copy of NAME (a kill between the two renames) and is kept, named, and never
removed. A live run's staging folder is never removed, and a second run into the same
place is refused.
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
import threading
from pathlib import Path

MARKER = "zero2robot-output.json"
WRITER = "zero2robot"
# folder -> open descriptor holding its lock (this process's)
_HELD: dict[Path, int] = {}
# --out folders this process's pending StagedOutputs will replace
_REPLACED: list[Path] = []


def write_marker(folder: Path, kind: str) -> None:
    text = json.dumps({"written_by": WRITER, "kind": kind}) + "\n"
    (Path(folder) / MARKER).write_text(text, encoding="utf-8")


def is_ours(folder: Path, kind: str | None = None) -> bool:
    """True if ``folder`` carries this project's marker for ``kind`` (None: any
    kind)."""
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

    The one rule for every leftover-cleaning in the project: a folder in use is never
    removed. The kernel drops a lock when its process dies, however it dies, so a free
    lock means the writer is gone (a pid could have been reused; a lock cannot outlive
    its process).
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
    """Remove and release a staging folder of this process. The marker goes last, so a
    kill half-way leaves a folder that the next run still knows for a leftover of ours.
    """
    staging = Path(staging)
    for entry in staging.iterdir() if staging.is_dir() else ():
        if entry.name != MARKER:
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry, ignore_errors=True)
            else:
                entry.unlink(missing_ok=True)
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
    """The output folder that ``path`` is or lies inside, if any: one a StagedOutput of
    this process will replace, or (``marked``) one with this project's marker, other
    than this process's own staging folders. Whatever lies inside it is deleted when it
    is replaced.
    """
    path = Path(path).absolute().resolve()
    for folder in _REPLACED:
        if path == folder or folder in path.parents:
            return folder
    own = {p.resolve() for p in _HELD}
    for folder in path.parents if marked else ():
        # what this process builds in its own staging folder (bc.py --smoke's demos)
        if own & {folder, *folder.parents}:
            break
        if is_ours(folder):
            return folder
    return None


def refuse_input_inside_output(path: Path, what: str) -> None:
    """Exit with one line if the input ``path`` lies inside an output this run
    replaces."""
    outer = enclosing_output(path, marked=False)
    if outer is not None:
        sys.exit(
            f"error: {what} {path} lies inside {outer}, which this run replaces when it"
            " finishes (deleting it): move it out or choose another --out"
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


# In a staging folder: the version being built, and the previous one during the swap.
NEW, OLD = "new", "old"
# A staging folder's name: `.NAME.partial-PID-RANDOM` (tempfile.mkdtemp's RANDOM)
LEFTOVER = re.compile(r"\.(?P<target>.+)\.partial-(?:(?P<pid>\d+)-)?.*", re.DOTALL)


def leftover(path: Path) -> re.Match | None:
    """The name's parts (``target``, ``pid``) if ``path`` is a folder named as a staging
    folder (whoever made it: ``clean_leftovers`` also asks for the marker)."""
    path = Path(path)
    if path.is_symlink() or not path.is_dir():
        return None
    return LEFTOVER.fullmatch(path.name)


def staging_folders(out: Path) -> list[Path]:
    """The folders named as staging folders of ``out``, next to it."""
    out = Path(out).absolute()
    if not out.parent.is_dir():
        return []
    return sorted(
        p
        for p in out.parent.iterdir()
        if (match := leftover(p)) and match["target"] == out.name
    )


def owner_alive(folder: Path) -> bool:
    """True while the process that made ``folder`` may still be writing it: its lock is
    held (this process's own included), or the pid in its name is another live process.
    A reused pid only keeps a leftover longer; it never lets a live one go."""
    if in_use(folder):
        return True
    match = LEFTOVER.fullmatch(Path(folder).name)
    pid = int(match["pid"]) if match and match["pid"] else None
    return pid is not None and pid != os.getpid() and _alive(pid)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's live process
    except OverflowError:
        return False  # no process has such a pid
    return True


def clean_leftovers(
    parent: Path, target: str | None = None, kind: str | None = None
) -> tuple[list[Path], list[Path]]:
    """(removed, kept): the one rule for the staging folders in ``parent`` (of
    ``target`` and ``kind`` only, if given) that killed runs left.

    Removed: those the project made (named so and carrying the marker) whose process is
    gone (``owner_alive``). Kept: those holding ``old`` while their target is missing,
    the last copy of the target's previous content. Anything else is never touched.
    """
    removed, kept = [], []
    parent = Path(parent)
    for path in sorted(parent.iterdir()) if parent.is_dir() else []:
        match = leftover(path)
        if match is None or target not in (None, match["target"]):
            continue
        if not is_ours(path, kind) or owner_alive(path):
            continue
        if (path / OLD).is_dir() and not (parent / match["target"]).exists():
            kept.append(path)
            continue
        remove_staging(path)
        removed.append(path)
    return removed, kept


def clean_stale_staging(out: Path, kind: str | None = None) -> None:
    """``clean_leftovers`` for the staging folders of ``out`` (and ``kind``) alone."""
    out = Path(out).absolute()
    clean_leftovers(out.parent, out.name, kind)


class Busy(OSError):
    """The output cannot be staged now: another live process is writing it, or a killed
    one left the last copy of its previous content."""


def make_staging(out: Path, kind: str) -> Path:
    """A new, locked staging folder for ``out``, carrying the marker (``kind``).

    Removes the leftovers of killed runs into ``out`` first. Raises ``Busy`` if another
    live run is writing ``out`` or a last copy is in the way, OSError if it cannot be
    made.
    """
    out = Path(out).absolute()
    parent = out.parent
    if parent.exists() and not parent.is_dir():
        raise NotADirectoryError(f"{parent} is a file, not a folder")
    parent.mkdir(parents=True, exist_ok=True)
    _, kept = clean_leftovers(parent, out.name)
    if kept:
        raise Busy(
            f"{kept[0] / OLD} holds the previous {out.name}, left by a run killed while"
            f" swapping it in: move it back to {out}, or remove it"
        )
    prefix = f".{out.name}.partial-{os.getpid()}-"
    staging = Path(tempfile.mkdtemp(prefix=prefix, dir=parent))
    try:
        hold(staging)  # before the marker: a marked folder is always locked while live
        os.chmod(staging, 0o755)  # mkdtemp makes it private; outputs are for everyone
        write_marker(staging, kind)
        others = [s for s in staging_folders(out) if s != staging and in_use(s)]
        if others:
            pid = LEFTOVER.fullmatch(others[0].name)["pid"]
            raise Busy(
                f"another run (process {pid}) is writing {out} now; "
                "wait for it to finish or choose another folder"
            )
    except BaseException:
        remove_staging(staging)
        raise
    return staging


def swap_in(new: Path, out: Path) -> None:
    """Replace ``out`` by the folder ``new`` with two renames; on failure ``out`` is
    restored.

    The previous ``out`` waits beside ``new`` (as ``old``, in its staging folder) until
    the second rename is done. Hand-written: the standard library has no atomic exchange
    of two folders.
    """
    new, out = Path(new).absolute(), Path(out).absolute()
    old = new.with_name(OLD)
    if old.exists() or old.is_symlink():
        raise FileExistsError(errno.EEXIST, "in the way of a swap", str(old))
    had = out.exists()
    if had:
        os.replace(out, old)
    try:
        os.replace(new, out)
    except BaseException:
        if had:
            os.replace(old, out)
        raise
    if had:
        shutil.rmtree(old, ignore_errors=True)


class Staging:
    """A new version of the folder ``out``: built at ``path`` (not made yet) inside a
    locked, marked staging folder, swapped in whole by ``commit()``, or dropped by
    ``abandon()``. Raises as ``make_staging``."""

    def __init__(self, out: Path, kind: str):
        self.out = Path(out).absolute()
        self.folder = make_staging(self.out, kind)
        self.path = self.folder / NEW

    def commit(self) -> Path:
        swap_in(self.path, self.out)
        remove_staging(self.folder)
        return self.out

    def abandon(self) -> None:
        """Drop the staging folder (a no-op after ``commit``)."""
        remove_staging(self.folder)


# OSErrors that are the machine's state, not a bug: one line naming the path is enough.
ENVIRONMENT_ERRNOS = {
    errno.ENOSPC: "the disk is full",
    errno.EDQUOT: "the disk quota is used up",
    errno.EROFS: "the file system is read-only",
    errno.EACCES: "permission denied",
    errno.EPERM: "permission denied",
}


def environment_error(error: BaseException, where: Path | None = None) -> str | None:
    """One line for a full disk, a read-only or forbidden path, or too little memory,
    naming the path (the error's own, else ``where``) or the size; None for any other
    error (a bug: its traceback is wanted). Libraries wrap such errors in their own
    (datasets, pyarrow): the causes are read too.
    """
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
    """One line if ``folder``'s file system is (nearly) full: some writers (torch.save's
    C++ stream) fail on a full disk with an error that carries no errno."""
    try:
        free = shutil.disk_usage(folder).free
    except OSError:
        return None
    if free >= 1 << 20:
        return None
    return f"{ENVIRONMENT_ERRNOS[errno.ENOSPC]} (at {folder}: {free} bytes free)"


def nonfinite(value, where: str = ""):
    """The first ``(key path, value)`` in parsed JSON that is NaN or infinite, or
    None."""
    if isinstance(value, float) and not math.isfinite(value):
        return where or "(top level)", value
    if isinstance(value, (dict, list)):
        for key, item in value.items() if isinstance(value, dict) else enumerate(value):
            found = nonfinite(item, f"{where}.{key}" if where else str(key))
            if found:
                return found
    return None


class StagedOutput(Staging):
    """A script's output folder, written in staging and swapped in by ``commit()``.

    Created before any expensive work, so a bad ``--out`` fails at once, with one line.
    Until ``commit()``, Ctrl-C or SIGTERM exits with one line and nothing at ``out``
    changes; so does a full disk, a read-only path or too little memory, anywhere in the
    script (its ``sys.excepthook`` says which in one line; other errors keep their
    traceback). Inputs inside ``out`` are refused where they are read
    (``enclosing_output``), since the swap would delete them. ``commit()`` refuses a
    JSON file holding NaN or infinity, and marks the folder as ``kind``'s.

    ``path`` is made at once, unless ``create`` is False (a writer that makes it
    itself). ``untouched`` ends each of those lines (default: "OUT left as it was").
    Used in a ``with`` block, a failure drops the staging folder there, and the handlers
    set here go back to what they were (as after ``commit()``): a script can run another
    one in process.
    """

    def __init__(
        self,
        out: Path,
        kind: str,
        program: str,
        untouched: str | None = None,
        create: bool = True,
    ):
        self.kind, self.program = kind, program
        self.untouched = untouched or f"{out} left as it was"
        problem = refusal(Path(out), kind)
        if problem is None:
            try:
                super().__init__(out, kind)
                if create:
                    self.path.mkdir()
            except Busy as error:
                problem = f"--out {error}"
            except OSError as error:
                if hasattr(self, "folder"):
                    remove_staging(self.folder)
                problem = f"cannot write to --out {out} ({error.strerror or error})"
        else:
            problem = f"--out {problem}"
        if problem:
            sys.exit(f"{program}: error: {problem}")
        _REPLACED.append(self.out.resolve())
        atexit.register(self.abandon)
        self._previous_signals = {}
        if threading.current_thread() is threading.main_thread():
            # signal handlers can only be set from the main thread
            for signum in (signal.SIGINT, signal.SIGTERM):
                self._previous_signals[signum] = signal.signal(
                    signum, self._interrupted
                )
        self._previous_hook = sys.excepthook
        sys.excepthook = self._excepthook

    def _interrupted(self, signum, frame):
        sys.exit(f"\n{self.program}: interrupted; {self.untouched}")

    def _environment_line(self, error) -> str | None:
        line = environment_error(error, self.out) or disk_full(self.out.parent)
        return line and f"{self.program}: error: {line}; {self.untouched}"

    def _excepthook(self, kind, error, traceback):
        line = self._environment_line(error)
        if line is None:
            return self._previous_hook(kind, error, traceback)
        print(line, file=sys.stderr)

    def _restore(self) -> None:
        for signum, handler in self._previous_signals.items():
            signal.signal(signum, handler)
        self._previous_signals = {}
        if sys.excepthook == self._excepthook:
            sys.excepthook = self._previous_hook
        atexit.unregister(self.abandon)
        if self.out.resolve() in _REPLACED:  # replaced now, or never will be
            _REPLACED.remove(self.out.resolve())

    def __enter__(self):
        return self

    def __exit__(self, kind, error, traceback):
        self.abandon()
        self._restore()
        if isinstance(error, KeyboardInterrupt):
            raise SystemExit(f"{self.program}: interrupted; {self.untouched}") from None
        line = self._environment_line(error) if isinstance(error, Exception) else None
        if line:
            raise SystemExit(line) from None
        return False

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
                    f"{self.program}: error: {name}: {found[0]} is {found[1]} (not a"
                    f" finite number); {self.untouched}"
                )
        write_marker(self.path, self.kind)
        # the swap itself is not interrupted
        for signum in self._previous_signals:
            signal.signal(signum, signal.SIG_IGN)
        super().commit()
        self._restore()
        return self.out
