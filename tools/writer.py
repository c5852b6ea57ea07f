"""All file writes of the tools go through one Transaction: plan every write, check,
then write.

Files are written atomically and folders replaced whole by the project's one primitive
for both (curriculum/common/atomic.py, curriculum/common/outputs.py's ``Staging``): a
results folder is at any moment either the old one or the new one, and a killed commit
leaves only staging folders that ``clean_leftovers`` (outputs' one rule) removes once
their process is gone. Nothing is written until every check of every planned write
passed.
"""

from pathlib import Path

from tools.errors import UserError


def _outputs():
    """The staged-output rules (curriculum/common/outputs.py), imported when first used:
    a cluster worker imports tools inside a shipped checkout whose curriculum/ may not
    be ours.
    """
    from curriculum.common import outputs

    return outputs


# the marker kind of a folder the tools replace (a results folder), in its staging
# folder
KIND = "tools-folder"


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
        """Plan FOLDER to hold exactly FILES (the caller has checked the folder is ours
        to replace)."""
        self.folders[self._target(path)] = files

    def remove(self, path: Path) -> None:
        self.removals.append(self._target(path))

    def changes(self) -> list[Path]:
        """Planned files whose content differs from what is on disk now (sorted,
        absolute)."""
        return sorted(
            p
            for p, content in self.planned.items()
            if not p.is_file() or p.read_bytes() != content.encode("utf-8")
        )

    def commit(self) -> list[Path]:
        """Stage every folder, write every changed file, swap the folders in, remove
        what is planned. Returns the files written and the folders replaced."""
        staged = {}
        try:
            for target, files in self.folders.items():
                staged[target] = stage(target, files)
        except BaseException as error:
            for staging in staged.values():
                staging.abandon()
            # disk full, no permission, another live commit: one line, nothing written
            if isinstance(error, OSError):
                raise UserError(
                    error.filename or target,
                    None,
                    f"cannot write ({error.strerror or error}); nothing was written",
                ) from None
            raise
        changed = self.changes()
        for target in changed:
            try:
                _write_file(target, self.planned[target])
            # each file is whole or untouched; the ones before it are written
            except OSError as error:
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
        for staging in staged.values():
            staging.commit()
        for target in self.removals:
            target.unlink(missing_ok=True)
        return changed + list(staged)


def _write_file(target: Path, content: str) -> None:
    from curriculum.common.atomic import write_atomically

    target.parent.mkdir(parents=True, exist_ok=True)
    mode = target.stat().st_mode & 0o777 if target.exists() else 0o644
    write_atomically(
        target,
        lambda tmp: tmp.write_text(content, encoding="utf-8", newline="\n"),
        mode=mode,
    )


def stage(target: Path, files: dict[str, bytes]):
    """TARGET's new version holding FILES, staged next to it (outputs.Staging)."""
    staging = _outputs().Staging(target, KIND)
    try:
        for name, data in files.items():
            (staging.path / name).parent.mkdir(parents=True, exist_ok=True)
            (staging.path / name).write_bytes(data)
        staging.path.mkdir(exist_ok=True)  # FILES may be none
    except BaseException:
        # a full disk half-way leaves no staging folder
        staging.abandon()
        raise
    return staging


def leftover(path: Path):
    """The name's parts if PATH is named as a staging folder (outputs.leftover)."""
    return _outputs().leftover(path)


def clean_leftovers(parent: Path) -> tuple[list[Path], list[Path]]:
    """(removed, kept): PARENT's staging folders of killed commits, by outputs' one rule
    (``outputs.clean_leftovers``): a kept one holds the last copy of its target's
    previous content, for the user to move back."""
    return _outputs().clean_leftovers(parent)
