"""Small inputs the CLI tests build instead of collecting or training: a valid ball_in_box dataset file
(synthetic arrays, the task's spec digest and instance ids) that commands accept up to the point where
they would simulate or train."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from langcompo.data.dataset import append_demo, finish, open_for_writing
from langcompo.sim.spec import load_task
from langcompo.types import Demo


def fake_demo(seed: int, size: int = 128) -> Demo:
    """A ball_in_box demonstration of consistent shapes (its values are random: nothing trains on it)."""
    spec = load_task("ball_in_box")
    rng = np.random.default_rng(seed)
    steps = list(spec.phases.values())
    T = spec.T
    phases = np.cumsum([0, *steps[:-1]]).astype(np.int32)
    masks = np.zeros((2, size, size), bool)
    masks[0, 10:30, 10:30] = masks[1, 60:100, 60:100] = True
    q = np.tile(np.array([0.0, 1.0, 0.0, 0.0], np.float32), (T, 1))
    return Demo(
        image=rng.integers(0, 255, (size, size, 3), dtype=np.uint8),
        segmentation=masks.argmax(0).astype(np.int32) + masks.any(0),
        coarse_masks=masks,
        tcp_pos=rng.normal(0, 0.05, (T, 3)).astype(np.float32),
        tcp_quat=q,
        gripper=np.where(np.arange(T) < T // 2, 1.0, -1.0).astype(np.float32),
        phases=phases,
        seed=seed,
        instances=["tennis_ball", "carton_box"],
        slot_ids=np.array([1, 2], np.int32),
        object_pos=rng.normal(0, 0.05, (2, 3)).astype(np.float32),
    )


def fake_dataset(path: Path, demos: int = 2) -> Path:
    """A finished ball_in_box dataset at ``path`` that loads and validates like a collected one."""
    spec = load_task("ball_in_box")
    header = {"task": spec.name, "spec_digest": spec.digest, "split": "train", "seed": 0, "requested": demos,
              "slot_names": spec.slot_names, "prompts": spec.prompts}
    f, _ = open_for_writing(path, header, overwrite=True)
    for k in range(demos):
        append_demo(f, k, fake_demo(k), f'{{"k": {k}}}')
    finish(f, path, {})
    return path
