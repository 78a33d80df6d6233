"""Robot frames under a tf prefix (leela_docking.core.frames)."""
from leela_docking.core.frames import prefixed_frame


def test_prefix_is_put_in_front_once_and_without_a_leading_slash():
    assert prefixed_frame("leela2", "base_link") == "leela2/base_link"
    assert prefixed_frame("/leela2/", "/base_link") == "leela2/base_link"
    assert prefixed_frame("leela2", "leela2/base_link") == "leela2/base_link"
    assert prefixed_frame("leela2", "leela21/base_link") == "leela2/leela21/base_link"


def test_no_prefix_or_no_frame_leaves_the_name():
    assert prefixed_frame("", "base_link") == "base_link"
    assert prefixed_frame("", "/base_link") == "base_link"
    assert prefixed_frame("leela2", "") == ""

