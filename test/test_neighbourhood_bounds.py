"""The node-side checks that match the message bounds (docs/messages.md): a deposit longer than
PheromoneDeposit's bounds is rejected even though the middleware delivers it."""
from collabots_msgs.msg import PheromoneDeposit

from collabots_ros.trust.neighbourhood import Limits, check_deposit


def _dep(n: int, deposit_id: str = "3:1"):
    return dict(sender=3, x=1.0, y=1.0, edge_from=list(range(n)), edge_to=list(range(1, n + 1)),
                amounts=[0.5] * n, n_places=5000, lim=Limits(), deposit_id=deposit_id)


def test_limits_are_the_message_bounds():
    slots = dict(zip(PheromoneDeposit.get_fields_and_field_types(), PheromoneDeposit.SLOT_TYPES))
    assert slots["amounts"].maximum_size == slots["path"].maximum_size == Limits().max_path_len
    assert slots["deposit_id"].maximum_size == Limits().max_deposit_id


def test_oversized_deposits_are_rejected():
    assert check_deposit(**_dep(1024)) is None
    assert check_deposit(**_dep(1025)) == "path too long"
    assert check_deposit(**_dep(3, "9" * 21 + ":" + "9" * 10)) == "malformed deposit id (not <origin id>:<seq>)"
    assert check_deposit(**_dep(3, "0" * 20 + "3:" + "0" * 9 + "1")) is None  # 32 characters
    assert check_deposit(**_dep(3, "A" * 1_000_000)) == "deposit id too long"


def test_deposit_ids_must_be_origin_colon_seq():
    for bad in ("", "abc", "3", "3:", ":1", "3:1:2", "3:-1", "-3:1", "3:4294967296", "3:1x", "３:1"):
        assert check_deposit(**_dep(3, bad)) == "malformed deposit id (not <origin id>:<seq>)", bad
    for good in ("3:0", "0:4294967295", "17:42"):
        assert check_deposit(**_dep(3, good)) is None, good
