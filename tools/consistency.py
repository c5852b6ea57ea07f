"""Results that hold together in themselves (each problem one phrase for `check`'s
line): a metrics.json's numbers, rates and counts (`metric_problems`), a provenance
record's date and wall time (`record_problems`), and a wallclock.csv row against the
run it timed (`wallclock_problem`). A file that passes its fingerprints can still say
what no run writes: a success_rate that is not its successes out of its trials, a date
in the future, minutes edited away from the run's wall time. `check` and `tools
results --stale` read them; `results.claim_kinds` reads `kind` and `trials_of` for what
a claim's references can be.
"""

import math
from datetime import UTC, datetime, timedelta

# A number a run records is finite and at most 2**53 in size: beyond it a float no
# longer holds every whole number, and no count or measurement of these runs comes near.
MAX_NUMBER = 2**53
# The trials a mapping's `successes` are out of: its own `eval_episodes` or `episodes`
# count, else the nearest enclosing mapping's `eval_episodes` (RUN@NAME's are RUN's).
TRIALS = ("eval_episodes", "episodes")


def number_problem(value) -> str | None:
    """Why VALUE is no number a run can record (not finite, absurdly large), or None."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    if isinstance(value, float) and not math.isfinite(value):
        return f"{value} (not a finite number)"
    if abs(value) > MAX_NUMBER:
        size = (
            f"a {len(str(abs(value)))}-digit number"
            if isinstance(value, int)
            else value
        )
        return f"{size} (more than 2**53: no count or measurement)"
    return None


def kind(key: str, value) -> str | None:
    """What the result at KEY can be, besides VALUE: claims.RATE (a success rate, a
    share, a coverage: in [0, 1]), claims.COUNT (an integer a run records: a whole
    number >= 0), or None (any number)."""
    from tools import claims

    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    last = key.rsplit(".", 1)[-1]
    if last == "success_rate" or last.endswith(("share", "coverage")):
        return claims.RATE
    if isinstance(value, int) and value >= 0:
        return claims.COUNT
    return None


def trials_of(chain: list[tuple[str, dict]]) -> tuple[str | None, object]:
    """(dotted key, value) of the trials the last mapping of CHAIN ((key, mapping)
    from the document down) counts its successes out of (TRIALS); (None, None) if
    none."""
    key, mapping = chain[-1]
    for name in TRIALS:
        value = mapping.get(name)
        if isinstance(value, int) and not isinstance(value, bool):
            return join(key, name), value
    for key, mapping in reversed(chain[:-1]):
        value = mapping.get(TRIALS[0])
        if isinstance(value, int) and not isinstance(value, bool):
            return join(key, TRIALS[0]), value
    return None, None


def join(key: str, name: str) -> str:
    return f"{key}.{name}" if key else name


def metric_problems(document) -> list[str]:
    """Everything in a metrics.json that no run can have written: a number that is not
    finite or absurdly large, a rate outside [0, 1], and in each mapping that counts
    `successes`: more than its trials (TRIALS) or fewer than 0, a `success_rate` that
    is not successes / trials (to the 6 decimals runs write), or an `episodes` list
    whose solved starts are not `successes`; in each mapping holding an `episodes` list
    of starts, a `mean_FIELD` that is not the mean of their FIELD, an `eval_episodes`
    that is not how many there are (`_episode_problems`). The walk that names a bad
    number's key runs only when a quick look finds one (a run's file holds tens of
    thousands)."""
    problems = []
    numbers = _odd_numbers(document)

    def walk(value, key: str, chain: list) -> None:
        if isinstance(value, dict):
            chain = [*chain, (key, value)]
            if "successes" in value:
                _count_problems(value, key, chain, problems)
            if isinstance(value.get("episodes"), list):
                _episode_problems(value, key, problems)
            for name, item in value.items():
                if numbers or isinstance(item, dict | list):
                    walk(item, join(key, str(name)), chain)
        elif isinstance(value, list):
            for index, item in enumerate(value):
                # without odd numbers, only what may count successes: a mapping that
                # does, or holds mappings (not each start of an `episodes` list)
                if (
                    numbers
                    or isinstance(item, list)
                    or (
                        isinstance(item, dict)
                        and ("successes" in item or _holds_mappings(item))
                    )
                ):
                    walk(item, join(key, str(index)), chain)
        else:
            problem = number_problem(value)
            if problem:
                problems.append(f"{key} is {problem}")
            elif kind(key, value) == "rate" and not 0 <= value <= 1:
                problems.append(f"{key} is {value}, but a rate lies in [0, 1]")

    walk(document, "", [])
    return problems


def _episode_problems(mapping: dict, key: str, problems: list) -> None:
    """The summaries a mapping keeps of its `episodes` starts (a list of mappings): its
    own `eval_episodes` their number, each `mean_FIELD` the mean of a FIELD every start
    holds as a number (to the 6 decimals runs write)."""
    episodes = mapping["episodes"]
    if not episodes or not all(isinstance(e, dict) for e in episodes):
        return
    where = join(key, "episodes")
    trials = mapping.get(TRIALS[0])
    if isinstance(trials, int) and not isinstance(trials, bool):
        if trials != len(episodes):
            problems.append(
                f"{join(key, TRIALS[0])} is {trials}, but {where} lists"
                f" {len(episodes)} starts"
            )
    for name, value in mapping.items():
        if not name.startswith("mean_") or number_problem(value) or not _real(value):
            continue
        field = name.removeprefix("mean_")
        if not all(
            _real(e.get(field)) and not number_problem(e[field]) for e in episodes
        ):
            continue  # not a field of the starts
        mean = sum(e[field] for e in episodes) / len(episodes)
        if abs(value - mean) > 5e-7 + 1e-9:
            problems.append(
                f"{join(key, name)} is {value}, but the mean of {where}' {field} is"
                f" {mean:.6f}"
            )


def _real(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _holds_mappings(mapping: dict) -> bool:
    return any(isinstance(value, dict | list) for value in mapping.values())


def _odd_numbers(document) -> bool:
    """Whether DOCUMENT holds a number that is not finite or is larger than MAX_NUMBER,
    or a rate outside [0, 1] (`kind`): one quick pass, no keys named."""
    rates: dict[str, bool] = {}  # key -> does `kind` call it a rate
    low, high, number, containers = -MAX_NUMBER, MAX_NUMBER, (float, int), (dict, list)
    pending = [document]
    while pending:
        value = pending.pop()
        items = value.items() if type(value) is dict else enumerate(value)
        for name, item in items:
            if type(item) in number:
                if not low <= item <= high:  # NaN fails it too
                    return True
                if (item < 0 or item > 1) and type(name) is str:
                    rate = rates.get(name)
                    if rate is None:
                        rate = rates[name] = kind(name, 0.5) == "rate"
                    if rate:
                        return True
            elif type(item) in containers:
                pending.append(item)
    return False


def _count_problems(mapping: dict, key: str, chain: list, problems: list) -> None:
    successes = mapping.get("successes")
    if isinstance(successes, bool) or not isinstance(successes, int):
        return
    name, trials = trials_of(chain)
    where = join(key, "successes")
    if trials is not None and not 0 <= successes <= trials:
        problems.append(f"{where} is {successes}, not between 0 and {name} {trials}")
        return
    rate = mapping.get("success_rate")
    if (
        trials
        and isinstance(rate, int | float)
        and not isinstance(rate, bool)
        and abs(rate - successes / trials) > 5e-7
    ):
        problems.append(
            f"{join(key, 'success_rate')} is {rate}, but {where} {successes} of"
            f" {name} {trials} is {successes / trials:.6g}"
        )
    episodes = mapping.get("episodes")
    if isinstance(episodes, list) and all(
        isinstance(e, dict) and "success" in e for e in episodes
    ):
        solved = sum(1 for e in episodes if e["success"] is True)
        if solved != successes:
            problems.append(
                f"{where} is {successes}, but {join(key, 'episodes')} solves"
                f" {solved} of {len(episodes)} starts"
            )


# --- provenance records and the wall clock ----------------------------------------


def record_problems(provenance: dict) -> list[str]:
    """What in a provenance record no run can have written: a `date` that is not a real
    UTC time (YYYY-MM-DDTHH:MM:SSZ, or a day YYYY-MM-DD) up to now, a `wall_time_s` that
    is not a finite number of seconds > 0."""
    found = []
    date = provenance.get("date")
    when = recorded_date(provenance)
    if when is None:
        found.append(
            f"date {date!r} is not a UTC time YYYY-MM-DDTHH:MM:SSZ (or a day"
            " YYYY-MM-DD) that exists"
        )
    elif when > datetime.now(UTC):
        found.append(f"date {date!r} is in the future")
    seconds = provenance.get("wall_time_s")
    problem = number_problem(seconds)
    if problem:
        found.append(f"wall_time_s is {problem}")
    elif not _real(seconds) or not seconds > 0:
        found.append(f"wall_time_s {seconds!r} is not a finite number of seconds > 0")
    return found


def recorded_date(provenance: dict) -> datetime | None:
    """The provenance's `date` as a UTC time, or None when it is not a real one."""
    date = provenance.get("date")
    for form in ("%Y-%m-%dT%H:%M:%SZ", "%Y-%m-%d"):
        try:
            return datetime.strptime(str(date), form).replace(tzinfo=UTC)
        except ValueError:
            continue
    return None


def machine_line(machine: dict) -> str:
    """A provenance `machine` as wallclock.csv's `machine` column writes it."""
    cpu = machine.get("processor")
    return ", ".join(
        [
            str(machine.get("arch")),
            f"{machine.get('cpus')} cpus",
            *([cpu] if cpu else []),
        ]
    )


def wallclock_problem(row: dict, provenance: dict) -> str | None:
    """How a measured wallclock.csv row disagrees with the provenance of its run, when
    that run is the one it measured (`tools results --tier` writes both at once: the
    same day, the row's machine the provenance's `machine`, its minutes the wall time
    / 60 to 2 decimals, at least 0.01); None when they agree. A row measured by an
    earlier run of the command (one rerun since without --tier) is not that run's, and
    `wallclock_measured_by` says so; a row dated after its run's next day cannot be,
    since a timed run lands its results with its row."""
    if not wallclock_measured_by(row, provenance):
        when = recorded_date(provenance)
        if when is None or record_problems(provenance):
            return None  # record_problems reports it
        last = (when + timedelta(days=1)).date().isoformat()
        if row["date"] > last:
            return (
                f"is dated {row['date']}, after the run it times ran"
                f" ({when.date().isoformat()} by its provenance.json), and a timed run"
                " lands its results with its row"
            )
        return None
    seconds = provenance["wall_time_s"]
    wanted = max(0.01, round(seconds / 60, 2))
    try:
        minutes = float(row["minutes"])
    except ValueError:
        return None  # read_wallclock refuses it
    if abs(minutes - wanted) > 0.01 + 1e-9:
        return (
            f"says {row['minutes']} min, but the run it measured took {seconds} s"
            f" ({wanted:.2f} min) by its provenance.json"
        )
    return None


def wallclock_measured_by(row: dict, provenance: dict) -> bool:
    """Whether RUN's provenance is the run a measured wallclock.csv row timed: the
    same machine (`machine_line`), on the day of the provenance's `date` (or the next:
    the two are stamped a moment apart)."""
    when, machine = recorded_date(provenance), provenance.get("machine")
    if when is None or not isinstance(machine, dict) or record_problems(provenance):
        return False
    day = when.date().isoformat()
    next_day = (when + timedelta(days=1)).date().isoformat()
    return row["date"] in (day, next_day) and row["machine"] == machine_line(machine)
