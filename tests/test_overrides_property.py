"""Properties of the scenario parser and its overrides (hypothesis).

Whatever override is generated, loading either gives a valid scenario (that survives a
round trip through its JSON form) or raises ConfigError naming the key: never another
exception. The same for ``--set`` text and for a scenario file with one field replaced.
Runs are derandomized, so CI sees the same examples on every run.
"""

import json
import math
import string

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dualarm as da
from dualarm.config import parse_override
from dualarm.config.paths import valid_children
from dualarm.errors import ConfigError
from dualarm.scenario import Scenario
from dualarm.tasks.registry import TASKS

BASE = "paper-nominal"
SETTINGS = settings(
    max_examples=150,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)


def _leaf_keys(path=(), kind="handling"):
    kids = valid_children(Scenario, path, kind)
    if kids is None:
        yield ".".join(path)
        return
    for kid in kids:
        yield from _leaf_keys((*path, kid), kind)


VALID_KEYS = sorted({key for kind in TASKS for key in _leaf_keys((), kind)})
TABLE_KEYS = sorted({key.rsplit(".", 1)[0] for key in VALID_KEYS if "." in key})

part = st.text(string.ascii_lowercase + "_", min_size=1, max_size=8)
keys = st.one_of(
    st.sampled_from(VALID_KEYS),  # a field
    st.sampled_from(TABLE_KEYS),  # a whole table
    st.builds(lambda k, p: f"{k}.{p}", st.sampled_from(VALID_KEYS + TABLE_KEYS), part),
    st.builds(lambda k, p: f"{k.rsplit('.', 1)[0]}.{p}", st.sampled_from(VALID_KEYS), part),
    st.lists(part, min_size=1, max_size=4).map(".".join),  # made up
    st.text(max_size=12),  # any text: empty parts, spaces, unicode
)
scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**20), max_value=10**20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=10),
    st.sampled_from(["sda10", "baxter", "min", "sat", "auto", "handling", "planar", "x.toml"]),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=7),
        st.dictionaries(part, inner, max_size=3),
    ),
    max_leaves=12,
)


def names(message, key):
    """Whether an error message names the override key (as given, or as its text)."""
    return str(key) in message or repr(key) in message


@pytest.fixture(scope="module")
def base():
    return da.load_scenario(BASE)


@SETTINGS
@given(key=keys, value=values)
def test_any_override_loads_or_names_its_key(base, key, value):
    try:
        scn = base.with_overrides({key: value})
    except ConfigError as exc:
        assert names(str(exc), key), (key, value, str(exc))
        return
    assert isinstance(scn, Scenario)
    assert Scenario.from_dict(scn.to_dict()) == scn
    json.dumps(scn.to_dict(), allow_nan=False)  # strict JSON: no NaN slipped in


@SETTINGS
@given(
    key=st.one_of(st.integers(), st.none(), st.binary(max_size=4), st.tuples(part)), value=values
)
def test_a_key_that_is_not_text_is_named(base, key, value):
    with pytest.raises(ConfigError, match="override key must be a non-empty dotted string") as e:
        base.with_overrides({key: value})
    assert repr(key) in str(e.value)


@SETTINGS
@given(overrides=st.dictionaries(st.sampled_from(VALID_KEYS), values, min_size=2, max_size=4))
def test_several_overrides_name_one_of_them(base, overrides):
    try:
        base.with_overrides(overrides)
    except ConfigError as exc:
        assert any(names(str(exc), k) for k in overrides), (overrides, str(exc))


@SETTINGS
@given(text=st.text(max_size=40))
def test_set_text_parses_or_says_how(base, text):
    """``--set`` text: parsed into an override (which then loads or names its key), or a
    ConfigError saying the form KEY=VALUE."""
    try:
        key, value = parse_override(text)
    except ConfigError as exc:
        assert "override" in str(exc) and (
            "KEY=VALUE" in str(exc) or "dotted field names" in str(exc) or "one line" in str(exc)
        ), str(exc)
        return
    assert key == key.strip() and key
    try:
        base.with_overrides({key: value})
    except ConfigError as exc:
        assert names(str(exc), key), (text, str(exc))


toml_scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),  # TOML's integer range
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(st.characters(exclude_categories=("Cs", "Cc")), max_size=10),
)


@SETTINGS
@given(key=st.sampled_from(VALID_KEYS), value=toml_scalars)
def test_set_text_round_trips_toml_values(key, value):
    """A TOML value written after ``key=`` is read back as that value."""
    if isinstance(value, float) and not math.isfinite(value):
        text = {math.inf: "inf", -math.inf: "-inf"}.get(value, "nan")
    elif isinstance(value, bool):
        text = str(value).lower()
    else:
        text = json.dumps(value, ensure_ascii=False)
    parsed = parse_override(f"{key}={text}")
    assert parsed.key == key
    if isinstance(value, float) and math.isnan(value):
        assert math.isnan(parsed.value)
    else:
        assert parsed.value == value


def _paths(table, prefix=()):
    for key, item in table.items():
        here = (*prefix, key)
        yield here
        if isinstance(item, dict):
            yield from _paths(item, here)


@SETTINGS
@given(data=st.data(), value=values)
def test_a_file_with_one_field_replaced_loads_or_names_it(base, data, value):
    """The parser on a file's table: the resolved shipped scenario with one field (or table)
    replaced by any value loads, or its ConfigError names the file and that field."""
    table = base.to_dict()
    path = data.draw(st.sampled_from(sorted(_paths(table), key=str)))
    node = table
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    try:
        scn = Scenario.from_dict(table, source="mutated.toml")
    except ConfigError as exc:
        assert "mutated.toml" in str(exc) and ".".join(path) in str(exc), (path, value, str(exc))
        return
    assert Scenario.from_dict(scn.to_dict()) == scn
