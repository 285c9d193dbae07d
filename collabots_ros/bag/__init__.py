"""MCAP bags in rosbag2's conventions: writer, reader, check and salvage, info, QoS, topics, schemas."""


class BagError(ValueError):
    """The one error of the bag package: a bag, a topic or a type that cannot be used as asked.

    str() is one line meant for the user and names the file where there is one. A ValueError, so
    callers that validate arguments catch it with the rest.
    """


def error_line(prog: str, path, exc: BaseException) -> str:
    """The one line a bag verb prints for a failure (no traceback for a user's bad or damaged file)."""
    if isinstance(exc, BagError):
        return f"{prog}: {exc}"
    if isinstance(exc, OSError):
        return f"{prog}: {exc.filename or path}: {exc.strerror or exc}"
    return f"{prog}: {path}: unreadable ({type(exc).__name__}: {exc})"
