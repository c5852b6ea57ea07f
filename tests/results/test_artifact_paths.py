"""No committed artifact carries a path of the machine that made it.

torch's ONNX exporter writes per-node stack traces (site-packages, the script's own
path) unless export_onnx strips them; provenance and metrics must name repo-relative
paths only. The built site gets the same scan in tests/book/test_site.py.
"""

import sys
from pathlib import Path

import pytest
from helpers import REPO_ROOT

# What an absolute path of an exporting machine looks like in a file's bytes.
NEEDLES = (
    str(REPO_ROOT).encode(),
    sys.prefix.encode(),
    b"site-packages",
    b"/home/",
    b"/root/",
)


def machine_paths(folder: Path) -> list[str]:
    found = []
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        data = path.read_bytes()
        found += [
            f"{path.relative_to(folder)}: {n.decode()}" for n in NEEDLES if n in data
        ]
    return found


def test_committed_results_hold_no_absolute_path():
    assert (REPO_ROOT / "results" / "ch1.1-bc" / "default" / "bc_policy.onnx").is_file()
    assert machine_paths(REPO_ROOT / "results") == []


def test_the_scan_finds_a_path_where_there_is_one(tmp_path):
    (tmp_path / "model.onnx").write_bytes(
        b"\x08\x01" + str(REPO_ROOT).encode() + b"/bc.py"
    )
    (tmp_path / "clean.json").write_text('{"script": "curriculum/x.py"}')
    assert machine_paths(tmp_path) == [f"model.onnx: {REPO_ROOT}"]


@pytest.mark.parametrize("needle", [b"site-packages", b"/home/"])
def test_each_kind_of_machine_path_is_caught(tmp_path, needle):
    (tmp_path / "f.bin").write_bytes(b"x" + needle + b"torch/nn/modules/linear.py")
    assert machine_paths(tmp_path) != []
