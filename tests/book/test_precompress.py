"""book/_ext/precompress.py on small folders: which files get a `.gz` beside them, which
are skipped, that each copy unpacks to its file, that a rerun (or a fresh build of the
same files) writes the same bytes, that stale copies go; and the playground's Start
label, which counts what a host serving those copies sends."""

import gzip
import json
import os
import random
import re
import shutil
import sys
from pathlib import Path

import pytest
import yaml
from helpers import REPO_ROOT, snapshot

sys.path.insert(0, str(REPO_ROOT / "book" / "_ext"))
import precompress  # noqa: E402

KB = 1000


def noise(n: int, seed: int = 0) -> bytes:
    return random.Random(seed).randbytes(n)


def text(n: int) -> bytes:
    """N bytes that compress well (a page's or a script's kind)."""
    line = b"<p class='z2r'>the pusher moves the block toward the target</p>\n"
    return (line * (n // len(line) + 1))[:n]


def mixed(n: int, seed: int = 0) -> bytes:
    """N bytes that compress, but not to nothing (a wasm build's kind)."""
    parts = (text(KB) + noise(200, seed + i) for i in range(n // 1200 + 1))
    return b"".join(parts)[:n]


@pytest.fixture
def site(tmp_path) -> Path:
    root = tmp_path / "html"
    files = {
        "chapters/page.html": text(300 * KB),
        "_static/playground/vendor/engine.wasm": mixed(400 * KB),
        "_static/playground/vendor/loader.mjs": text(150 * KB),
        "_static/theme.css": text(120 * KB),
        "_static/small.js": text(90 * KB),  # under MIN_BYTES
        "_static/playground/ch/policy.onnx": noise(300 * KB),  # does not compress
        "_static/photo.png": text(300 * KB),  # a type that is compressed already
        "_downloads/code.tar.gz": noise(200 * KB),  # an archive: never touched
    }
    for rel, data in files.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_bytes(data)
    return root


COMPRESSED = [
    "_static/playground/vendor/engine.wasm",
    "_static/playground/vendor/loader.mjs",
    "_static/theme.css",
    "chapters/page.html",
]


def copies(root: Path, suffix: str = ".gz") -> list[str]:
    return sorted(
        p.relative_to(root).as_posix()[: -len(suffix)]
        for p in root.rglob(f"*{suffix}")
        if p.relative_to(root).as_posix() != "_downloads/code.tar.gz"
    )


def test_the_large_files_that_compress_get_a_gz_and_the_rest_are_skipped(site):
    written = precompress.precompress(site)
    gz = [p for p in written if p.suffix == ".gz"]
    assert sorted(p.relative_to(site).as_posix() for p in gz) == [
        f"{rel}.gz" for rel in sorted(COMPRESSED)
    ]
    assert copies(site) == sorted(COMPRESSED)
    # small, not compressing, an image, the archive: nothing beside them
    for rel in ["_static/small.js", "_static/playground/ch/policy.onnx"]:
        assert not (site / f"{rel}.gz").exists(), rel
    assert not (site / "_static/photo.png.gz").exists()
    assert not (site / "_downloads/code.tar.gz.gz").exists()
    if not precompress.has_brotli():  # no dependency added for it
        assert copies(site, ".br") == []


def test_each_copy_unpacks_to_its_file_and_is_level_9_with_mtime_0(site):
    precompress.precompress(site)
    for rel in COMPRESSED:
        body = (site / f"{rel}.gz").read_bytes()
        data = (site / rel).read_bytes()
        assert gzip.decompress(body) == data, rel
        assert body[4:8] == b"\0\0\0\0", rel  # the header's mtime
        assert body == gzip.compress(data, compresslevel=9, mtime=0), rel
        assert len(body) <= 0.9 * len(data), rel


def test_a_rerun_and_a_fresh_build_of_the_same_files_write_the_same_bytes(
    site, tmp_path
):
    fresh = tmp_path / "fresh"
    shutil.copytree(site, fresh)
    precompress.precompress(site)
    first = snapshot(site)
    assert precompress.precompress(site) == []  # nothing rewritten
    assert snapshot(site) == first
    precompress._CACHE.clear()  # a new build process compresses from scratch
    precompress.precompress(fresh)
    assert snapshot(fresh) == first


def test_stale_copies_are_rewritten_or_removed(site):
    precompress.precompress(site)
    page, engine = site / "chapters/page.html", site / "_static/playground/vendor"
    page.write_bytes(text(250 * KB) + b"<p>edited</p>")
    (engine / "engine.wasm").write_bytes(mixed(50 * KB))  # now under MIN_BYTES
    (site / "_static/theme.css").write_bytes(noise(200 * KB))  # no longer compresses
    (site / "_static/playground/vendor/loader.mjs.gz").write_bytes(b"not gzip")
    stale_br = site / "chapters/page.html.br"
    stale_br.write_bytes(b"from a build that had brotli")
    written = precompress.precompress(site)
    assert gzip.decompress((site / "chapters/page.html.gz").read_bytes()) == (
        page.read_bytes()
    )
    assert gzip.decompress(
        (site / "_static/playground/vendor/loader.mjs.gz").read_bytes()
    ) == ((site / "_static/playground/vendor/loader.mjs").read_bytes())
    assert not (engine / "engine.wasm.gz").exists()
    assert not (site / "_static/theme.css.gz").exists()
    assert site / "chapters/page.html.gz" in written
    if not precompress.has_brotli():
        assert not stale_br.exists()


def test_sent_bytes_is_the_copy_where_one_is_shipped_else_the_file(site):
    precompress.precompress(site)
    for rel in COMPRESSED:
        assert precompress.sent_bytes(site / rel) == os.path.getsize(site / f"{rel}.gz")
    for rel in ["_static/small.js", "_static/playground/ch/policy.onnx"]:
        assert precompress.sent_bytes(site / rel) == os.path.getsize(site / rel)


def test_a_size_once_computed_is_read_back_from_the_disk_cache(tmp_path, monkeypatch):
    monkeypatch.setenv(precompress.CACHE_VAR, str(tmp_path / "cache"))
    data = mixed(300 * KB, seed=7)
    size = precompress.sent_size("engine.wasm", data)
    assert size == len(precompress.gzip_bytes(data))
    assert len(list((tmp_path / "cache").iterdir())) == 1
    precompress._CACHE.clear()  # another process: it reads the size, compresses nothing

    def refuse(suffix, data):
        raise AssertionError("compressed again")

    monkeypatch.setattr(precompress, "_encode", refuse)
    assert precompress.sent_size("engine.wasm", data) == size
    # other bytes are another entry; a small file or one that does not pay is itself
    with pytest.raises(AssertionError, match="compressed again"):
        precompress.sent_size("engine.wasm", data + b"!")
    assert precompress.sent_size("small.js", text(50 * KB)) == 50 * KB
    assert precompress.sent_size("photo.png", data) == len(data)


def test_the_book_loads_it_and_it_runs_after_the_other_build_finished_hooks():
    config = yaml.safe_load((REPO_ROOT / "book" / "_config.yml").read_text())
    assert config["sphinx"]["local_extensions"]["precompress"] == "_ext"

    class App:
        connected = []

        def connect(self, event, handler, priority=500):
            self.connected.append((event, priority))

    precompress.setup(App())
    assert App.connected == [("build-finished", precompress.PRIORITY)]
    assert precompress.PRIORITY > 500  # the playground's files and the archive first


# ---- the playground's Start label ------------------------------------------------


@pytest.fixture(scope="module")
def assets():
    import playground_assets

    return playground_assets


def test_the_start_label_is_the_compressed_download_and_keeps_the_raw_size(
    assets, tmp_path
):
    from playground_html import start_button

    modules = tmp_path / "web" / "node_modules"
    for name in assets.START_FILES["teleop"]:
        path = modules / assets.VENDOR[name]
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(mixed(2000 * KB, seed=len(name)))
    config = {"env": {"control_hz": 10}}
    weight = assets.start_weight(tmp_path, "teleop", config, None)
    files = [modules / assets.VENDOR[n] for n in assets.START_FILES["teleop"]]
    xml = Path(assets.pusht_env.XML_PATH)
    written = len(json.dumps(config, indent=1).encode())
    assert weight["raw"] == written + xml.stat().st_size + sum(
        p.stat().st_size for p in files
    )
    gz = sum(len(precompress.gzip_bytes(p.read_bytes())) for p in files)
    assert weight["sent"] == written + xml.stat().st_size + gz  # pusht.xml is small
    assert weight["sent"] < 0.6 * weight["raw"]

    shown = start_button(1234, weight, "recorder")
    sent_mb = f"{weight['sent'] / 1e6:.1f} MB"
    assert f"Start the recorder ({sent_mb})</button>" in shown
    assert f'data-sent-bytes="{weight["sent"]}"' in shown
    assert f'data-raw-bytes="{weight["raw"]}"' in shown
    assert '<progress max="1234"' in shown  # the bar counts the decoded bytes
    title = re.search(r'title="([^"]*)"', shown)[1]
    assert "pre-compressed" in title and f"{weight['raw'] / 1e6:.1f} MB" in title
    assert f"{sent_mb} to download ({weight['raw'] / 1e6:.1f} MB unpacked)" in shown
