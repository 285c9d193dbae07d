"""CPU cost per message of the swarm key (collabots_ros/swarm_key.py via nodes/convert.py): signing before
publishing and verifying on receipt, for each swarm message, beside the message's CDR serialisation and
the checks a robot runs anyway (the ratio says what the key adds). No DDS. Writes docs/_bench_auth.md.

Usage: python -m bench.bench_auth [--number 5000] [--repeats 15]
"""
from __future__ import annotations

import argparse
import datetime
import itertools
import os
import statistics
import time
from pathlib import Path

from collabots_msgs.msg import Chirp, PheromoneDeposit, RobotState
from rclpy.serialization import deserialize_message, serialize_message

from bench.bench_convert import samples  # the same robot messages as the conversion benchmark
from bench.common import ROOT, machine
from collabots_ros.core.pheromone import Deposit
from collabots_ros.trust.neighbourhood import Limits
from collabots_ros.nodes import convert
from collabots_ros.trust import signing
from collabots_ros.trust import plausibility
from collabots_ros.trust.swarm_key import Freshness, SwarmKey

KEY = SwarmKey(b"a benchmark swarm key, 32 bytes.")


def messages() -> dict:
    stamp, _, _, state, chirp = samples(chirp_kind=1)
    path = list(range(40))  # a 39-hop trail: long for the default 17 x 17 map
    dep = Deposit(deposit_id="4:17", sender="4", edges=list(itertools.pairwise(path)), amounts=[0.9] * 39, hops=39.0)
    deposit = convert.deposit_msg(4, 2.0, 3.0, dep, path, stamp)
    return {"RobotState": state, "Chirp": chirp, "PheromoneDeposit (39 links)": deposit}


def cpu_us(fn, number: int, repeats: int) -> float:
    """median over repeats of process CPU time per call, microseconds."""
    per = []
    for _ in range(repeats):
        t0 = time.process_time()
        for _ in range(number):
            fn()
        per.append((time.process_time() - t0) / number * 1e6)
    return statistics.median(per)


def costs(m, number: int, repeats: int) -> tuple[int, dict[str, float]]:
    """CDR size and the CPU µs of each step for one message, side by side."""
    lim = Limits()
    wire = serialize_message(signing.sign(KEY, m))
    received = deserialize_message(wire, type(m))
    now = signing.stamp_seconds(m)
    assert signing.auth_reject_reason(KEY, Freshness(), received, now) is None
    checks = {RobotState: lambda: plausibility.state_reject_reason(received, lim),
              Chirp: lambda: plausibility.chirp_reject_reason(received, lim),
              PheromoneDeposit: lambda: plausibility.deposit_reject_reason(received, 289, lim)}
    fresh = Freshness(window=1e9)

    def verify():
        fresh.last_state.clear()  # the same message each call: the RobotState rule would take it as a duplicate
        return signing.auth_reject_reason(KEY, fresh, received, now)

    return len(wire), {
        "sign": cpu_us(lambda: signing.sign(KEY, m), number, repeats),
        "verify": cpu_us(verify, number, repeats),
        "serialise": cpu_us(lambda: serialize_message(received), number, repeats),
        "deserialise": cpu_us(lambda: deserialize_message(wire, type(m)), number, repeats),
        "checks": cpu_us(checks[type(m)], number, repeats),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--number", type=int, default=5000)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--write", default=str(ROOT / "docs" / "_bench_auth.md"))
    a = ap.parse_args()
    load0 = os.getloadavg()
    rows = []
    for name, m in messages().items():
        size, cost = costs(m, a.number, a.repeats)
        rows.append((name, size, cost))
        print(f"{name:28s} {size:6d} B  " + "  ".join(f"{k} {v:6.2f} us" for k, v in cost.items()), flush=True)
    load1 = os.getloadavg()
    lines = ["### Swarm key: CPU per message (bench/bench_auth.py)", "",
             (f"{datetime.date.today()}, {machine()}; load average "
             f"{load0[0]:.1f} before, {load1[0]:.1f} after. CPU time (time.process_time) per call, median of "
             f"{a.repeats} x {a.number} calls, all measured in the same run. *sign*: pack the fields and HMAC-SHA256 "
             "(signing.sign); *verify*: pack, HMAC, constant-time compare and the replay rule "
             "(signing.auth_reject_reason); beside them what a robot does to every message anyway (rclpy CDR "
             "serialise / deserialise, the neighbourhood checks)."), "",
             "| message | CDR bytes | sign µs | verify µs | serialise µs | deserialise µs | checks µs | (sign + verify) / (serialise + deserialise) |",
             "|---|---|---|---|---|---|---|---|"]
    for name, size, c in rows:
        ratio = (c["sign"] + c["verify"]) / (c["serialise"] + c["deserialise"])
        lines.append(f"| {name} | {size} | {c['sign']:.2f} | {c['verify']:.2f} | {c['serialise']:.2f} | "
                     f"{c['deserialise']:.2f} | {c['checks']:.2f} | {ratio:.2f} |")
    st = rows[0][2]
    lines += ["", (f"A robot of the default 12-robot swarm sends 5 RobotStates a second and hears at most 11 x 5; at "
              f"{st['sign']:.1f} + {st['verify']:.1f} µs that is about "
              f"{(5 * st['sign'] + 55 * st['verify']) / 1e4:.3f} % of one core for the key on the pose stream.")]
    Path(a.write).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {a.write}")


if __name__ == "__main__":
    main()
