"""Peer process for test_msgs_dds: `pub` publishes every collabots_msgs type and serves Link;
`sub` receives each, compares it field by field with the sample, calls the service, and exits 0
when all arrived intact (1 on a mismatch or timeout)."""
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import rclpy  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy  # noqa: E402

from collabots_msgs.srv import Link  # noqa: E402
from msg_samples import TOPIC_TYPES, samples  # noqa: E402

QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


def pub(node, timeout):
    expected = samples()
    pubs = {n: node.create_publisher(t, f"/exchange/{n}", QOS) for n, t in TOPIC_TYPES.items()}

    def serve(req, res):
        if req == expected["Link_Request"]:
            res.success, res.message = expected["Link_Response"].success, expected["Link_Response"].message
        else:
            res.success, res.message = True, f"unexpected request {req}"
        return res

    node.create_service(Link, "/exchange/link", serve)
    node.create_timer(0.1, lambda: [p.publish(expected[n]) for n, p in pubs.items()])
    end = time.monotonic() + timeout
    while rclpy.ok() and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    return 0


def sub(node, timeout):
    expected = samples()
    got, bad = {}, []

    def make_cb(name):
        def cb(msg):
            if msg != expected[name]:
                bad.append(name)
            got[name] = True
        return cb

    subs = [node.create_subscription(t, f"/exchange/{n}", make_cb(n), QOS) for n, t in TOPIC_TYPES.items()]
    client = node.create_client(Link, "/exchange/link")
    end = time.monotonic() + timeout
    future = None
    while time.monotonic() < end and not (len(got) == len(TOPIC_TYPES) and future and future.done()):
        rclpy.spin_once(node, timeout_sec=0.1)
        if future is None and client.service_is_ready():
            future = client.call_async(expected["Link_Request"])
    del subs
    for n in sorted(got):
        print(f"received {n}", flush=True)
    if future is not None and future.done():
        if future.result() == expected["Link_Response"]:
            print("received Link_Response", flush=True)
        else:
            bad.append("Link_Response")
    missing = set(TOPIC_TYPES) - set(got) | ({"Link_Response"} if not (future and future.done()) else set())
    if bad or missing:
        print(f"FAILED mismatched={sorted(set(bad))} missing={sorted(missing)}", flush=True)
        return 1
    print("ALL OK", flush=True)
    return 0


def main():
    role, timeout = sys.argv[1], float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node(f"exchange_{role}")
    try:
        return (pub if role == "pub" else sub)(node, timeout)
    except KeyboardInterrupt:
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
