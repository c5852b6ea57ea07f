"""The inputs a run reads, and their fingerprints (provenance.json's `inputs`).

A run that trains on outputs/pusht-demos rests on that data as much as on its code, but
the data is not in the repo: `make demos` writes it. A run that grades an exported
policy rests on that file, another run's result. So provenance records a fingerprint of
each input the run names with an INPUT_FLAGS flag (a dataset folder:
tools/fingerprint.py's `dataset_fingerprint`; a file: the sha256 of its bytes), taken
before the run and again at landing (a change meanwhile is an error), and the checker
holds the run stale where that input is here and differs (provenance.stale_files).
"""

from pathlib import Path

from tools.fingerprint import artifact_fingerprint, dataset_fingerprint
from tools.script_flags import parser_options

# The flags that name what a run reads: demos (--data), an exported policy (--policy).
INPUT_FLAGS = ("--data", "--policy")


def run_inputs(root: Path, script: str, flags: list[str]) -> list[str]:
    """Repo paths of what a run reads: each INPUT_FLAGS flag as its flags give it, else
    as its script's parser defaults it (read statically, as comparisons do); none with
    --smoke (a smoke run makes its own demos) or for a flag the script does not
    declare. A value outside the repo is left out: it is nothing a clone holds."""
    if "--smoke" in flags:
        return []
    try:
        options = parser_options((root / script).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, SyntaxError, ValueError):
        return []
    found = []
    for name in INPUT_FLAGS:
        if name not in options:
            continue
        value = options[name].default
        for index, flag in enumerate(flags):
            if flag == name and index + 1 < len(flags):
                value = flags[index + 1]
            elif flag.startswith(name + "="):
                value = flag.split("=", 1)[1]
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
