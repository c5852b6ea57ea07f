"""The web step (setup/web-deps.sh): `npm ci` in web/ before `make book` and `make
test`, or one line saying npm is missing."""

import shutil
import subprocess

from helpers import REPO_ROOT


def test_without_npm_the_web_step_prints_one_line_and_exits_2(tmp_path):
    bash = shutil.which("bash")
    # A PATH with a shell's basics but no npm: links to the few commands the script may
    # call.
    for tool in ("dirname", "touch"):
        (tmp_path / tool).symlink_to(shutil.which(tool))
    done = subprocess.run(
        [bash, str(REPO_ROOT / "setup" / "web-deps.sh")],
        capture_output=True,
        text=True,
        timeout=60,
        env={"PATH": str(tmp_path), "HOME": str(tmp_path)},
    )
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert (
        len(lines) == 1
        and lines[0].startswith("error: npm not found")
        and "apt-get install" in lines[0]
    ), lines
    assert done.stdout == ""


def test_make_book_and_make_test_run_the_web_step_first():
    for target in ("book", "test"):
        plan = subprocess.run(
            ["make", "-n", "-B", target],
            cwd=REPO_ROOT,
            capture_output=True,
            text=True,
            check=True,
        )
        steps = plan.stdout.splitlines()
        web = next(i for i, line in enumerate(steps) if "setup/web-deps.sh" in line)
        work = next(
            i
            for i, line in enumerate(steps)
            if "-m tools book" in line or "pytest" in line
        )
        assert web < work, steps


def test_the_web_lock_pins_the_stack_the_page_was_measured_on():
    import json

    lock = json.loads((REPO_ROOT / "web" / "package-lock.json").read_text())["packages"]
    assert lock["node_modules/@mujoco/mujoco"]["version"] == "3.14.0"
    assert lock["node_modules/onnxruntime-web"]["version"] == "1.31.1"
    assert not any(
        p.get("resolved", "").startswith("http")
        and "registry.npmjs.org" not in p["resolved"]
        for p in lock.values()
    ), "a package resolved from somewhere other than the npm registry"
