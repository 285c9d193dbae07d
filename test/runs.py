"""What must repeat between two lockstep runs of the same seed (docs/lockstep.md): result.json without its
wall-clock fields and paths, and the content of the bag's /world/ground_truth and /swarm/pose."""
import json
from pathlib import Path

from mcap.reader import make_reader

WALL_FIELDS = {"wall_time", "series_csv", "plot_png", "arena_png", "pheromone_png", "bag"}
COMPARED_TOPICS = ("/world/ground_truth", "/swarm/pose")


def comparable(result_json: Path) -> dict:
    res = json.loads(result_json.read_text())
    return {k: v for k, v in res.items() if k not in WALL_FIELDS}


def bag_content(bag: Path, topics=COMPARED_TOPICS) -> dict[str, list[bytes]]:
    """Each topic's messages, sorted: the bag's order is the order of arrival at the recorder; the content is
    what must repeat."""
    msgs: dict[str, list[bytes]] = {t: [] for t in topics}
    with open(bag, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(topics=list(topics)):
            msgs[channel.topic].append(bytes(message.data))
    return {t: sorted(v) for t, v in msgs.items()}


def differences(a: dict, b: dict) -> dict:
    """The fields of two comparable() results that differ: {field: (a's, b's)}."""
    return {k: (a.get(k), b.get(k)) for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)}
