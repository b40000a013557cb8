"""The two numbers of the paper's Table I, for any :class:`~langcompo.evaluate.policies.Policy`.

- MED: the mean Euclidean distance (cm) between the predicted and the demonstrated TCP positions,
  averaged over the steps of a trajectory and then over held-out demonstrations.
- Success: the task's success in ManiSkill after executing the predicted mean trajectory with the
  common executor (for PickCube-v1 and StackCube-v1 that is ManiSkill's own ``evaluate()``).

The measurements of single episodes that the evaluation and ``langcompo diagnose`` share are
:func:`mask_iou` (a mask against the ground truth) and :func:`first_closed_step` (where a
trajectory grasps); they are defined once in :mod:`langcompo.types`, where the stage packages,
which may not import this package, use them too.
"""

from __future__ import annotations

import numpy as np

from langcompo.data.dataset import Dataset
from langcompo.evaluate.policies import Observation, Policy
from langcompo.motion import med_cm, trajectory_poses
from langcompo.pipeline import demo_prompts, run_episodes, torch_threads
from langcompo.progress import progress_bar
from langcompo.segment.base import PromptNotFoundError
from langcompo.sim.spec import TaskSpec
from langcompo.types import first_closed_step, mask_iou

__all__ = ["first_closed_step", "heldout_med", "mask_iou", "mean_std", "success_episodes"]


def mean_std(values: list[float]) -> dict[str, float]:
    """{"mean", "std", "n"} of ``values`` (population std; 0 for one value)."""
    a = np.asarray(values, dtype=np.float64)
    return {"mean": float(a.mean()), "std": float(a.std()), "n": len(a)}


def heldout_med(policy: Policy, spec: TaskSpec, heldout: Dataset, seed: int = 0) -> dict:
    """MED (cm) of ``policy`` on every held-out demonstration; prompts found nothing -> NaN row."""
    rows = []
    with torch_threads(), progress_bar(f"MED {policy.name}", len(heldout)) as advance:
        scans = heldout.scans or [None] * len(heldout)
        for k, (demo, prompts) in enumerate(zip(heldout.demos, demo_prompts(spec, heldout))):
            try:
                traj = policy.predict(Observation.of_demo(demo, prompts, scans[k]), seed=seed + k)
                rows.append(med_cm(trajectory_poses(traj)[0], demo.tcp_pos))
            except PromptNotFoundError:
                rows.append(float("nan"))
            advance(1)
    found = [r for r in rows if np.isfinite(r)]
    return {"per_demo": rows, "not_found": len(rows) - len(found),
            **(mean_std(found) if found else {"mean": float("nan"), "std": 0.0, "n": 0})}


def success_episodes(policy: Policy, spec: TaskSpec, seeds: list[int], split: str = "unseen") -> dict:
    """Execute ``policy`` on the scenes that ``seeds`` draw from ``split``; one row per episode.

    The episodes go through the one episode runner (:func:`~langcompo.pipeline.run_episodes`). A
    prompt that matches nothing fails its episode. The observation's prompts are the slots', and
    the oracle resolves them by slot (the spec's slot order is the segmentation's).
    """
    summary, _ = run_episodes(policy, spec, seeds, split, f"execute {policy.name}", resolve="slots")
    return {**summary, "rate": summary["success_rate"]}
