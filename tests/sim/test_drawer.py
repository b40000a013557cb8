"""The box_in_drawer task: the drawer articulation, its scripted 6-DoF demos, success, and 3-D scans."""

import numpy as np
import pytest

from langcompo.sim.demos import record_scripted
from langcompo.sim.drawer import DRAWER_PHASES, DrawerGeometry, approach_axis
from langcompo.sim.executor import ExecutorConfig, execute
from langcompo.sim.layout import Layout, Placement, sample_layouts
from langcompo.sim.objects import load_instances
from langcompo.sim.spec import load_task

pytestmark = pytest.mark.sim
SPEC = load_task("box_in_drawer")


@pytest.fixture(scope="module")
def env():
    from langcompo.sim.runtime import make_task_env

    e = make_task_env(SPEC)
    yield e
    e.close()


def _layouts(n: int, split: str = "train", seed: int = 0) -> list[Layout]:
    return sample_layouts(SPEC, load_instances(SPEC.instances_path()), n, split, seed)


def test_spec_and_instances_describe_a_drawer_task():
    assert list(SPEC.phases) == list(DRAWER_PHASES) and SPEC.T == sum(SPEC.phases.values())
    inst = load_instances(SPEC.instances_path())
    for split in ("train", "unseen"):
        assert inst.select(["cabinet"], split) and inst.select(["carton"], split)
    geo = DrawerGeometry.of(inst["white_cabinet"])
    drawer = SPEC.slots[0]
    assert drawer.x[1] - drawer.x[0] < geo.open_to <= geo.max_opening, (
        "initial openings stay below the pulled one"
    )


def test_articulation_has_one_prismatic_joint_at_the_layout_opening(env):
    base = env.unwrapped
    for layout in _layouts(2):  # the closed and the most open drawer (range corners)
        env.reset(seed=0, options={"layout": layout, "reconfigure": True})
        joints = base.cabinet.active_joints
        assert len(joints) == 1 and joints[0].type[0] == "prismatic"
        geo = base.geometry
        assert np.allclose(joints[0].limits[0].cpu().numpy(), [[0.0, geo.max_opening]], atol=1e-6)
        expected = SPEC.slots[0].x[1] - layout.slots[0].x
        assert base.opening == pytest.approx(expected, abs=1e-5)
        # the drawer opens towards the robot (-x): its link sits `opening` in front of the cabinet face
        assert float(base.drawer_link.pose.p[0, 0]) == pytest.approx(SPEC.slots[0].x[1] - expected, abs=1e-5)
        assert np.allclose(base.object_positions()[1, :2], [layout.slots[1].x, layout.slots[1].y], atol=1e-4)
    assert {round(SPEC.slots[0].x[1] - lay.slots[0].x, 6) for lay in _layouts(2)} == {
        0.0,
        round(SPEC.slots[0].x[1] - SPEC.slots[0].x[0], 6),
    }


def test_scripted_demo_succeeds_and_the_box_left_outside_fails(env):
    layout = _layouts(1)[0]
    attempt = record_scripted(
        env, SPEC, layout, seed=5, settle=ExecutorConfig(settle_steps=SPEC.settle_steps)
    )
    assert attempt.demo is not None, attempt.reason
    d = attempt.demo
    assert d.T == SPEC.T and list(d.phases) == list(np.cumsum([0, *SPEC.phases.values()])[:-1])
    # 6-DoF: the gripper turns to the tilted front grasp at the handle and back to top-down
    names = list(SPEC.phases)
    at_handle = d.tcp_quat[d.phases[names.index("pull")] - 1]
    assert approach_axis(at_handle)[0] > 0.75, "the gripper points forward at the handle"
    assert approach_axis(d.tcp_quat[0])[2] < -0.99 and approach_axis(d.tcp_quat[-1])[2] < -0.95
    assert (np.sum(d.tcp_quat[1:] * d.tcp_quat[:-1], axis=1) > 0.9).all(), "sign-continuous, no jumps"
    assert np.allclose(np.linalg.norm(d.tcp_quat, axis=1), 1.0, atol=1e-4)
    base = env.unwrapped
    assert base.opening > 0.12, "the drawer was pulled open"
    # the same episode, replayed without ever closing on the box: the box stays in its compartment
    grip = d.gripper.copy()
    grasp0, release0 = d.phases[names.index("grasp")], d.phases[names.index("release")]
    grip[grasp0:release0] = 1.0
    env.reset(seed=5, options={"layout": layout, "reconfigure": True})
    res = execute(env, d.tcp_pos, d.tcp_quat, grip, ExecutorConfig(settle_steps=SPEC.settle_steps))
    assert not res.success and not res.info["is_placed"]
    assert base.opening > 0.12, "the drawer part of the task still ran"
    # and the recorded demo itself replays through the common executor
    env.reset(seed=5, options={"layout": layout, "reconfigure": True})
    assert execute(
        env, d.tcp_pos, d.tcp_quat, d.gripper, ExecutorConfig(settle_steps=SPEC.settle_steps)
    ).success
    # its scan: the slots' 3-D boxes contain their points; the box's contains the true box
    scan = attempt.scan
    assert scan is not None and scan.distance.shape == SPEC.scan.grid_shape
    for n, sid in enumerate(d.slot_ids):
        mine = scan.points[scan.point_labels == sid]
        assert len(mine) > 50
        assert ((mine >= scan.slot_boxes[n, 0]) & (mine <= scan.slot_boxes[n, 1])).all()
    lo, hi = scan.slot_boxes[1]
    assert ((d.object_pos[1] > lo) & (d.object_pos[1] < hi)).all()
    geo = base.geometry
    handle = np.array(
        [
            SPEC.slots[0].x[1] - (SPEC.slots[0].x[1] - layout.slots[0].x) + geo.handle_u,
            layout.slots[0].y,
            geo.handle_z,
        ]
    )
    assert ((handle > scan.slot_boxes[0, 0]) & (handle < scan.slot_boxes[0, 1])).all(), (
        "the drawer's box holds its handle"
    )
    table = scan.points[~np.isin(scan.point_labels, d.slot_ids) & (np.abs(scan.points[:, 2]) < 0.004)]
    assert len(table) > 1000, "the table top is at z = 0 in the fused cloud"
    occ = scan.occupancy()
    assert 0.1 < occ.mean() < 0.7
    assert scan.occupancy()[
        tuple(np.round((d.object_pos[1] - scan.grid_origin) / scan.voxel_size).astype(int))
    ]


def test_demos_are_time_aligned_across_seeds_and_scans_differ(env):
    demos = []
    for k, layout in enumerate(_layouts(4)[2:]):
        attempt = record_scripted(
            env, SPEC, layout, seed=k, settle=ExecutorConfig(settle_steps=SPEC.settle_steps)
        )
        assert attempt.demo is not None, attempt.reason
        demos.append(attempt)
    a, b = (x.demo for x in demos)
    assert np.array_equal(a.phases, b.phases) and a.T == b.T == SPEC.T
    assert np.array_equal(a.gripper, b.gripper)
    assert not np.allclose(demos[0].scan.slot_boxes[1], demos[1].scan.slot_boxes[1]), (
        "the box moved between scenes"
    )


def test_unknown_pairing_of_instances_is_refused(env):
    from langcompo.errors import TaskError

    bad = Layout((Placement("carton", 0.0, 0.08), Placement("carton", 0.1, -0.1)))
    with pytest.raises(TaskError, match="cabinet and a carton"):
        env.reset(seed=0, options={"layout": bad, "reconfigure": True})


@pytest.mark.slow
def test_collect_and_replay_box_in_drawer(tmp_path):
    from langcompo.data.dataset import load_dataset
    from langcompo.sim.collect import collect, replay

    path = tmp_path / "bid.h5"
    collect("box_in_drawer", 2, "train", 0, path)
    ds = load_dataset(path, task="box_in_drawer", spec_digest=SPEC.digest)
    assert len(ds) == 2 and all(s is not None for s in ds.scans) and "scan" in ds.meta
    assert ds.scans[0].distance.dtype == np.float16
    assert replay(path).successes == [True, True]
