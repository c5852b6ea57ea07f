"""The chapters' own code, run by the benchmarks: regions of the tangled scripts, exec'd
with the script's own imports, so a benchmark times what the chapter runs and never a
copy of it (a copy drifts: bench_eval.py once broke on a name bc.py had started to
import).

    from chapter_code import BC_PY, run_regions
    namespace = run_regions(BC_PY, ["rollout"])  # bc.py's imports, then its region

Also what every benchmark prints first (`machine_line`) and the one shape of a ratio
line (`ratio_line`), which tests/benchmarks/test_benchmarks.py parses.
"""

import ast
import os
import re
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
# `python benchmarks/bench_x.py` puts benchmarks/ on the path, not the repo; every
# benchmark imports this module before curriculum or tools
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))
BC_PY = REPO_ROOT / "curriculum" / "phase1_imitation" / "ch1.1_bc" / "bc.py"
CHUNKING_PY = (
    REPO_ROOT / "curriculum" / "phase1_imitation" / "ch1.2_chunking" / "chunking.py"
)
# bc.py and chunking.py print this after training (bc.py's train region,
# curriculum/common/training.py's fit); the thread count came later, so it is optional
TRAIN_LINE = re.compile(
    r"train: (?P<steps>\d+) steps in (?P<seconds>[\d.]+) s"
    r" \((?P<ms_per_step>[\d.]+) ms/step(?:, (?P<threads>\d+) threads)?\)"
)


def regions(script: Path) -> dict[str, str]:
    """A tangled script's regions, name -> code, read at its `# %% FILE#NAME`
    markers."""
    text = Path(script).read_text(encoding="utf-8")
    marker = rf"^# %% {re.escape(Path(script).name)}#([\w-]+) sha256:\w+\n"
    parts = re.split(marker, text, flags=re.M)
    return dict(zip(parts[1::2], parts[2::2], strict=True))


def imports(script: Path) -> str:
    """The script's module-level import statements, as written in it."""
    text = Path(script).read_text(encoding="utf-8")
    return "\n".join(
        ast.get_source_segment(text, node)
        for node in ast.parse(text).body
        if isinstance(node, (ast.Import, ast.ImportFrom))
    )


def run_regions(script: Path, names, namespace=None, *, only=None) -> dict:
    """Exec the script's imports, then its regions NAMES in order, in NAMESPACE (the
    globals a region reads that the skipped regions would have set: args, rng, ...).

    With ONLY, just those top-level functions and classes of the regions are defined:
    a region's other statements (bc.py's eval region rolls out on its own) are left out.
    Returns the namespace.
    """
    namespace = {} if namespace is None else namespace
    path = str(script)
    exec(compile(imports(script), path, "exec"), namespace)
    found = regions(script)
    for name in names:
        if name not in found:
            raise KeyError(f"{Path(script).name} has no region {name!r}")
        code = found[name]
        if only is not None:
            keep = [
                ast.get_source_segment(code, node)
                for node in ast.parse(code).body
                if isinstance(node, (ast.FunctionDef, ast.ClassDef))
                and node.name in only
            ]
            code = "\n\n".join(keep)
        exec(compile(code, f"{path}#{name}", "exec"), namespace)
    missing = [n for n in only or () if n not in namespace]
    if missing:
        raise KeyError(f"{Path(script).name}: no {', '.join(missing)} in {names}")
    return namespace


def train_figures(output: str) -> dict:
    """The train line a chapter script printed: steps, seconds, ms_per_step, threads.
    A script that stopped printing it is an error here, not a None further on."""
    found = TRAIN_LINE.search(output)
    if not found:
        raise ValueError(
            f"no `train: N steps in S s (M ms/step...)` line in:\n{output}"
        )
    return {
        "steps": int(found["steps"]),
        "seconds": float(found["seconds"]),
        "ms_per_step": float(found["ms_per_step"]),
        "threads": int(found["threads"]) if found["threads"] else None,
    }


def machine_line() -> str:
    """Which machine the figures below came from, and how busy it was."""
    from tools.provenance import short_machine

    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    return f"machine: {short_machine()}; load average {load}"


def ratio_line(name: str, measured: float, target: float, unit: str, note="") -> str:
    """`NAME: MEASURED UNIT, target TARGET UNIT, ratio R (PASS|over)[; NOTE]`: a figure
    against its target, where a ratio above 1 misses it."""
    ratio = measured / target
    verdict = "PASS" if ratio <= 1 else "over"
    return (
        f"{name}: {measured:.4g} {unit}, target {target:.4g} {unit}, ratio"
        f" {ratio:.2f} ({verdict})" + (f"; {note}" if note else "")
    )


def floor_line(name, measured, floor, target, unit, note="") -> str:
    """`NAME: measured M UNIT, floor F UNIT, ratio R (PASS|over), target <= Tx`: a
    figure against the least its work can cost."""
    ratio = measured / floor
    verdict = "PASS" if ratio <= target else "over"
    return (
        f"{name}: measured {measured:.4g} {unit}, floor {floor:.4g} {unit}, ratio"
        f" {ratio:.2f} ({verdict}), target <= {target}x" + (f"; {note}" if note else "")
    )
