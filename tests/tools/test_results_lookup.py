"""A result reference reads nested keys and list entries (tools/results.py lookup)."""

import json

import pytest

from tools.results import MissingResult, Ref, lookup


@pytest.fixture
def root(tmp_path):
    run = tmp_path / "results" / "ch-x" / "default"
    run.mkdir(parents=True)
    metrics = {
        "near_far": {"far": {"successes": 7}},
        "plan": {"speed": [0.01, 0.5, 0.7]},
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
