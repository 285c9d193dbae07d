"""nodes/guard.py: a callback that raises is counted and logged, and the node goes on; one that raises because
its context has just been shut down (a signal while it published) is a stop, not a failure."""
from collabots_ros.nodes.guard import CallbackGuard


def boom(x: int) -> int:
    raise RuntimeError(f"bad input {x}")


def test_a_raising_callback_is_counted_logged_once_and_returns_the_default():
    logged, rejected = [], []
    g = CallbackGuard(logged.append, rejected.append, running=lambda: True)
    f = g.wrap(boom, "step", default=-1)
    assert f(1) == -1 and f(2) == -1
    assert g.errors == {"step raised RuntimeError": 2} and g.total == 2
    assert rejected == ["step raised RuntimeError"] * 2
    assert len(logged) == 1 and "bad input 1" in logged[0] and "Traceback" in logged[0]


def test_a_callback_raising_once_the_context_is_down_is_not_a_failure():
    logged, rejected, up = [], [], [True]
    g = CallbackGuard(logged.append, rejected.append, running=lambda: up[0])
    f = g.wrap(boom, "step")
    up[0] = False  # rclpy's signal handler shut the context down while the callback published
    assert f(3) is None
    assert g.total == 0 and not logged and not rejected
    up[0] = True
    f(4)
    assert g.total == 1
