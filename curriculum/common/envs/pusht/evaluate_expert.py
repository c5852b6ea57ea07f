"""Measure the scripted expert's success over held-out reset seeds; write metrics + provenance.

    python -m curriculum.common.envs.pusht.evaluate_expert --seeds 100000:100500 --out results/pusht-expert

Demonstrations use reset seeds 0.. (gen_demos --seed 0), so 100000.. are starts the demos never
saw. metrics.json holds only what the rollouts determine (identical on every rerun);
provenance.json holds the command, the code fingerprints, package versions, date and wall time.
"""

import argparse
import json
import os
import platform
import sys
import time
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

import numpy as np

from curriculum.common.envs.pusht.pusht_env import XML_PATH, PushTEnv
from curriculum.common.envs.pusht.scripted_expert import ScriptedExpert

REPO_ROOT = Path(__file__).resolve().parents[4]
CODE_FILES = ["curriculum/common/envs/pusht/pusht_env.py", "curriculum/common/envs/pusht/scripted_expert.py",
              "curriculum/common/envs/pusht/evaluate_expert.py"]


def seed_range(text):
    try:
        start, stop = (int(part) for part in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected START:STOP (e.g. 100000:100500), got {text!r}")
    if not 0 <= start < stop:
        raise argparse.ArgumentTypeError(f"expected 0 <= START < STOP, got {text!r}")
    return range(start, stop)


def evaluate(seeds):
    env, expert = PushTEnv(), ScriptedExpert()
    lengths, failures, final_pos_err, final_yaw_err = [], [], [], []
    for seed in seeds:
        obs, done, steps = env.reset(seed=seed), False, 0
        expert.reset()
        while not done:
            obs, _, done, info = env.step(expert.act(obs))
            steps += 1
        lengths.append(steps)
        final_pos_err.append(info["pos_err"])
        final_yaw_err.append(info["yaw_err"])
        if not info["success"]:
            failures.append(seed)
    lengths = np.array(lengths)
    successes = len(seeds) - len(failures)
    return {
        "seeds": f"{seeds.start}:{seeds.stop}",
        "episodes": len(seeds),
        "successes": successes,
        "success_rate": round(successes / len(seeds), 6),
        "failed_seeds": failures,
        "episode_length_median": float(np.median(lengths)),
        "episode_length_p95": round(float(np.percentile(lengths, 95)), 3),
        "episode_length_max": int(lengths.max()),
        "total_frames": int(lengths.sum()),
        "final_pos_err_median_m": round(float(np.median(final_pos_err)), 6),
        "final_yaw_err_median_rad": round(float(np.median(final_yaw_err)), 6),
        "pos_tol_m": PushTEnv.POS_TOL,
        "yaw_tol_rad": PushTEnv.YAW_TOL,
        "max_steps": PushTEnv.MAX_STEPS,
    }


def provenance(argv, wall_time_s):
    sys.path.insert(0, str(REPO_ROOT))
    from tools.fingerprint import semantic_fingerprint  # the repo's one fingerprint function
    from tools.results_store import file_fingerprint

    code = {rel: semantic_fingerprint((REPO_ROOT / rel).read_text(encoding="utf-8")) for rel in CODE_FILES}
    model = {XML_PATH.relative_to(REPO_ROOT).as_posix(): file_fingerprint(XML_PATH)}
    return {
        "command": "python -m curriculum.common.envs.pusht.evaluate_expert " + " ".join(argv),
        "flags": argv,
        "code": code,
        "model_files": model,  # plain-text fingerprint: the MJCF is data, not Python
        "packages": {name: metadata.version(name) for name in ("mujoco", "numpy")} | {"python": platform.python_version()},
        "machine": {"system": platform.system(), "arch": platform.machine(), "cpus": os.cpu_count()},
        "date": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "wall_time_s": round(wall_time_s, 2),
    }


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(prog="evaluate_expert", description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=seed_range, default=seed_range("100000:100500"),
                        help="reset seeds START:STOP (STOP excluded)")
    parser.add_argument("--out", type=Path, default=Path("results/pusht-expert"))
    args = parser.parse_args(argv)
    start = time.perf_counter()
    metrics = evaluate(args.seeds)
    record = provenance(argv, time.perf_counter() - start)
    args.out.mkdir(parents=True, exist_ok=True)
    for name, content in (("metrics.json", metrics), ("provenance.json", record)):
        text = json.dumps(content, indent=2, sort_keys=True) + "\n"
        tmp = args.out / f".{name}.tmp"
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, args.out / name)  # never a half-written file
    print(f"expert: {metrics['successes']}/{metrics['episodes']} succeeded "
          f"(success rate {metrics['success_rate']:.3f}), median {metrics['episode_length_median']:.0f} steps, "
          f"p95 {metrics['episode_length_p95']:.0f}; wrote {args.out}/metrics.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
