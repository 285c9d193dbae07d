"""Where config/ lives: the package's share directory found through the ament index, else the source tree.

An installed package (colcon, pip, or the set-up's venv) has its data files in <prefix>/share/collabots_ros/
(setup.py's data_files; the set-up links config/ and launch/ there). The ament index finds that prefix
through AMENT_PREFIX_PATH, which a sourced ROS 2 install sets and the pip wheels do not, so this
interpreter's own prefix is tried next, and the source tree last (a checkout run without installing).
"""
from __future__ import annotations

import sys
from pathlib import Path

PACKAGE = "collabots_ros"  # the one definition (setup.py and tools/bootstrap.py run before it is installed)
SOURCE_CONFIG = Path(__file__).resolve().parent.parent / "config"


def share_dir() -> Path | None:
    """share/collabots_ros of the prefix the ament index names, else of this interpreter's prefix."""
    from ament_index_python.packages import get_package_share_directory
    try:
        return Path(get_package_share_directory(PACKAGE, print_warning=False))
    except (KeyError, OSError):  # AMENT_PREFIX_PATH unset, or no prefix on it has this package
        own = Path(sys.prefix) / "share" / PACKAGE
        return own if own.is_dir() else None


def config_dirs() -> list[Path]:
    """The config/ directories to look in, the installed one first; each once (a linked share is the source)."""
    share = share_dir()
    out: list[Path] = []
    for d in ((share / "config") if share else None, SOURCE_CONFIG):
        if d is not None and d.is_dir() and all(d.resolve() != o.resolve() for o in out):
            out.append(d)
    return out


def find_scenario(name_or_path: str) -> Path:
    """A scenario by path, or by name in config/scenarios/; FileNotFoundError names what was tried."""
    p = Path(name_or_path).expanduser()
    if p.is_file():
        return p
    stem = name_or_path if name_or_path.endswith((".yaml", ".yml")) else f"{name_or_path}.yaml"
    tried = [d / "scenarios" / stem for d in config_dirs()]
    for c in tried:
        if c.is_file():
            return c
    names = sorted({f.stem for d in config_dirs() for f in (d / "scenarios").glob("*.yaml")})
    raise FileNotFoundError(f"scenario '{name_or_path}' not found (not a file; known names: "
                            f"{', '.join(names) or 'none'})")


def find_config(name: str) -> Path:
    for d in config_dirs():
        if (d / name).is_file():
            return d / name
    raise FileNotFoundError(f"config file '{name}' not found in {', '.join(map(str, config_dirs()))}")
