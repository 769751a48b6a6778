"""Parameter registry: names, ranges, NaN, integers, versions and loading persisted values."""

from __future__ import annotations

import math
import struct

import pytest

from autopilot.core.params import ParamSpec, ParamStore, ParamType, default_param_specs
from autopilot.errors import ParamError


def _store() -> ParamStore:
    return ParamStore(default_param_specs())


def test_default_specs_are_valid_and_unique() -> None:
    specs = default_param_specs()
    names = [spec.name for spec in specs]
    assert len(names) == len(set(names))
    assert all(len(name) <= 16 and name.isupper() for name in names)
    store = ParamStore(specs)
    assert store.count() == len(specs)
    assert [store.name_at(i) for i in range(store.count())] == names
    assert store.values() == {spec.name: float(spec.default) for spec in specs}


@pytest.mark.parametrize(
    "name", ["lower_case", "A_NAME_LONGER_THAN_16", "", "1STARTS_DIGIT", "SP ACE"]
)
def test_bad_names_rejected(name: str) -> None:
    with pytest.raises(ValueError, match="parameter name"):
        ParamSpec(name, ParamType.REAL32, 0.0, 0.0, 1.0, "", "x")


def test_bad_default_and_range_rejected() -> None:
    with pytest.raises(ValueError, match="default refused"):
        ParamSpec("X", ParamType.REAL32, 2.0, 0.0, 1.0, "", "x")
    with pytest.raises(ValueError, match="minimum"):
        ParamSpec("X", ParamType.REAL32, 0.5, 1.0, 0.0, "", "x")
    with pytest.raises(ValueError, match="duplicate"):
        spec = ParamSpec("X", ParamType.REAL32, 0.5, 0.0, 1.0, "", "x")
        ParamStore([spec, spec])


def test_set_validates_and_counts_versions() -> None:
    store = _store()
    assert store.version() == 0
    assert store.set("MAX_DEPTH", 8.0) == 8.0
    assert store.version() == 1
    store.set("MAX_DEPTH", 8.0)
    assert store.version() == 1, "storing the same value is not a change"
    for bad, reason in ((math.nan, "not a finite"), (math.inf, "not a finite"),
                        (12.5, "outside 0.5..12 m"), (0.4, "outside")):
        with pytest.raises(ParamError, match=reason):
            store.set("MAX_DEPTH", bad)
    assert store.value("MAX_DEPTH") == 8.0
    assert store.version() == 1


def test_every_limit_as_float32_carries_it_is_accepted_as_the_limit() -> None:
    store = _store()
    for spec in default_param_specs():
        for limit in (spec.minimum, spec.maximum):
            sent = struct.unpack("<f", struct.pack("<f", limit))[0]  # PARAM_SET's float32
            stored = store.set(spec.name, sent)
            assert spec.minimum <= stored <= spec.maximum and math.isclose(stored, limit,
                                                                           rel_tol=1e-6,
                                                                           abs_tol=1e-9), \
                spec.name
    above = struct.unpack("<f", struct.pack("<f", 0.2))[0]
    assert above > 0.2 and _store().set("HOLD_DBAND", above) == 0.2
    next_up = struct.unpack("<f", struct.pack("<I", struct.unpack("<I", struct.pack("<f", 0.2))[0]
                                              + 1))[0]
    with pytest.raises(ParamError, match="outside 0..0.2 m"):
        _store().set("HOLD_DBAND", next_up)  # one float32 step past the limit is past it


def test_integer_parameters() -> None:
    store = _store()
    assert store.is_integer("CTRL_TYPE")
    assert not store.is_integer("DEPTH_P")
    with pytest.raises(ParamError, match="not an integer"):
        store.set("CTRL_TYPE", 0.5)
    assert store.set("CTRL_TYPE", 0.0) == 0.0


def test_unknown_names_and_indices() -> None:
    store = _store()
    assert store.index_of("NOPE") is None
    assert store.index_of("DEPTH_P") == 1
    for call in (lambda: store.value("NOPE"), lambda: store.set("NOPE", 1.0),
                 lambda: store.is_integer("NOPE")):
        with pytest.raises(ParamError, match="no parameter named 'NOPE'"):
            call()
    with pytest.raises(IndexError):
        store.name_at(store.count())


def test_load_applies_good_entries_and_reports_each_bad_one() -> None:
    store = _store()
    refusals = store.load({"MAX_DEPTH": 6.0, "NOPE": 1.0, "WATER_DENSITY": math.nan,
                           "ROLL_P": -1.0, "SURFACE_DEPTH": 0.2})
    assert store.value("MAX_DEPTH") == 6.0
    assert store.value("SURFACE_DEPTH") == 0.2
    assert store.value("WATER_DENSITY") == 997.0
    assert store.value("ROLL_P") == 60.0
    assert len(refusals) == 3
    assert "NOPE" in refusals[0] and "WATER_DENSITY" in refusals[1] and "ROLL_P" in refusals[2]
