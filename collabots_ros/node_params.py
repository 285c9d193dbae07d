"""Node parameters declared once: name, default, range and description in one table per node.

`declare_all` turns a table into rclpy declarations with descriptors (so `ros2 param describe` shows the
range) and converts rclpy's range/type exceptions into one ParameterError line for the user. A
parameter the node reads only at start-up is declared read_only: rclpy then refuses a `ros2 param set`
with the reason, instead of answering "successful" and changing nothing.
"""
from __future__ import annotations

import dataclasses
import inspect
import re
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)


class ParameterError(ValueError):
    """A parameter value the node cannot run with."""


READ_ONLY = "read-only: read at start-up; restart the node to change it"


@dataclass(frozen=True)
class ParamSpec:
    name: str
    default: Any
    lo: float | int | None
    hi: float | int | None
    description: str
    read_only: bool = False

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(name=self.name, description=self.description, read_only=self.read_only,
                                additional_constraints=READ_ONLY if self.read_only else "")
        if self.lo is None or isinstance(self.default, (bool, str)):
            return d
        if isinstance(self.default, int):
            d.integer_range = [IntegerRange(from_value=int(self.lo), to_value=int(self.hi), step=0)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(self.lo), to_value=float(self.hi),
                                                         step=0.0)]
        return d


def declare_all(node, specs: list[ParamSpec]) -> dict[str, Any]:
    values: dict[str, Any] = {}
    for s in specs:
        try:
            p = node.declare_parameter(s.name, s.default, s.descriptor())
        except InvalidParameterValueException as e:
            raise ParameterError(f"{s.name}: value out of range [{s.lo}, {s.hi}] ({_short(e)})") from None
        except (InvalidParameterTypeException, ParameterException) as e:
            raise ParameterError(f"{s.name}: expected {type(s.default).__name__} ({_short(e)})") from None
        v = p.value
        if isinstance(s.default, float) and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        values[s.name] = v
    return values


def field_comments(cls) -> dict[str, str]:
    """The trailing `# comment` of each dataclass field: a parameter's meaning is written once, there."""
    out: dict[str, str] = {}
    for line in inspect.getsource(cls).splitlines():
        m = re.match(r"\s+(\w+):\s*[^=]+=[^#]*#\s*(.+)$", line)
        if m:
            out[m.group(1)] = m.group(2).strip()
    return out


def read_only(specs: list[ParamSpec], names: set[str] | None = None) -> list[ParamSpec]:
    """The specs (all, or those named) declared read-only; the table's meaning says so too."""
    return [dataclasses.replace(s, read_only=True, description=s.description + " (read-only)")
            if (names is None or s.name in names) and not s.read_only else s for s in specs]


def dataclass_specs(cls, instance=None, note: str = "", prefix: str = "", skip: tuple[str, ...] = ()) -> list[ParamSpec]:
    """One ParamSpec per dataclass field: default from the dataclass, meaning from its comment.

    The parameter is named prefix + field name; fields in `skip` are declared elsewhere (one parameter
    feeding two dataclasses). A field whose default is None ("derived") is declared as -1.0, meaning
    "derive it".
    """
    obj = instance if instance is not None else cls()
    comments = field_comments(cls)
    specs = []
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        d, name, meaning = getattr(obj, f.name), prefix + f.name, comments.get(f.name, note)
        if d is None:
            specs.append(ParamSpec(name, -1.0, -1.0, 1e6, meaning + "; -1 = derived"))
        elif isinstance(d, bool):
            specs.append(ParamSpec(name, d, None, None, meaning))
        elif isinstance(d, int):
            specs.append(ParamSpec(name, d, 0, 100000, meaning))
        else:
            specs.append(ParamSpec(name, float(d), 0.0, 1e6, meaning))
    return specs


def dataclass_from(cls, values: dict[str, Any], prefix: str = "", shared: tuple[str, ...] = ()):
    """The dataclass built from parameter values (the inverse of dataclass_specs; -1 = derived = None).

    Field f is read from parameter prefix + f, or plain f for the fields in `shared` (a parameter feeding
    two dataclasses); a field with no parameter keeps its default. The dataclass validates itself; its
    ValueError becomes a ParameterError.
    """
    defaults = cls()
    kwargs = {}
    for f in dataclasses.fields(cls):
        v = values.get(f.name if f.name in shared else prefix + f.name)
        if v is None:
            continue
        if getattr(defaults, f.name) is None and isinstance(v, (int, float)) and v < 0:
            v = None
        kwargs[f.name] = v
    try:
        return cls(**kwargs)
    except ValueError as e:
        raise ParameterError(str(e)) from None


def _short(e: Exception) -> str:
    return " ".join(str(e).split())[:160]


def defaults_yaml(node_name: str, specs: list[ParamSpec]) -> str:
    """The ROS 2 params-file text of a table's defaults (config/ files are checked against it)."""
    lines = [f"{node_name}:", "  ros__parameters:"]
    for s in specs:
        v = s.default
        text = ("true" if v else "false") if isinstance(v, bool) else repr(v)
        lines.append(f"    {s.name}: {text}")
    return "\n".join(lines) + "\n"
