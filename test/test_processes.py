"""The process plumbing every multi-process run stands on: children die with their launcher, the DDS
environment is isolated."""
import json
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

from pids import alive

from collabots_ros.processes import (
    DDS_ENV_KEYS,
    LOCALHOST_PROFILE,
    NETWORK_PROFILE,
    apply_dds_env,
    discovery_server_cmd,
    fastdds_profile,
    isolated_env,
)

ROOT = Path(__file__).resolve().parent.parent

PARENT = """
import json, sys, time
from collabots_ros.processes import ProcessGroup
g = ProcessGroup()
c = g.start("sleeper", [sys.executable, "-c", "import time; time.sleep(120)"])
print(json.dumps({"child": c.pid}), flush=True)
time.sleep(120)
"""


def test_children_die_when_their_launcher_is_killed_outright():
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    parent = subprocess.Popen([sys.executable, "-c", PARENT], env=env, stdout=subprocess.PIPE, text=True)
    child = None
    try:
        child = json.loads(parent.stdout.readline())["child"]
        assert alive(child)
        parent.send_signal(signal.SIGKILL)  # no handler runs, no stop_all(): only the kernel can help
        parent.wait(timeout=10)
        deadline = time.monotonic() + 10
        while alive(child) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not alive(child), "child outlived its SIGKILLed launcher"
    finally:
        if parent.poll() is None:
            parent.kill()
        if child and alive(child):
            os.kill(child, signal.SIGKILL)


def test_isolated_env_is_udp_only_localhost_only_in_its_own_domain():
    base = {"ROS_DISCOVERY_SERVER": "x", "PATH": "/bin", "RMW_FASTRTPS_USE_QOS_FROM_XML": "1",
            "FASTDDS_BUILTIN_TRANSPORTS": "SHM", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    env = isolated_env(42, base=base)
    assert env["ROS_DOMAIN_ID"] == "42" and env["RMW_IMPLEMENTATION"] == "rmw_fastrtps_cpp"
    # LOCALHOST would make rmw_fastrtps add shared memory over the profile
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    for gone in ("ROS_DISCOVERY_SERVER", "RMW_FASTRTPS_USE_QOS_FROM_XML", "FASTDDS_BUILTIN_TRANSPORTS"):
        assert gone not in env
    assert Path(env["FASTDDS_DEFAULT_PROFILES_FILE"]) == fastdds_profile(LOCALHOST_PROFILE)
    assert set(DDS_ENV_KEYS) - {"ROS_DISCOVERY_SERVER"} <= set(env)


def _profile(name: str) -> ET.Element:
    ns = {"d": "http://www.eprosima.com"}
    root = ET.parse(fastdds_profile(name)).getroot()
    (participant,) = [p for p in root.iterfind(".//d:participant", ns) if p.get("is_default_profile") == "true"]
    rtps = participant.find("d:rtps", ns)
    assert rtps.findtext("d:useBuiltinTransports", namespaces=ns) == "false"
    (tid,) = [t.text for t in rtps.iterfind("d:userTransports/d:transport_id", ns)]
    (desc,) = [t for t in root.iterfind(".//d:transport_descriptor", ns) if t.findtext("d:transport_id", namespaces=ns) == tid]
    assert desc.findtext("d:type", namespaces=ns) == "UDPv4"
    return rtps, desc, ns


def test_localhost_profile_is_one_udp_transport_on_127_0_0_1():
    rtps, desc, ns = _profile(LOCALHOST_PROFILE)
    assert [i.get("name") for i in desc.iterfind("d:interfaces/d:allowlist/d:interface", ns)] == ["127.0.0.1"]
    for where in ("d:defaultUnicastLocatorList", "d:builtin/d:metatrafficUnicastLocatorList",
                  "d:builtin/d:initialPeersList"):
        assert [a.text for a in rtps.iterfind(f"{where}/d:locator/d:udpv4/d:address", ns)] == ["127.0.0.1"], where


def test_network_profile_is_one_udp_transport_on_every_interface():
    _rtps, desc, ns = _profile(NETWORK_PROFILE)
    assert desc.find("d:interfaces", ns) is None
    env = isolated_env(7, base={}, network=True, discovery_server="10.0.0.1:11811")
    assert Path(env["FASTDDS_DEFAULT_PROFILES_FILE"]) == fastdds_profile(NETWORK_PROFILE)
    assert env["ROS_DISCOVERY_SERVER"] == "10.0.0.1:11811"


def test_profile_lookup_prefers_the_installed_share(tmp_path, monkeypatch):
    share = tmp_path / "share" / "collabots_ros"
    (share / "config" / "fastdds").mkdir(parents=True)
    (share / "config" / "fastdds" / LOCALHOST_PROFILE).write_text("<dds/>")
    marker = tmp_path / "share" / "ament_index" / "resource_index" / "packages"
    marker.mkdir(parents=True)
    (marker / "collabots_ros").write_text("")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    assert fastdds_profile(LOCALHOST_PROFILE) == share / "config" / "fastdds" / LOCALHOST_PROFILE
    monkeypatch.delenv("AMENT_PREFIX_PATH")
    assert fastdds_profile(LOCALHOST_PROFILE) == ROOT / "config" / "fastdds" / LOCALHOST_PROFILE


def test_apply_dds_env_sets_and_removes():
    target = {"RMW_FASTRTPS_USE_QOS_FROM_XML": "1", "ROS_DISCOVERY_SERVER": "x", "HOME": "/root"}
    apply_dds_env(isolated_env(9, base={}), target)
    assert target["ROS_DOMAIN_ID"] == "9" and target["HOME"] == "/root"
    assert "RMW_FASTRTPS_USE_QOS_FROM_XML" not in target and "ROS_DISCOVERY_SERVER" not in target


def test_discovery_server_command_is_the_fastdds_tool():
    cmd = discovery_server_cmd("127.0.0.1", 11811)
    assert Path(cmd[0]).name in ("fast-discovery-server", "fastdds")
    assert cmd[-4:] == ["-l", "127.0.0.1", "-p", "11811"]
