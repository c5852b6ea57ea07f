"""All file writes of the tools go through one Transaction: plan every write, check, then write.

Files are written atomically (a temp file in the target's folder, then os.replace, atomic per file
on POSIX); a folder is replaced whole (staged next to it, then swapped in with two renames), so a
results folder is at any moment either the old one or the new one. Nothing is written until every
check of every planned write passed. Hand-written because it is small and the standard library
has no atomic directory exchange.
"""

import os
import re
import shutil
import tempfile
import time
from pathlib import Path

from tools.errors import UserError


def _outputs():
    """The staged-output rules (curriculum/common/outputs.py), imported when first used: a
    cluster worker imports tools inside a shipped checkout whose curriculum/ may not be ours."""
    from curriculum.common import outputs

    return outputs


class Transaction:
    def __init__(self, root: Path):
        self.root = root.resolve()
        self.planned: dict[Path, str] = {}  # file -> its new text
        # folder -> {relative name: bytes}: its whole new content
        self.folders: dict[Path, dict[str, bytes]] = {}
        self.removals: list[Path] = []  # files to delete

    def _target(self, path: Path) -> Path:
        target = (self.root / path).resolve()
        if not target.is_relative_to(self.root) or target == self.root:
            raise UserError(path, None, "refusing to write outside the repo")
        # planned, so before anything is written
        for parent in target.relative_to(self.root).parents:
            if (self.root / parent).exists() and not (self.root / parent).is_dir():
                raise UserError(
                    parent.as_posix(),
                    None,
                    f"is a file, so {target.relative_to(self.root).as_posix()} "
                    "cannot be written under it; move the file away",
                )
        return target

    def write(self, path: Path, content: str) -> None:
        self.planned[self._target(path)] = content

    def replace_folder(self, path: Path, files: dict[str, bytes]) -> None:
        """Plan FOLDER to hold exactly FILES (the caller has checked the folder is ours to replace)."""
        self.folders[self._target(path)] = files

    def remove(self, path: Path) -> None:
        self.removals.append(self._target(path))

    def changes(self) -> list[Path]:
        """Planned files whose content differs from what is on disk now (sorted, absolute)."""
        return sorted(
            p
            for p, content in self.planned.items()
            if not p.is_file() or p.read_bytes() != content.encode("utf-8")
        )

    def commit(self) -> list[Path]:
        """Stage every folder, write every changed file, swap the folders in, remove what is planned.
        Returns the files written and the folders replaced."""
        staged = {}
        try:
            for target, files in self.folders.items():
                staged[target] = _stage(target, files)
        except BaseException as error:
            for folder in staged.values():
                _outputs().remove_staging(folder)
            # disk full, no permission: one line, nothing written
            if isinstance(error, OSError):
                raise UserError(
                    error.filename or target,
                    None,
                    f"cannot write ({error.strerror}); nothing was written",
                ) from None
            raise
        changed = self.changes()
        for target in changed:
            try:
                _write_file(target, self.planned[target])
            except OSError as error:  # each file is whole or untouched; the ones before it are written
                written = [
                    p.relative_to(self.root).as_posix()
                    for p in changed[: changed.index(target)]
                ]
                raise UserError(
                    target.relative_to(self.root).as_posix(),
                    None,
                    f"cannot write ({error.strerror}); "
                    f"written before it: {', '.join(written) or 'nothing'}",
                ) from None
        for target, folder in staged.items():
            _swap_in(folder, target)
            _outputs().release(folder)
        for target in self.removals:
            target.unlink(missing_ok=True)
        return changed + list(staged)


def _write_file(target: Path, content: str) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    mode = target.stat().st_mode & 0o777 if target.exists() else 0o644
    handle, temp = tempfile.mkstemp(
        dir=target.parent, prefix=f".{target.name}.", suffix=".tmp"
    )
    try:
        with os.fdopen(handle, "w", encoding="utf-8", newline="\n") as out:
            out.write(content)
        os.chmod(temp, mode)
        os.replace(temp, target)
    except BaseException:
        Path(temp).unlink(missing_ok=True)
        raise


def _stage(target: Path, files: dict[str, bytes]) -> Path:
    """A hidden folder next to TARGET (same filesystem, so the swap is a rename) holding FILES."""
    target.parent.mkdir(parents=True, exist_ok=True)
    folder = Path(
        tempfile.mkdtemp(
            prefix=f".{target.name}.staging-{os.getpid()}-", dir=target.parent
        )
    )
    try:
        # in use until swapped in or removed: never taken for a leftover
        _outputs().hold(folder)
        for name, data in files.items():
            (folder / name).parent.mkdir(parents=True, exist_ok=True)
            (folder / name).write_bytes(data)
        os.chmod(folder, 0o755)  # mkdtemp makes it private
    except BaseException:
        # a full disk half-way leaves no staging folder
        _outputs().remove_staging(folder)
        raise
    return folder


def _swap_in(staged: Path, target: Path) -> None:
    """Replace the folder TARGET by STAGED with two renames."""
    old = None
    if target.exists():
        old = target.with_name(f".{target.name}.old-{os.getpid()}-{time.time_ns()}")
        os.replace(target, old)
    os.replace(staged, target)
    if old is not None:
        shutil.rmtree(old)


# The folders _stage and _swap_in leave next to their target when a process dies between steps.
LEFTOVER = re.compile(
    r"^\.(?P<target>.+)\.(?P<kind>staging|old)-(?P<pid>\d+)-[A-Za-z0-9_]+$"
)


def leftover(path: Path) -> re.Match | None:
    """The name's parts if PATH is a staging or old folder that a commit of ours left behind."""
    return (
        LEFTOVER.match(path.name) if path.is_dir() and not path.is_symlink() else None
    )


def clean_leftovers(parent: Path) -> tuple[list[Path], list[Path]]:
    """(removed, kept): remove PARENT's leftover folders of crashed commits (their process is gone).

    A staging folder is a copy that never went in: removed. An old folder is removed only when its
    target exists (the swap finished and only the clean-up was lost); otherwise it is the last copy
    of the target's previous content, so it is kept and named for the user to restore.
    """
    removed, kept = [], []
    for path in sorted(parent.iterdir()) if parent.is_dir() else []:
        match = leftover(path)
        # the project's one rule (outputs.in_use): a folder whose lock is held is a live
        # commit's, this process's included; an old folder has no lock, but its pid
        if match is None or _outputs().in_use(path) or _alive(int(match["pid"])):
            continue
        if match["kind"] == "staging" or (parent / match["target"]).is_dir():
            shutil.rmtree(path)
            removed.append(path)
        else:
            kept.append(path)
    return removed, kept


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        # not mid-swap while it cleans up; its staging folders are held (in_use)
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's live process
    except OverflowError:
        return False  # no process has such a pid
    return True
