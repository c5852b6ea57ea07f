"""Loaded at start by every Python process of a `tools results` run: the runner puts
this folder on the run's PYTHONPATH (tools/runs.py's `run_environment`), and Python
imports `sitecustomize` from there.

At exit each process writes, to the folder ZERO2ROBOT_IMPORTS names, which file every
module it imported came from (real paths): `main.json` for the run's own process, the
first to start, `PID.json` for each process it started. The landing
(tools/landing.py's `foreign_imports`) refuses a run that imported a module of the
checkout's packages from anywhere else: an editable install or a PYTHONPATH pointing
at another checkout would otherwise run that checkout's code under this one's
fingerprints.

It changes nothing else: this folder leaves sys.path again, and a sitecustomize that
Python would have loaded without it is loaded as before.
"""

import atexit
import json
import os
import sys

_FOLDER = os.environ.get("ZERO2ROBOT_IMPORTS")
_MAIN = "ZERO2ROBOT_IMPORTS_MAIN"


def _report() -> None:
    modules = {}
    for name, module in list(sys.modules.items()):
        file = getattr(module, "__file__", None)
        if isinstance(file, str):
            modules[name] = os.path.realpath(file)
    pid = os.getpid()
    stem = "main" if os.environ.get(_MAIN) == str(pid) else str(pid)
    path = os.path.join(_FOLDER, f"{stem}.json")
    try:
        with open(f"{path}.{pid}.tmp", "w", encoding="utf-8") as file:
            json.dump({"argv": sys.argv[:1], "modules": modules}, file)
        os.replace(f"{path}.{pid}.tmp", path)
    except OSError:
        pass  # a run without its report is refused at landing


def _install() -> None:
    if _FOLDER:
        os.environ.setdefault(_MAIN, str(os.getpid()))
        atexit.register(_report)
    here = os.path.dirname(os.path.abspath(__file__))
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != here]
    # the sitecustomize Python would have loaded without this one, if any
    from importlib.machinery import PathFinder
    from importlib.util import module_from_spec

    spec = PathFinder.find_spec("sitecustomize", sys.path)
    if spec is not None and spec.loader is not None:
        spec.loader.exec_module(module_from_spec(spec))


_install()
