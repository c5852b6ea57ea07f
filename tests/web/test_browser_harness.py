"""The Node harness the browser tests share (web/test/chromium.mjs, measure.mjs).

A page's requests may still be finishing when a test closes its context (under load, a
built page's late requests do): the response recorder must drop them, not crash the
script with "Target page, context or browser has been closed" (what once failed the
front-door fixture under pytest-xdist).
"""

import json
import shutil
import subprocess

import pytest
from helpers import REPO_ROOT

pytestmark = pytest.mark.slow  # headless Chromium


def test_requests_finishing_while_their_context_closes_do_not_crash_the_recorder():
    node = shutil.which("node")
    assert node and shutil.which("chromium"), "the browser tests need node and chromium"
    run = subprocess.run(
        [node, str(REPO_ROOT / "web" / "test" / "late_requests.mjs")],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    snapshots = json.loads(run.stdout)["snapshots"]
    assert len(snapshots) == 5 and all(n >= 1 for n in snapshots), snapshots
