"""A page measured in headless Chromium from Python: the folder served over HTTP on
127.0.0.1, and the browser script run in its own process group, ended with everything
it started if it runs past its time.

Chapter 0.4's measure_loop.py (the control loop's timing) and chapter 1.1's
poster_live.py (every playground's live run against its poster) both drive the page
this way; the browser side of each is its own web/bench/*.mjs.
"""

import functools
import http.server
import os
import shutil
import signal
import subprocess
import threading
from pathlib import Path


def missing(repo: Path) -> str | None:
    """What a measurement in the browser lacks, in one line, or None: node, a chromium
    on PATH, and web/node_modules' playwright-core (never a downloaded browser)."""
    if not shutil.which("node"):
        return "node is not on PATH (apt-get install -y nodejs)"
    if not (shutil.which("chromium") or shutil.which("chromium-browser")):
        return "no chromium on PATH (apt-get install -y chromium; make test does)"
    if not (repo / "web" / "node_modules" / "playwright-core").is_dir():
        return "web/node_modules lacks playwright-core (cd web && npm ci)"
    return None


def serve(folder: Path):
    """FOLDER over HTTP on 127.0.0.1 (a free port), in a thread: (server, base URL)."""

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(Quiet, directory=str(folder))
    )
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, f"http://127.0.0.1:{server.server_address[1]}"


def run_browser(command, timeout, cwd: Path):
    """COMMAND (from CWD) in its own process group, which is ended with it (the browser
    it starts included) if it runs past TIMEOUT seconds: (stdout, stderr, exit code)."""
    child = subprocess.Popen(
        command,
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        stdout, stderr = child.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(child.pid, signal.SIGKILL)
        child.communicate()
        return "", f"the browser ran past {timeout} s", 1
    return stdout, stderr, child.returncode
