"""A step's rollout video, rendered after its result is printed: the executed states replayed on a
second env of the same scene, on the session's background writer thread.

On lavapipe a video frame costs several control steps (0.05 s a 256 px frame with the clustered
robot, 2 loaded cores), so rendering inside the execution loop delays the step's result by as much
as the simulation itself. The shell instead keeps each frame's simulation state (actor poses,
articulation joints: :func:`sim_state`, a few hundred floats) while the robot moves, prints the
result, and a :class:`ReplayRenderer` sets those states on its own env and renders them. The live
env is never touched, so the scene carries on exactly as without video.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from langcompo.pipeline import write_video
from langcompo.sim.layout import Layout
from langcompo.sim.runtime import make_task_env
from langcompo.sim.spec import TaskSpec


def sim_state(env: Any) -> dict:
    """A copy of the env's simulation state (ManiSkill's ``get_sim_state``: actors and articulations)."""
    def copy(value: Any) -> Any:
        if isinstance(value, dict):
            return {k: copy(v) for k, v in value.items()}
        return value.clone() if isinstance(value, torch.Tensor) else value

    return copy(env.unwrapped.scene.get_sim_state())


class ReplayRenderer:
    """Renders recorded :func:`sim_state` frames of a scene on an env of its own (made on first use).

    ``size``: the square video camera's pixels; ``robot_cell``: the robot's render meshes clustered
    on that grid (metres, 0: full meshes; :mod:`langcompo.sim.lowpoly`). Not thread-safe: one thread
    (the session's background writer) calls it.
    """

    def __init__(self, spec: TaskSpec, split: str, instances_file: str | Path | None, size: int,
                 robot_cell: float) -> None:
        self.spec, self.split, self.instances_file = spec, split, instances_file
        self.size, self.robot_cell = size, robot_cell
        self.env: Any = None
        self._scene: tuple[str, int] | None = None

    def show(self, layout: Layout, seed: int) -> Any:
        """The renderer's env reset to the scene of ``layout`` and ``seed`` (rebuilt only when it changes)."""
        if self.env is None:
            self.env = make_task_env(self.spec, self.split, self.instances_file, render_size=self.size)
        key = (layout.to_json(), seed)
        if self._scene != key:
            self.env.reset(seed=seed, options={"layout": layout, "reconfigure": True})
            if self.robot_cell > 0:
                from langcompo.sim.lowpoly import simplify_robot_visuals

                simplify_robot_visuals(self.env, self.robot_cell)
            self._scene = key
        return self.env

    def frames(self, layout: Layout, seed: int, states: list[dict]) -> list[np.ndarray]:
        """uint8 [H, W, 3] frames of ``states`` recorded on the scene of ``layout`` and ``seed``."""
        env = self.show(layout, seed)
        out = []
        for state in states:
            env.unwrapped.scene.set_sim_state(state)
            out.append(env.render()[0].cpu().numpy().astype(np.uint8))
        return out

    def write(self, path: Path, layout: Layout, seed: int, states: list[dict], fps: float) -> None:
        """Render ``states`` and write them as an mp4 at ``path`` (atomically)."""
        write_video(path, self.frames(layout, seed, states), fps=fps)

    def close(self) -> None:
        if self.env is not None:
            self.env.close()
            self.env = None
