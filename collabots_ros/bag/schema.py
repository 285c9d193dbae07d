"""Message definitions and type hashes in rosbag2's conventions, looked up from installed interfaces.

rosbag2 (rosbag2_cpp LocalMessageDefinitionSource) stores one `ros2msg` schema per type: the type's .msg
text, then for each dependency, depth first, each package level in sorted order, each type once:
"\\n" + 80 "=" + "\\nMSG: pkg/Type\\n" + its .msg text. The dependency name is spelled as in the .msg
field ("geometry_msgs/Point"). No rclpy import: only files under <prefix>/share/<pkg>/msg/.
"""
from __future__ import annotations

import importlib
import json
import os
import re
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from collabots_ros.bag import BagError

SEPARATOR = "=" * 80
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
PRIMITIVE_TYPES = frozenset({"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
                             "uint16", "int32", "uint32", "int64", "uint64", "string", "wstring"})
# rosbag2's MSG_FIELD_TYPE_REGEX: the type at the start of a line ("foo_msgs/Bar" in "foo_msgs/Bar[] bar")
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_NAME = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")
_MAX_DEPTH = 50


class MissingTypeError(BagError, LookupError):
    """A message type is not installed here (no .msg file or no Python module)."""


@dataclass(frozen=True)
class TypeName:
    package: str
    interface: str  # "msg" (or "srv"/"action" for their generated message parts)
    name: str

    @classmethod
    def parse(cls, text: str) -> "TypeName":
        m = _TYPE_NAME.match(text)
        if not m:
            raise BagError(f"type name {text!r} is not 'pkg/msg/Type' or 'pkg/Type'")
        return cls(m.group(1), m.group(2) or "msg", m.group(3))

    def __str__(self) -> str:
        return f"{self.package}/{self.interface}/{self.name}"


def prefixes() -> list[Path]:
    """Install prefixes to search: AMENT_PREFIX_PATH (a full ROS install) first, then this venv."""
    found = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for p in (sys.prefix, sys.base_prefix):
        if Path(p) not in found:
            found.append(Path(p))
    return found


@lru_cache(maxsize=None)
def _interface_file(type_name: TypeName, suffix: str) -> Path:
    for prefix in prefixes():
        path = prefix / "share" / type_name.package / type_name.interface / f"{type_name.name}{suffix}"
        if path.is_file():
            return path
    raise MissingTypeError(f"no {type_name.interface}/{type_name.name}{suffix} for package "
                           f"{type_name.package!r} under {', '.join(str(p / 'share') for p in prefixes())}")


def msg_text(type_name: str) -> str:
    """The installed .msg text of a type, verbatim."""
    return _interface_file(TypeName.parse(type_name), ".msg").read_text()


def msg_dependencies(text: str, package: str) -> list[str]:
    """Non-primitive field types of one .msg text, sorted, as rosbag2 collects them (std::set)."""
    deps: set[str] = set()
    for m in _FIELD_TYPE.finditer(text):
        t = m.group(1)
        if t in PRIMITIVE_TYPES:
            continue
        deps.add(t if "/" in t else f"{package}/{t}")
    return sorted(deps)


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """The full ros2msg schema text of a type, byte-identical to what rosbag2 writes."""
    seen: set[str] = set()  # rosbag2 compares the names as spelled

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f"message definition of {type_name} nests deeper than {_MAX_DEPTH} levels")
        tn = TypeName.parse(name)
        text = msg_text(name)
        out = text
        for dep in msg_dependencies(text, tn.package):
            if dep in seen:
                continue
            seen.add(dep)
            out += f"\n{SEPARATOR}\nMSG: {dep}\n" + append(dep, depth - 1)
        return out

    return append(type_name, _MAX_DEPTH)


def split_definition(schema_text: str, type_name: str) -> dict[str, str]:
    """Split a concatenated ros2msg schema back into {'pkg/msg/Type': msg text} (root first)."""
    parts = schema_text.split(f"\n{SEPARATOR}\n")
    out = {str(TypeName.parse(type_name)): parts[0]}
    for part in parts[1:]:
        header, _, body = part.partition("\n")
        if not header.startswith("MSG: "):
            raise BagError(f"schema of {type_name}: expected 'MSG: pkg/Type' after the separator, got {header!r}")
        out[str(TypeName.parse(header[5:].strip()))] = body
    return out


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """The RIHS01 type description hash of an installed type ('' if the .json is not installed)."""
    tn = TypeName.parse(type_name)
    try:
        path = _interface_file(tn, ".json")
    except MissingTypeError:
        return ""
    data = json.loads(path.read_text())
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == str(tn):
            return str(entry.get("hash_string", ""))
    return ""


def import_message_type(type_name: str) -> type:
    """The Python message class of a type (rosidl_runtime_py's get_message, which is not installed here)."""
    tn = TypeName.parse(type_name)
    try:
        module = importlib.import_module(f"{tn.package}.{tn.interface}")
        return getattr(module, tn.name)
    except (ImportError, AttributeError) as exc:
        raise MissingTypeError(f"message type {tn} is not installed ({exc})") from None


def check_schema_text(type_name: str, data: bytes) -> str | None:
    """Why a ros2msg schema is unusable (not UTF-8, not a type name, a part that does not parse as .msg
    text), or None. The parser is rosbags', independent of ours and of rosidl."""
    from rosbags.typesys import get_types_from_msg

    try:
        text = data.decode("utf-8")
        for name, part in split_definition(text, type_name).items():
            get_types_from_msg(part, name)
    except UnicodeDecodeError as exc:
        return f"not UTF-8 text (byte 0x{data[exc.start]:02x} at {exc.start})"
    except Exception as exc:  # noqa: BLE001 - whatever the parser says, the schema is unusable
        return f"does not parse ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})"
    return None
