"""All file writes go through one Transaction: plan every write, check, then write atomically.

Hand-written because it is small: tempfile in the target's folder + os.replace, which is
atomic per file on POSIX. Nothing is written until every check of every planned file passed.
"""

import os
import tempfile
from pathlib import Path

from tools.errors import UserError


class Transaction:
    def __init__(self, root: Path):
        self.root = root.resolve()
        self.planned: dict[Path, str] = {}

    def write(self, path: Path, content: str) -> None:
        target = (self.root / path).resolve()
        if not target.is_relative_to(self.root):
            raise UserError(path, None, "refusing to write outside the repo")
        self.planned[target] = content

    def changes(self) -> list[Path]:
        """Planned files whose content differs from what is on disk now (sorted, absolute)."""
        return sorted(p for p, content in self.planned.items()
                      if not p.is_file() or p.read_bytes() != content.encode("utf-8"))

    def commit(self) -> list[Path]:
        changed = self.changes()
        for target in changed:
            target.parent.mkdir(parents=True, exist_ok=True)
            mode = target.stat().st_mode & 0o777 if target.exists() else 0o644
            handle, temp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
            try:
                with os.fdopen(handle, "w", encoding="utf-8", newline="\n") as out:
                    out.write(self.planned[target])
                os.chmod(temp, mode)
                os.replace(temp, target)
            except BaseException:
                Path(temp).unlink(missing_ok=True)
                raise
        return changed
