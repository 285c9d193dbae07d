"""The swarm key and its replay rules (collabots_ros.trust.swarm_key), pure; signing real messages: test_convert."""
import pytest

from collabots_ros.trust.swarm_key import (
    CHIRP,
    MAC_BYTES,
    STATE,
    Freshness,
    SwarmKey,
    SwarmKeyError,
)

SECRET = b"0123456789abcdef-swarm"


def test_tag_is_hmac_sha256_and_depends_on_kind_body_and_key():
    k = SwarmKey(SECRET)
    t = k.tag(STATE, b"body")
    assert len(t) == MAC_BYTES and t == k.tag(STATE, b"body")
    assert t != k.tag(CHIRP, b"body") and t != k.tag(STATE, b"bodz")
    assert t != SwarmKey(SECRET + b"x").tag(STATE, b"body")
    assert k.verifies(STATE, b"body", t)
    assert not k.verifies(STATE, b"body", t[:-1] + bytes([t[-1] ^ 1]))
    assert not k.verifies(STATE, b"body", b"") and not k.verifies(STATE, b"body", t[:16])


def test_the_secret_never_shows():
    k = SwarmKey(SECRET)
    assert "0123" not in repr(k) and "0123" not in str(k)


def test_key_file(tmp_path):
    f = tmp_path / "swarm.key"
    f.write_bytes(SECRET + b"\n")
    assert SwarmKey.from_file(f).tag(STATE, b"x") == SwarmKey(SECRET).tag(STATE, b"x")
    f.write_bytes(b"short\n")
    with pytest.raises(SwarmKeyError, match=f"swarm key file {f}: .*at least 16 bytes") as e:
        SwarmKey.from_file(f)
    assert "short" not in str(e.value)
    with pytest.raises(SwarmKeyError, match="swarm key file .*missing"):
        SwarmKey.from_file(tmp_path / "missing")


def test_freshness_window_and_increasing_state_stamps():
    f = Freshness(window=2.0)
    assert f.check(9.0, 10.0) is None and f.check(12.0, 10.0) is None
    assert f.check(7.9, 10.0) == "stamp outside the replay window" == f.check(12.1, 10.0)
    assert f.state(3, 9.5, 10.0) is None
    assert f.state(3, 9.5, 10.1) == ""  # the filter overlap's second copy
    assert f.state(3, 9.4, 10.1) == "replayed or reordered RobotState"
    assert f.state(3, 9.7, 10.1) is None and f.state(4, 9.4, 10.1) is None  # per sender
    assert f.state(3, 1.0, 10.1) == "stamp outside the replay window"


def test_freshness_memory_is_bounded():
    f = Freshness(window=1.0, limit=8)
    for i in range(100):
        assert f.state(i, 10.0 + i, 10.0 + i) is None
        assert len(f.last_state) <= 9
