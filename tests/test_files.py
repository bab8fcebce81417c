"""Tests of snakelab._files' JSON default: the package's read-only constants (mapping
proxies) go into JSON manifests exactly as the dicts they wrap, and other types are still
refused by name."""

import json
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from snakelab import cache
from snakelab._files import json_default

_scalars = st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=False, allow_infinity=False),
                     st.text(max_size=5), st.booleans(), st.none())
_plain = st.recursive(_scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=4), inner, max_size=3)), max_leaves=12)


def _freeze(value):
    """``value`` with every dict, at any depth, behind a ``MappingProxyType``."""
    if isinstance(value, dict):
        return MappingProxyType({k: _freeze(v) for k, v in value.items()})
    if isinstance(value, list):
        return [_freeze(v) for v in value]
    return value


@given(st.dictionaries(st.text(max_size=4), _plain, max_size=4))
def test_a_read_only_mapping_is_written_exactly_like_its_dict(plain):
    frozen = _freeze(plain)
    for kw in ({}, {"sort_keys": True}, {"sort_keys": True, "indent": 1}):
        assert json.dumps(frozen, default=json_default, **kw) == json.dumps(plain, **kw)


def test_numpy_values_inside_a_read_only_mapping_are_converted():
    frozen = MappingProxyType({"b": np.float64(0.5), "a": MappingProxyType({"x": np.arange(2),
                                                                           "p": Path("d/f")})})
    assert json.dumps(frozen, default=json_default, sort_keys=True) == \
        '{"a": {"p": "d/f", "x": [0, 1]}, "b": 0.5}'


def test_a_read_only_manifest_has_the_key_of_its_dict():
    plain = {"n_frames": 1000, "physics_options": {"tip_load": 0.1}, "range": (0.5, 2.0)}
    frozen = MappingProxyType({**plain, "physics_options": MappingProxyType(plain["physics_options"])})
    assert cache.canonical_manifest(frozen) == cache.canonical_manifest(plain)
    assert cache.manifest_key({"physics": frozen}) == cache.manifest_key({"physics": plain})


@pytest.mark.parametrize("value, name", [({1, 2}, "set"), (object(), "object"), (b"ab", "bytes")])
def test_other_types_are_still_refused_by_name(value, name):
    with pytest.raises(TypeError, match=f"must be JSON-serialisable, got {name}"):
        json.dumps({"v": value}, default=json_default)
