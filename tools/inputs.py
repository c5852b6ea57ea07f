"""The inputs a run reads, and their fingerprints (provenance.json's `inputs`).

A run that trains on outputs/pusht-demos rests on that data as much as on its code, but
the data is not in the repo: `make demos` writes it. A run that grades an exported
policy rests on that file, another run's result. So provenance records a fingerprint of
each input the run names with an INPUT_FLAGS flag (a dataset folder:
tools/fingerprint.py's `dataset_fingerprint`; a file: the sha256 of its bytes), taken
before the run and again at landing (a change meanwhile is an error), and the checker
holds the run stale where that input is here and differs (provenance.stale_files).
"""

import shlex
from pathlib import Path

from tools.fingerprint import artifact_fingerprint, dataset_fingerprint
from tools.script_flags import given_flags, parser_options

# The flags that name what a run reads: demos (--data), an exported policy (--policy).
INPUT_FLAGS = ("--data", "--policy")


def run_inputs(root: Path, script: str, flags: list[str]) -> list[str]:
    """Repo paths of what a run reads: each INPUT_FLAGS flag as its flags give it, else
    as its script's parser defaults it (both read statically, as comparisons read
    them); none with --smoke (a smoke run makes its own demos) or for a flag the script
    does not declare. A value outside the repo is left out: it is nothing a clone
    holds."""
    try:
        options = parser_options((root / script).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, SyntaxError, ValueError):
        return []
    given = given_flags(shlex.join(flags), options)
    if given.get("smoke") is True:
        return []
    found = []
    for name in INPUT_FLAGS:
        if name in options:
            value = given.get(options[name].dest, options[name].default)
            if isinstance(value, str) and value and not Path(value).is_absolute():
                if ".." not in Path(value).parts:
                    found.append(Path(value).as_posix())
    return found


def input_fingerprint(path: Path) -> str:
    """A dataset folder's dataset_fingerprint, a file's sha256."""
    return dataset_fingerprint(path) if path.is_dir() else artifact_fingerprint(path)


def input_fingerprints(root: Path, inputs: list[str]) -> dict[str, str]:
    """What provenance.json["inputs"] records: repo path -> input_fingerprint, for each
    input that exists (a missing one fails the run itself)."""
    return {
        rel: input_fingerprint(root / rel)
        for rel in sorted(inputs)
        if (root / rel).exists()
    }
