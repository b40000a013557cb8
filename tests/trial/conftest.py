import pytest
from tiny_run import tiny_run


@pytest.fixture(scope="session")
def tiny(tmp_path_factory):
    """The shared tiny ball_in_box run (trained once per test session)."""
    return tiny_run(tmp_path_factory.getbasetemp() / "tiny_ball_in_box")
