"""Moving AI grid benchmark files (movingai.com/benchmarks): .map grids and .scen start/goal pairs.

.map: a header `type octile`, `height H`, `width W`, `map`, then H rows of W characters; '.', 'G' and
'S' are passable, '@', 'O', 'T', 'W' are not (W is water: passable only for some agents, not here).
.scen: `version 1`, then per line: bucket, map file, width, height, start x, start y, goal x, goal y,
optimal length (octile: diagonals cost sqrt 2, no corner cutting), tab-separated; x is the column.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

FREE = frozenset(".GS")
KNOWN = frozenset(".GS@OTW")


class MapFormatError(ValueError):
    """A .map or .scen file that does not follow the Moving AI format (message names file and line)."""


@dataclass(frozen=True)
class Scenario:
    bucket: int
    map_name: str
    width: int
    height: int
    start: tuple[int, int]  # (x = column, y = row)
    goal: tuple[int, int]
    optimal: float


def read_map(path: str | Path) -> np.ndarray:
    """free[row, col] (bool) of a Moving AI .map file."""
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise MapFormatError(f"{path}: cannot read ({exc})") from None
    header: dict[str, str] = {}
    k = 0
    while k < len(lines) and lines[k].strip() != "map":
        parts = lines[k].split()
        if len(parts) != 2:
            raise MapFormatError(f"{path}:{k + 1}: expected 'key value' header line, got {lines[k]!r}")
        header[parts[0]] = parts[1]
        k += 1
    if k == len(lines):
        raise MapFormatError(f"{path}: no 'map' line")
    try:
        height, width = int(header["height"]), int(header["width"])
    except (KeyError, ValueError):
        raise MapFormatError(f"{path}: header needs integer 'height' and 'width'") from None
    if height < 1 or width < 1:
        raise MapFormatError(f"{path}: height and width must be >= 1, got {height} x {width}")
    rows = lines[k + 1:k + 1 + height]
    if len(rows) != height:
        raise MapFormatError(f"{path}: {height} rows announced, {len(rows)} found")
    free = np.zeros((height, width), dtype=bool)
    for r, row in enumerate(rows):
        row = row.rstrip("\r")
        if len(row) != width:
            raise MapFormatError(f"{path}:{k + 2 + r}: row of {len(row)} characters, width is {width}")
        bad = set(row) - KNOWN
        if bad:
            raise MapFormatError(f"{path}:{k + 2 + r}: unknown map characters {sorted(bad)}")
        free[r] = [c in FREE for c in row]
    return free


def write_map(path: str | Path, free: np.ndarray) -> None:
    """Write free[row, col] as a Moving AI .map ('.' free, '@' blocked)."""
    free = np.asarray(free, dtype=bool)
    rows = ["".join("." if f else "@" for f in row) for row in free]
    text = f"type octile\nheight {free.shape[0]}\nwidth {free.shape[1]}\nmap\n" + "\n".join(rows) + "\n"
    Path(path).write_text(text)


def read_scen(path: str | Path) -> list[Scenario]:
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise MapFormatError(f"{path}: cannot read ({exc})") from None
    if not lines or not lines[0].startswith("version"):
        raise MapFormatError(f"{path}:1: expected 'version 1'")
    out = []
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        f = line.split("\t") if "\t" in line else line.split()
        if len(f) != 9:
            raise MapFormatError(f"{path}:{n}: expected 9 fields, got {len(f)}")
        try:
            out.append(Scenario(int(f[0]), f[1], int(f[2]), int(f[3]), (int(f[4]), int(f[5])),
                                (int(f[6]), int(f[7])), float(f[8])))
        except ValueError:
            raise MapFormatError(f"{path}:{n}: non-numeric field in {line!r}") from None
    return out


def write_scen(path: str | Path, scenarios: list[Scenario]) -> None:
    lines = ["version 1"] + [
        f"{s.bucket}\t{s.map_name}\t{s.width}\t{s.height}\t{s.start[0]}\t{s.start[1]}\t{s.goal[0]}\t{s.goal[1]}"
        f"\t{s.optimal:.8f}" for s in scenarios]
    Path(path).write_text("\n".join(lines) + "\n")
