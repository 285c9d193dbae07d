"""A malformed .msg fails the interface build with rosidl's error shown and installs nothing."""
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PREFIX = Path(sys.prefix)


def test_malformed_msg_fails_cleanly(tmp_path):
    src = tmp_path / "collabots_msgs_scratch"
    shutil.copytree(ROOT / "msg_defs", src)
    for f in ("package.xml", "CMakeLists.txt"):
        p = src / f
        p.write_text(p.read_text().replace("collabots_msgs", "collabots_msgs_scratch"))
    (src / "msg" / "Chirp.msg").write_text("uint8 kind\nfloat64[ broken_field\nnotatype also_bad\n")
    r = subprocess.run([sys.executable, str(ROOT / "tools" / "bootstrap.py"), "build-msgs", "--src", str(src),
                        "--prefix", str(PREFIX), "--build-dir", str(tmp_path / "build")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode != 0
    assert "nothing was installed" in r.stderr
    assert "Chirp.msg" in r.stderr or "broken_field" in r.stderr or "rosidl" in r.stderr.lower(), r.stderr
    assert "Traceback" not in r.stderr.splitlines()[-1]
    leftovers = [p for p in PREFIX.rglob("collabots_msgs_scratch*")]
    assert not leftovers, leftovers
