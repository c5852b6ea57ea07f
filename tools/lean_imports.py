"""jupytext without its Jupyter server contents managers.

`import jupytext` also imports its contents managers (jupyter_server, tornado): a third
of the checker's start-up, for classes no tool uses. jupytext imports them in `try: ...
except ImportError`, so hiding the two modules while it loads leaves placeholders that
raise only if called; the modules themselves stay importable afterwards.
"""

import importlib
import sys

CONTENTS_MANAGERS = ("jupytext.sync_contentsmanager", "jupytext.async_contentsmanager")


def import_jupytext():
    if "jupytext" in sys.modules:
        return sys.modules["jupytext"]
    hidden = [name for name in CONTENTS_MANAGERS if name not in sys.modules]
    for name in hidden:
        # makes `from .sync_contentsmanager import ...` an ImportError
        sys.modules[name] = None
    try:
        return importlib.import_module("jupytext")
    finally:
        for name in hidden:
            sys.modules.pop(name, None)
