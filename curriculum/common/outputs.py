"""Output folders this project may replace, and how a run replaces one without losing it.

A folder a command writes (a demo dataset, a bc.py run) carries a marker file,
``MARKER`` = ``zero2robot-output.json``, naming what wrote it. A command replaces an
existing folder only if it is empty or carries the marker of the same kind; anything else
(a git checkout, ``.``, someone's notes) is refused with one line saying what is there.

A run writes into a hidden staging sibling, ``.NAME.partial-*``, which holds the marker
from its first moment. Only a finished run is swapped in (two renames), so the folder
always holds all of the old outputs or all of the new ones. Ctrl-C, SIGTERM or an error
removes the staging folder; one left by a SIGKILL is recognised by its marker and
removed by the next run into the same place.
"""

import atexit
import json
import os
import shutil
import signal
import sys
import tempfile
import time
from pathlib import Path

MARKER = "zero2robot-output.json"
WRITER = "zero2robot"


def write_marker(folder: Path, kind: str) -> None:
    text = json.dumps({"written_by": WRITER, "kind": kind}) + "\n"
    (Path(folder) / MARKER).write_text(text, encoding="utf-8")


def is_ours(folder: Path, kind: str) -> bool:
    """True if ``folder`` carries this project's marker for ``kind``."""
    try:
        mark = json.loads((Path(folder) / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(mark, dict) and mark == {"written_by": WRITER, "kind": kind}


def describe(folder: Path) -> str:
    """A few words on what a folder holds, for a refusal message."""
    names = sorted(p.name for p in Path(folder).iterdir())
    if ".git" in names:
        return "a git repository (.git)"
    shown = ", ".join(names[:4]) + (", ..." if len(names) > 4 else "")
    return f"{len(names)} entries ({shown})"


def refusal(out: Path, kind: str, holds: tuple[str, ...] = ()) -> str | None:
    """Why ``out`` may not be (re)placed by a ``kind`` output, or None if it may.

    ``holds``: files an output of this kind always has (a dataset's meta/info.json).
    """
    out = Path(out)
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        return f"{out} exists and is not a folder"
    if not out.exists() or not any(out.iterdir()):
        return None
    if is_ours(out, kind) and all((out / name).is_file() for name in holds):
        return None
    return (
        f"{out} holds {describe(out)}, not a {kind} this project wrote (no {MARKER}); "
        "refusing to replace it: choose another folder"
    )


def clean_stale_staging(out: Path, kind: str) -> None:
    """Remove staging folders that an earlier, killed run into ``out`` left behind."""
    out = Path(out).absolute()
    for stale in out.parent.glob(f".{out.name}.partial-*"):
        if stale.is_dir() and is_ours(stale, kind):
            shutil.rmtree(stale, ignore_errors=True)


def make_staging(out: Path, kind: str) -> Path:
    """A new hidden sibling of ``out`` carrying the marker; raises OSError if it cannot be made."""
    out = Path(out).absolute()
    parent = out.parent
    if parent.exists() and not parent.is_dir():
        raise NotADirectoryError(f"{parent} is a file, not a folder")
    parent.mkdir(parents=True, exist_ok=True)
    clean_stale_staging(out, kind)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=parent))
    os.chmod(staging, 0o755)  # mkdtemp makes it private; outputs are for everyone
    write_marker(staging, kind)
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


class StagedOutput:
    """A script's output folder, written in staging and swapped in by ``commit()``.

    Created before any expensive work, so a bad ``--out`` fails at once, with one line.
    Until ``commit()``, Ctrl-C or SIGTERM exits with one line and nothing at ``out`` changes.
    """

    def __init__(self, out: Path, kind: str, program: str):
        self.out, self.kind, self.program = Path(out), kind, program
        problem = refusal(self.out, kind)
        if problem is None:
            try:
                self.path = make_staging(self.out, kind)
            except OSError as error:
                problem = f"cannot write to {self.out} ({error.strerror or error})"
        if problem:
            sys.exit(f"{program}: error: --out {problem}")
        atexit.register(self.abandon)
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, self._interrupted)

    def _interrupted(self, signum, frame):
        sys.exit(f"\n{self.program}: interrupted; {self.out} left as it was")

    def abandon(self) -> None:
        """Drop the staging folder (a no-op after ``commit``)."""
        shutil.rmtree(self.path, ignore_errors=True)

    def commit(self) -> Path:
        """Swap the finished outputs into place; returns the output folder."""
        for signum in (signal.SIGINT, signal.SIGTERM):  # the swap itself is not interrupted
            signal.signal(signum, signal.SIG_IGN)
        swap_in(self.path, self.out)
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(
                signum, signal.SIG_DFL if signum == signal.SIGTERM else signal.default_int_handler
            )
        return self.out
