"""What the book's evidence costs to regenerate: lane-minutes per chapter, from each
declared run's recorded wall time.

A lane is one run on one core: `tools results --jobs N` keeps N lanes busy. A run's
cost is the `wall_time_s` its provenance.json records (its last run, on whatever machine
that was); a chapter's cost is the sum over its declared runs, in lane-minutes; the wall
time at N lanes is what the pool would take, starting the longest runs first as it does
(tools/runs.py, `longest_first`): each run goes to the lane that frees up first. A run
never timed counts as unknown, and the table says how many there are, so a new chapter
sees its budget before its first `make results` and an old one never hides a gap.

`tools results --cost` prints the table; the how-this-book-is-built page renders it with
the `{run-costs}` directive.
"""

import heapq
from dataclasses import dataclass
from pathlib import Path

from tools import provenance
from tools.chapter import load_chapters


@dataclass
class Cost:
    """One row: a chapter (or the whole book), its runs' recorded seconds."""

    name: str
    seconds: list[float]  # one per timed run
    untimed: int  # declared runs with no recorded wall time

    @property
    def runs(self) -> int:
        return len(self.seconds) + self.untimed

    @property
    def lane_minutes(self) -> float:
        return sum(self.seconds) / 60

    def wall_minutes(self, lanes: int) -> float:
        return makespan(self.seconds, lanes) / 60


def makespan(seconds: list[float], lanes: int) -> float:
    """Seconds until the last run ends when LANES run at once, longest first."""
    if lanes < 1:
        raise ValueError(f"lanes must be at least 1, not {lanes}")
    free_at = [0.0] * min(lanes, max(1, len(seconds)))
    for duration in sorted(seconds, reverse=True):
        heapq.heapreplace(free_at, free_at[0] + duration)
    return max(free_at)


def book_costs(root: Path) -> list[Cost]:
    """One Cost per chapter that declares runs, in toc order of slugs, then the book's
    (all runs in one pool, as `make results` runs them)."""
    rows = []
    for chapter in load_chapters(root):
        if not (chapter.slug and chapter.runs):
            continue
        recorded = [
            provenance.recorded_wall_time(root, chapter.slug, run)
            for run in chapter.runs
        ]
        timed = [seconds for seconds in recorded if seconds > 0]
        rows.append(Cost(chapter.slug, timed, len(recorded) - len(timed)))
    book = Cost(
        "the book",
        [s for row in rows for s in row.seconds],
        sum(row.untimed for row in rows),
    )
    return [*rows, book]


LANES = (1, 2)  # the columns the page shows: one core, and the 2-core tier


def table(costs: list[Cost], lanes=LANES) -> tuple[list[str], list[list[str]]]:
    """(header, rows) as text, the one rendering the command line and the page share."""
    header = [
        "chapter",
        "runs",
        "lane-minutes",
        *(f"wall at --jobs {n}" for n in lanes),
    ]
    rows = []
    for cost in costs:
        untimed = f" ({cost.untimed} never timed)" if cost.untimed else ""
        rows.append(
            [
                cost.name,
                f"{cost.runs}{untimed}",
                f"{cost.lane_minutes:.0f}",
                *(f"{cost.wall_minutes(n):.0f} min" for n in lanes),
            ]
        )
    return header, rows


def report(root: Path, jobs: int | None = None) -> str:
    """The table as plain text for `tools results --cost [--jobs N]`."""
    lanes = sorted({*LANES, jobs}) if jobs else LANES
    header, rows = table(book_costs(root), lanes)
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    lines = [
        "  ".join(cell.ljust(width) for cell, width in zip(row, widths, strict=True))
        for row in [header, *rows]
    ]
    lines.append(
        "from each run's recorded wall time (provenance.json); runs start longest"
        " first, each on the lane that frees up first"
    )
    return "\n".join(line.rstrip() for line in lines)
