"""Node parameters, the rclpy side: `declare_all` turns a table (collabots_ros/specs/, ParamSpec in
collabots_ros/param_spec.py) into rclpy declarations with descriptors (so `ros2 param describe` shows the
range) and converts rclpy's range/type exceptions into one ParameterError line for the user. A parameter the
node reads only at start-up is declared read_only: rclpy then refuses a `ros2 param set` with the reason,
instead of answering "successful" and changing nothing.
"""
from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)

# the pure half, handed on for the nodes and plug-ins that import it from here
from collabots_ros.param_spec import (  # noqa: F401
    READ_ONLY,
    STANDARD_PARAMS,
    ParameterError,
    ParamSpec,
    check_value,
    dataclass_from,
    dataclass_specs,
    defaults_yaml,
    field_comments,
    load_params_file,
    node_matches,
    read_only,
)


def descriptor(s: ParamSpec) -> ParameterDescriptor:
    d = ParameterDescriptor(name=s.name, description=s.description, read_only=s.read_only,
                            additional_constraints=READ_ONLY if s.read_only else "")
    if s.lo is None or isinstance(s.default, (bool, str)):
        return d
    if isinstance(s.default, int):
        d.integer_range = [IntegerRange(from_value=int(s.lo), to_value=int(s.hi), step=0)]
    else:
        d.floating_point_range = [FloatingPointRange(from_value=float(s.lo), to_value=float(s.hi),
                                                     step=0.0)]
    return d


def declare_all(node, specs: list[ParamSpec]) -> dict[str, Any]:
    values: dict[str, Any] = {}
    for s in specs:
        try:
            p = node.declare_parameter(s.name, s.default, descriptor(s))
        except InvalidParameterValueException as e:
            raise ParameterError(f"{s.name}: value out of range [{s.lo}, {s.hi}] ({_short(e)})") from None
        except (InvalidParameterTypeException, ParameterException) as e:
            raise ParameterError(f"{s.name}: expected {type(s.default).__name__} ({_short(e)})") from None
        v = p.value
        if isinstance(s.default, float) and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        values[s.name] = v
    return values


def _short(e: Exception) -> str:
    return " ".join(str(e).split())[:160]


def swarm_key_param(value: str):
    """The swarm key named by a node's `swarm_key_file` parameter (None when empty); ParameterError, naming the
    parameter and never the key, for a file that cannot be used."""
    from collabots_ros.trust.swarm_key import SwarmKey, SwarmKeyError
    try:
        return SwarmKey.from_file(value) if value else None
    except SwarmKeyError as e:
        raise ParameterError(f"swarm_key_file: {e}") from None
