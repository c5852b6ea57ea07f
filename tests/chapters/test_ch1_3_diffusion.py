"""diffusion.py (chapter 1.3) and its two-mode demonstrations.

The smoke runs train, sample, roll out and export for real; the session starts them
together and the tests share them. The sampler is tested from the chapter's own regions,
the two-mode expert on a few held-out starts.
"""

import ast
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from helpers import REPO_ROOT, metrics
from helpers import run_script as run

DIFFUSION = "curriculum/phase1_imitation/ch1.3_diffusion/diffusion.py"


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    """name -> (completed process, out folder): two identical smoke runs, and one that
    also samples with 1 step and replans every step."""
    base = tmp_path_factory.mktemp("diffusion-smoke")

    def one(name):
        out = base / name
        more = ["--also_steps", "1", "--also_n_action_steps", "1"]
        more = more if name == "also" else []
        return name, (run(DIFFUSION, "--smoke", "--no-rerun", "--out", out, *more), out)

    with ThreadPoolExecutor(2) as pool:
        done = dict(pool.map(one, ("first", "again", "also")))
    for name, (proc, _) in done.items():
        assert proc.returncode == 0, f"{name}: {proc.stderr[-2000:]}"
    return done


@pytest.mark.slow
def test_two_smoke_runs_write_byte_identical_metrics(smoke):
    texts = {(smoke[n][1] / "metrics.json").read_bytes() for n in ("first", "again")}
    assert len(texts) == 1


@pytest.mark.slow
def test_metrics_hold_every_chapters_records_and_gym_pushts_figures(smoke):
    m = metrics(smoke["first"][1])
    assert (m["chunk_size"], m["n_action_steps"], m["denoising_steps"]) == (8, 4, 10)
    assert len(m["episodes"]) == m["eval_episodes"] == 5
    best = [e["max_coverage"] for e in m["episodes"]]
    assert all(e["final_coverage"] <= e["max_coverage"] <= 1 for e in m["episodes"])
    reached = sum(b >= 0.95 for b in best)
    assert m["gym_pusht_successes"] == reached
    score = np.mean(np.minimum(np.array(best) / 0.95, 1.0))
    assert m["gym_pusht_score"] == pytest.approx(score, abs=1e-6)
    split = m["stall_split"]
    assert split["solved"]["episodes"] + split["failed"]["episodes"] == 5
    assert m["demos"]["episodes"] == 8 and m["parity_delta"] < 1e-4
    assert "also" not in m
    # graded as the regression arms are (chunks.graded): hesitation, sides per episode
    sides = m["sides"]
    assert sum(side["episodes"] for side in sides.values()) == 5
    assert sum(side["solved"] for side in sides.values()) == m["successes"]
    for e in m["episodes"]:
        assert 0 <= e["no_progress_share"] <= 1 and 0 <= e["reversal_share"] <= 1
        assert e["pusher_path_m"] >= e["pusher_net_m"] - 1e-6


@pytest.mark.slow
def test_other_samplings_reuse_the_weights_and_leave_the_headline_as_it_was(smoke):
    plain, also = metrics(smoke["first"][1]), metrics(smoke["also"][1])
    assert set(also["also"]) == {"s1", "n1"}
    assert {k: v for k, v in also.items() if k != "also"} == plain
    one_step, replanning = also["also"]["s1"], also["also"]["n1"]
    assert (one_step["denoising_steps"], one_step["n_action_steps"]) == (1, 4)
    assert (replanning["denoising_steps"], replanning["n_action_steps"]) == (10, 1)
    timing = json.loads((smoke["also"][1] / "timing.json").read_text())
    assert set(timing) == {"s10.n4", "s1.n4", "s10.n1"}


@pytest.mark.slow
def test_plan_times_go_beside_the_metrics_not_into_them(smoke):
    timing = json.loads((smoke["first"][1] / "timing.json").read_text())
    assert list(timing) == ["s10.n4"]
    assert timing["s10.n4"]["batch"] == 5
    assert 0 < timing["s10.n4"]["one_plan_ms"] and 0 < timing["s10.n4"]["batch_plan_ms"]
    assert "plan_ms" not in (smoke["first"][1] / "metrics.json").read_text()


@pytest.mark.slow
def test_smoke_demos_record_both_modes_per_episode(smoke):
    record = json.loads((smoke["first"][1] / "smoke-demos" / "modes.json").read_text())
    modes = [e["mode"] for e in record["episodes"]]
    assert record["modes"] == ["ccw", "cw"] and set(modes) == {0, 1}
    assert len(modes) == metrics(smoke["first"][1])["demos"]["episodes"]


@pytest.mark.slow
def test_the_onnx_step_names_its_contract_and_matches_torch(smoke):
    import onnx

    path = smoke["first"][1] / "denoiser.onnx"
    model = onnx.load(path)
    props = {p.key: p.value for p in model.metadata_props}
    assert props["zero2robot.tensor_contract"] == "denoiser-v1"
    assert (props["zero2robot.chunk_size"], props["zero2robot.steps"]) == ("8", "10")
    assert len(props["zero2robot.act_range"].split(",")) == 2
    assert [i.name for i in model.graph.input] == ["obs", "x", "t"]


# (flags, what the one error line says); each is refused before anything is written
BAD_FLAGS = [
    (["--steps", "0"], "argument --steps: must be > 0"),
    (["--chunk_size", "0"], "argument --chunk_size: must be > 0"),
    (["--n_action_steps", "9"], "argument --n_action_steps: at most --chunk_size (8)"),
    (["--chunk_size", "2", "--n_action_steps", "3"], "at most --chunk_size (2)"),
    (["--also_steps", "0"], "argument --also_steps: must be > 0"),
    (["--also_n_action_steps", "0"], "argument --also_n_action_steps: must be > 0"),
    (
        ["--also_n_action_steps", "2", "9"],
        "argument --also_n_action_steps: at most --chunk_size (8), got [2, 9]",
    ),
]

# Runs the script as __main__ once per argv in one fresh interpreter (torch loads once),
# writing each run's (exit status, stderr) as JSON; only for argparse refusals.
RUN_EACH = """
import contextlib, io, json, runpy, sys
script, runs, report = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3]
done = []
for argv in runs:
    sys.argv, err, code = [script, *argv], io.StringIO(), 0
    with contextlib.redirect_stderr(err):
        try:
            runpy.run_path(script, run_name="__main__")
        except SystemExit as stop:
            code = stop.code if isinstance(stop.code, int) else 1
    done.append([code, err.getvalue()])
with open(report, "w") as file:
    json.dump(done, file)
"""


@pytest.fixture(scope="module")
def refused(tmp_path_factory):
    base = tmp_path_factory.mktemp("flags")
    runs = [
        [*flags, "--out", str(base / str(i) / "run"), "--data", str(base / "none")]
        for i, (flags, _) in enumerate(BAD_FLAGS)
    ]
    report = base / "report.json"
    done = subprocess.run(
        [sys.executable, "-c", RUN_EACH, DIFFUSION, json.dumps(runs), report],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        timeout=900,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return {
        tuple(flags): (code, stderr, base / str(i))
        for i, ((flags, _), (code, stderr)) in enumerate(
            zip(BAD_FLAGS, json.loads(report.read_text()), strict=True)
        )
    }


@pytest.mark.slow
@pytest.mark.parametrize(("flags", "message"), BAD_FLAGS)
def test_bad_flags_are_one_error_line_and_write_nothing(refused, flags, message):
    code, stderr, folder = refused[tuple(flags)]
    assert code == 2
    errors = [line for line in stderr.splitlines() if "error:" in line]
    assert len(errors) == 1 and message in errors[0], stderr
    assert not folder.exists()


@pytest.mark.slow
def test_a_demo_set_without_the_features_is_one_line_and_writes_nothing(tmp_path):
    data = tmp_path / "demos"
    (data / "meta").mkdir(parents=True)
    features = {"observation.state": {"dtype": "float32", "shape": [2]}}
    (data / "meta" / "info.json").write_text(json.dumps({"features": features}))
    out = tmp_path / "run"
    proc = run(DIFFUSION, "--no-rerun", "--data", data, "--out", out)
    assert proc.returncode == 1
    errors = [line for line in proc.stderr.splitlines() if "error:" in line]
    assert len(errors) == 1 and "'observation.environment_state'" in errors[0]
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["demos"]


def _regions(script):
    """{name: text} of a tangled file's regions."""
    text = (REPO_ROOT / script).read_text()
    found, name = {}, None
    for line in text.splitlines(keepends=True):
        if line.startswith("# %% "):
            name = line.split()[2].split("#")[1]
            found[name] = ""
        elif name is not None:
            found[name] += line
    return found


def test_the_sampler_gives_chunks_of_the_right_shape_and_repeats_from_its_seed():
    import torch

    found = _regions(DIFFUSION)
    setup = ast.parse(found["setup"])
    imports = [n for n in setup.body if isinstance(n, (ast.Import, ast.ImportFrom))]
    namespace = {}
    exec(compile(ast.Module(imports, []), DIFFUSION, "exec"), namespace)
    for region, keep in (
        ("model", {"time_features", "Denoiser"}),
        ("sample", {"sample"}),
    ):
        body = [
            n
            for n in ast.parse(found[region]).body
            if isinstance(n, (ast.FunctionDef, ast.ClassDef)) and n.name in keep
        ]
        exec(compile(ast.Module(body, []), DIFFUSION, "exec"), namespace)
    k, device = 6, torch.device("cpu")
    torch.manual_seed(0)
    denoiser = namespace["Denoiser"](
        32, k, np.zeros(10, np.float32), np.ones(10, np.float32)
    ).eval()
    namespace.update(
        K=k,
        device=device,
        denoiser=denoiser,
        act_low=torch.tensor([-1.0, -0.5]),
        act_scale=torch.tensor([2.0, 1.0]),
    )
    obs = np.random.default_rng(0).uniform(-0.3, 0.3, (7, 10)).astype(np.float32)

    def draw(seed, steps=3):
        return namespace["sample"](obs, steps, torch.Generator().manual_seed(seed))

    first = draw(1)
    assert first.shape == (7, k, 2) and first.dtype == np.float32
    assert np.array_equal(first, draw(1)) and not np.array_equal(first, draw(2))
    assert (first[..., 0] >= -1).all() and (first[..., 0] <= 1).all()  # clipped range
    assert (first[..., 1] >= -0.5).all() and (first[..., 1] <= 0.5).all()


def test_the_two_modes_each_solve_and_circle_the_other_way():
    from curriculum.common.envs.pusht.pusht_env import PushTEnv
    from curriculum.common.envs.pusht.scripted_expert import ScriptedExpert
    from curriculum.common.envs.pusht.two_mode_expert import TwoModeExpert, draw_modes
    from curriculum.common.evaluation import held_out_seeds

    env, base = PushTEnv(), ScriptedExpert()
    played = {}
    for mode in (0, 1):
        expert, runs = TwoModeExpert(mode), []
        for seed in held_out_seeds(10):
            obs, done, actions = env.reset(seed=seed), False, []
            expert.reset(), base.reset()
            while not done:
                action = expert.act(obs)
                if mode == 0:  # mode 0 is the base expert, action for action
                    assert np.array_equal(action, base.act(obs))
                actions.append(action)
                obs, _, done, info = env.step(action)
            runs.append((np.array(actions), info["success"]))
        assert all(success for _, success in runs), mode
        played[mode] = runs
    differ = sum(
        len(a) != len(b) or not np.array_equal(a, b)
        for (a, _), (b, _) in zip(played[0], played[1], strict=True)
    )
    assert differ >= 5  # most starts need a detour, and the modes take it differently
    modes = draw_modes(200, 0)
    assert np.array_equal(modes, draw_modes(200, 0)) and 60 < modes.sum() < 140
    with pytest.raises(ValueError):
        TwoModeExpert(2)


def test_chunk_targets_pad_each_episodes_tail_with_its_last_action():
    from curriculum.common.chunks import chunk_targets

    actions = np.arange(10, dtype=np.float32).reshape(
        5, 2
    )  # episodes [0, 0, 0], [1, 1]
    chunks, is_pad = chunk_targets(actions, np.array([0, 0, 0, 1, 1]), 3)
    assert chunks.shape == (5, 3, 2)
    assert chunks[1].tolist() == [[2, 3], [4, 5], [4, 5]]  # never the next episode's
    assert is_pad.tolist() == [
        [False, False, False],
        [False, False, True],
        [False, True, True],
        [False, False, True],
        [False, True, True],
    ]
    with pytest.raises(ValueError, match="episode by episode"):
        chunk_targets(actions, np.array([1, 1, 0, 0, 0]), 3)
