"""bench.stock_failures' angle measures and failure causes, and bench.mask_yaw's probe."""

import math

import numpy as np
from scipy.spatial.transform import Rotation

from bench.mask_yaw import fold_error, loo_yaw_errors
from bench.stock_failures import (
    classify,
    follow_slopes,
    grasp_yaw,
    held,
    quat_yaw,
    ray_split,
    summarise,
    wrap90,
    yaw_agreement,
)


def _wxyz(r: Rotation) -> np.ndarray:
    x, y, z, w = r.as_quat()
    return np.array([w, x, y, z])


def test_yaws_of_a_turned_cube_and_a_top_down_grasp_agree_modulo_90():
    for deg in (-44.0, -10.0, 0.0, 30.0, 44.0):
        cube = _wxyz(Rotation.from_euler("z", deg, degrees=True))
        assert abs(quat_yaw(cube) - deg) < 1e-6
        # a TCP pointing down (x turned by 180) whose closing axis is turned like the cube, or 90 more
        for extra in (0.0, 90.0, 180.0):
            tcp = _wxyz(
                Rotation.from_euler("z", deg + extra, degrees=True)
                * Rotation.from_euler("x", 180, degrees=True)
            )
            assert abs(wrap90(grasp_yaw(tcp) - quat_yaw(cube))) < 1e-6
    assert wrap90(46.0) == -44.0 and wrap90(-45.0) == -45.0 and wrap90(89.0) == -1.0


def test_yaw_agreement_tells_a_grasp_that_turns_with_the_cube_from_one_that_does_not():
    rng = np.random.default_rng(0)
    cube = rng.uniform(-45, 45, size=40)
    assert yaw_agreement(wrap90(cube + rng.normal(0, 3, size=40)), cube) > 0.9
    assert yaw_agreement(wrap90(cube + 30.0), cube) > 0.99  # a fixed offset still turns with the cube
    assert yaw_agreement(rng.uniform(-45, 45, size=40), cube) < 0.4
    assert yaw_agreement(np.zeros(40), cube) < 0.4  # a constant grasp ignores the cube
    assert yaw_agreement(wrap90(-cube), cube) < 0.4  # one turning the other way too


def test_a_failure_is_put_down_to_its_first_cause():
    row = {
        "mask_iou": [0.8, 0.7],
        "grasp_offset_cm": [0.2, 0.1, 0.0],
        "grasp_yaw_err_deg": 2.0,
        "goal_offset_cm": [0.5, 0, 0],
        "final_offset_cm": [0.5, 0, -1.0],
    }
    assert held(row, "pick_cube") and classify(row, "pick_cube") == "other"
    assert (
        classify({**row, "info": {"is_obj_placed": True}}, "pick_cube")
        == "placed, not at rest or not released"
    )
    sphere = {
        **row,
        "goal_offset_cm": [0.3, 0, 0],
        "final_offset_cm": [0.3, 0, -2.75],
    }  # dropped into the bin
    assert not held({**sphere, "final_offset_cm": [0.3, 0, -6.0]}, "place_sphere")  # left on the table
    assert held(sphere, "place_sphere")
    assert (
        classify({**row, "goal_offset_cm": [3.0, 0, 0], "final_offset_cm": [3.0, 0, 0]}, "pick_cube")
        == "goal"
    )
    assert (
        classify({**row, "goal_offset_cm": [1.5, 0, 0], "final_offset_cm": [1.5, 0, 0]}, "stack_cube")
        == "goal"
    )
    dropped = {
        **row,
        "goal_offset_cm": [3.0, 0, 0],
        "final_offset_cm": [-6.0, 0, -20.0],
    }  # the cube stayed behind
    assert not held(dropped, "pick_cube") and classify(dropped, "pick_cube") == "grasp"
    assert classify({**dropped, "mask_iou": [0.1, 0.7]}, "pick_cube") == "search miss"
    assert classify({"not_found": "x"}, "pick_cube") == "search miss"


def test_goal_offset_splits_along_and_across_the_camera_ray():
    row = {"target_cm": [0.0, 0.0, 0.0], "goal_offset_cm": [3.0, 0.0, 4.0]}
    along, across = ray_split(row, 1, (0.0, 0.0, 1.0))  # camera 1 m above: the ray is -z
    assert abs(along - 4.0) < 1e-9 and abs(across - 3.0) < 1e-9
    along, across = ray_split(row, 1, (1.0, 0.0, 0.0))  # from +x: the ray is -x
    assert abs(along - 3.0) < 1e-9 and abs(across - 4.0) < 1e-9


def test_follow_slopes_are_one_when_the_prediction_moves_with_the_object_and_half_when_it_halves():
    truth = [[x, 2.0 * x, 0.0] for x in np.linspace(-10, 10, 9)]
    exact = follow_slopes(truth, [[0.3, -0.2, 0.1]] * 9)  # a constant offset keeps the slope
    assert exact[:2] == [1.0, 1.0] and math.isnan(exact[2])  # z does not vary
    half = follow_slopes(truth, [[-0.5 * t[0], -0.5 * t[1], 0.0] for t in truth])
    assert half[:2] == [0.5, 0.5]


def test_mask_yaw_probe_recovers_a_yaw_its_features_hold_and_not_one_they_miss():
    rng = np.random.default_rng(0)
    yaw = np.radians(rng.uniform(-40, 40, size=20))
    held = np.c_[np.cos(4 * yaw), np.sin(4 * yaw)] + rng.normal(0, 0.02, size=(20, 2))
    assert loo_yaw_errors(held, yaw).mean() < 2.0
    assert loo_yaw_errors(rng.normal(size=(20, 2)), yaw).mean() > 10.0
    np.testing.assert_allclose(fold_error(np.radians([44.0, -10.0]), np.radians([-44.0, 80.0])), [2.0, 0.0],
                               atol=1e-9)


def test_the_summary_times_generation_without_the_warm_up_scene_and_splits_successes_from_failures():
    rng = np.random.default_rng(1)

    def row(seed: int, success: bool, seconds: float) -> dict:
        cube, goal = rng.uniform(-10, 10, 3), rng.uniform(-10, 10, 3)
        return {"seed": seed, "success": success, "info": {}, "mask_iou": [0.8, 0.9], "search_error": 0.01,
                "object_xyz_cm": [cube.tolist(), goal.tolist()], "pick_yaw_deg": float(rng.uniform(-45, 45)),
                "grasp_offset_cm": [0.1, 0.2, 0.0], "grasp_yaw_deg": 0.0, "grasp_yaw_err_deg": 5.0,
                "target_cm": goal.tolist(), "goal_offset_cm": [0.3 if success else 4.0, 0.0, 0.0],
                "final_offset_cm": [0.3 if success else 4.0, 0.0, 0.0], "generate_s_per_object": seconds}

    rows = [row(0, True, 9.0), row(1, True, 0.4), row(2, False, 0.6), row(3, True, 0.5)]
    out = summarise(rows, "pick_cube", (0.42, 0.0, 0.52))
    assert out["generate_s_per_object"] == {"mean": 0.5, "max": 0.6}  # scene 0 warmed torch up
    assert out["successes"] == 3 and out["causes"] == {"goal": 1}
    assert out["success"]["n"] == 3 and out["failure"]["goal_cm"] == 4.0
