"""Nothing lost, nothing damaged: concurrent runs, inputs inside outputs, non-finite
numbers, a full disk, a read-only folder and too little memory, tried on the real
scripts.

Each is one line on stderr, a non-zero exit, and no leftover (no output, no staging
folder).
"""

import ast
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import REPO_ROOT
from hypothesis import given, settings
from hypothesis import strategies as st

from curriculum.common import outputs

BC = REPO_ROOT / "curriculum" / "phase1_imitation" / "ch1.1_bc" / "bc.py"
GEN = REPO_ROOT / "curriculum" / "common" / "envs" / "pusht" / "gen_demos.py"
IMPORT = REPO_ROOT / "curriculum" / "common" / "envs" / "pusht" / "import_demos.py"
ENV = {**os.environ, "PYTHONPATH": str(REPO_ROOT), "TQDM_DISABLE": "1"}


def run(*argv, prefix=(), timeout=300):
    return subprocess.run(
        [*prefix, *map(str, argv)],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        env=ENV,
        timeout=timeout,
    )


def one_line(done, code=1) -> str:
    """The one line on stderr (argparse's usage lines before it aside)."""
    lines = [
        line
        for line in done.stderr.strip().splitlines()
        if not line.startswith(("usage:", " "))
    ]
    assert done.returncode == code and len(lines) == 1, done.stderr[-3000:]
    return lines[0]


def run_and_list(prefix, folder, *argv):
    """Run argv where `prefix` mounts `folder`, and list the folder there (the mount is
    gone after): (CompletedProcess, sorted names in `folder`, the filler file left
    out)."""
    lister = "import os, sys; print(sorted(set(os.listdir(sys.argv[1])) - {'filler'}))"
    script = f'"$@"; rc=$?; "{sys.executable}" -c "{lister}" "{folder}"; exit $rc'
    done = run(*argv, prefix=[*prefix, "sh", "-c", script, "sh"])
    return done, done.stdout.strip().splitlines()[-1]


HOLDER = """
import sys, time
from curriculum.common import outputs
print(outputs.make_staging(sys.argv[1], sys.argv[2]), flush=True)
time.sleep(600)
"""


@pytest.fixture
def live_run():
    """live_run(out, kind): another process that is writing `out` now; its staging
    folder."""
    holders = []

    def start(out, kind):
        holder = subprocess.Popen(
            [sys.executable, "-c", HOLDER, str(out), kind],
            stdout=subprocess.PIPE,
            text=True,
            cwd=REPO_ROOT,
            env=ENV,
        )
        holders.append(holder)
        return holder.pid, Path(holder.stdout.readline().strip())

    yield start
    for holder in holders:
        holder.kill()
        holder.wait()


@pytest.fixture(scope="module")
def dataset(expert_demos):
    """Three real expert episodes, as `make demos` writes them (smaller); copy to
    change."""
    return expert_demos


def a_bc_run(folder: Path) -> Path:
    folder.mkdir(parents=True)
    outputs.write_marker(folder, "bc-run")
    (folder / "metrics.json").write_text("{}\n")
    return folder


# ---- two runs into one --out ---------------------------------------------------------


# a fresh bc.py run (seconds of imports); the edit loop has gen_demos' twin below
@pytest.mark.slow
def test_a_second_bc_run_into_a_live_runs_out_is_refused_and_the_first_keeps_its_work(
    tmp_path, live_run, dataset
):
    pid, staging = live_run(tmp_path / "run", "bc-run")
    (staging / "bc_policy.pt").write_text("the first run's training")
    line = one_line(
        run(sys.executable, BC, "--data", dataset, "--out", tmp_path / "run")
    )
    assert line.startswith(
        f"bc.py: error: --out another run (process {pid}) is writing"
    ), line
    assert (staging / "bc_policy.pt").read_text() == "the first run's training"
    assert sorted(p.name for p in tmp_path.iterdir()) == [staging.name]


def test_a_second_gen_demos_into_a_live_runs_out_is_refused_and_the_first_keeps_its_work(
    tmp_path, live_run
):
    pid, staging = live_run(tmp_path / "demos", "pusht-demos")
    (staging / "dataset").mkdir()
    line = one_line(
        run(
            sys.executable,
            GEN,
            "--episodes",
            "1",
            "--out",
            tmp_path / "demos",
            "--no-video",
        )
    )
    assert line.startswith(
        f"gen_demos: error: --out another run (process {pid}) is writing"
    ), line
    assert (staging / "dataset").is_dir()
    assert sorted(p.name for p in tmp_path.iterdir()) == [staging.name]


# ---- inputs inside the output a run replaces -----------------------------------------


# Each is a bc.py run (seconds of imports): the edit loop tries the link, which bc.py
# must resolve to see it lies inside; `make test` tries all three.
@pytest.mark.parametrize(
    "where",
    [
        pytest.param("smoke-demos", marks=pytest.mark.slow),
        pytest.param("deeper/demos", marks=pytest.mark.slow),
        "a link to it",
    ],
)
def test_data_inside_the_out_that_bc_replaces_is_refused_and_kept(
    tmp_path, dataset, where
):
    run_folder = a_bc_run(tmp_path / "run")
    inside = run_folder / ("smoke-demos" if where == "a link to it" else where)
    shutil.copytree(dataset, inside)
    data = inside
    if where == "a link to it":
        data = tmp_path / "link"
        data.symlink_to(inside)
    before = sorted(str(p) for p in tmp_path.rglob("*"))
    line = one_line(
        run(sys.executable, BC, "--out", run_folder, "--data", data, "--no-rerun")
    )
    assert "--data" in line and f"lies inside {run_folder}" in line, line
    assert sorted(str(p) for p in tmp_path.rglob("*")) == before


@pytest.mark.parametrize("kind", ["bc-run", "pusht-demos"])
def test_gen_demos_refuses_a_dataset_inside_another_output(tmp_path, kind):
    outer = tmp_path / "outer"
    outer.mkdir()
    outputs.write_marker(outer, kind)
    done = run(
        sys.executable, GEN, "--episodes", "1", "--out", outer / "demos", "--no-video"
    )
    line = one_line(done, code=2)
    assert f"lies inside {outer}" in line, line
    assert sorted(p.name for p in outer.iterdir()) == [outputs.MARKER]


# ---- non-finite numbers in a dataset -------------------------------------------------


def demo_features() -> list[str]:
    """demos.FEATURES' names, read from demos.py's source: importing demos imports
    MuJoCo, which collecting the tests must not."""
    tree = ast.parse((REPO_ROOT / "curriculum" / "common" / "demos.py").read_text())
    [features] = [
        node.value
        for node in tree.body
        if isinstance(node, ast.Assign)
        and getattr(node.targets[0], "id", "") == "FEATURES"
    ]
    return [key.value for key in features.keys]


def damaged_copy(dataset, tmp_path, feature, episode, value):
    """A copy of `dataset` whose `feature` holds `value` in one frame of `episode`."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    copy = tmp_path / "damaged"
    shutil.copytree(dataset, copy)
    [parquet] = sorted((copy / "data").rglob("*.parquet"))
    table = pq.read_table(parquet)
    rows = table.to_pylist()
    frame = [i for i, row in enumerate(rows) if row["episode_index"] == episode][3]
    rows[frame][feature][-1] = value
    pq.write_table(pa.Table.from_pylist(rows, schema=table.schema), parquet)
    return copy


@pytest.mark.parametrize("feature", demo_features())
@pytest.mark.parametrize("value", [float("nan"), float("inf"), float("-inf")])
def test_a_dataset_with_a_non_finite_value_is_refused_naming_episode_and_feature(
    dataset, tmp_path, feature, value
):
    from curriculum.common import demos

    damaged = damaged_copy(dataset, tmp_path, feature, 1, value)
    with pytest.raises(SystemExit) as stop:
        demos.load_demos(damaged)
    message = str(stop.value)
    assert (
        f"episode 1, feature {feature!r}, frame 3" in message
        and "not finite" in message
    )


# a bc.py run; the edit loop has load_demos' refusal above, in process
@pytest.mark.slow
def test_bc_on_a_dataset_with_nan_is_one_line_and_writes_nothing(dataset, tmp_path):
    damaged = damaged_copy(
        dataset, tmp_path, "observation.environment_state", 0, float("nan")
    )
    done = run(
        sys.executable, BC, "--data", damaged, "--out", tmp_path / "out", "--no-rerun"
    )
    line = one_line(done)
    assert "episode 0, feature 'observation.environment_state'" in line, line
    assert not (tmp_path / "out").exists() and not list(tmp_path.glob(".out.*"))


# ---- full disk, read-only, too little memory -----------------------------------------


# "fills up" writes two real datasets until the disk is full: slow; "already full" fails
# at the first write, in the edit loop
@pytest.mark.parametrize(
    "fill",
    [pytest.param(False, marks=pytest.mark.slow), True],
    ids=["fills up", "already full"],
)
def test_gen_demos_on_a_full_disk_is_one_line_and_leaves_nothing_each_try(
    tmp_path, small_disk, fill
):
    disk = tmp_path / "disk"
    disk.mkdir()
    for _ in range(2):  # a retry must not add a leftover either
        done, listing = run_and_list(
            small_disk(disk, size="64k", fill=fill),
            disk,
            sys.executable,
            GEN,
            "--episodes",
            "2",
            "--out",
            disk / "demos",
            "--no-video",
        )
        line = one_line(done)
        assert line.startswith("gen_demos: error:") and f"{disk}" in line, line
        assert "the disk is full" in line or "No space left on device" in line, line
        assert listing == "[]"


@pytest.mark.slow  # trains bc.py for an epoch until the disk is full
def test_bc_on_a_full_disk_is_one_line_and_leaves_nothing(
    tmp_path, small_disk, dataset
):
    disk = tmp_path / "disk"
    disk.mkdir()
    done, listing = run_and_list(
        small_disk(disk, size="1m"),
        disk,
        sys.executable,
        BC,
        "--data",
        dataset,
        "--out",
        disk / "run",
        "--epochs",
        "1",
        "--eval_episodes",
        "1",
        "--no-rerun",
        "--device",
        "cpu",
    )
    line = done.stderr.strip().splitlines()[-1]
    assert done.returncode == 1 and "Traceback" not in done.stderr, done.stderr[-3000:]
    assert line.startswith("bc.py: error: the disk is full") and f"{disk}" in line, line
    assert listing == "[]"


@pytest.mark.parametrize("script", ["gen_demos", "import_demos"])
def test_a_read_only_out_is_one_line(tmp_path, small_disk, script, valid_file):
    disk = tmp_path / "disk"
    disk.mkdir()
    argv = (
        [GEN, "--episodes", "1", "--no-video"]
        if script == "gen_demos"
        else [IMPORT, valid_file]
    )
    done = run(
        sys.executable,
        *argv,
        "--out",
        disk / "demos",
        prefix=small_disk(disk, read_only=True),
    )
    line = done.stderr.strip().splitlines()[-1]
    assert done.returncode == 1 and "Traceback" not in done.stderr, done.stderr[-3000:]
    assert f"cannot write to --out {disk / 'demos'} (Read-only file system)" in line, (
        line
    )
    assert list(disk.iterdir()) == []


def test_bc_hidden_dim_that_could_only_exhaust_memory_is_refused_in_one_line(
    tmp_path, dataset
):
    # 300000 wide: 335 GiB of weights. The flag is bounded; past the bound, bc.py's
    # staged output still turns a MemoryError into one line naming the size
    # (outputs.py).
    done = run(
        sys.executable,
        BC,
        "--data",
        dataset,
        "--out",
        tmp_path / "run",
        "--hidden_dim",
        "300000",
        "--no-rerun",
        "--device",
        "cpu",
    )
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr[-3000:]
    assert "--hidden_dim" in lines[-1] and "at most 8192" in lines[-1], lines[-1]
    assert sorted(p.name for p in tmp_path.iterdir()) == []


# ---- flags that could only exhaust the machine ---------------------------------------


@given(st.integers(min_value=-(2**70), max_value=2**70))
@settings(max_examples=60, deadline=None)
def test_gen_demos_image_size_is_bounded_by_the_renderers_framebuffer(size):
    from curriculum.common.envs.pusht import gen_demos

    argv = [
        "--episodes",
        "1",
        "--out",
        "/nonexistent-parent/demos",
        "--image-size",
        str(size),
    ]
    if 8 <= size <= gen_demos.MAX_IMAGE_SIZE:
        assert gen_demos.parse_args(argv).image_size == size
    else:
        with pytest.raises(SystemExit) as stop:
            gen_demos.parse_args(argv)
        assert stop.value.code == 2


def test_gen_demos_huge_image_size_is_one_line(tmp_path):
    done = run(
        sys.executable,
        GEN,
        "--episodes",
        "1",
        "--out",
        tmp_path / "d",
        "--image-size",
        "100000",
    )
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "--image-size must be in [8, 480], got 100000" in done.stderr
    assert list(tmp_path.iterdir()) == []


# ---- import_demos --------------------------------------------------------------------


@pytest.fixture(scope="module")
def valid(tmp_path_factory):
    """One short expert episode as the playground's Download writes it."""
    from curriculum.common.envs.pusht import PushTEnv, ScriptedExpert, import_demos

    env, expert = PushTEnv(), ScriptedExpert()
    seed = import_demos.RECORD_SEEDS[0]
    obs, done = env.reset(seed), False
    expert.reset()
    start, observations, actions = [*env.block_pose(), *env.pusher_xy()], [], []
    while not done and len(actions) < 6:
        action = np.clip(expert.act(obs), -1, 1)
        observations.append([float(v) for v in obs])
        actions.append([float(v) for v in action])
        obs, _, done, info = env.step(action)
    episode = {
        "seed": seed,
        "start": start,
        "observations": observations,
        "actions": actions,
        "success": info["success"],
    }
    return {
        "schema": import_demos.SCHEMA,
        "version": import_demos.VERSION,
        "control_hz": PushTEnv.CONTROL_HZ,
        "obs_layout": list(PushTEnv.OBS_LAYOUT),
        "act_layout": list(PushTEnv.ACT_LAYOUT),
        "episodes": [episode],
    }


@pytest.fixture(scope="module")
def valid_file(valid, tmp_path_factory):
    path = tmp_path_factory.mktemp("valid") / "demos.json"
    path.write_text(json.dumps(valid))
    return path


BIG = "1" + "0" * 400
BAD_TEXT = [  # (a JSON edit of the valid file, what the one line says)
    (("observations", 2, 0), "1e39", "observations[2]: 1e+39 is not a finite number"),
    (("observations", 2, 7), "-1e39", "observations[2]: -1e+39 is not a finite number"),
    (("start", 1), BIG, "start: 1000000000"),
    (("observations", 1, 0), "0.9", "observations[1]: pusher_x 0.9 is off the table"),
    (("observations", 1, 3), "-2.5", "observations[1]: block_y -2.5 is off the table"),
    (("start", 0), "1.0", "start: block_x 1 is off the table"),
    (("observations", 1, 4), "1.5", "observations[1]: block_sin_yaw 1.5 is not a sine"),
    (("seed",), BIG, "seed: "),
]


@pytest.mark.parametrize(
    "path, number, message", BAD_TEXT, ids=[b[2][:40] for b in BAD_TEXT]
)
def test_import_refuses_numbers_float32_cannot_hold_and_positions_off_the_table(
    valid, tmp_path, path, number, message
):
    data = json.loads(json.dumps(valid))
    target = data["episodes"][0]
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = "@@"
    (tmp_path / "demos.json").write_text(json.dumps(data).replace('"@@"', number))
    line = one_line(
        run(sys.executable, IMPORT, tmp_path / "demos.json", "--out", tmp_path / "out")
    )
    assert f"episode 0: {message}" in line and line.endswith("nothing written"), line
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "text, message",
    [
        ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
        ('{"schema": ' + "1" * 5000 + "}", "not valid JSON (Exceeds the limit"),
    ],
    ids=["deeply nested", "a 5000-digit integer"],
)
def test_import_of_json_python_cannot_hold_is_one_line(tmp_path, text, message):
    (tmp_path / "demos.json").write_text(text)
    line = one_line(
        run(sys.executable, IMPORT, tmp_path / "demos.json", "--out", tmp_path / "out")
    )
    assert message in line, line
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "value, finite",
    [
        (3.4028234663852886e38, True),
        (-1e38, True),
        (1e39, False),
        (2**128, False),
        (10**400, False),
    ],
)
def test_a_number_passes_exactly_when_it_is_finite_as_float32_at_the_edges(
    value, finite
):
    _check_float32(value, finite)


@given(st.floats(allow_nan=True, allow_infinity=True) | st.integers(-(2**200), 2**200))
def test_a_number_passes_exactly_when_it_is_finite_as_float32(value):
    with np.errstate(over="ignore"):
        _check_float32(value, bool(np.isfinite(np.float32(float(value)))))


def _check_float32(value, finite):
    from curriculum.common.envs.pusht import import_demos

    try:
        import_demos.finite_numbers([value], 1, "where")
    except import_demos.BadDemos as error:
        assert not finite and "is not a finite number" in str(error)
    else:
        assert finite
