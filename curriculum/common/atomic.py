"""Write a file so that a reader sees the old version or the new one, never half of one.

    write_atomically(path, lambda tmp: torch.save(state, tmp))

The writer gets a temporary path in the same folder (so the final rename stays on one
filesystem, where it is atomic), and the file is renamed over ``path`` only once the
writer returns. A crash or Ctrl-C leaves ``path`` as it was and removes the temporary
file. It is the project's one atomic file write: the tools' writes (tools/writer.py) go
through it too.
"""

import os
import tempfile
from pathlib import Path


def write_atomically(path, write, mode: int = 0o644) -> Path:
    """Call ``write(tmp)``, then rename ``tmp`` to ``path`` with ``mode``; return
    ``path``."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        write(tmp)
        os.chmod(tmp, mode)  # mkstemp makes it owner-only; an output is for everyone
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_text_atomically(path, text: str) -> Path:
    """`write_atomically` for UTF-8 text; return ``path``."""
    return write_atomically(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
