"""The env README quotes the expert's measured figures; they must equal the committed run's.

README.md is read on GitHub, not rendered by the book, so this test is what keeps its numbers
tied to results/pusht-expert/metrics.json (rerun: see the README's command).
"""

import json
import re
from pathlib import Path

from tools.results import stale_code

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "curriculum/common/envs/pusht/README.md").read_text()
EXPERT = json.loads((ROOT / "results/pusht-expert/metrics.json").read_text())


def quoted(pattern: str) -> tuple[str, ...]:
    match = re.search(pattern, README)
    assert match, f"README.md no longer states {pattern!r}"
    return match.groups()


def test_readme_success_matches_the_committed_run():
    successes, episodes, percent = quoted(r"success: (\d+) / (\d+) \(([\d.]+) %\)")
    assert (int(successes), int(episodes)) == (EXPERT["successes"], EXPERT["episodes"])
    assert float(percent) == round(100 * EXPERT["success_rate"], 1)


def test_readme_episode_lengths_match_the_committed_run():
    median, p95 = quoted(r"median (\d+) control steps, 95th percentile (\d+)")
    assert int(median) == round(EXPERT["episode_length_median"])
    assert int(p95) == round(EXPERT["episode_length_p95"])


def test_readme_names_the_command_that_produced_them():
    provenance = json.loads((ROOT / "results/pusht-expert/provenance.json").read_text())
    assert "evaluate_expert --seeds 100000:100500 --out results/pusht-expert" in README
    assert "evaluate_expert" in json.dumps(provenance["command"])


def test_the_committed_expert_run_is_fresh():
    # The drift checker covers chapter runs; this run belongs to the env, so check it here
    # with the checker's own staleness function, code and pusht.xml alike (fix: rerun the
    # README's command).
    provenance = json.loads((ROOT / "results/pusht-expert/provenance.json").read_text())
    assert "curriculum/common/envs/pusht/pusht.xml" in provenance["model_files"]
    assert not stale_code(ROOT, provenance), "results/pusht-expert is stale: rerun evaluate_expert"
