"""Pick the fastest torch device this machine has, and say which one a run really uses.

`detect_device()` tries cuda, then mps (Apple silicon), then falls back to cpu.
`banner(run_name, device=...)` prints one line naming the device the run ended up on
(after flags such as --smoke have had their say) and the torch version, and refuses a
device the machine does not have, before any work starts. `tune_cpu(device)`, called
just before training, gives a CPU run one thread and flushes denormal floats to zero.
"""

import torch

DEVICES = ("cuda", "mps", "cpu")


def _available(device: str) -> bool:
    if device == "cuda":
        return torch.cuda.is_available()
    if device == "mps":
        return torch.backends.mps.is_available()
    return device == "cpu"


def detect_device() -> str:
    """The first of cuda, mps, cpu that works here."""
    return next(name for name in DEVICES if _available(name))


def banner(run_name: str, device: str) -> str:
    """Print (and return) a one-line banner; exit with a clear message if `device` is
    absent."""
    if device not in DEVICES:
        raise SystemExit(
            f"error: unknown device {device!r}; choose one of {', '.join(DEVICES)}"
        )
    if not _available(device):
        raise SystemExit(
            f"error: device {device!r} is not available on this machine "
            f"(available here: {detect_device()})"
        )
    detail = f" ({torch.cuda.get_device_name()})" if device == "cuda" else ""
    line = f"[{run_name}] device {device}{detail} | torch {torch.__version__}"
    print(line, flush=True)
    return line


def tune_cpu(device: str) -> None:
    """On CPU: one torch thread, and denormal floats flushed to zero; elsewhere nothing.

    One thread: a small MLP's step is too little work to split across threads (measured
    in benchmarks/bench_bc.py), and one thread is the most reproducible choice.
    Denormals: late in training Adam's second moments shrink into denormal floats, which
    x86 CPUs compute far slower (flushing took a 60-epoch run from 4.2 to 2.9 ms a
    step). Call it after the data is loaded: under the flush numpy reads its smallest
    floats as zero, and the dataset readers warn about it.
    """
    if torch.device(device).type == "cpu":
        torch.set_num_threads(1)
        torch.set_flush_denormal(True)
