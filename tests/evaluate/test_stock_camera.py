"""bench.stock_camera points the spec loader at a copy of tasks/ with the candidate camera."""

from bench.stock_camera import CAMERAS, use_camera
from langcompo.sim import spec as spec_module
from langcompo.sim.spec import CameraSpec, load_task


def test_a_candidate_camera_changes_only_that_task_and_only_in_the_copy(tmp_path, monkeypatch):
    original = spec_module.TASKS_DIR
    monkeypatch.setattr(spec_module, "TASKS_DIR", original)
    before = load_task("stack_cube")
    use_camera("stack_cube", CAMERAS["stack_cube"]["top"], tmp_path)
    assert spec_module.TASKS_DIR == tmp_path / "tasks"
    spec = load_task("stack_cube")
    assert spec.camera == CameraSpec(eye=(0.06, 0.0, 0.50), target=(0.0, 0.0, 0.0), fov=62.0)
    assert spec.slots == before.slots and spec.digest != before.digest
    assert load_task("ball_in_box").digest == "ea89bfff8be83374"  # the other tasks are copied as they are
    assert spec.instances_path().is_file() and str(spec.instances_path()).startswith(str(tmp_path))
    assert (original / "stack_cube.yaml").read_text() != (tmp_path / "tasks" / "stack_cube.yaml").read_text()
    for task, cameras in CAMERAS.items():
        assert "front" in cameras and load_task(
            task
        )  # every candidate set has the old default to compare with


def test_wall_avoidance_ships_the_chosen_candidate_camera():
    """tasks/wall_avoidance.yaml's camera is bench.stock_camera's "steep" (BENCHMARKS.md: 16/20 validation
    scenes against 11/20 for "front", the first default, which stays a candidate to compare with)."""
    steep = CAMERAS["wall_avoidance"]["steep"]
    assert load_task("wall_avoidance").camera == CameraSpec(
        width=steep["width"],
        height=steep["height"],
        eye=tuple(steep["eye"]),
        target=tuple(steep["target"]),
        fov=steep["fov"],
    )
    assert CAMERAS["wall_avoidance"]["front"]["eye"] != steep["eye"]
