"""`collabots`: the project's verbs, one module each, as ros2cli has them (found by module name here, so
that adding a verb needs no reinstall).

A verb is a module in this package, or a package whose modules are its sub-verbs (`collabots bag info` is
collabots_ros/cli/bag/info.py). Each defines

    HELP = "one line for the verb list"
    def main(argv: list[str]) -> int      # the arguments after the verb's name; returns the exit code

and nothing else names it: adding a verb or a sub-verb is adding that one file. Modules whose name starts
with "_" are not verbs. Conventions shared by all: `--help` prints the usage and exits 0; a bad argument
is one line on stderr (`collabots VERB: error: ...`) and exit 2.
"""
from __future__ import annotations

import argparse
import contextlib
import importlib
import pkgutil
import sys
from types import ModuleType

from collabots_ros.arguments import VerbParser

PROG = "collabots"


@contextlib.contextmanager
def one_line_errors():
    """Every parser a verb builds, also one of a library module (bag/info.py), reports bad arguments as
    VerbParser does."""
    saved = argparse.ArgumentParser.error
    argparse.ArgumentParser.error = VerbParser.error
    try:
        yield
    finally:
        argparse.ArgumentParser.error = saved


def verbs(package: str) -> dict[str, ModuleType]:
    """The verbs of a package: its modules and sub-packages not starting with '_', by name."""
    pkg = importlib.import_module(package)
    found = {}
    for info in pkgutil.iter_modules(pkg.__path__):
        if not info.name.startswith("_"):
            found[info.name.replace("_", "-")] = importlib.import_module(f"{package}.{info.name}")
    return found


def dispatch(prog: str, package: str, argv: list[str]) -> int:
    """Run the verb argv[0] of package with the rest of argv; list the verbs for --help."""
    table = verbs(package)
    listing = "\n".join(f"  {name:<12} {getattr(m, 'HELP', '')}" for name, m in sorted(table.items()))
    usage = f"usage: {prog} {{{','.join(sorted(table))}}} ..."
    if argv and argv[0] in ("-h", "--help"):
        print(f"{usage}\n\n{listing}\n\n`{prog} VERB --help` for a verb's arguments.")
        return 0
    if not argv:
        print(f"{prog}: error: a verb is needed ({', '.join(sorted(table))}); see {prog} --help", file=sys.stderr)
        return 2
    verb = table.get(argv[0])
    if verb is None:
        print(f"{prog}: error: unknown verb '{argv[0]}' ({', '.join(sorted(table))})", file=sys.stderr)
        return 2
    with one_line_errors():
        return int(verb.main(argv[1:]) or 0)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        return dispatch(PROG, __name__, argv)
    except SystemExit as e:  # argparse's --help (0) and bad arguments (2)
        return e.code if isinstance(e.code, int) else 1
    except BrokenPipeError:  # `| head` closed the pipe: nothing left to say
        return 0
