"""Chapter 1.3's playground runs the exported denoiser (tensor contract denoiser-v1) as
diffusion.py samples it.

The denoiser comes from a real `diffusion.py --smoke` run (denoiser.onnx and the torch
weights beside it, denoiser.pt). Python: the build's contract check reads its sampling
metadata and refuses broken files in one line; the poster's rollout samples PLANS plans
each time it plans and draws the widest spread of them faint. Chromium (chapter 1.3's
playground page, assembled from the extension's own render and write_assets, its policy
the smoke export, so no book build and no reference run are needed): the page's sampler
on fixed noise gives the chunks diffusion.py's own `sample` region gives on the same
noise with the same weights in torch; the page's noise stream is its Python twin's, draw
for draw; the page's controller samples PLANS plans every n_action_steps steps and runs
the first; an episode runs to PushTEnv's end with the faint plans and the bold one
drawn; a reload gives the same plans again. How long a plan takes in Chromium is
benchmarks/bench_playground.py's, not a test's.
"""

import html
import json
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
from helpers import REPO_ROOT, playground_page

from tools.chapter import parse_chapter
from tools.errors import UserError

pytestmark = pytest.mark.slow  # a diffusion.py smoke run, then Chromium

PROGRAM = (
    REPO_ROOT / "curriculum" / "phase1_imitation" / "ch1.3_diffusion" / "diffusion.py"
)
CHAPTER = REPO_ROOT / "chapters" / "phase1_imitation" / "ch1.3_diffusion.md"
PAGE = "phase1_imitation/ch1.3_diffusion"
ARTIFACTS = REPO_ROOT / "_build" / "test-artifacts"
# The page's policy before the default run has landed: the smoke run's metrics (its
# evaluation starts) and, through the development override, a fresh smoke export.
OPTIONS = {"policy": "smoke/denoiser.onnx", "coverage": "ch1.1-bc/demo-coverage"}
TOL = 1e-4  # the chunks of the page against torch's: onnxruntime-web against torch
SEED = 100_000  # a start no smoke run trained on
SEQUENCE = 13  # observations the page's controller is run on: plans at 0, 4, 8, 12
TICKS = 9  # ticks compared across a reload
FIGURES = ARTIFACTS / "playground-diffusion.json"  # the largest differences measured

sys.path.insert(0, str(REPO_ROOT / "book" / "_ext"))


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    """The folder of a real `diffusion.py --smoke` run: denoiser.onnx, denoiser.pt."""
    out = tmp_path_factory.mktemp("diffusion") / "run"
    done = subprocess.run(
        [sys.executable, str(PROGRAM), "--smoke", "--no-rerun", "--out", str(out)],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return out


def _region(name):
    """diffusion.py's region NAME, as the chapter shows it."""
    lines = PROGRAM.read_text(encoding="utf-8").splitlines()
    start = next(
        i
        for i, line in enumerate(lines)
        if line.startswith(f"# %% diffusion.py#{name}")
    )
    end = next(
        (i for i in range(start + 1, len(lines)) if lines[i].startswith("# %% ")),
        len(lines),
    )
    return "\n".join(lines[start + 1 : end])


def torch_sampler(folder, contract):
    """diffusion.py's own `sample`, compiled from its `model` and `sample` regions with
    the run's weights (denoiser.pt): sample(obs float32[N, 10], noise float32[N, K, 2])
    -> raw chunks, its torch.randn draw replaced by `noise`."""
    import torch
    from torch import nn

    from curriculum.common.envs.pusht import PushTEnv

    weights = torch.load(folder / "denoiser.pt", map_location="cpu")
    scope = {
        "np": np,
        "torch": torch,
        "nn": nn,
        "PushTEnv": PushTEnv,
        "K": contract["chunk_size"],
        "args": type("Args", (), {"hidden_dim": weights["net.0.weight"].shape[0]}),
        "obs_min": weights["obs_min"].numpy(),
        "obs_range": weights["obs_range"].numpy(),
        "act_min": np.float32(contract["act_min"]),
        "act_range": np.float32(contract["act_range"]),
        "device": torch.device("cpu"),
    }
    exec(_region("model"), scope)
    scope["denoiser"].load_state_dict(weights)
    scope["denoiser"].eval()

    class FixedNoise:  # torch, but randn answers the noise handed over
        noise = None

        def __getattr__(self, name):
            return getattr(torch, name)

        def randn(self, shape, generator=None, device=None):
            assert tuple(shape) == self.noise.shape, (shape, self.noise.shape)
            return torch.from_numpy(self.noise).to(device)

    fixed = FixedNoise()
    sampling = {**scope, "torch": fixed}
    exec(_region("sample"), sampling)

    def sample(obs, noise):  # as many Euler steps as the file says
        fixed.noise = np.ascontiguousarray(noise, np.float32)
        return sampling["sample"](np.asarray(obs, np.float32), contract["steps"], None)

    return sample


@pytest.fixture(scope="module")
def contract(smoke):
    import playground_contract

    return playground_contract.policy_contract(smoke / "denoiser.onnx")


def _session(path):
    import onnxruntime

    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = 1
    return onnxruntime.InferenceSession(
        str(path), options, providers=["CPUExecutionProvider"]
    )


def _reference_sequence(onnx_path, contract, seed, steps):
    """The page's rule in Python (playground_contract: Chunks, Gaussian, sample_plans)
    from reset seed `seed`: the observations seen and the plans sampled at each
    planning step."""
    import playground_contract as pc

    from curriculum.common.envs.pusht import PushTEnv

    session, noise = _session(onnx_path), pc.Gaussian(pc.NOISE_SEED)
    k = contract["chunk_size"]

    def velocity(obs, x, t):
        return session.run(["velocity"], {"obs": obs, "x": x, "t": t})[0]

    plans, seen = {}, []

    def plan(obs):
        chunks = pc.sample_plans(velocity, contract, obs, noise.draw((pc.PLANS, k, 2)))
        plans[len(seen) - 1] = chunks
        return chunks[0]

    env = PushTEnv()
    obs, chunks, actions = env.reset(seed), pc.Chunks(plan, contract), []
    for _ in range(steps):
        seen.append(obs)
        action, _ = chunks.act(obs)
        actions.append(action)
        obs, _, done, _ = env.step(action)
        assert not done
    return {"obs": np.array(seen), "plans": plans, "actions": np.array(actions)}


# ---- the chapter and the build -------------------------------------------------------
def test_the_chapter_declares_the_default_run_s_denoiser_and_the_run_keeps_it():
    text = CHAPTER.read_text(encoding="utf-8")
    assert "```{playground}\n:policy: default/denoiser.onnx\n" in text
    chapter = parse_chapter(CHAPTER, REPO_ROOT)
    assert "denoiser.onnx" in chapter.runs["default"]["keep"]


def test_the_build_reads_the_denoiser_s_sampling_metadata(contract):
    assert contract["version"] == "denoiser-v1" and contract["ensemble"] is None
    assert (contract["chunk_size"], contract["steps"], contract["n_action_steps"]) == (
        8,
        10,
        4,
    )  # diffusion.py's defaults: K = 8, 10 Euler steps, K / 2 run a plan
    assert all(len(contract[key]) == 2 for key in ("act_min", "act_range"))


def _broken(source, folder, name, change):
    import onnx

    model = onnx.load(str(source))
    props = {p.key: p.value for p in model.metadata_props}
    change(props)
    del model.metadata_props[:]
    onnx.helper.set_model_props(model, props)
    path = folder / f"{name}.onnx"
    onnx.save_model(model, str(path))
    return path


BROKEN = [
    ("no-steps", "zero2robot.steps", None, "needs metadata zero2robot.steps"),
    ("steps-0", "zero2robot.steps", "0", 'zero2robot.steps "0" is not a whole'),
    ("act-min-one", "zero2robot.act_min", "0.5", "is not two finite numbers"),
    ("act-range-nan", "zero2robot.act_range", "nan,1.0", "is not two finite numbers"),
    ("n-past-k", "zero2robot.n_action_steps", "9", 'n_action_steps "9" is not'),
    ("k-wrong", "zero2robot.chunk_size", "6", "its output 'velocity' is [batch, 8, 2]"),
]


@pytest.mark.parametrize(
    "name, key, value, message", BROKEN, ids=[b[0] for b in BROKEN]
)
def test_the_build_refuses_a_broken_denoiser_in_one_line_naming_it(
    smoke, tmp_path, name, key, value, message
):
    import playground

    def change(props):
        if value is None:
            props.pop(key)
        else:
            props[key] = value

    bad = _broken(smoke / "denoiser.onnx", tmp_path, name, change)
    with pytest.raises(UserError) as error:
        playground.check_layout(bad, f"results/x/default/{name}.onnx")
    text = str(error.value)
    assert text.startswith(f"results/x/default/{name}.onnx: ") and message in text, text
    assert "\n" not in text


def test_the_poster_samples_plans_and_draws_the_widest_spread_faint(smoke, contract):
    import playground
    import playground_contract as pc

    shown = playground.render(
        REPO_ROOT,
        parse_chapter(CHAPTER, REPO_ROOT),
        OPTIONS,
        1,
        str(smoke / "denoiser.onnx"),
    )
    raw = shown["html"]
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    (ARTIFACTS / "poster-diffusion.svg").write_text(
        raw[raw.index("<svg") : raw.index("</svg>") + 6]
    )
    svg = raw.split("</svg>")[0]
    faint = re.findall(r'<polyline [^>]*stroke="#c05800" stroke-width="2"', svg)
    bold = re.findall(r'<polyline [^>]*stroke="#c05800" stroke-width="3"', svg)
    assert len(faint) == pc.PLANS - 1 and 1 <= len(bold) <= 6
    page = " ".join(html.unescape(raw).split())
    assert (
        f"it sampled {pc.PLANS} plans of 8 actions from noise in 10 Euler steps" in page
    )
    assert f"The faint lines are the {pc.PLANS - 1} other plans it sampled" in page
    assert shown["config"]["sampler"] == {"plans": pc.PLANS, "seed": pc.NOISE_SEED}
    assert "the bold dotted one the plan it runs" in page


def _figure(name, value):
    """Keep a measured difference in FIGURES, to read after the run."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    figures = json.loads(FIGURES.read_text()) if FIGURES.is_file() else {}
    FIGURES.write_text(json.dumps(figures | {name: value}, indent=1) + "\n")


# ---- in Chromium ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def page_url(smoke, tmp_path_factory):
    import functools
    import http.server
    import threading

    site = tmp_path_factory.mktemp("diffusion-site")
    playground_page(site, PAGE, OPTIONS, str(smoke / "denoiser.onnx"))

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(Quiet, directory=str(site))
    )
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{server.server_address[1]}/chapters/{PAGE}.html"
    server.shutdown()


GAUSSIAN_SEEDS = [0, 1, 2**31 + 5]


@pytest.fixture(scope="module")
def page(page_url, smoke, contract, tmp_path_factory):
    from curriculum.common.envs.pusht import PushTEnv

    if shutil.which("node") is None or shutil.which("chromium") is None:
        pytest.fail(
            "the browser test needs node and chromium (make test installs them)"
        )
    rng = np.random.default_rng(0)
    env, k = PushTEnv(), contract["chunk_size"]
    starts = [env.reset(seed) for seed in (SEED, SEED + 1)]
    far = rng.uniform(-1, 1, size=(1, PushTEnv.OBS_DIM))  # off the demos, clipped
    cases = []
    for obs, count in zip([*starts, far[0]], (8, 3, 1), strict=True):
        noise = rng.standard_normal((count, k, 2)).astype(np.float32)
        noise[0, 0] *= 3.0  # a draw far out in the tail, so the clip is exercised
        cases.append({"obs": np.float32(obs).tolist(), "noise": noise, "count": count})
    reference = _reference_sequence(smoke / "denoiser.onnx", contract, SEED, SEQUENCE)
    work = tmp_path_factory.mktemp("diffusion-page")
    sent = {
        "cases": [c | {"noise": c["noise"].ravel().tolist()} for c in cases],
        "gaussian": {"seeds": GAUSSIAN_SEEDS, "draws": 1001},
        "sequence": reference["obs"].astype(np.float32).tolist(),
        "ticks": TICKS,
    }
    (work / "in.json").write_text(json.dumps(sent))
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(
        [
            "node",
            str(REPO_ROOT / "web" / "test" / "diffusion.mjs"),
            page_url,
            str(ARTIFACTS),
            str(work / "in.json"),
        ],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return {"report": json.loads(done.stdout), "cases": cases, "reference": reference}


def test_the_page_s_sampler_gives_torch_s_chunks_on_the_same_noise(
    page, smoke, contract
):
    sample = torch_sampler(smoke, contract)
    worst = 0.0
    for case, shown in zip(page["cases"], page["report"]["parity"], strict=True):
        obs = np.repeat(np.array([case["obs"]], np.float32), case["count"], axis=0)
        expected = sample(obs, case["noise"])
        got = np.array(shown)
        assert got.shape == expected.shape == (case["count"], contract["chunk_size"], 2)
        worst = max(worst, float(np.abs(got - expected).max()))
    _figure("max |page - torch| over the chunks of fixed noise", worst)
    assert worst <= TOL, worst
    # the check can fail: other noise gives other chunks, by far more than TOL
    case = page["cases"][0]
    obs = np.repeat(np.array([case["obs"]], np.float32), case["count"], axis=0)
    other = sample(obs, np.roll(case["noise"], 1, axis=0))
    assert np.abs(other - np.array(page["report"]["parity"][0])).max() > 100 * TOL


def test_the_page_s_noise_stream_is_its_python_twin_draw_for_draw(page):
    import playground_contract as pc

    for seed, shown in zip(GAUSSIAN_SEEDS, page["report"]["gaussian"], strict=True):
        twin = pc.Gaussian(seed)
        expected = np.array([twin.next() for _ in range(len(shown))])
        assert np.abs(np.array(shown) - expected).max() <= 1e-12, seed
    first, second = (np.array(d) for d in page["report"]["gaussian"][:2])
    assert np.abs(first - second).max() > 1.0  # another seed, another stream


def test_the_python_twin_draws_standard_normals():
    import playground_contract as pc

    draws = pc.Gaussian(0).draw((20_000,)).astype(np.float64)
    assert abs(draws.mean()) < 0.03 and abs(draws.std() - 1.0) < 0.03
    assert abs(np.mean(draws[:-1] * draws[1:])) < 0.03  # pairs not correlated
    assert np.mean(np.abs(draws) > 3.0) < 0.01


def test_the_page_samples_plans_every_n_steps_and_runs_the_first(page, contract):
    import playground_contract as pc

    shown, reference = page["report"]["controller"], page["reference"]
    n, plans = contract["n_action_steps"], pc.PLANS
    assert shown["plannedAt"] == [t - t % n for t in range(SEQUENCE)]
    assert sorted(map(int, shown["plans"])) == sorted(reference["plans"])
    for t, sampled in shown["plans"].items():
        got = np.array(sampled)
        assert got.shape == (plans, contract["chunk_size"], 2)
        # the same noise stream, drawn in the same order: the same plans as Python's
        worst = float(np.abs(got - reference["plans"][int(t)]).max())
        _figure(f"max |page - python onnxruntime| over the plans of step {t}", worst)
        assert worst <= TOL
    for t, action in enumerate(shown["actions"]):
        planned = t - t % n
        assert action == shown["plans"][str(planned)][0][t - planned]  # the first plan
    assert np.abs(np.array(shown["actions"]) - reference["actions"]).max() <= TOL


def test_an_episode_runs_to_its_end_with_the_faint_plans_and_the_bold_one(
    page, contract
):
    import playground_contract as pc

    from curriculum.common.envs.pusht import PushTEnv

    episode = page["report"]["episode"]
    assert (
        episode["ended"] is not None and 1 <= episode["simSteps"] <= episode["maxSteps"]
    )
    assert episode["ended"]["steps"] == episode["simSteps"]
    assert episode["sampler"] == {"plans": pc.PLANS, "seed": pc.NOISE_SEED}
    reach = PushTEnv.MAX_SPEED / PushTEnv.CONTROL_HZ
    n = contract["n_action_steps"]
    planning = [s for s in episode["steps"] if s["plannedAt"] == s["step"]]
    assert [s["step"] for s in planning] == list(range(0, episode["simSteps"], n))
    for step in planning:
        lines = np.array(step["planLines"])
        assert lines.shape == (pc.PLANS, contract["chunk_size"] + 1, 2)
        assert step["drawnPlans"] == {"faint": pc.PLANS - 1, "bold": 1}
        assert np.allclose(lines[:, 0], step["pusher"], atol=1e-12)  # from the pusher
        assert np.array_equal(lines[0], step["planLine"])  # the bold one: the one run
        expected = lines[:, :1] + reach * np.cumsum(
            np.clip(step["plans"], -1, 1), axis=1
        )
        assert np.allclose(lines[:, 1:], expected, atol=1e-12)
    spread = max(
        np.ptp(np.array(s["planLines"])[:, -1], axis=0).max() for s in planning
    )
    assert spread > 0.0  # the plans are samples: they differ


def test_a_reload_gives_the_same_plans_again(page):
    first, again = page["report"]["first"], page["report"]["again"]
    assert len(first["steps"]) >= 2
    assert first["steps"] == again["steps"]


def test_the_legend_and_status_say_what_the_faint_and_bold_lines_are(page):
    import playground_contract as pc

    report = page["report"]
    assert report["legend"]["visible"]
    legend = report["legend"]["text"]
    assert f"samples {pc.PLANS} plans of 8 actions" in legend
    assert f"The faint orange lines are {pc.PLANS - 1} of them" in legend
    assert "the bold dotted one" in legend and "its first 4 actions" in legend
    assert f"seeded with {pc.NOISE_SEED}" in legend
    assert "the faint orange lines ahead of the pusher" in report["status"]


def test_the_page_logs_no_errors_and_stays_on_127_0_0_1_with_a_denoiser(page):
    assert page["report"]["console"] == [] and page["report"]["offHost"] == []


def test_without_js_the_poster_is_the_playground_and_nothing_live_loads_unasked(page):
    off = page["report"]["noScript"]
    assert off["poster"] > 0 and off["liveHidden"] and off["starterHidden"]
    assert "The faint lines are the" in off["title"]
    assert "The live playground replaces this poster" in " ".join(off["status"].split())
    fetched = page["report"]["beforeStart"]
    assert not [url for url in fetched if url.endswith((".onnx", ".wasm"))], fetched
