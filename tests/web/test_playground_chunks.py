"""The playground runs chapter 1.2's chunk policies (tensor contract v2) as chunking.py
does.

Real chunk policies come from `chunking.py --smoke` (one open-loop, one temporally
ensembled export). Python: the build's contract check (playground.py's `check_layout`)
accepts v1 and v2 and refuses each broken v2 file with one line naming it; the poster's
rollout runs chunks by chunking.py's own `rollout` region, executed from the file, on
the same start. Chromium (the built chapter page, each policy offered as the reader's
own file): onnxruntime-web's chunks equal Python onnxruntime's, the page's chunk rule
(web/src/chunks.js) runs the actions chunking.py's rule runs on the same observations,
the plan line is drawn from the pusher as chunking.py draws it, and every broken file is
refused with its reason on the page.
"""

import html
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import REPO_ROOT, one_line_per_playground_page

from tools.book_build import book_command
from tools.chapter import parse_chapter
from tools.errors import UserError

# two chunking.py smoke runs, then Chromium over a built site
pytestmark = pytest.mark.slow

CHUNKING = (
    REPO_ROOT / "curriculum" / "phase1_imitation" / "ch1.2_chunking" / "chunking.py"
)
ARTIFACTS = REPO_ROOT / "_build" / "test-artifacts"
PAGE = "chapters/phase1_imitation/ch1.1_bc.html"
CHAPTER = REPO_ROOT / "chapters" / "phase1_imitation" / "ch1.1_bc.md"
SEED = 100_000  # a start no smoke run trained on
TOL = 1e-5  # onnxruntime-web against onnxruntime, as for chapter 1.1's policy
# Two real exports: K = 6 run 4 at a time (4 does not divide 6, so t % n is tested), and
# K = 4 ensembled at m = 0.5 (weights far from equal, so the oldest-first order is
# tested).
EXPORTS = {
    "open-loop": ["--chunk_size", "6", "--n_action_steps", "4"],
    "ensemble": ["--chunk_size", "4", "--ensemble", "0.5"],
}

sys.path.insert(0, str(REPO_ROOT / "book" / "_ext"))


@pytest.fixture(scope="module")
def exports(tmp_path_factory):
    """{name: the chunk_policy.onnx of a real `chunking.py --smoke` run}."""
    found = {}
    for name, flags in EXPORTS.items():
        out = tmp_path_factory.mktemp(f"chunking-{name}") / "run"
        done = subprocess.run(
            [
                sys.executable,
                str(CHUNKING),
                "--smoke",
                "--no-rerun",
                "--out",
                str(out),
                *flags,
            ],
            cwd=REPO_ROOT,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
        found[name] = out / "chunk_policy.onnx"
    return found


def _rollout_rule():
    """chunking.py's `ensembled` and `rollout`, compiled from the program's own
    regions."""
    lines = CHUNKING.read_text(encoding="utf-8").splitlines()
    start = next(
        i
        for i, line in enumerate(lines)
        if line.startswith("# %% chunking.py#ensemble")
    )
    end = next(
        i for i, line in enumerate(lines) if line.startswith("# %% chunking.py#eval")
    )
    return "\n".join(
        line for line in lines[start + 1 : end] if not line.startswith("# %% ")
    )


def _chunking_rollout(policy_file, seed):
    """chunking.py's rollout of one start, with the observation at every step
    recorded."""
    import onnxruntime
    import playground_contract

    from curriculum.common import evaluation
    from curriculum.common.envs.pusht import PushTBatch, PushTEnv

    session = onnxruntime.InferenceSession(
        str(policy_file), providers=["CPUExecutionProvider"]
    )
    contract = playground_contract.policy_contract(policy_file)

    class Recorded(PushTBatch):  # the real batch, keeping what it returned
        def reset(self, seeds):
            self.seen = [super().reset(seeds)[0]]
            return self.seen[0][None, :].copy()

        def step(self, actions):
            result = super().step(actions)
            self.seen.append(result[0][0])
            return result

    scope = {
        "np": np,
        "PushTEnv": PushTEnv,
        "evaluation": evaluation,
        "K": contract["chunk_size"],
    }
    exec(_rollout_rule(), scope)
    envs = Recorded(threads=1)
    plan = lambda obs: session.run(["action"], {"obs": obs})[0]  # noqa: E731
    _, trace = scope["rollout"](
        plan, envs, [seed], contract["n_action_steps"], contract["ensemble"]
    )
    steps = len(trace["action"])
    return {
        "obs": np.array(envs.seen[:steps]),
        "actions": np.array([a[0] for a in trace["action"]]),
        "planned": [t for t, _ in trace["plan"]],
        "pusher": np.array([p[0] for p in trace["pusher_xy"]]),
        "plans": {t: chunk[0] for t, chunk in trace["plan"]},
    }


def _broken(source: Path, folder: Path, name: str, change) -> Path:
    import onnx

    model = onnx.load(str(source))
    props = {p.key: p.value for p in model.metadata_props}
    change(props)
    del model.metadata_props[:]
    onnx.helper.set_model_props(model, props)
    path = folder / f"{name}.onnx"
    onnx.save_model(model, str(path))
    return path


def _set(key, value):
    return lambda props: props.__setitem__(key, value)


def _drop(key):
    return lambda props: props.pop(key)


# name, the change to the open-loop export (K = 6, n = 4), what the page and the build
# say.
BROKEN = [
    ("contract-v3", _set("zero2robot.tensor_contract", "v3"), 'tensor contract "v3"'),
    ("no-contract", _drop("zero2robot.tensor_contract"), "declares no tensor contract"),
    (
        "no-n-steps",
        _drop("zero2robot.n_action_steps"),
        "needs metadata zero2robot.n_action_steps",
    ),
    (
        "no-chunk-size",
        _drop("zero2robot.chunk_size"),
        "needs metadata zero2robot.chunk_size",
    ),
    ("no-ensemble", _drop("zero2robot.ensemble"), "needs metadata zero2robot.ensemble"),
    (
        "chunk-size-0",
        _set("zero2robot.chunk_size", "0"),
        'chunk_size "0" is not a whole number',
    ),
    (
        "chunk-size-word",
        _set("zero2robot.chunk_size", "six"),
        'chunk_size "six" is not',
    ),
    (
        "n-steps-past-k",
        _set("zero2robot.n_action_steps", "7"),
        'n_action_steps "7" is not',
    ),
    ("n-steps-0", _set("zero2robot.n_action_steps", "0"), 'n_action_steps "0" is not'),
    ("ensemble-nan", _set("zero2robot.ensemble", "nan"), 'ensemble "nan" is neither'),
    (
        "ensemble-word",
        _set("zero2robot.ensemble", "fast"),
        'ensemble "fast" is neither',
    ),
    (
        "layout",
        _set("zero2robot.obs_layout", "pusher_x,pusher_y"),
        "observation layout",
    ),
]
# The build reads the output's shape from the graph; the page from what the policy
# answers.
WRONG_K = ("chunk-size-5", _set("zero2robot.chunk_size", "5"))


@pytest.fixture(scope="module")
def broken(exports, tmp_path_factory):
    folder = tmp_path_factory.mktemp("broken")
    made = {
        name: _broken(exports["open-loop"], folder, name, change)
        for name, change, _ in BROKEN
    }
    made[WRONG_K[0]] = _broken(exports["open-loop"], folder, *WRONG_K)
    return made


# ---- the build's check ---------------------------------------------------------------
def test_the_build_accepts_v1_and_both_v2_exports_and_reads_their_rule(
    exports, playground_policy
):
    import playground

    assert playground.check_layout(playground_policy, "v1.onnx") == {"version": "v1"}
    assert playground.check_layout(exports["open-loop"], "a.onnx") == {
        "version": "v2",
        "chunk_size": 6,
        "n_action_steps": 4,
        "ensemble": None,
    }
    assert playground.check_layout(exports["ensemble"], "b.onnx") == {
        "version": "v2",
        "chunk_size": 4,
        "n_action_steps": 1,  # ensembling plans every step, and the export says so
        "ensemble": 0.5,
    }


@pytest.mark.parametrize(
    "name, message", [(b[0], b[2]) for b in BROKEN], ids=[b[0] for b in BROKEN]
)
def test_the_build_refuses_a_broken_v2_file_in_one_line_naming_it(
    broken, name, message
):
    import playground

    with pytest.raises(UserError) as error:
        playground.check_layout(broken[name], f"results/x/default/{name}.onnx")
    text = str(error.value)
    assert text.startswith(f"results/x/default/{name}.onnx: ") and message in text, text
    assert "\n" not in text


def test_the_build_refuses_a_chunk_size_the_output_does_not_have(broken):
    import playground

    with pytest.raises(
        UserError,
        match=r"k5\.onnx: its output 'action' is \[batch, 6, 2\], not the "
        r"\[batch, 5, 2\] of tensor contract v2",
    ):
        playground.check_layout(broken["chunk-size-5"], "k5.onnx")


def test_the_build_refuses_a_file_that_is_not_onnx_in_one_line(tmp_path):
    import playground

    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"\x08\x07not an onnx file at all")
    with pytest.raises(UserError, match=r"^bad\.onnx: "):
        playground.check_layout(bad, "bad.onnx")


def test_a_book_build_with_a_broken_v2_policy_fails_in_one_line_naming_it(
    broken, tmp_path
):
    """The real build, its policy a v2 file without n_action_steps (the development
    override)."""
    import playground

    bad = broken["no-n-steps"]
    done = subprocess.run(
        book_command(tmp_path / "out"),
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        env={
            **os.environ,
            playground.DEV_POLICY_VAR: str(bad),
            "PYTHONDONTWRITEBYTECODE": "1",
        },
    )
    lines = [
        line for line in (done.stdout + done.stderr).splitlines() if str(bad) in line
    ]
    assert done.returncode != 0 and one_line_per_playground_page(lines), lines
    assert all(
        f"{bad}: tensor contract v2 needs metadata zero2robot.n_action_steps" in line
        for line in lines
    )
    assert "Traceback" not in done.stdout + done.stderr


# ---- the poster's rollout ------------------------------------------------------------
@pytest.mark.parametrize("name", list(EXPORTS))
def test_the_poster_runs_chunks_by_chunking_py_s_own_rule(exports, name):
    import playground_poster

    from curriculum.common.envs.pusht import PushTEnv

    reference = _chunking_rollout(exports[name], SEED)
    poster = playground_poster.rollout(exports[name], SEED)
    assert poster["steps"] == len(reference["actions"])
    assert np.abs(np.array(poster["actions"]) - reference["actions"]).max() <= 1e-12
    assert [t for t, _ in poster["plans"]] == reference["planned"]
    # chunking.py's rerun drawing: pusher + reach * cumsum
    for t, path in poster["plans"]:
        reach = PushTEnv.MAX_SPEED / PushTEnv.CONTROL_HZ
        expected = reference["pusher"][t] + reach * np.cumsum(
            np.clip(reference["plans"][t], -1, 1), axis=0
        )
        assert np.allclose(path[0], reference["pusher"][t], atol=1e-12)
        assert np.allclose(path[1:], expected, atol=1e-12)


def test_the_ensemble_check_can_tell_the_weights_order(exports):
    """Weighting the newest chunk most (the wrong order for m > 0) changes the actions
    by far more than TOL, so the rule's comparisons above and in the browser can
    fail."""
    import onnxruntime

    reference = _chunking_rollout(exports["ensemble"], SEED)
    session = onnxruntime.InferenceSession(
        str(exports["ensemble"]), providers=["CPUExecutionProvider"]
    )
    chunks = session.run(["action"], {"obs": reference["obs"].astype(np.float32)})[0]
    k, m, worst = chunks.shape[1], 0.5, 0.0
    for t in range(len(chunks)):
        recent = list(range(max(0, t - k + 1), t + 1))  # planning steps, oldest first
        predictions = np.stack([chunks[s, t - s] for s in recent])
        weights = np.exp(-m * np.arange(len(recent)))[::-1, None]
        wrong = (weights * predictions).sum(axis=0) / weights.sum()
        worst = max(worst, float(np.abs(wrong - reference["actions"][t]).max()))
    assert worst > 100 * TOL, worst


def test_a_v2_page_draws_the_plans_on_the_poster_and_says_what_they_are(exports):
    """The directive's output for a chapter whose policy is a chunk policy (through the
    development-build override, as before the reference runs exist)."""
    import playground
    import playground_poster

    chapter = parse_chapter(CHAPTER, REPO_ROOT)
    shown = playground.render(
        REPO_ROOT,
        chapter,
        {"policy": "default/bc_policy.onnx", "coverage": "demo-coverage"},
        1,
        str(exports["open-loop"]),
    )
    page, raw = html.unescape(shown["html"]), shown["html"]
    ARTIFACTS.mkdir(parents=True, exist_ok=True)  # the poster, to look at
    (ARTIFACTS / "poster-chunks.svg").write_text(
        raw[raw.index("<svg") : raw.index("</svg>") + 6]
    )
    drawn = re.findall(r'<polyline [^>]*stroke="#c05800"', page)  # the committed plans
    assert 1 <= len(drawn) <= playground_poster.POSTER_PLANS
    assert page.count('fill="#c05800"') == 6 * len(drawn)  # a dot per action of each
    said = re.search(
        r"The orange dotted lines are (its (\d+) plans|(\d) of its (\d+) plans, evenly"
        r" spaced) "
        r"\(it ran 4 of each chunk's 6 actions, then planned again\)",
        page,
    )
    assert said and int(said[2] or said[3]) == len(drawn), page[-1500:]
    assert (
        "predicts 6 actions at a time; the orange dotted line ahead of the pusher"
        in page
    )
    assert '<p class="z2r-pg-legend" hidden></p>' in page


def test_a_v1_page_draws_no_plan_and_its_caption_is_as_before(playground_policy):
    import playground

    chapter = parse_chapter(CHAPTER, REPO_ROOT)
    shown = playground.render(
        REPO_ROOT,
        chapter,
        {"policy": "default/bc_policy.onnx", "coverage": "demo-coverage"},
        1,
    )
    assert "#c05800" not in shown["html"].split("</svg>")[0]
    assert (
        "orange" not in shown["html"] and "plan" not in shown["html"].split("</svg>")[1]
    )


# ---- in Chromium ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def page_report(site_url, exports, broken, tmp_path_factory):
    from curriculum.common.envs.pusht import PushTEnv

    if shutil.which("node") is None or shutil.which("chromium") is None:
        pytest.fail(
            "the browser test needs node and chromium (make test installs them)"
        )
    rng = np.random.default_rng(0)
    policies, references = [], {}
    work = tmp_path_factory.mktemp("chunks-page")
    for name, export in exports.items():
        # the page names the file it runs
        file = shutil.copyfile(export, work / f"{name}.onnx")
        reference = _chunking_rollout(file, SEED)
        references[name] = reference
        far = rng.uniform(-1, 1, size=(20, PushTEnv.OBS_DIM)).astype(np.float32)
        obs = np.concatenate([reference["obs"].astype(np.float32), far])
        policies.append(
            {
                "file": str(file),
                "obs": obs.tolist(),
                "sequence": reference["obs"].tolist(),
            }
        )
    offered = [str(broken[name]) for name, _, _ in BROKEN] + [str(broken[WRONG_K[0]])]
    (work / "in.json").write_text(json.dumps({"policies": policies, "broken": offered}))
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(
        [
            "node",
            str(REPO_ROOT / "web" / "test" / "chunks.mjs"),
            f"{site_url}/{PAGE}",
            str(ARTIFACTS),
            str(work / "in.json"),
        ],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout)
    return {"report": report, "references": references, "policies": policies}


def test_onnxruntime_web_s_chunks_match_python_onnxruntime(page_report):
    import onnxruntime

    for policy, shown in zip(
        page_report["policies"], page_report["report"]["policies"], strict=True
    ):
        session = onnxruntime.InferenceSession(
            policy["file"], providers=["CPUExecutionProvider"]
        )
        expected = session.run(
            ["action"], {"obs": np.array(policy["obs"], dtype=np.float32)}
        )[0]
        got = np.array(shown["chunks"]).reshape(expected.shape)
        assert np.abs(got - expected).max() <= TOL


@pytest.mark.parametrize("index, name", list(enumerate(EXPORTS)))
def test_the_page_runs_chunks_by_chunking_py_s_rule(page_report, index, name):
    reference, shown = (
        page_report["references"][name],
        page_report["report"]["policies"][index],
    )
    assert np.abs(np.array(shown["actions"]) - reference["actions"]).max() <= TOL
    planned = [
        max(t for t in reference["planned"] if t <= step)
        for step in range(len(reference["actions"]))
    ]
    assert shown["plannedAt"] == planned


@pytest.mark.parametrize("index, every", [(0, 4), (1, 1)])
def test_the_plan_line_starts_at_the_pusher_and_follows_the_chunk(
    page_report, index, every
):
    from curriculum.common.envs.pusht import PushTEnv

    shown = page_report["report"]["policies"][index]
    reach = PushTEnv.MAX_SPEED / PushTEnv.CONTROL_HZ
    assert [s["plannedAt"] for s in shown["steps"]] == [
        t - t % every for t in range(12)
    ]
    for t, step in enumerate(shown["steps"]):
        line = np.array(step["planLine"])
        assert len(line) == len(step["plan"]) + 1
        if t % every == 0:  # replanned at this step: from where the pusher was
            assert np.allclose(line[0], step["pusher"], atol=1e-12)
        expected = line[0] + reach * np.cumsum(np.clip(step["plan"], -1, 1), axis=0)
        assert np.allclose(line[1:], expected, atol=1e-12)


def test_the_legend_says_what_the_line_is_for_a_chunk_policy_only(page_report):
    report = page_report["report"]
    assert report["reference"]["legendHidden"] and report["reference"]["contract"] == {
        "version": "v1"
    }
    assert all(step["planLine"] is None for step in report["reference"]["steps"])
    open_loop, ensemble = report["policies"]
    assert open_loop["legendVisible"] and ensemble["legendVisible"]
    assert "orange dotted line ahead of the pusher is the plan" in open_loop["legend"]
    assert "first 4 of them open loop, then plans again" in open_loop["legend"]
    assert (
        "plans again every step" in ensemble["legend"]
        and "m = 0.5" in ensemble["legend"]
    )
    assert "newest chunk" in ensemble["legend"]
    assert "a chunk of 6 actions, 4 run before it plans again" in open_loop["label"]


def test_a_broken_v2_file_is_refused_on_the_page_with_its_reason(page_report):
    report = page_report["report"]
    messages = [b[2] for b in BROKEN] + [
        "answers an action of shape [1,6,2], not [1,5,2]"
    ]
    assert len(report["broken"]) == len(messages)
    for shown, message in zip(report["broken"], messages, strict=True):
        assert (
            "is not a policy this page can run" in shown["label"]
            and message in shown["label"]
        ), shown
        assert (
            "The chapter's policy keeps running" in shown["label"]
            and shown["running"] == "reference"
        )
    assert "The policy before it keeps running" in report["brokenWhileChunks"]["label"]
    assert report["brokenWhileChunks"]["contract"]["version"] == "v2"


def test_the_page_logs_no_errors_and_stays_on_127_0_0_1_with_chunk_policies(
    page_report,
):
    assert (
        page_report["report"]["console"] == []
        and page_report["report"]["offHost"] == []
    )
