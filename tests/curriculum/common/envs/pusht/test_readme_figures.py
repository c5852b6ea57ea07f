"""The env README quotes the expert's measured figures; they must equal the committed
run's.

README.md is read on GitHub, not rendered by the book, so this test is what keeps its
numbers tied to results/ch1.1-bc/expert-heldout/metrics.json, a reference run of chapter
1.1 (its freshness is the drift checker's job; rerun: `python -m tools results --run
expert-heldout`).
"""

import json
import re

from helpers import REPO_ROOT

README = (REPO_ROOT / "curriculum/common/envs/pusht/README.md").read_text()
RUN = REPO_ROOT / "results/ch1.1-bc/expert-heldout"
EXPERT = json.loads((RUN / "metrics.json").read_text())


def quoted(pattern: str) -> tuple[str, ...]:
    match = re.search(pattern, README)
    assert match, f"README.md no longer states {pattern!r}"
    return match.groups()


def test_readme_success_matches_the_committed_run():
    successes, episodes, percent = quoted(r"success: (\d+) / (\d+) \(([\d.]+) %\)")
    assert (int(successes), int(episodes)) == (
        EXPERT["successes"],
        EXPERT["eval_episodes"],
    )
    assert float(percent) == round(100 * EXPERT["success_rate"], 1)


def test_readme_episode_lengths_match_the_committed_run():
    median, p95 = quoted(r"median (\d+) control steps, 95th percentile (\d+)")
    assert int(median) == round(EXPERT["episode_length_median"])
    assert int(p95) == round(EXPERT["episode_length_p95"])


def test_readme_names_the_seeds_of_the_run_that_produced_them():
    provenance = json.loads((RUN / "provenance.json").read_text())
    assert "--seeds 100000:100500" in provenance["command"]
    assert "evaluate_expert" in README and "--seeds 100000:100500" in README
