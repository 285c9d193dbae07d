"""Node parameters declared once, pure of rclpy: name, default, range and description in one table per node
(the tables themselves: collabots_ros/specs/), the dataclass <-> table helpers, and a ROS 2 params file read
and checked against a table. The rclpy side (declarations with descriptors) is collabots_ros/node_params.py.
"""
from __future__ import annotations

import dataclasses
import inspect
import re
from dataclasses import dataclass
from typing import Any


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


def defaults_yaml(node_name: str, specs: list[ParamSpec]) -> str:
    """The ROS 2 params-file text of a table's defaults (config/ files are checked against it)."""
    lines = [f"{node_name}:", "  ros__parameters:"]
    for s in specs:
        v = s.default
        text = ("true" if v else "false") if isinstance(v, bool) else repr(v)
        lines.append(f"    {s.name}: {text}")
    return "\n".join(lines) + "\n"


# names every rclpy node has besides its own table
STANDARD_PARAMS = ("use_sim_time",)


def node_matches(pattern: str, fqn: str) -> bool:
    """A params-file section name against a node's fully qualified name, with rcl's wildcards:
    `*` one name token, `**` any number of them; a name without a leading '/' is taken from the root."""
    import re
    pattern = pattern if pattern.startswith("/") else "/" + pattern
    rx = "".join("(/[^/]+)*" if tok == "**" else "/[^/]+" if tok == "*" else "/" + re.escape(tok)
                 for tok in pattern.strip("/").split("/"))
    return re.fullmatch(rx, fqn) is not None


def _flatten(d: dict, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, name + "."))  # nested keys are dotted parameter names
        else:
            out[name] = v
    return out


def check_value(s: ParamSpec, v: Any, where: str) -> Any:
    """v as the node would hold it for spec s (an integer is a valid double), or ParameterError."""
    want = type(s.default)
    if isinstance(s.default, float) and isinstance(v, int) and not isinstance(v, bool):
        v = float(v)
    if type(v) is not want:
        raise ParameterError(f"{where}: {s.name}: expected {want.__name__}, got {v!r}")
    if s.lo is not None and not isinstance(v, (bool, str)) and not s.lo <= v <= s.hi:
        raise ParameterError(f"{where}: {s.name}: value {v!r} out of range [{s.lo}, {s.hi}]")
    return v


def load_params_file(path, node_fqn: str, specs: list[ParamSpec], overrides: list[str] = ()) -> dict[str, Any]:
    """Every parameter of a node as it will run: the table's defaults, then each section of the ROS 2 params
    file that applies to node_fqn (in file order, a later one wins), then `NAME:=VALUE` overrides (as
    `--ros-args -p`, the value read as YAML). Checked against the table: an unknown name, a wrong type or a
    value out of range is a ParameterError naming the file and the parameter."""
    from pathlib import Path

    import yaml
    table = {s.name: s for s in specs}
    values = {s.name: s.default for s in specs}
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as e:
        raise ParameterError(f"{path}: cannot read the params file ({e.strerror or e})") from None
    except yaml.YAMLError as e:
        raise ParameterError(f"{path}: not YAML ({' '.join(str(e).split())[:120]})") from None
    if not isinstance(doc, dict):
        raise ParameterError(f"{path}: a params file maps node names to {{ros__parameters: ...}}")
    given: list[tuple[str, str, Any]] = []
    for section, body in doc.items():
        params = body.get("ros__parameters") if isinstance(body, dict) else None
        if not isinstance(params, dict):
            raise ParameterError(f"{path}: section '{section}' has no ros__parameters mapping")
        if node_matches(str(section), node_fqn):
            given += [(f"{path}", k, v) for k, v in _flatten(params).items()]
    for o in overrides:
        key, sep, text = o.partition(":=")
        if not sep or not key.strip():
            raise ParameterError(f"parameter override wants NAME:=VALUE (got {o!r})")
        try:
            given.append((f"-p {o}", key.strip(), yaml.safe_load(text)))
        except yaml.YAMLError:
            raise ParameterError(f"-p {o}: the value is not YAML") from None
    for where, name, v in given:
        if name in table:
            values[name] = check_value(table[name], v, where)
        elif name not in STANDARD_PARAMS:
            raise ParameterError(f"{where}: unknown parameter '{name}' for {node_fqn}")
    return values
