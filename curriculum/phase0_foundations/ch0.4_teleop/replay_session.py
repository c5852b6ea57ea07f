"""Chapter 0.4: how far Python's replay of a recorded teleoperation session drifts.

    python curriculum/phase0_foundations/ch0.4_teleop/replay_session.py \
        --session tests/fixtures/teleop-session.json --out outputs/ch0.4-replay

The session is read with import_demos' own checks (a file the import refuses is refused
here, in the same one line, and nothing is written), and each episode is replayed in
Python from its seed with its actions, as the import does. OUT/metrics.json holds
import_demos.summarize's figures: ``episodes`` and ``steps``; the largest and the
median, over the episodes, of each episode's largest pusher and block drift (m) and
observation drift; ``diverged_episodes`` (beyond 1e-6 at some step); the recorded and
replayed success counts and ``success_agreement_share`` (the share of episodes whose
replayed success is the recorded one); then the session's ``version``,
``model_sha256``, ``discarded`` and ``session_sha256`` (its bytes: which recording
this is), and ``per_episode``, the import's ``--report`` rows.

Not tangled from the chapter: a chapter declares it as a reference run by its path, as
chapter 1.1 does curriculum/common/envs/pusht/evaluate_expert.py.
"""

import hashlib
import sys
from pathlib import Path

from curriculum.common.envs.pusht import import_demos
from curriculum.common.envs.pusht.measuring import metrics_parser, write_metrics


def main(argv=None) -> int:
    parser = metrics_parser("replay_session.py", __doc__)
    parser.add_argument(
        "--session",
        type=Path,
        required=True,
        help="the session JSON the page downloaded (import_demos' schema)",
    )
    args = parser.parse_args(argv)
    name = import_demos.shown(args.session)
    try:
        text = import_demos.read_session(args.session)
        session = import_demos.parse_session(text, name)
        rows = import_demos.replay_session(session, name)
    except import_demos.BadDemos as error:
        sys.exit(f"replay_session: error: {error}; nothing written")
    header = import_demos.report(session, rows, name)
    metrics = import_demos.summarize(rows) | {
        key: header[key]
        for key in ("version", "model_sha256", "discarded")
        if key in header
    }
    metrics["session_sha256"] = hashlib.sha256(text.encode("utf-8")).hexdigest()
    metrics["per_episode"] = rows
    return write_metrics(
        args.out,
        metrics,
        f"{metrics['episodes']} episodes replayed: pusher drift at most"
        f" {metrics['max_pusher_drift_m']:.2e} m, block {metrics['max_block_drift_m']:.2e}"
        f" m; replayed success agrees on {metrics['success_agreement_share']:.0%}",
    )


if __name__ == "__main__":
    sys.exit(main())
