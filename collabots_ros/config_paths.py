"""Where config/ lives: the source tree (editable install, colcon --symlink-install) or the installed share."""
from __future__ import annotations

import sys
from pathlib import Path

SOURCE_CONFIG = Path(__file__).resolve().parent.parent / "config"
SHARE_CONFIG = Path(sys.prefix) / "share" / "collabots_ros" / "config"


def config_dirs() -> list[Path]:
    return [d for d in (SOURCE_CONFIG, SHARE_CONFIG) if d.is_dir()]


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
