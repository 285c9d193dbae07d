"""The test hosts' guard: where namespaces cannot be made, the hosts test is skipped with the reason."""
from collabots_ros import netns
import pytest


def test_not_root_is_a_reason_not_a_failure(monkeypatch):
    monkeypatch.setattr(netns.os, "geteuid", lambda: 1000)
    with pytest.raises(netns.NetnsUnavailable, match="root"):
        netns.TestNet(["a"])


def test_no_iproute2_is_a_reason_not_a_failure(monkeypatch):
    monkeypatch.setattr(netns.os, "geteuid", lambda: 0)
    monkeypatch.setattr(netns.shutil, "which", lambda name: None)
    with pytest.raises(netns.NetnsUnavailable, match="iproute2"):
        netns.TestNet(["a"])
