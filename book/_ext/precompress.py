"""Sphinx extension: pre-compressed copies of the site's largest files.

A host that serves pre-compressed files (nginx's `gzip_static on;`, Caddy's
`file_server { precompressed gzip }`, and so on) answers a browser that accepts gzip
with `X.gz` for `X`: level-9 bytes, made once at build time, not its on-the-fly level
on every request. So once the other extensions have written their files (the
playground's wasm builds and policy, the code archive), this one gives every file of the
built site that is over MIN_BYTES and of a type that compresses (COMPRESSIBLE) an `X.gz`
beside it, when that saves at least MIN_SAVING of its bytes; gzip at level 9 with mtime
0, so a rebuild writes the same bytes. `X.br` comes too, only where the `brotli` package
is installed (it is no dependency of the book). A copy that no longer should exist (its
file shrank, stopped compressing, or brotli went away) is removed, so no host sends a
stale one.

The playground's Start button says what such a host sends: `sent_bytes` of each file
it loads (book/_ext/playground.py), decided by the same rule as the copies here. Level 9
takes seconds on the wasm builds, and both the build and `check --html` need those
sizes, so each size is also kept on disk, one small file per content hash and zlib
version, under $ZERO2ROBOT_CACHE (the tests point it into their temp dir), else the
checkout's own _build/.cache/precompress (git-ignored, like the site): a size is only
ever of the bytes it is named by, so nothing there can go stale.
"""

import functools
import gzip
import hashlib
import importlib.util
import os
import zlib
from pathlib import Path

# the checkout's build folder (book/_ext/ is two levels below the root)
REPO_BUILD = Path(__file__).resolve().parents[2] / "_build"

MIN_BYTES = 100_000
MIN_SAVING = 0.10  # a copy at most 90% of its file's bytes, or none
# The site's types that compress; images, fonts and archives are compressed already.
COMPRESSIBLE = frozenset(
    {".html", ".js", ".mjs", ".css", ".json", ".wasm", ".onnx", ".svg", ".xml", ".txt"}
    | {".map", ".ipynb", ".py", ".md"}
)
ENCODINGS = (".gz", ".br")
CACHE_VAR = "ZERO2ROBOT_CACHE"
PRIORITY = 900  # build-finished handlers run by priority: after the default 500


def has_brotli() -> bool:
    return importlib.util.find_spec("brotli") is not None


def encodings() -> tuple[str, ...]:
    """The copies this machine can write: `.gz`, and `.br` where brotli is installed."""
    return ENCODINGS if has_brotli() else ENCODINGS[:1]


def best_encoding() -> str:
    """The name of the encoding that sent_bytes counts: the smallest one written."""
    return "brotli" if has_brotli() else "gzip"


def gzip_bytes(data: bytes) -> bytes:
    """DATA as gzip at level 9, with mtime 0 (the same bytes on every build)."""
    return gzip.compress(data, compresslevel=9, mtime=0)


def _encode(suffix: str, data: bytes) -> bytes:
    if suffix == ".gz":
        return gzip_bytes(data)
    import brotli

    return brotli.compress(data, quality=11)


def _decode(suffix: str, body: bytes) -> bytes | None:
    try:
        if suffix == ".gz":
            return gzip.decompress(body)
        import brotli

        return brotli.decompress(body)
    except Exception:  # noqa: BLE001 (not a copy of anything: write it again)
        return None


def unpacked(copy: Path) -> bytes | None:
    """The bytes the copy COPY (`.gz` or `.br`) holds; None where it unpacks to none."""
    if copy.suffix == ".br" and not has_brotli():
        return None
    return _decode(copy.suffix, copy.read_bytes())


_CACHE: dict[tuple[str, str], bytes] = {}  # (sha256, suffix): the copy, per process


def candidate(path: Path, size: int) -> bool:
    """Whether a file of SIZE bytes at PATH gets copies (those that save enough)."""
    return path.suffix.lower() in COMPRESSIBLE and size > MIN_BYTES


def saves(copy_size: int, size: int) -> bool:
    """Whether a copy of COPY_SIZE bytes of a file of SIZE is worth shipping."""
    return copy_size <= size * (1 - MIN_SAVING)


def compress(data: bytes) -> dict[str, bytes]:
    """{".gz": bytes, ".br": bytes}: the copies of DATA that save enough (see
    MIN_SAVING), whatever its size."""
    digest = hashlib.sha256(data).hexdigest()
    found = {}
    for suffix in encodings():
        if (digest, suffix) not in _CACHE:
            _CACHE[digest, suffix] = _encode(suffix, data)
        if saves(len(_CACHE[digest, suffix]), len(data)):
            found[suffix] = _CACHE[digest, suffix]
    return found


def _cache_dir() -> Path:
    if os.environ.get(CACHE_VAR):
        return Path(os.environ[CACHE_VAR])
    return REPO_BUILD / ".cache" / "precompress"  # beside the site, git-ignored


def _version(suffix: str) -> str:
    if suffix == ".gz":
        return f"zlib{zlib.ZLIB_RUNTIME_VERSION}"
    import brotli

    return f"brotli{getattr(brotli, '__version__', '')}"


def _copy_size(data: bytes, digest: str, suffix: str) -> int:
    """len(_encode(SUFFIX, DATA)), from the disk cache where it is there."""
    if (digest, suffix) in _CACHE:
        return len(_CACHE[digest, suffix])
    kept = _cache_dir() / f"{digest}{suffix}-9-{_version(suffix)}.size"
    try:
        return int(kept.read_text())
    except (OSError, ValueError):
        pass
    _CACHE[digest, suffix] = _encode(suffix, data)
    size = len(_CACHE[digest, suffix])
    try:  # a cache only: a machine where it cannot be written computes again
        kept.parent.mkdir(parents=True, exist_ok=True)
        staged = kept.with_name(f".{kept.name}.{os.getpid()}")
        staged.write_text(str(size))
        staged.replace(kept)
    except OSError:
        pass
    return size


def sent_size(name: str, data: bytes) -> int:
    """What a host serving the pre-compressed copies sends for DATA, a file named NAME:
    its smallest copy the site ships, or DATA itself where it ships none."""
    if not candidate(Path(name), len(data)):
        return len(data)
    digest = hashlib.sha256(data).hexdigest()
    sizes = [_copy_size(data, digest, suffix) for suffix in encodings()]
    return min([len(data), *(n for n in sizes if saves(n, len(data)))])


@functools.lru_cache(maxsize=256)
def _sent(path: str, size: int, mtime_ns: int) -> int:
    return sent_size(path, Path(path).read_bytes())


def sent_bytes(path: Path) -> int:
    """What a host serving the pre-compressed copies sends for PATH: its smallest copy,
    or the file itself where there is none."""
    stat = path.stat()
    return _sent(str(path), stat.st_size, stat.st_mtime_ns)


def _current(target: Path, data: bytes) -> bool:
    """TARGET is already a copy of DATA worth shipping (an incremental build leaves it
    be rather than compress the same bytes again)."""
    if not target.is_file():
        return False
    body = target.read_bytes()
    return saves(len(body), len(data)) and _decode(target.suffix, body) == data


def precompress(folder: Path) -> list[Path]:
    """Write the copies of every file under FOLDER (see the module docstring), removing
    stale ones. Returns the copies written, sorted; a copy that already holds its file's
    bytes is left as it is."""
    written = []
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        if path.suffix.lower() not in COMPRESSIBLE:
            continue  # a `.gz` or `.br` of its own (the code archive) is never touched
        data = path.read_bytes()
        targets = [path.with_name(path.name + suffix) for suffix in ENCODINGS]
        if not candidate(path, len(data)):
            for target in targets:
                target.unlink(missing_ok=True)
            continue
        wanted = None
        for target in targets:
            if target.suffix in encodings() and _current(target, data):
                continue
            wanted = compress(data) if wanted is None else wanted
            if target.suffix in wanted:
                target.write_bytes(wanted[target.suffix])
                written.append(target)
            else:
                target.unlink(missing_ok=True)
    return sorted(written)


def _write(app, exception):
    if exception is not None or app.builder.format != "html":
        return
    precompress(Path(app.outdir))


def setup(app):
    app.connect("build-finished", _write, priority=PRIORITY)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
