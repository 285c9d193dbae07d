"""Every entry point under generated arguments and input files (hypothesis): random flags of its own, values
(huge numbers, NaN, infinities, negative, text), and paths that are valid files, directories, missing,
unreadable, non-UTF-8 or binary YAML, garbage bags. None may print a Python traceback; a refusal is one line
on stderr and exit 2 (exit 0 for inputs that happen to be valid; exit 1 only where it is a verdict on a
bag: `bag check`/`bag info`/`bag recover` of a damaged one).

In-process where nothing starts (swarm's prepare(): every check and input file, no process; the `collabots`
verbs, the experiments with --report-only), subprocesses with short timeouts for the ROS nodes (robot, world,
markers, record, replay), bounded so that a valid combination ends by itself or is stopped.
The number of cases is in docs/security.md.
"""
from __future__ import annotations

import contextlib
import inspect
import io
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parent.parent
NOISE = ("pybullet build time",)  # pybullet's banner, printed on import


@pytest.fixture(scope="module")
def pool(tmp_path_factory) -> dict[str, str]:
    """Input files of every kind, by name."""
    d = tmp_path_factory.mktemp("inputs")
    files = {
        "scenario.yaml": (ROOT / "test" / "data" / "flood.yaml").read_bytes(),
        "robot.yaml": (ROOT / "config" / "robot.yaml").read_bytes(),
        "latin1.yaml": b"name: caf\xe9\narena: {width: 4, height: 4}\n",
        "binary.yaml": bytes(range(256)) * 8,
        "empty.yaml": b"",
        "unparseable.yaml": b"a: [1, 2\n  b: {\n",
        "alias.yaml": b"a: *nowhere\n",
        "huge.yaml": b"name: huge\narena: {width: 1e400, height: .nan}\nrobots: {count: 99999999999999999999}\n",
        "list.yaml": b"- 1\n- 2\n",
        "params_bad.yaml": b"/**:\n  ros__parameters:\n    comm_range: .nan\n    seed: 1e999\n",
        "garbage.mcap": b"\x89MCAP0\r\n" + b"\x00" * 64,
        "results.json": b'{"runs": [{"scenario": "wa',
        "text.txt": "ä\u2028\n".encode(),
    }
    for name, data in files.items():
        (d / name).write_bytes(data)
    (d / "unreadable.yaml").write_text("name: x\n")
    (d / "unreadable.yaml").chmod(0)
    (d / "adir").mkdir()
    from collabots_ros.bag.writer import BagWriter
    with BagWriter(d / "tiny.mcap") as w:  # a valid bag with nothing a verb wants
        w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        w.write("/clock", b"\x00\x01\x00\x00" + b"\x00" * 8, 1)
    out = {p.name: str(p) for p in d.iterdir()}
    out["missing"] = str(d / "missing.yaml")
    out["under_a_file"] = str(d / "text.txt" / "x.yaml")
    out["devnull"] = os.devnull
    return out


NUMBERS = ["0", "-1", "1", "3", "1e309", "-1e309", "nan", "NaN", "inf", "-inf", "1e-320", "-0.0",
           str(2**63), str(-2**63 - 1), str(10**40), "0x10", "1_000", "٣"]


def values(pool: dict[str, str]):
    return st.one_of(st.sampled_from(NUMBERS), st.sampled_from(sorted(pool.values())),
                     st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=12),
                     st.integers(min_value=-10**30, max_value=10**30).map(str),
                     st.floats(allow_nan=True, allow_infinity=True).map(repr))


def flags_of(source_module) -> list[str]:
    """The long options a module's parsers declare (read from its source: every one, new ones too)."""
    src = inspect.getsource(source_module)
    return sorted(set(re.findall(r"add_argument\(\s*\"(--[a-z][a-z0-9-]*)\"", src)))


def argv_for(flags: list[str], pool, positional: bool = False):
    item = st.tuples(st.sampled_from(flags), st.one_of(st.none(), values(pool)))
    flat = st.lists(item, max_size=4).map(lambda xs: [a for f, v in xs for a in ((f,) if v is None else (f, v))])
    if not positional:
        return flat
    return st.tuples(st.lists(values(pool), max_size=2), flat).map(lambda t: t[0] + t[1])


def check(name: str, argv: list[str], code: int, err: str, verdict_ok: bool = False) -> None:
    assert "Traceback" not in err, (name, argv, err)
    if code == 0:
        return
    lines = [ln for ln in err.split("\n") if ln.strip() and not any(n in ln for n in NOISE)]  # not splitlines: \x1e is no line end here
    assert code == 2 or (verdict_ok and code == 1), (name, argv, code, err)
    # one line; the bag verbs that take several files say one line for each bad one
    assert len(lines) == 1 or (verdict_ok and 1 <= len(lines) <= len(argv)), (name, argv, code, lines)


CASES = {"n": 0}


@contextlib.contextmanager
def captured():
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        yield err


def in_process(fn, argv) -> tuple[int, str]:
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        with captured() as err:
            try:
                code = fn(argv)
            except SystemExit as e:
                code = e.code if isinstance(e.code, int) else 1
        return (0 if code is None else code), err.getvalue()
    finally:
        for s, h in saved.items():
            signal.signal(s, h)


FUZZ = settings(max_examples=60, deadline=None, database=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


def test_swarm_arguments_and_input_files(pool, tmp_path, monkeypatch):
    """swarm's every check (arguments, scenario, params files, --out), up to the point a run would start."""
    from collabots_ros import swarm
    from collabots_ros.launcher import command_line
    monkeypatch.chdir(tmp_path)  # relative --out and --record values land here
    flags = flags_of(command_line)
    assert {"--scenario", "--params-file", "--out", "--robots", "--duration"} <= set(flags)

    @FUZZ
    @given(argv_for(flags, pool))
    def one(argv):
        CASES["n"] += 1
        if "--out" not in argv:
            argv = [*argv, "--out", str(tmp_path / "out")]
        code, err = in_process(swarm.prepare, argv)
        code = 0 if isinstance(code, swarm.Swarm) else code
        check("swarm", argv, code, err)
    one()


def verb_table() -> dict[tuple[str, ...], object]:
    """Every `collabots` verb and sub-verb (found as `collabots --help` finds them: a new one is fuzzed too)."""
    from collabots_ros.cli import verbs
    table = {}
    for name, mod in verbs("collabots_ros.cli").items():
        subs = verbs(mod.__name__) if hasattr(mod, "__path__") else {}
        for sub, m in (subs.items() if subs else [(None, mod)]):
            table[(name,) if sub is None else (name, sub)] = m
    return table


def verb_flags(module) -> list[str]:
    """The verb's own flags and those of the main() it hands its arguments to."""
    import importlib
    src = inspect.getsource(module)
    flags = set(flags_of(module))
    for target in re.findall(r"from (collabots_ros[\w.]+) import main as", src):
        flags |= set(flags_of(importlib.import_module(target)))
    return sorted(flags) or ["--help"]


# what bounds a valid combination: nothing runs (--report-only), or very little
TAILS = {("bag", "render"): ["--width", "64", "--end", "0.5", "--quiet"],
         ("experiment", "trails"): ["--report-only"], ("experiment", "ordering"): ["--report-only"],
         ("experiment", "size"): ["--report-only"],
         ("sim",): ["--duration", "0.5", "--seeds", "1"]}
VERBS = verb_table()


def test_every_verb_is_fuzzed():
    assert {("params",), ("bag", "info"), ("bag", "check"), ("bag", "recover"), ("bag", "render"),
            ("experiment", "trails"), ("experiment", "ordering"), ("experiment", "size")} <= set(VERBS)
    assert all(verb_flags(m) for m in VERBS.values())


@pytest.mark.parametrize("verb", sorted(VERBS), ids=" ".join)
def test_collabots_verbs(pool, tmp_path, monkeypatch, verb):
    from collabots_ros.cli import main
    tail = TAILS.get(verb, [])
    monkeypatch.chdir(tmp_path)
    flags = verb_flags(VERBS[verb])

    @settings(FUZZ, max_examples=25)
    @given(argv_for(flags, pool, positional=True))
    def one(argv):
        CASES["n"] += 1
        full = [*verb, *argv, *tail] + ([] if "--out" in argv or "experiment" not in verb else ["--out", str(tmp_path)])
        code, err = in_process(main, full)
        check("collabots " + " ".join(verb), full, code, err, verdict_ok=verb[0] == "bag")
    one()


def test_collabots_top_level(pool):
    from collabots_ros.cli import main

    @settings(FUZZ, max_examples=20)
    @given(st.lists(values(pool), max_size=3))
    def one(argv):
        CASES["n"] += 1
        if argv and argv[0] in ("params", "bag", "experiment"):
            return  # the verbs' own fuzz above
        code, err = in_process(main, argv)
        check("collabots", argv, code, err)
    one()


# --- the ROS nodes: subprocesses, a few generated cases each, four at a time --------------------------------
NODE_TIMEOUT = 8.0  # wall s: a node still running then took its arguments as valid; it is stopped


def node_cases(pool) -> list[tuple[str, list[str]]]:
    from collabots_ros.specs.markers import MARKERS_PARAMS
    from collabots_ros.specs.robot import BEHAVIOUR_PARAMS, ROBOT_PARAMS
    from collabots_ros.specs.world import PHYSICS_PARAMS, WORLD_NODE_PARAMS
    names = {"robot": [p.name for p in ROBOT_PARAMS + BEHAVIOUR_PARAMS],
             "world": [p.name for p in WORLD_NODE_PARAMS + PHYSICS_PARAMS],
             "markers": [p.name for p in MARKERS_PARAMS]}
    cases: list[tuple[str, list[str]]] = []

    def ros_args(node):
        param = st.tuples(st.sampled_from(names[node]), values(pool)).map(lambda t: ["-p", f"{t[0]}:={t[1]}"])
        pfile = st.sampled_from(sorted(pool.values())).map(lambda p: ["--params-file", p])
        return st.lists(st.one_of(param, pfile), min_size=1, max_size=3).map(
            lambda xs: ["--ros-args", *(a for x in xs for a in x)])

    @settings(FUZZ, max_examples=3)
    @given(st.sampled_from(["robot", "world", "markers"]).flatmap(lambda n: st.tuples(st.just(n), ros_args(n))))
    def ros(case):
        cases.append(case)

    from collabots_ros.nodes import recorder, replay

    @settings(FUZZ, max_examples=3)
    @given(st.tuples(st.just("record"), argv_for(flags_of(recorder), pool)),)
    def rec(case):
        cases.append(case)

    @settings(FUZZ, max_examples=3)
    @given(st.tuples(st.just("replay"), argv_for(flags_of(replay), pool, positional=True)))
    def play(case):
        cases.append(case)

    for gen in (ros, ros, ros, rec, play):  # about three each of robot, world, markers; three of each bag node
        gen()
    return cases


MODULES = {"robot": "collabots_ros.nodes.robot", "world": "collabots_ros.nodes.world",
           "markers": "collabots_ros.nodes.markers", "record": "collabots_ros.nodes.recorder",
           "replay": "collabots_ros.nodes.replay"}


def test_ros_nodes(pool, tmp_path, ros_env):
    cases = node_cases(pool)
    bounded = {"record": ["--duration", "0.5"], "world": ["-p", "duration:=0.5", "-p", "wait_for_robots:=0.1", "-p", "lockstep:=false"]}
    running: list = []
    results = []
    for name, argv in cases:
        CASES["n"] += 1
        tail = bounded.get(name, [])
        if name == "world" and argv[:1] == ["--ros-args"]:
            full = [*argv, *tail]
        elif name == "record":
            full = [*argv, *tail, "-o", str(tmp_path / f"rec{len(running)}")]
        else:
            full = argv
        while len([p for p in running if p[2].poll() is None]) >= 4:
            time.sleep(0.1)
        proc = subprocess.Popen([sys.executable, "-m", MODULES[name], *full], env=ros_env, cwd=tmp_path,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, errors="replace",
                                start_new_session=True)
        running.append((name, full, proc, time.monotonic()))
    for name, full, proc, t0 in running:
        try:
            _, err = proc.communicate(timeout=max(0.5, NODE_TIMEOUT - (time.monotonic() - t0)))
            results.append((name, full, proc.returncode, err))
        except subprocess.TimeoutExpired:  # took its arguments: running; stopped here
            os.killpg(proc.pid, signal.SIGKILL)
            _, err = proc.communicate()
            results.append((name, full, 0, err))
    for name, full, code, err in results:
        check(name, full, code, err, verdict_ok=name == "replay")
    print(f"\nentry-point fuzz: {len(cases)} node cases; {CASES['n']} cases in all so far")
