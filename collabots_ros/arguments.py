"""The project's convention for command lines (the `collabots` verbs, `swarm`, the recorder and replay): a bad
argument is one line on stderr and exit 2, a line break inside a value the user gave shown escaped."""
from __future__ import annotations

import argparse


def one_line(text: str) -> str:
    """A message as one line: a line break inside a value the user gave is shown escaped."""
    return text.replace("\r", "\\r").replace("\n", "\\n")


class VerbParser(argparse.ArgumentParser):
    """argparse with the verbs' convention: a bad argument is one line and exit 2 (no usage block)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {one_line(message)}\n")
