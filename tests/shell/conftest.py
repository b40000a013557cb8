import pytest
from tiny_run import tiny_run


@pytest.fixture(scope="session")
def tiny(tmp_path_factory):
    """The shared tiny ball_in_box run (trained once per test session)."""
    return tiny_run(tmp_path_factory.getbasetemp() / "tiny_ball_in_box")


@pytest.fixture(scope="session")
def tiny_cube(tmp_path_factory):
    """A tiny cube_stacking run (a task with no written prompt set whose env holds only its own
    objects), trained once per test session (about 30 s)."""
    return tiny_run(tmp_path_factory.getbasetemp() / "tiny_cube_stacking", "cube_stacking")
