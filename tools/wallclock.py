"""results/wallclock.csv: the wall-clock rows a page shows beside a run, validated as
they are read (tools/results.py re-exports these for its callers)."""

import csv
import io
import math
import re
from pathlib import Path

from tools.errors import UserError, read_text
from tools.provenance import WALLCLOCK

WALLCLOCK_COLUMNS = ["chapter", "run", "tier", "status", "minutes", "machine", "date"]


def read_wallclock(root: Path) -> list[dict]:
    """Rows of results/wallclock.csv, validated; [] when the file does not exist yet."""
    rel = WALLCLOCK
    path = root / rel
    if path.is_symlink() or (path.exists() and not path.is_file()):
        raise UserError(rel, None, "must be a plain file (it is a link or a folder)")
    if not path.is_file():
        return []
    # bytes that are not UTF-8: one line
    with io.StringIO(read_text(path, rel), newline="") as handle:
        reader = csv.DictReader(handle)
        if reader.fieldnames != WALLCLOCK_COLUMNS:
            raise UserError(rel, 1, f"header must be {','.join(WALLCLOCK_COLUMNS)}")
        rows = []
        for number, row in enumerate(reader, start=2):
            if None in row or None in row.values():
                raise UserError(
                    rel,
                    number,
                    f"a row needs exactly the {len(WALLCLOCK_COLUMNS)} columns "
                    f"{','.join(WALLCLOCK_COLUMNS)}",
                )
            if row["status"] == "measured":
                try:
                    minutes = float(row["minutes"])
                except ValueError:
                    minutes = 0.0
                finite = math.isfinite(minutes) and minutes > 0
                if row["date"] and not _a_past_date(row["date"]):
                    raise UserError(
                        rel,
                        number,
                        f"date {row['date']!r} is not a day in YYYY-MM-DD form, up to"
                        " today (UTC)",
                    )
                if not finite or not row["machine"] or not row["date"]:
                    raise UserError(
                        rel,
                        number,
                        "a measured row needs minutes > 0, the machine and the date"
                        + (
                            ""
                            if finite
                            else (
                                f" (minutes is {row['minutes']!r}, not a finite number"
                                " > 0)"
                            )
                        ),
                    )
            elif row["status"] != "pending":
                raise UserError(
                    rel,
                    number,
                    f"status must be measured or pending, not {row['status']!r}",
                )
            key = (row["chapter"], row["run"], row["tier"])
            first = next(
                (
                    n
                    for n, r in enumerate(rows, start=2)
                    if (r["chapter"], r["run"], r["tier"]) == key
                ),
                None,
            )
            if first is not None:
                raise UserError(
                    rel,
                    number,
                    f"a second row for {'/'.join(key)} (the first is line {first});"
                    " keep one",
                )
            rows.append(row)
    return rows


def _a_past_date(text: str) -> bool:
    from datetime import UTC, date, datetime

    if not re.fullmatch(r"\d{4}-\d{2}-\d{2}", text):
        return False
    try:
        return date.fromisoformat(text) <= datetime.now(UTC).date()
    except ValueError:
        return False


def wallclock_entry(
    rows: list[dict], slug: str, run: str, tier: str
) -> tuple[str, str]:
    """(text, status) for one tier: '~3.1 min (measured on MACHINE)', or '~10 s (...)'
    under a minute, the row's machine; or 'not yet measured — pending'.

    RUN may be `SLUG/RUN`, a run of another chapter (a page that is no chapter names its
    slug).
    """
    if "/" in run:
        slug, run = run.split("/", 1)
    for row in rows:
        if (row["chapter"], row["run"], row["tier"]) == (slug, run, tier) and row[
            "status"
        ] == "measured":
            minutes, machine = float(row["minutes"]), row["machine"]
            # under a minute, seconds: "~0.2 min" would hide a 10 s run's real size
            size = f"{minutes * 60:.0f} s" if minutes < 1 else f"{minutes:.1f} min"
            return f"~{size} (measured on {machine})", "measured"
    return "not yet measured — pending", "pending"
