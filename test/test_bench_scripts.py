"""Every benchmark runs the one documented way, `python -m bench.<script>` from the repository root (bench/ is a
package; nothing edits sys.path): each answers --help, and bench_neighbours refuses a malformed case in one
line. docs/benchmarks.md is what tools/benchmarks_md.py assembles, and its --run stamps each snippet with its
command and commit. The benchmarks themselves run on an idle machine (`make bench`), not in the suite."""
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCRIPTS = sorted(p.stem for p in (ROOT / "bench").glob("*.py") if p.stem not in ("__init__", "common"))


def bench(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *argv], cwd=ROOT, capture_output=True, text=True, timeout=120)


# what `python -m bench.<script> --help` does, for every script in one process (the imports are shared):
# each must print its usage and exit 0
HELP_ALL = """
import contextlib, io, json, runpy, sys
failed = {}
for name in sys.argv[1:]:
    out, sys.argv = io.StringIO(), [name, "--help"]
    try:
        with contextlib.redirect_stdout(out):
            runpy.run_module(f"bench.{name}", run_name="__main__", alter_sys=True)
        failed[name] = "returned without exiting"
    except SystemExit as e:
        if e.code not in (0, None) or "usage:" not in out.getvalue():
            failed[name] = f"exit {e.code}: {out.getvalue()[-300:]}"
    except Exception as e:
        failed[name] = repr(e)
print(json.dumps(failed))
"""


def test_every_bench_script_answers_help():
    r = subprocess.run([sys.executable, "-c", HELP_ALL, *SCRIPTS], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.loads(r.stdout.strip().splitlines()[-1]) == {}, r.stdout[-3000:]
    assert len(SCRIPTS) >= 20, SCRIPTS


def test_no_bench_script_edits_sys_path_or_imports_the_tests():
    for p in (ROOT / "bench").glob("*.py"):
        text = p.read_text()
        assert "sys.path" not in text, p.name
        assert not any(ln.startswith(("from test", "import test")) for ln in text.splitlines()), p.name


@pytest.mark.parametrize("text", ["40x1", "1x1@1", "40x0@1"])
def test_a_malformed_neighbours_case_is_a_usage_error(text):
    r = bench("bench.bench_neighbours", "--cases", text)
    assert r.returncode == 2 and "a case is NxK@RTF" in r.stderr and "Traceback" not in r.stderr, r.stderr


def benchmarks_md():
    spec = importlib.util.spec_from_file_location("benchmarks_md", ROOT / "tools" / "benchmarks_md.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_benchmarks_page_is_assembled_from_every_snippet_each_naming_its_command_and_commit():
    md = benchmarks_md()
    listed = [name for name, _, _ in md.SECTIONS]
    snippets = sorted(p.name for p in (ROOT / "docs").glob("_bench_*.md"))
    assert sorted(set(snippets) - set(listed)) == [], "a snippet tools/benchmarks_md.py does not put on the page"
    assert (ROOT / "docs" / "benchmarks.md").read_text() == md.assemble(), \
        "docs/benchmarks.md differs from what tools/benchmarks_md.py assembles: edited by hand, or not re-assembled"
    for name, commands, _ in md.SECTIONS:
        for cmd in commands:  # every command names a script that exists
            target = cmd.split()[1] if cmd.startswith("-m ") else cmd.split()[0]
            path = ROOT / (target.replace(".", "/") + ".py" if cmd.startswith("-m ") else target)
            assert path.is_file(), (name, cmd)
        text = (ROOT / "docs" / name).read_text() if (ROOT / "docs" / name).is_file() else None
        if text is not None:
            assert "no commit named" not in md.source_line(commands, "", text), name


def test_run_stamps_each_snippet_with_its_command_and_commit(tmp_path, monkeypatch):
    md = benchmarks_md()
    out = tmp_path / "_bench_convert.md"
    cmd = f"-m bench.bench_convert --number 5 --repeats 1 --out {out}"
    monkeypatch.setattr(md, "DOCS", tmp_path)
    monkeypatch.setattr(md, "SECTIONS", [("_bench_convert.md", [cmd], ""), ("_bench_faults.md", ["-m x"], "by hand")])
    md.run_all()
    text = out.read_text()
    assert text.startswith("## Message conversion per message") and f"Made by `.venv/bin/python {cmd}` at commit " in text
    page = md.assemble()
    assert "each run's stamp" not in page and "(named above)" in page and "has not been produced yet" in page
