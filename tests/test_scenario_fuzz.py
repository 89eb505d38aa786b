"""Fuzz the scenario loader: any document either loads or fails with one ScenarioError line."""

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from workcycle.optimizer.scenario.loader import FIELDS, Scenario, ScenarioError, loads, to_toml

scalars = st.one_of(
    st.integers(-10**6, 10**6),
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.booleans(),
    st.text(max_size=8),
)
values = st.one_of(
    scalars,
    st.lists(scalars, max_size=4),
    st.lists(st.lists(st.floats(-2, 2), min_size=3, max_size=3), min_size=3, max_size=3),
    st.fixed_dictionaries({"joints": st.lists(st.floats(-4, 4), min_size=3, max_size=3)}),
    st.fixed_dictionaries({"point": st.lists(st.floats(-3, 3), min_size=3, max_size=3),
                           "reach": st.sampled_from([1, -1, 0]), "elbow": st.sampled_from([1, -1, 2])}),
)
known = [(s, k) for s, fields in FIELDS.items() for k in fields if k != "mjcf"]
entries = st.lists(st.one_of(st.sampled_from(known),
                             st.tuples(st.sampled_from(list(FIELDS)), st.text(min_size=1, max_size=6))),
                   max_size=6)


def _toml_value(v):
    if isinstance(v, float) and math.isnan(v):
        return "nan"
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(a) for a in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(a)}" for k, a in v.items()) + " }"
    return to_toml({"v": v}).split(" = ", 1)[1].strip()


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(entries, st.data())
def test_loader_never_raises_anything_else(keys, data):
    tables: dict[str, dict] = {}
    for section, key in keys:
        name = '"' + key.replace('"', "") + '"' if not key.isidentifier() else key
        tables.setdefault(section, {})[name] = data.draw(values)
    lines = [f"{k} = {_toml_value(v)}" for k, v in tables.get("", {}).items()]
    for section, kv in tables.items():
        if section:
            lines.append(f"[{section}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in kv.items()]
    text = "\n".join(lines)
    try:
        sc = loads(text)
    except ScenarioError as e:
        msg = str(e)
        assert msg and "\n" not in msg
        assert ":" in msg  # names a field (or the file) before the reason
    else:
        assert isinstance(sc, Scenario)
        assert loads(to_toml(sc.resolved)).resolved == sc.resolved


def _toml_string(text: str) -> str:
    """text as a TOML basic string: quotes, backslashes and control characters escaped, every
    other character as itself (TOML's escapes hold no surrogate half, which JSON's would use)."""
    return '"' + "".join(f"\\u{ord(c):04x}" if c in '"\\' or ord(c) < 0x20 or ord(c) == 0x7F else c
                         for c in text) + '"'


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=64), st.text(max_size=200))
def test_any_name_and_description_survive_the_resolved_copy(name, description):
    """The resolved scenario.toml of a run reloads whatever text the names hold."""
    import unicodedata

    text = f"name = {_toml_string(name)}\ndescription = {_toml_string(description)}\n"
    # the README's rules, restated: a name is at most 64 printable characters; a description
    # holds no control character but tabs and line breaks
    why = {"name": len(name) > 64 or any(unicodedata.category(c) in ("Cc", "Cf", "Zl", "Zp") for c in name),
           "description": any(unicodedata.category(c) == "Cc" and c not in "\t\n\r" for c in description)}
    try:
        sc = loads(text)
    except ScenarioError as e:  # refused only for a reason the rules give, and named by it
        assert why.get(e.field), (e.field, str(e))
        return
    assert not any(why.values()), why  # nothing the rules refuse is accepted
    # an empty name takes the label of where the text came from (no file here: "scenario")
    assert (sc.name, sc.description) == (name or "scenario", description)
    again = loads(to_toml(sc.resolved))
    assert (again.name, again.description) == (sc.name, description)


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=80))
def test_a_name_loads_exactly_when_it_is_short_and_printable(name):
    """Every character of an accepted name prints as itself (no control, format or separator
    character); a refused one is refused by a one-line error naming the field."""
    import json as _json
    import unicodedata

    try:
        sc = loads(f"name = {_json.dumps(name)}\n")
    except ScenarioError as e:
        assert e.field in ("name", "scenario")  # "scenario": TOML cannot hold it (a lone surrogate)
        assert "\n" not in str(e)
        if e.field == "name":
            assert len(name) > 64 or any(unicodedata.category(c) in ("Cc", "Cf", "Zl", "Zp") for c in name)
            assert all(c.isprintable() for c in e.reason)
    else:
        assert len(sc.name) <= 64
        assert not any(unicodedata.category(c) in ("Cc", "Cf", "Zl", "Zp") for c in sc.name)
