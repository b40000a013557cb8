"""``langcompo demo``: the shipped model on the shipped example scene, through the episode runner."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from langcompo.io import read_json
from langcompo.pipeline.perception import Observation, load_image, oracle_resolver
from langcompo.pipeline.rollout import RunPlanner, run_episode
from langcompo.pipeline.run import Run
from langcompo.resources import example_dir, shipped_model
from langcompo.segment.base import PromptNotFoundError
from langcompo.sim.runtime import make_task_env

SHIPPED = shipped_model()
EXAMPLE = example_dir()


def run_demo(out_dir: Path, model: Path = SHIPPED, example: Path = EXAMPLE,
             video: bool = False) -> dict[str, Any]:
    """The shipped model on the shipped example: segment, generate, write the panel, execute.

    ``example`` holds ``scene.png`` (the scene camera image) and ``scene.json`` (task, split, seed
    and layout, so the same scene is rebuilt in ManiSkill for execution). The embedded segmenter is
    used when its shipped weights exist; otherwise the oracle (ManiSkill's ground truth), and the
    report says which.
    """
    from langcompo.pipeline.outputs import write_video
    from langcompo.segment.builder import DEFAULT_EMBEDDED_WEIGHTS
    from langcompo.sim.demos import observe
    from langcompo.sim.layout import Layout

    run = Run.load(model)
    meta = read_json(example / "scene.json")
    image, warning = load_image(example / "scene.png", tuple(run.header["image_size"]))
    embedded = (DEFAULT_EMBEDDED_WEIGHTS / "config.json").is_file()
    name = "embedded" if embedded else "oracle (no shipped embedded weights)"
    env = make_task_env(run.spec, meta["split"])
    try:
        env.reset(seed=meta["seed"],
                  options={"layout": Layout.from_json(meta["layout"]), "reconfigure": True})
        observed = observe(env, run.spec)
        _, seg, coarse, _ = observed
        obs = Observation(image, seg, list(meta["prompts"]), oracle_resolver(env), coarse,
                          views=observed.views)
        planner = RunPlanner(run, "embedded" if embedded else "oracle")
        episode = run_episode(env, run.spec, planner, obs, seed=meta["seed"], record_video=video)
    finally:
        env.close()
    if episode.not_found is not None:
        raise PromptNotFoundError(episode.not_found)
    run.representation.write_generation(out_dir, episode.result, run.spec, image, list(meta["prompts"]))
    if video:
        write_video(Path(out_dir) / "rollout.mp4", episode.frames)
    return {"success": episode.success, "segmenter": name,
            "per_object_s": episode.result.timings["per_object_s"],
            "seconds": episode.seconds, "warning": warning}
