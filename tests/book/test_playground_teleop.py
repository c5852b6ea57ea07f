"""The playground directive's `:mode: teleop` (book/_ext/playground.py): what it renders
and serves for chapter 0.4, and the options it refuses, each as one line."""

import hashlib
import json
import re
import sys
from pathlib import Path

import pytest
from helpers import REPO_ROOT

from tools.chapter import parse_chapter
from tools.errors import UserError

CHAPTER = REPO_ROOT / "chapters" / "phase0_foundations" / "ch0.4_teleop.md"
OPTIONS = {"mode": "teleop", "coverage": "ch1.1-bc/demo-coverage"}


@pytest.fixture(scope="module")
def playground():
    sys.path.insert(0, str(REPO_ROOT / "book" / "_ext"))
    import playground

    return playground


@pytest.fixture(scope="module")
def shown(playground):
    return playground.render(REPO_ROOT, parse_chapter(CHAPTER, REPO_ROOT), OPTIONS, 1)


def test_a_teleop_playground_serves_no_policy_and_loads_mujoco_alone(shown, playground):
    from playground_assets import VENDOR  # book/_ext/, on the path (the fixture)

    assert shown["policy"] is None
    wasm = REPO_ROOT / "web" / "node_modules" / VENDOR["mujoco.wasm"]
    assert f'data-bytes="{wasm.stat().st_size}"' in shown["html"]
    assert 'class="z2r-playground z2r-pg-teleop"' in shown["html"]
    assert "onnx" not in shown["html"].lower() and "policy" not in shown["config"]


def test_its_config_names_the_model_and_the_version_2_session_file(shown):
    from curriculum.common.envs.pusht import import_demos, pusht_env
    from curriculum.common.episode_measures import BLOCK_STILL_M
    from curriculum.common.evaluation import STALL_FRACTION

    config = shown["config"]
    record = config["record"]
    model = hashlib.sha256(open(pusht_env.XML_PATH, "rb").read()).hexdigest()
    assert config["mode"] == "teleop" and record["model_sha256"] == model
    assert record["schema"] == import_demos.SCHEMA and record["version"] == 2
    assert [s["seed"] for s in record["starts"]] == list(import_demos.RECORD_SEEDS)
    assert config["measures"] == {
        "stall_fraction": STALL_FRACTION,
        "block_still_m": BLOCK_STILL_M,
    }


def test_its_poster_is_the_scripted_expert_from_the_first_record_start(shown):
    from curriculum.common.envs.pusht import import_demos

    seed = import_demos.RECORD_SEEDS[0]
    assert (
        f"scripted expert in Python (PushTEnv) from record start seed {seed}"
        in (shown["html"])
    )
    assert shown["html"].count("<svg") == 1


def test_its_start_button_says_the_compressed_download_not_the_raw_bytes(
    shown, playground
):
    import precompress
    from playground_assets import VENDOR

    from curriculum.common.envs.pusht import pusht_env

    modules = REPO_ROOT / "web" / "node_modules"
    files = [modules / VENDOR[n] for n in ("mujoco.js", "mujoco.wasm")]
    files.append(Path(pusht_env.XML_PATH))
    config = json.dumps(shown["config"], indent=1).encode()
    raw = len(config) + sum(p.stat().st_size for p in files)
    sent = precompress.sent_size("config.json", config) + sum(
        precompress.sent_bytes(p) for p in files
    )
    page = shown["html"]
    assert f'data-sent-bytes="{sent}" data-raw-bytes="{raw}"' in page
    label = re.search(r"Start the recorder \(([\d.]+) MB\)</button>", page)[1]
    assert label == f"{sent / 1e6:.1f}" and sent < raw / 2  # mujoco.wasm packs well
    assert (
        "pre-compressed" in re.search(r'data-action="start" title="([^"]*)"', page)[1]
    )


@pytest.mark.parametrize(
    "options, message",
    [
        ({**OPTIONS, "mode": "drive"}, ":mode: 'drive' is not one of policy, teleop"),
        (
            {**OPTIONS, "policy": "default/bc_policy.onnx"},
            ":mode: teleop runs no policy",
        ),
        ({"mode": "teleop"}, "does not exist (fix: make results)"),
        (
            {"mode": "teleop", "coverage": "ch1.1-bc/no-such-run"},
            "results/ch1.1-bc/no-such-run/metrics.json does not exist",
        ),
    ],
    ids=["unknown mode", "teleop with a policy", "no coverage", "missing coverage"],
)
def test_a_teleop_playground_refuses_bad_options_in_one_line(
    playground, options, message
):
    with pytest.raises(UserError) as error:
        playground.render(REPO_ROOT, parse_chapter(CHAPTER, REPO_ROOT), options, 7)
    assert message in str(error.value) and "\n" not in str(error.value)
    assert "ch0.4_teleop.md:7" in str(error.value)
