"""The action server's memory of cancels that overtook their goals."""
from leela_docking.ros.action_server import RecentIds


def test_the_last_ids_are_remembered_and_the_oldest_forgotten():
    ids = RecentIds(3)
    for goal_id in ("a", "b", "c", "d"):
        ids.add(goal_id)
    assert "a" not in ids and all(g in ids for g in ("b", "c", "d"))


def test_an_id_seen_again_counts_as_new():
    ids = RecentIds(2)
    ids.add("a")
    ids.add("b")
    ids.add("a")            # a cancel repeated: "b" is now the oldest
    ids.add("c")
    assert "a" in ids and "c" in ids and "b" not in ids
