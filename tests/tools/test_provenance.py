"""tools/provenance.py: the writer refuses a record that would read as stale, and the
run folder's path is spelled in one place."""

import json
import re
from pathlib import Path

import pytest
from helpers import REPO_ROOT

from tools import provenance
from tools.errors import UserError
from tools.fingerprint import artifact_fingerprint, code_fingerprints, data_fingerprints


def record(root: Path, code: dict, data: dict) -> dict:
    return provenance.provenance_of(
        script="run.py",
        flags=["--seed", "0"],
        slug="demo",
        run="default",
        code=code,
        data=data,
        artifacts={"metrics.json": "sha256:" + "0" * 64},
        uses=[],
        keep=[],
        wall_s=1.234,
        remote={"packages": {}, "machine": {}},
    )


def test_a_fresh_record_is_written_as_sorted_json(tmp_path):
    (tmp_path / "run.py").write_text("print(1)\n")
    (tmp_path / "scene.xml").write_text("<mujoco/>\n")
    fresh = record(
        tmp_path,
        code_fingerprints(tmp_path, ["run.py"]),
        data_fingerprints(tmp_path, ["scene.xml"]),
    )
    written = provenance.provenance_file(tmp_path, fresh)
    assert json.loads(written) == fresh
    assert fresh["command"] == "python run.py --seed 0 --out results/demo/default"
    assert fresh["wall_time_s"] == 1.23


@pytest.mark.parametrize("changed", ["run.py", "scene.xml"])
def test_a_record_that_would_read_stale_is_refused_not_asserted(tmp_path, changed):
    # Was an `assert` (gone under python -O): now one UserError naming the file.
    (tmp_path / "run.py").write_text("print(1)\n")
    (tmp_path / "scene.xml").write_text("<mujoco/>\n")
    code = code_fingerprints(tmp_path, ["run.py"])
    data = data_fingerprints(tmp_path, ["scene.xml"])
    (tmp_path / changed).write_text(
        "print(2)\n" if changed == "run.py" else "<mujoco a='1'/>\n"
    )
    with pytest.raises(
        UserError, match=rf"^{re.escape(changed)}: recorded as .*nothing written"
    ):
        provenance.provenance_file(tmp_path, record(tmp_path, code, data))


def test_stale_is_true_for_a_missing_or_edited_run_and_cached(tmp_path):
    (tmp_path / "run.py").write_text("print(1)\n")
    folder = tmp_path / provenance.run_folder("demo", "default")
    assert provenance.stale(tmp_path, "demo", "default")  # no folder at all
    folder.mkdir(parents=True)
    (folder / "metrics.json").write_text("{}\n")
    fresh = record(tmp_path, code_fingerprints(tmp_path, ["run.py"]), {})
    fresh["artifacts"] = {"metrics.json": artifact_fingerprint(folder / "metrics.json")}
    (folder / "provenance.json").write_bytes(
        provenance.provenance_file(tmp_path, fresh)
    )
    cache = {}
    assert not provenance.stale(tmp_path, "demo", "default", cache)
    (tmp_path / "run.py").write_text("print(2)\n")
    assert not provenance.stale(tmp_path, "demo", "default", cache)  # remembered
    assert provenance.stale(tmp_path, "demo", "default")


def test_the_run_folder_is_spelled_only_by_run_folder():
    # results/<slug>/<run> comes from provenance.run_folder everywhere in tools/ and
    # book/_ext.
    spelled = re.compile(r"""f["']results/\{|["']results["']\s*\)?\s*/""")
    sources = [*REPO_ROOT.glob("tools/*.py"), *REPO_ROOT.glob("book/_ext/*.py")]
    found = [
        f"{path.relative_to(REPO_ROOT)}:{number}"
        for path in sources
        if path.name != "provenance.py"
        for number, line in enumerate(
            path.read_text(encoding="utf-8").splitlines(), start=1
        )
        if spelled.search(line)
    ]
    assert found == []


def test_the_wallclock_machine_names_the_processor_beside_arch_and_cores():
    from tools import provenance

    line = provenance.short_machine()
    assert line.startswith(f"{provenance.platform.machine()}, ")
    assert f"{provenance.available_cores()} cpus" in line
    cpu = provenance.processor()
    assert line.endswith(f", {cpu}") if cpu else line.endswith(" cpus"), line
