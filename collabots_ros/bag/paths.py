"""Which .mcap files a bag argument names: a file, a rosbag2 directory (its metadata.yaml's order), or a list."""
from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

import yaml

from collabots_ros.bag import BagError


def bag_files(path: str | os.PathLike | Iterable[str | os.PathLike]) -> list[Path]:
    """The .mcap files of a bag argument: a file, a rosbag2 directory, or several files."""
    if not isinstance(path, (str, os.PathLike)):
        files = [Path(p) for p in path]
        if not files:
            raise BagError("no bag files given")
        for f in files:
            if not f.is_file():
                raise BagError(f"{f}: no such file")
        return files
    p = Path(path)
    if p.is_file():
        return [p]
    if p.is_dir():
        meta = p / "metadata.yaml"
        if meta.is_file():
            try:
                info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
                names = list(info["relative_file_paths"])
            except (yaml.YAMLError, KeyError, TypeError) as exc:
                raise BagError(f"{meta}: not a rosbag2 metadata.yaml ({type(exc).__name__})") from None
            files = [p / n for n in names]
            missing = [f.name for f in files if not f.is_file()]
            if missing:
                raise BagError(f"{p}: files listed in metadata.yaml are missing: {', '.join(missing)}")
            if any(f.suffix != ".mcap" for f in files):
                raise BagError(f"{p}: only MCAP storage is supported (files: {', '.join(names)})")
            return files
        files = sorted(p.glob("*.mcap"), key=lambda f: (len(f.name), f.name))
        if not files:
            raise BagError(f"{p}: a directory with no .mcap file and no metadata.yaml")
        return files
    raise BagError(f"{p}: no such file or directory")
