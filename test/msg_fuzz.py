"""Messages of any ROS 2 type with every field over its type's full range: the type's extremes, NaN and the
infinities, arrays and strings at their bounds. Read from the type's own field table (rosidl), so a field
added to msg_defs/ is fuzzed without a change here.

Two ways to draw: hypothesis strategies (`strategy(T)`, for property tests) and a seeded numpy generator
(`random_message(T, rng)`, for a flood over real DDS). Fields named x/y (a sender's position, what the
neighbour screen reads) are drawn near `near` most of the time, so that samples pass the range screen
and reach the checks behind it.
"""
from __future__ import annotations

import importlib
import math
import re

import numpy as np
from hypothesis import strategies as st

INT_RANGES = {"int8": (-2**7, 2**7 - 1), "uint8": (0, 2**8 - 1), "int16": (-2**15, 2**15 - 1),
              "uint16": (0, 2**16 - 1), "int32": (-2**31, 2**31 - 1), "uint32": (0, 2**32 - 1),
              "int64": (-2**63, 2**63 - 1), "uint64": (0, 2**64 - 1), "octet": (0, 255), "char": (0, 255)}
FLOAT_SPECIALS = [math.nan, math.inf, -math.inf, 0.0, -0.0, 1.7976931348623157e308, -1.7976931348623157e308,
                  5e-324, 1.0, -1.0, 0.5, 1e6, 1e300]
SEQ = re.compile(r"sequence<([\w/]+)(?:, (\d+))?>")
ARRAY = re.compile(r"([\w/]+)\[(\d+)\]")
STRING = re.compile(r"w?string(?:<(\d+)>)?")
UNBOUNDED = 64  # elements of an unbounded sequence or string drawn at most


def msg_class(type_name: str):
    """'geometry_msgs/Pose' -> the class."""
    pkg, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def _int_extremes(lo: int, hi: int) -> list[int]:
    return sorted({lo, hi, 0 if lo <= 0 <= hi else lo, min(hi, lo + 1), max(lo, hi - 1), min(hi, max(lo, 1))})


# --- hypothesis --------------------------------------------------------------------------------
def _near(centre: tuple[float, float], axis: int):
    return st.floats(centre[axis] - 2.0, centre[axis] + 2.0, allow_nan=False)


def _scalar(kind: str, field: str, near):
    if kind in INT_RANGES:
        lo, hi = INT_RANGES[kind]
        return st.one_of(st.sampled_from(_int_extremes(lo, hi)), st.integers(lo, hi), st.integers(0, min(hi, 2048)))
    if kind in ("double", "float"):
        wide = st.floats(allow_nan=True, allow_infinity=True, width=64 if kind == "double" else 32)
        if near is not None and field in ("x", "y"):
            return st.one_of(_near(near, 0 if field == "x" else 1), _near(near, 0 if field == "x" else 1),
                             st.sampled_from(FLOAT_SPECIALS), wide)
        return st.one_of(st.sampled_from(FLOAT_SPECIALS), st.floats(-10.0, 10.0), wide)
    if kind == "boolean":
        return st.booleans()
    if m := STRING.fullmatch(kind):
        bound = int(m.group(1)) if m.group(1) else UNBOUNDED
        return st.one_of(st.text(max_size=bound).filter(lambda s: len(s.encode()) <= bound),
                         st.sampled_from([s for s in ("", "1:5", "0:0", "x" * bound, "1:4294967295", "1:4294967296",
                                                      "4294967295:1", "-1:3", ":", "1:", "abc") if len(s) <= bound]))
    if "/" in kind:
        return strategy(msg_class(kind), None)
    raise ValueError(f"no strategy for field type {kind!r}")


def _field(kind: str, field: str, near):
    if m := SEQ.fullmatch(kind):
        bound = int(m.group(2)) if m.group(2) else UNBOUNDED
        elem = _scalar(m.group(1), field, None)
        # short, any length up to UNBOUNDED, and exactly at the bound (one value repeated: drawing 1024 or 4096
        # independent elements makes each example slow, and the bound is what is tested there)
        return st.one_of(st.lists(elem, max_size=min(bound, 8)), st.lists(elem, max_size=min(bound, UNBOUNDED)),
                         elem.map(lambda v: [v] * bound), st.sampled_from([bound - 1, bound]).flatmap(
                             lambda n: elem.map(lambda v: [v] * n)))
    if m := ARRAY.fullmatch(kind):
        n = int(m.group(2))
        return st.lists(_scalar(m.group(1), field, None), min_size=n, max_size=n)
    return _scalar(kind, field, near)


def strategy(msg_type, near: tuple[float, float] | None = (1.0, 1.0)):
    """Messages of msg_type, every field drawn over its whole range."""
    fields = msg_type.get_fields_and_field_types()
    return st.fixed_dictionaries({f: _field(k, f, near) for f, k in fields.items()}).map(
        lambda values: msg_type(**values))


# --- numpy (a flood) ---------------------------------------------------------------------------
def _rand_scalar(kind: str, field: str, rng: np.random.Generator, near):
    if kind in INT_RANGES:
        lo, hi = INT_RANGES[kind]
        ext = _int_extremes(lo, hi)
        return int(ext[rng.integers(len(ext))]) if rng.random() < 0.5 else int(rng.integers(max(lo, 0), min(hi, 2048) + 1))
    if kind in ("double", "float"):
        if near is not None and field in ("x", "y") and rng.random() < 0.8:
            return float(near[0 if field == "x" else 1] + rng.uniform(-0.5, 0.5))
        r = rng.random()
        if r < 0.4:
            return float(FLOAT_SPECIALS[rng.integers(len(FLOAT_SPECIALS))])
        return float(rng.uniform(-10, 10)) if r < 0.8 else float(rng.standard_normal() * 1e200)
    if kind == "boolean":
        return bool(rng.random() < 0.5)
    if m := STRING.fullmatch(kind):
        bound = int(m.group(1)) if m.group(1) else UNBOUNDED
        picks = ["", "1:5", "x" * bound, "1:4294967296", "abc", f"{rng.integers(2**32)}:{rng.integers(2**33)}"]
        return picks[rng.integers(len(picks))][:bound]
    if "/" in kind:
        return random_message(msg_class(kind), rng, None)
    raise ValueError(f"no generator for field type {kind!r}")


def random_message(msg_type, rng: np.random.Generator, near: tuple[float, float] | None = (1.0, 1.0)):
    values = {}
    for f, kind in msg_type.get_fields_and_field_types().items():
        if m := SEQ.fullmatch(kind):
            bound = int(m.group(2)) if m.group(2) else UNBOUNDED
            n = (bound, 0, int(rng.integers(0, 9)))[rng.integers(3)]
            values[f] = [_rand_scalar(m.group(1), f, rng, None) for _ in range(n)]
        else:
            values[f] = _rand_scalar(kind, f, rng, near)
    return msg_type(**values)


def mutated(template, name: str, near: tuple[float, float] | None = (1.0, 1.0)):
    """A valid message (template: a function returning a fresh one) with its field `name` drawn over the full
    range of its type: what gets past the checks that one bad field would have stopped."""
    kind = type(template()).get_fields_and_field_types()[name]
    return _field(kind, name, near).map(lambda v: _with(template(), name, v))


def _with(msg, name: str, value):
    setattr(msg, name, value)
    return msg
