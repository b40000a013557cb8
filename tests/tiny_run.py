"""The CI-size training config and a tiny trained ball_in_box run shared by the end-to-end tests.

Such a model rarely succeeds at the task: the tests assert what does not depend on a good model.
"""

from pathlib import Path

import numpy as np
import torch

from langcompo.data.dataset import load_dataset
from langcompo.motion import MotionTrainConfig
from langcompo.pipeline import PipelineConfig, Run, VolumePipelineConfig, train, with_recipe
from langcompo.scene import SceneTrainConfig, SearchConfig, StageConfig
from langcompo.scene.data import mask_extents, mask_shapes
from langcompo.sim.collect import collect
from langcompo.sim.spec import load_task

TINY = PipelineConfig(
    perception="segmenter",
    segmenter="oracle",
    scene_train=SceneTrainConfig(
        background=StageConfig(steps=80, batch_size=1024),
        objects=StageConfig(steps=80, batch_size=1024),
        joint=StageConfig(steps=40, batch_size=1024),
    ),
    search=SearchConfig(num_samples=8, refine_steps=3, max_corners=3),
    motion=MotionTrainConfig(max_steps=60),
)

# The 3-D (occupancy) runs' CI-size config.
TINY_3D = VolumePipelineConfig(
    scene_train=SceneTrainConfig(
        background=StageConfig(steps=30, batch_size=512),
        objects=StageConfig(steps=30, batch_size=512),
        joint=StageConfig(steps=20, batch_size=512),
        surface_fraction=0.5,
    ),
    search=SearchConfig(num_samples=8, refine_steps=2, min_corners=2, max_corners=2, surface_points=512,
                        free_points=128,
                        refine_space="weights", refine_lr=0.05),
    motion=MotionTrainConfig(max_steps=30, val_fraction=0.0),
)


def tiny_run(base: Path, task: str = "ball_in_box", demos: int = 3) -> Run:
    """Collect ``demos`` demonstrations of ``task`` and train into ``base/run`` with the CI-size config
    under the task spec's recipe; a finished run there is reloaded."""
    torch.set_num_threads(1)
    base.mkdir(parents=True, exist_ok=True)
    data = base / ("bib.h5" if task == "ball_in_box" else f"{task}.h5")
    if not data.is_file():
        collect(task, demos, "train", 0, data)
    return train(task, data, base / "run", with_recipe(TINY, load_task(task)))


def checked_feature_states(run: Run) -> np.ndarray:
    """Each training demonstration's best state [K, N, d_z + 7] of a run whose anchors hold mask
    features, after checking the extents and shape moments against its dataset's true masks."""
    d_z = run.scene.config.latent_dim
    states = run.latents.z[:, 0]
    assert states.shape[1:] == (len(run.spec.slots), d_z + 7)
    dataset = load_dataset(run.header["dataset"], task=run.task)
    true = np.stack([d.true_masks() for d in dataset.demos[: len(states)]])  # [K, N, H, W]
    np.testing.assert_allclose(states[..., d_z + 2], mask_extents(true), atol=1e-6)  # the fine masks'
    np.testing.assert_allclose(states[..., d_z + 3 :], mask_shapes(true), atol=1e-6)
    return states


def trajectory_shift(run: Run, state: np.ndarray, slot: int, numbers: slice) -> float:
    """How far (max abs, m or rad) the generated mean trajectory moves when ``numbers`` of ``slot``'s
    state [N, d] grow by 0.5."""
    shifted = state.copy()
    shifted[slot, numbers] += 0.5
    return float(np.abs(run.motion.generate(shifted).mu - run.motion.generate(state).mu).max())
