"""The README's layout names only paths that exist, and every module and package of collabots_ros/."""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def layout_lines() -> list[str]:
    text = (ROOT / "README.md").read_text()
    block = text.split("## Layout", 1)[1].split("```", 2)[1]
    return [ln for ln in block.splitlines() if ln.strip()]


def test_readme_layout_names_real_paths_and_every_package_module():
    named: set[str] = set()
    parents: dict[int, Path] = {}
    for ln in layout_lines():
        indent = len(ln) - len(ln.lstrip(" "))
        first = ln.split()[0]
        if indent >= 10 or not re.fullmatch(r"[\w.]+/?", first):
            continue  # a continuation line of a description
        base = ROOT if indent == 0 else parents[indent - 2]
        path = base / first.rstrip("/")
        if indent == 0:  # the top level lists several names on a line
            for name in ln.split():
                if not re.fullmatch(r"[\w.]+/|\w+\.\w+", name):
                    break  # the description begins
                assert (ROOT / name.rstrip("/")).exists(), f"README layout names {name}, which does not exist"
        else:
            assert path.exists(), f"README layout names {path.relative_to(ROOT)}, which does not exist"
            named.add(str(path.relative_to(ROOT)))
        if first.endswith("/"):
            parents[indent] = path
    pkg = ROOT / "collabots_ros"
    modules = {str(p.relative_to(ROOT)) for p in pkg.iterdir()
               if (p.suffix == ".py" and p.name != "__init__.py") or (p.is_dir() and (p / "__init__.py").exists())}
    missing = sorted(modules - named)
    assert not missing, f"the README's layout misses {missing}"
