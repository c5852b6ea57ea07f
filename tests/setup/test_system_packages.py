"""The set-up step's system-package check (setup/system-packages.sh), run for real.

Nothing is uninstalled: a package name that cannot exist stands in for a missing
package, a fake apt-get records what would be installed, and an unprivileged user shows
the message a learner without root sees.
"""

import os
import shutil
import subprocess
from pathlib import Path

import pytest
from helpers import REPO_ROOT

SCRIPT = REPO_ROOT / "setup" / "system-packages.sh"
MISSING = "zero2robot-no-such-package"


def run(*packages, env=None, user=None):
    command = ["bash", str(SCRIPT), *packages]
    if user is not None:  # drop root for real: no sudo rights, no apt
        command = [
            "setpriv",
            f"--reuid={user}",
            f"--regid={user}",
            "--clear-groups",
            *command,
        ]
    return subprocess.run(
        command, capture_output=True, text=True, env={**os.environ, **(env or {})}
    )


def fake_apt_get(tmp_path: Path, exit_code: int = 0) -> Path:
    log = tmp_path / "apt-get.log"
    fake = tmp_path / "apt-get"
    fake.write_text(f'#!/bin/sh\necho "$@" >> {log}\nexit {exit_code}\n')
    fake.chmod(0o755)
    return fake


needs_root = pytest.mark.skipif(os.geteuid() != 0, reason="exercises the root path")


def test_installed_packages_pass_silently():
    result = run("bash", "coreutils")
    assert (result.returncode, result.stdout, result.stderr) == (0, "", "")


@needs_root
def test_a_missing_package_is_installed_with_apt_get_as_root(tmp_path):
    fake = fake_apt_get(tmp_path)
    result = run("bash", MISSING, env={"APT_GET": str(fake)})
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "apt-get.log").read_text().splitlines() == [
        f"install -y -qq {MISSING}"
    ]
    assert f"installing system packages: {MISSING}" in result.stderr


@needs_root
def test_an_install_that_fails_is_one_line_and_exit_2(tmp_path):
    fake = fake_apt_get(tmp_path, exit_code=100)
    result = run(MISSING, env={"APT_GET": str(fake)})
    assert result.returncode == 2
    assert (
        result.stderr.splitlines()[-1]
        == f"error: could not install {MISSING} with apt-get; install them and rerun"
    )
    # it retried once after refreshing the package lists, as a fresh machine needs
    assert (tmp_path / "apt-get.log").read_text().splitlines() == [
        f"install -y -qq {MISSING}",
        "update -qq",
    ]


@needs_root
@pytest.mark.skipif(
    shutil.which("setpriv") is None, reason="needs setpriv to drop root"
)
def test_without_root_or_sudo_it_prints_the_command_and_exits_2_before_anything_else(
    tmp_path,
):
    fake = fake_apt_get(tmp_path)
    tmp_path.chmod(0o777)
    result = run("bash", MISSING, "coreutils", env={"APT_GET": str(fake)}, user=65534)
    assert result.returncode == 2
    assert result.stderr.splitlines() == [
        f"error: missing system packages: {MISSING}; run: sudo apt-get install -y"
        f" {MISSING}"
    ]
    assert not (tmp_path / "apt-get.log").exists()


def test_book_and_test_run_the_system_step_first():
    for target in ("book", "test"):
        # Run as a fresh make would, also when this test itself runs under `make test`.
        outside_make = {
            k: v
            for k, v in os.environ.items()
            if k not in ("MAKEFLAGS", "MAKELEVEL", "MFLAGS")
        }
        plan = subprocess.run(
            ["make", "-n", "-B", "--no-print-directory", target],
            cwd=REPO_ROOT,
            capture_output=True,
            text=True,
            check=True,
            env=outside_make,
        ).stdout.splitlines()
        assert "system-packages.sh" in plan[0], (target, plan[:3])
