"""TOML written by tomli-w (harness.tomlwrite): what is written parses back to the same values."""

import tomllib

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from harness.tomlwrite import dumps, plain

# Any key: TOML quotes a key that is not bare (spaces, dots, quotes, unicode, control characters, empty).
keys = st.text(max_size=12)
scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-2 ** 63, max_value=2 ** 63 - 1),
    st.floats(allow_nan=False),
    st.text(max_size=20),
    st.floats(allow_nan=False, width=32).map(np.float32),
    st.floats(allow_nan=False).map(np.float64),
    st.integers(min_value=-2 ** 31, max_value=2 ** 31 - 1).map(np.int32),
    st.integers(min_value=0, max_value=2 ** 63 - 1).map(np.int64),
    st.booleans().map(np.bool_),
)
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4),
    st.lists(st.floats(allow_nan=False), max_size=4).map(np.array),
    st.dictionaries(keys, inner, max_size=3)), max_leaves=8)
documents = st.dictionaries(keys, st.one_of(values, st.dictionaries(keys, values, max_size=4)), max_size=4)


@settings(max_examples=100, deadline=None)
@given(documents)
def test_round_trip(doc):
    text = dumps(doc)
    assert tomllib.loads(text) == plain(doc)


@settings(max_examples=40, deadline=None)
@given(documents, st.lists(st.text(max_size=30), max_size=3), st.lists(st.text(max_size=30), max_size=3))
def test_comments_are_comments(doc, header, table_comment):
    """Any comment text, even with newlines or TOML inside, is comment lines only: the values are unchanged."""
    tables = [k for k, v in doc.items() if isinstance(v, dict)]
    text = dumps(doc, header=header, comments={k: table_comment for k in tables})
    assert tomllib.loads(text) == plain(doc)


def test_numpy_values_are_plain_python():
    doc = {"c1": {"f_fr_hz": np.float64(29.97), "zebra_marks": np.int64(36), "ok": np.bool_(True),
                  "widths": np.array([0.5, 0.25]), "éè ü": "naïve ☃", "a.b": 1, "": 2, 'q"uote': 3}}
    back = tomllib.loads(dumps(doc))
    assert back == {"c1": {"f_fr_hz": 29.97, "zebra_marks": 36, "ok": True, "widths": [0.5, 0.25],
                           "éè ü": "naïve ☃", "a.b": 1, "": 2, 'q"uote': 3}}
    assert type(back["c1"]["f_fr_hz"]) is float and type(back["c1"]["zebra_marks"]) is int


def test_header_and_table_comments_are_written_before_what_they_describe():
    text = dumps({"contest": {"name": "x"}, "c1": {"f_fr_hz": 30.0}}, header=["made by a test"],
                 comments={"c1": ["f_fr_hz: measured"]})
    lines = text.splitlines()
    assert lines[0] == "# made by a test"
    assert lines.index("# f_fr_hz: measured") == lines.index("[c1]") - 1


@pytest.mark.parametrize("bad", [None, 1j, object()])
def test_what_toml_cannot_hold_is_refused(bad):
    with pytest.raises(TypeError):
        dumps({"t": {"k": bad}})
