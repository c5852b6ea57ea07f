"""A result reference reads nested keys and list entries (tools/results.py lookup)."""

import json

import pytest

from tools.results import MissingResult, Ref, lookup, wallclock_entry


@pytest.fixture
def root(tmp_path):
    run = tmp_path / "results" / "ch-x" / "default"
    run.mkdir(parents=True)
    metrics = {
        "near_far": {"far": {"successes": 7}},
        "plan": {"speed": [0.01, 0.5, 0.7]},
        "successes": 9,
        "eval_episodes": 10,
        "episodes": [{"seed": 1, "success": True}, {"seed": 2, "success": False}],
        "also": {
            "n1": {
                "successes": 4,
                "episodes": [
                    {"seed": 1, "success": False},
                    {"seed": 2, "success": False},
                ],
            }
        },
    }
    (run / "metrics.json").write_text(json.dumps(metrics))
    return tmp_path


@pytest.mark.parametrize(
    "ref, value",
    [
        ("default/near_far.far.successes", 7),
        ("default/plan.speed.0", 0.01),
        ("default/plan.speed.2", 0.7),
    ],
)
def test_nested_keys_and_list_indices_resolve(root, ref, value):
    assert lookup(root, "ch-x", Ref.parse(ref)) == value


@pytest.mark.parametrize(
    "ref",
    [
        "default/plan.speed.3",
        "default/plan.speed.x",
        "default/near_far.0",
        "default/plan.speed.-1",
    ],
)
def test_an_index_past_the_list_or_on_a_mapping_names_the_key(root, ref):
    with pytest.raises(MissingResult, match="has no key"):
        lookup(root, "ch-x", Ref.parse(ref))


def test_run_at_name_reads_another_evaluation_of_the_run_under_also(root):
    assert lookup(root, "ch-x", Ref.parse("default@n1/successes")) == 4
    assert lookup(root, "ch-x", Ref.parse("default/successes")) == 9
    ref = Ref.parse("default@n1/successes:wilson(eval_episodes)")
    assert (ref.run, ref.key, ref.evaluation, ref.path) == (
        "default",
        "successes",
        "n1",
        "also.n1.successes",
    )


@pytest.mark.parametrize(
    "ref, message",
    [
        ("default@n2/successes", "has no key 'also.n2.successes'"),
        ("default@/successes", "expected RUN@NAME"),
        ("@n1/successes", "expected RUN@NAME"),
        ("default@n1@x/successes", "expected RUN@NAME"),
    ],
)
def test_a_bad_or_missing_evaluation_is_named(root, ref, message):
    with pytest.raises(MissingResult, match=message):
        lookup(root, "ch-x", Ref.parse(ref))


def test_paired_and_wilson_formats_take_run_at_name(root, monkeypatch):
    from tools import provenance, results

    # no code here to hash
    monkeypatch.setattr(provenance, "stale", lambda *args: False)
    # the same starts: default solved 1 of 2, default@n1 none of them
    paired, _ = results.resolve(root, "ch-x", "default/episodes:paired(default@n1)")
    assert paired.startswith("+50")
    interval, _ = results.resolve(
        root, "ch-x", "default@n1/successes:wilson(eval_episodes)"
    )
    assert interval.startswith("4/10")


@pytest.mark.parametrize(
    "minutes, text",
    [
        ("0.17", "~10 s"),
        ("0.01", "~1 s"),
        ("0.99", "~59 s"),
        ("1.00", "~1.0 min"),
        ("20.89", "~20.9 min"),
    ],
)
def test_a_wallclock_figure_under_a_minute_is_given_in_seconds(minutes, text):
    row = {
        "chapter": "ch-x",
        "run": "smoke",
        "tier": "cpu-2core",
        "status": "measured",
        "minutes": minutes,
        "machine": "m",
        "date": "2026-12-24",
    }
    assert wallclock_entry([row], "ch-x", "smoke", "cpu-2core") == (
        f"{text} (measured on m)",
        "measured",
    )
    assert wallclock_entry([row], "ch-x", "smoke", "t4")[1] == "pending"


def test_a_provenance_key_reads_the_runs_recorded_numbers(root):
    folder = root / "results" / "ch-x" / "default"
    record = {"wall_time_s": 61.5, "command": "python a.py", "machine": "x", "ok": True}
    (folder / "provenance.json").write_text(json.dumps(record))
    assert lookup(root, "ch-x", Ref.parse("default/provenance.wall_time_s")) == 61.5
    for field in ("command", "nope", "ok"):  # a string, a missing field, a bool
        with pytest.raises(MissingResult, match=f"has no number '{field}'"):
            lookup(root, "ch-x", Ref.parse(f"default/provenance.{field}"))
    (folder / "provenance.json").unlink()
    with pytest.raises(MissingResult, match="provenance.json: missing"):
        lookup(root, "ch-x", Ref.parse("default/provenance.wall_time_s"))


def test_a_timing_key_reads_the_runs_timing_file_keys_with_dots_included(root):
    folder = root / "results" / "ch-x" / "default"
    timing = {"s10.n4": {"one_plan_ms": 1.81, "batch": 500}, "s1.n4": {"x": [3, 4]}}
    (folder / "timing.json").write_text(json.dumps(timing))
    assert lookup(root, "ch-x", Ref.parse("default/timing.s10.n4.one_plan_ms")) == 1.81
    assert lookup(root, "ch-x", Ref.parse("default/timing.s1.n4.x.1")) == 4
    with pytest.raises(MissingResult, match="has no key 's10.n2.one_plan_ms'"):
        lookup(root, "ch-x", Ref.parse("default/timing.s10.n2.one_plan_ms"))
    (folder / "timing.json").write_text("{ not json")
    with pytest.raises(MissingResult, match="timing.json: Expecting"):
        lookup(root, "ch-x", Ref.parse("default/timing.s10.n4.one_plan_ms"))
    (folder / "timing.json").unlink()
    with pytest.raises(MissingResult, match="timing.json is missing"):
        lookup(root, "ch-x", Ref.parse("default/timing.s10.n4.one_plan_ms"))
    # a metrics.json key that is itself dotted still resolves there
    (folder / "metrics.json").write_text(json.dumps({"a.b": {"c": 2}, "a": {"d": 5}}))
    assert lookup(root, "ch-x", Ref.parse("default/a.b.c")) == 2
    assert lookup(root, "ch-x", Ref.parse("default/a.d")) == 5


def test_paired_on_another_key_pairs_it_with_the_other_runs_own_episodes(root):
    """`RUN/shoved.episodes:paired(RUN)`: the shoved evaluation minus the run as is,
    not the shoved episodes against themselves."""
    from tools.results import resolve

    folder = root / "results" / "ch-x" / "default"
    metrics = json.loads((folder / "metrics.json").read_text())
    metrics["shoved"] = {
        "episodes": [{"seed": 1, "success": False}] * 1
        + [{"seed": 2, "success": False}]
    }
    (folder / "metrics.json").write_text(json.dumps(metrics))
    text, _ = resolve(root, "ch-x", "default/shoved.episodes:paired(default)")
    assert text.startswith("-50.0 points"), text  # seed 1 lost to the shove
