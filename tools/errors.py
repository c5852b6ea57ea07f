"""User errors (bad input, reported plainly as `file:LINE: message`) versus bugs
(tracebacks)."""

from pathlib import Path


class UserError(Exception):
    """Bad input. The CLI prints it as one line and exits 1; it never shows a
    traceback."""

    def __init__(self, path: Path | str, line: int | None, message: str):
        self.path, self.line, self.message = str(path), line, message
        super().__init__(str(self))

    def __str__(self) -> str:
        where = f"{self.path}:{self.line}" if self.line else self.path
        return f"{where}: {self.message}"


class UserErrors(Exception):
    """Several independent user errors found in one pass (e.g. one per chapter)."""

    def __init__(self, errors: list[UserError]):
        self.errors = errors
        super().__init__("\n".join(map(str, errors)))


def read_text(path: Path, rel: str) -> str:
    """A user's file as text; bytes that are not UTF-8 are a user error naming their
    line."""
    data = path.read_bytes()
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        line = data[: error.start].count(b"\n") + 1
        raise UserError(
            rel,
            line,
            f"not UTF-8 text (byte {data[error.start]:#04x} at offset {error.start}); "
            "save the file as UTF-8",
        ) from None
