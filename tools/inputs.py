"""The datasets a run reads, and their fingerprints (provenance.json's `inputs`).

A run that trains on outputs/pusht-demos rests on that data as much as on its code, but
the data is not in the repo: `make demos` writes it. So provenance records a fingerprint
of each dataset folder the run read (tools/fingerprint.py's `dataset_fingerprint`), taken
before the run and again at landing (a change meanwhile is an error), and the checker
holds the run stale where that folder is here and differs (provenance.stale_files).
"""

from pathlib import Path

from tools.fingerprint import dataset_fingerprint
from tools.script_flags import parser_options


def run_inputs(root: Path, script: str, flags: list[str]) -> list[str]:
    """Repo paths of the dataset folders a run reads: its `--data` as its flags give it,
    else as its script's parser defaults it (read statically, as comparisons do); none
    with --smoke (a smoke run makes its own demos) or for a script without --data. A
    value outside the repo is left out: it is nothing a clone holds."""
    if "--smoke" in flags:
        return []
    try:
        options = parser_options((root / script).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, SyntaxError, ValueError):
        return []
    if "--data" not in options:
        return []
    value = options["--data"].default
    for index, flag in enumerate(flags):
        if flag == "--data" and index + 1 < len(flags):
            value = flags[index + 1]
        elif flag.startswith("--data="):
            value = flag.split("=", 1)[1]
    if not isinstance(value, str) or not value or Path(value).is_absolute():
        return []
    parts = Path(value).parts
    return [Path(value).as_posix()] if ".." not in parts else []


def input_fingerprints(root: Path, inputs: list[str]) -> dict[str, str]:
    """What provenance.json["inputs"] records: repo path -> dataset_fingerprint, for
    each input folder that exists (a missing one fails the run itself)."""
    return {
        rel: dataset_fingerprint(root / rel)
        for rel in sorted(inputs)
        if (root / rel).is_dir()
    }
