"""ManiSkill renders for training and evaluating the embedded segmenter.

Training scenes hold many *procedural* instances: per category random sizes and proportions (for
cups also handle and wall), and colours drawn around the vocabulary's named colours, 2-5 objects a
scene on the task table, seen by the tasks' scene camera. A procedural instance that comes within
15% of an unseen instance's shape with the same colour name is redrawn, so the unseen instances of
``tasks/instances.yaml`` are never trained on. Evaluation scenes are the tasks' own layouts of
unseen instances. Labels come from ManiSkill's per-actor segmentation.

A reconfigure of :class:`SegmentationScenesEnv` builds a pool of procedural instances (about
0.3-2 s on this CPU); each scene then places a few of them in view, parks the rest out of view and
renders (about 50 ms), so the pool is rebuilt only every ``POOL_EVERY`` scenes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import sapien
import torch
from mani_skill.envs.sapien_env import BaseEnv
from mani_skill.utils.registration import register_env
from mani_skill.utils.scene_builder.table import TableSceneBuilder
from mani_skill.utils.structs.pose import Pose

from langcompo.sim.envs import ROBOT_BASE, SceneCameraMixin, capture_scene
from langcompo.sim.objects import ObjectInstance, build_instance, load_instances
from langcompo.sim.spec import CameraSpec

# Shape parameter ranges of procedural instances (metres), wide enough to cover the unseen sets.
RANGES: dict[str, dict[str, tuple[float, float]]] = {
    "ball": {"radius": (0.014, 0.028)},
    "box": {"half_x": (0.045, 0.075), "half_y": (0.045, 0.075), "height": (0.028, 0.06)},
    "cup": {"radius": (0.02, 0.03), "height": (0.065, 0.095)},
    "paper": {"half_x": (0.035, 0.065), "half_y": (0.05, 0.08)},
    "bowl": {"radius": (0.038, 0.052), "height": (0.035, 0.055)},
    "cube": {"half_size": (0.015, 0.024)},
    "cylinder": {"radius": (0.016, 0.024), "half_height": (0.022, 0.038)},
}
PICKABLE_Z = {"ball": "radius", "cube": "half_size", "cylinder": "half_height"}
POOL_SIZE = 14  # two instances per category
POOL_EVERY = 8  # scenes drawn from one pool before it is rebuilt
PARKED = (2.0, 2.0)  # out of the camera's view
CHECKPOINT_EVERY = 50  # scenes between cache checkpoints (an interrupted cache resumes from the last)
# What the renders look like: bumped when the objects' geometry changes, so caches (and the
# segmenters trained on them) of an older geometry are not reused. 1: bowls narrowing upwards
# (earlier weights' renders); 2: bowls widening upwards (the shipped weights' renders).
RENDERS_VERSION = 2


def procedural_instance(
    category: str, colours: dict[str, tuple[int, int, int]], rng: np.random.Generator, index: int
) -> ObjectInstance:
    """A random instance of ``category`` with a colour jittered around a named vocabulary colour."""
    params: dict[str, Any] = {k: float(rng.uniform(*r)) for k, r in RANGES[category].items()}
    if category == "box":
        params["wall"] = 0.006
    if category == "cup":
        params.update(wall=float(rng.uniform(0.003, 0.005)), handle=bool(rng.random() < 0.5))
    if category == "bowl":
        params["wall"] = 0.005
    name = list(colours)[rng.integers(len(colours))]
    rgb = np.clip(np.asarray(colours[name], float) / 255.0 + rng.uniform(-0.08, 0.08, 3), 0.0, 1.0)
    return ObjectInstance(f"proc_{category}_{index}", category, "train", tuple(rgb.tolist()), name, params)  # type: ignore[arg-type]


def _too_close(a: ObjectInstance, unseen: list[ObjectInstance]) -> bool:
    for u in unseen:
        if u.category == a.category and u.color_name == a.color_name:
            if all(
                abs(float(a.params[k]) - float(u.params[k])) <= 0.15 * abs(float(u.params[k]))
                for k in RANGES[a.category]
            ):
                return True
    return False


@register_env("LangcompoSegmentationScenes-v1", max_episode_steps=1)
class SegmentationScenesEnv(SceneCameraMixin, BaseEnv):
    """A table with the objects of ``options['objects']`` ([(instance, x, y)]), rebuilt every reset."""

    TASK = "ball_in_box"  # only its camera is used
    SUPPORTED_ROBOTS = ["panda"]

    def __init__(self, *args: Any, camera: CameraSpec | None = None, **kwargs: Any) -> None:
        self._init_spec(camera)
        self.objects: list[tuple[ObjectInstance, float, float]] = []
        kwargs.setdefault("reconfiguration_freq", 1)
        super().__init__(*args, robot_uids="panda", **kwargs)

    def _load_agent(self, options: dict) -> None:
        super()._load_agent(options, sapien.Pose(p=list(ROBOT_BASE)))

    def _load_scene(self, options: dict) -> None:
        self.table_scene = TableSceneBuilder(self, robot_init_qpos_noise=0.0)
        self.table_scene.build()
        self.objects = list(options.get("objects", []))
        self.slot_actors = [
            build_instance(self.scene, inst, f"obj_{k}", (x, y, self._z(inst)))
            for k, (inst, x, y) in enumerate(self.objects)
        ]

    @staticmethod
    def _z(inst: ObjectInstance) -> float:
        key = PICKABLE_Z.get(inst.category)
        return float(inst.params[key]) + 1e-4 if key else 1e-4

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict) -> None:
        self.table_scene.initialize(env_idx)
        for actor, (inst, x, y) in zip(self.slot_actors, self.objects):
            yaw = float(options.get("yaw", 0.0))
            actor.set_pose(
                Pose.create_from_pq(
                    torch.tensor([[x, y, self._z(inst)]]),
                    torch.tensor([[math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]]),
                )
            )

    def evaluate(self) -> dict:
        return {}

    def _get_obs_extra(self, info: dict) -> dict:
        return {}

    def compute_dense_reward(self, obs: Any, action: Any, info: dict) -> torch.Tensor:
        return torch.zeros(1)

    def compute_normalized_dense_reward(self, obs: Any, action: Any, info: dict) -> torch.Tensor:
        return torch.zeros(1)


def _place(
    instances: list[ObjectInstance], rng: np.random.Generator, x_range=(-0.15, 0.10), y_range=(-0.21, 0.21)
) -> list[tuple[ObjectInstance, float, float]]:
    placed: list[tuple[ObjectInstance, float, float]] = []
    for inst in instances:
        for _ in range(100):
            x, y = float(rng.uniform(*x_range)), float(rng.uniform(*y_range))
            if all(math.hypot(x - px, y - py) > inst.footprint + o.footprint + 0.01 for o, px, py in placed):
                placed.append((inst, x, y))
                break
    return placed


def render_scene(env, objects: list[tuple[ObjectInstance, float, float]], seed: int):
    """Build and render one scene; returns a ``SegmentationSample``."""
    env.reset(seed=seed, options={"objects": objects, "reconfigure": True})
    return _capture_labelled(env, list(range(len(objects))))


def _capture_labelled(env, visible: list[int]):
    """Render the scene camera and label the pool objects listed in ``visible``."""
    from langcompo.segment.base import SegmentationSample

    rgb, seg = capture_scene(env)
    base = env.unwrapped
    ids = [int(base.slot_actors[k].per_scene_id[0]) for k in visible]
    masks = np.stack([seg == i for i in ids]) if ids else np.zeros((0, *seg.shape), bool)
    keep = [j for j in range(len(ids)) if masks[j].any()]  # fully occluded objects are not labelled
    objs = [base.objects[visible[j]][0] for j in keep]
    return SegmentationSample(
        image=rgb,
        masks=masks[keep],
        categories=[o.category for o in objs],
        colours=[o.color_name for o in objs],
        instances=[o.id for o in objs],
    )


def training_scenes(
    n: int,
    seed: int,
    colours: dict[str, tuple[int, int, int]],
    instances_file: str | None = None,
    start: int = 0,
) -> Iterator[Any]:
    """Yield labelled renders of random procedural scenes ``start..n-1`` (2-5 objects each).

    Scene k is the same whatever ``start`` is (the random draws of skipped scenes are replayed
    without rendering), so an interrupted cache resumes exactly.
    """
    from langcompo.sim.runtime import make_env

    rng = np.random.default_rng(seed)
    unseen = [i for i in load_instances(instances_file).instances.values() if i.split == "unseen"]
    categories = list(RANGES)
    env = make_env("LangcompoSegmentationScenes-v1")
    built = False
    try:
        for k in range(n):
            if k % POOL_EVERY == 0:
                pool = []
                for j in range(POOL_SIZE):
                    while True:
                        inst = procedural_instance(
                            categories[j % len(categories)], colours, rng, k * POOL_SIZE + j
                        )
                        if not _too_close(inst, unseen):
                            break
                    pool.append((inst, *PARKED))
                built = False
            chosen = sorted(
                rng.choice(POOL_SIZE, size=int(rng.integers(2, 6)), replace=False).tolist(),
                key=lambda j: -pool[j][0].footprint,
            )
            placed = _place([pool[j][0] for j in chosen], rng)  # large and flat objects first
            if k < start:
                continue
            if not built:
                env.reset(seed=seed * 1_000_003 + k, options={"objects": pool, "reconfigure": True})
                built = True
            visible = chosen[: len(placed)]
            base = env.unwrapped
            for j, actor in enumerate(base.slot_actors):
                inst = pool[j][0]
                x, y = PARKED if j not in visible else placed[visible.index(j)][1:]
                park = 0.0 if j in visible else 0.3 * j  # parked objects are spread out of view
                actor.set_pose(Pose.create_from_pq(torch.tensor([[x + park, y, base._z(inst)]])))
            yield _capture_labelled(env, visible)
    finally:
        env.close()


def task_scenes(
    task: str, n: int, split: str, seed: int, instances_file: str | None = None, start: int = 0
) -> Iterator[Any]:
    """Yield labelled renders of a task's own layouts (slots and distractors) from ``split``."""
    from langcompo.sim.layout import sample_layouts
    from langcompo.sim.runtime import make_env
    from langcompo.sim.spec import load_task

    spec = load_task(task)
    inst = load_instances(instances_file or spec.instances_path())
    env = make_env("LangcompoSegmentationScenes-v1")
    try:
        for k, layout in enumerate(sample_layouts(spec, inst, n, split, seed)):
            if k < start:
                continue
            objects = [(inst[p.instance], p.x, p.y) for p in [*layout.slots, *layout.distractors]]
            yield render_scene(env, objects, seed * 1_000_003 + k)
    finally:
        env.close()


def cache_scenes(path, scenes: Callable[[int], Iterator[Any]], n: int) -> list[Any]:
    """Render ``n`` scenes (``scenes(start)`` yields scene ``start`` onwards) into an HDF5 cache at
    ``path``, resuming a partial one, and return them all.

    Layout: ``images`` uint8 [n, H, W, 3]; ``labels`` int16 [n, H, W] (object index + 1, 0 for
    none); attribute ``objects`` JSON, per scene a list of [category, colour, instance].
    """
    import json
    from pathlib import Path

    import h5py

    from langcompo.progress import progress_bar
    from langcompo.segment.base import SegmentationSample

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(path, "a") as f:
        done = int(f.attrs.get("done", 0))
        meta = json.loads(f.attrs.get("objects", "[]"))[:done]
        with progress_bar(f"render {path.name}", n) as advance:
            advance(done)
            # A complete cache never starts the renderer: a generator's first scene builds the env.
            for k, sample in enumerate(scenes(done) if done < n else (), start=done):
                if k >= n:
                    break
                if "images" not in f:
                    h, w = sample.image.shape[:2]
                    f.create_dataset(
                        "images", (n, h, w, 3), np.uint8, chunks=(1, h, w, 3), compression="gzip"
                    )
                    f.create_dataset("labels", (n, h, w), np.int16, chunks=(1, h, w), compression="gzip")
                label = np.zeros(sample.image.shape[:2], np.int16)
                for j, m in enumerate(sample.masks):
                    label[m] = j + 1
                f["images"][k] = sample.image
                f["labels"][k] = label
                meta.append(
                    [[c, col, i] for c, col, i in zip(sample.categories, sample.colours, sample.instances)]
                )
                # rewriting a large attribute grows the file
                if (k + 1) % CHECKPOINT_EVERY == 0 or k + 1 == n:
                    f.attrs["objects"] = json.dumps(meta)
                    f.attrs["done"] = k + 1
                    f.flush()
                advance()
        images, labels = f["images"][:n], f["labels"][:n]
    out = []
    for k in range(n):
        objs = meta[k]
        masks = (
            np.stack([labels[k] == j + 1 for j in range(len(objs))])
            if objs
            else np.zeros((0, *labels.shape[1:]), bool)
        )
        out.append(
            SegmentationSample(
                images[k], masks, [o[0] for o in objs], [o[1] for o in objs], [o[2] for o in objs]
            )
        )
    return out


# Variants of a task's training instances for the segmenter's task renders: each numeric shape
# parameter scaled within VARIANT_SCALE; half the variants keep the colour name with the shade
# scaled within VARIANT_SHADE, the other half take another vocabulary colour. A variant within 15% of
# an unseen instance's shape with its colour name is redrawn, as the procedural scenes' are.
VARIANT_SCALE = (0.85, 1.15)
VARIANT_SHADE = (0.6, 1.25)
FIXED_SHAPE = {"cabinet"}  # the drawer's articulation is built from its exact sizes


def _similar(a: ObjectInstance, unseen: list[ObjectInstance]) -> bool:
    """Whether ``a`` comes within 15% of an unseen instance's every shape parameter, colour name alike."""
    from langcompo.sim.objects import SHAPE_PARAMS

    for u in unseen:
        if u.category != a.category or u.color_name != a.color_name:
            continue
        keys = [k for k in SHAPE_PARAMS[a.category] if isinstance(u.params.get(k), (int, float))
                and not isinstance(u.params.get(k), bool)]
        if all(abs(float(a.params[k]) - float(u.params[k])) <= 0.15 * abs(float(u.params[k])) for k in keys):
            return True
    return False


def instance_variants(
    train: list[ObjectInstance], unseen: list[ObjectInstance], colours: dict[str, tuple[int, int, int]],
    per_instance: int, rng: np.random.Generator,
) -> list[ObjectInstance]:
    """``per_instance`` procedural variants of each training instance (sizes and colours varied), all
    in the train split; the originals come first."""
    from langcompo.sim.objects import SHAPE_PARAMS

    out = list(train)
    for inst in train:
        for j in range(per_instance):
            for _ in range(50):
                params = dict(inst.params)
                if inst.category not in FIXED_SHAPE and "mesh" not in params:
                    for key in SHAPE_PARAMS[inst.category]:
                        if isinstance(params[key], (int, float)) and not isinstance(params[key], bool):
                            params[key] = float(params[key]) * float(rng.uniform(*VARIANT_SCALE))
                if j % 2 == 0:
                    name = inst.color_name
                    rgb = np.asarray(inst.color, float) * rng.uniform(*VARIANT_SHADE)
                else:
                    name = list(colours)[int(rng.integers(len(colours)))]
                    rgb = np.asarray(colours[name], float) / 255.0
                rgb = np.clip(rgb + rng.uniform(-0.06, 0.06, 3), 0.0, 1.0)
                variant = ObjectInstance(f"{inst.id}_v{j}", inst.category, "train",
                                         tuple(float(c) for c in rgb), name, params)  # type: ignore[arg-type]
                if not _similar(variant, unseen):
                    out.append(variant)
                    break
    return out


def write_instances(path, instances: list[ObjectInstance]) -> None:
    """Write ``instances`` as an instance YAML file (the layout of ``tasks/instances.yaml``), atomically."""
    import yaml

    from langcompo.io import atomic_path

    entries = [{"id": i.id, "category": i.category, "split": i.split, "color": [round(c, 4) for c in i.color],
                "color_name": i.color_name, **i.params} for i in instances]
    with atomic_path(path) as tmp:
        tmp.write_text(yaml.safe_dump({"instances": entries}, sort_keys=False))


def nearest_colour(image: np.ndarray, mask: np.ndarray, colours: dict[str, tuple[int, int, int]]) -> str:
    """The vocabulary colour nearest to the median RGB of ``mask``'s pixels (an object whose env draws
    its own colour, as ManiSkill's stock tasks do)."""
    rgb = np.median(image[mask].reshape(-1, 3).astype(float), axis=0)
    names = list(colours)
    return names[int(np.argmin([np.linalg.norm(rgb - np.asarray(colours[n], float)) for n in names]))]


def slot_category(slot: Any, instance: ObjectInstance, vocab: Any) -> str:
    """The segmentation category a slot's object is labelled with: what the slot's own prompt names
    when the vocabulary reads it and the slot takes one category (box_in_drawer's carton is a "box",
    PickCube's goal marker a "green sphere", a ball), else the instance's category."""
    parsed = vocab.parse(slot.prompt)
    if parsed is not None and len(slot.categories) == 1:
        return parsed.category
    return instance.category


def task_env_scenes(
    spec: Any, n: int, split: str, seed: int, vocab: Any, instances_file: str | None = None,
    start: int = 0,
) -> Iterator[Any]:
    """Yield labelled renders of a task's own env and scene camera: ``n`` layouts of ``split``
    (uniform positions), each object labelled by its actor's pixels.

    Slot objects take :func:`slot_category` and their prompt's colour word, else their instance's
    colour name (for envs that draw their own objects, the vocabulary colour nearest the pixels);
    distractors take their instance's category and colour. Scene k is the same whatever ``start`` is.
    """
    from langcompo.segment.base import SegmentationSample
    from langcompo.sim.layout import sample_layouts
    from langcompo.sim.runtime import make_task_env

    inst = load_instances(instances_file or spec.instances_path())
    layouts = sample_layouts(spec, inst, n, split, seed, uniform=True)
    if start >= n:
        return
    env = make_task_env(spec, split, instances_file)
    try:
        for k, layout in enumerate(layouts):
            if k < start:
                continue
            env.reset(seed=seed * 1_000_003 + k, options={"layout": layout, "reconfigure": True})
            rgb, seg = capture_scene(env)
            base = env.unwrapped
            listed = base.objects() if hasattr(base, "objects") else None
            actors = [a for _, a in listed] if listed is not None else list(base.slot_actors)
            objs = [i for i, _ in listed] if listed is not None else [inst[p.instance] for p in layout.slots]
            masks, cats, cols, ids = [], [], [], []
            for j, (obj, actor) in enumerate(zip(objs, actors)):
                mask = seg == int(actor.per_scene_id[0])
                if not mask.any():  # fully occluded or out of view: not labelled
                    continue
                if j < len(spec.slots):
                    slot = spec.slots[j]
                    parsed = vocab.parse(slot.prompt)
                    colour = parsed.colour if parsed is not None else None
                    if colour is None and listed is None:
                        colour = nearest_colour(rgb, mask, vocab.colours)
                    colour = colour or obj.color_name
                    category = slot_category(slot, obj, vocab)
                else:
                    colour, category = obj.color_name, obj.category
                masks.append(mask)
                cats.append(category)
                cols.append(colour)
                ids.append(obj.id)
            yield SegmentationSample(
                image=rgb, masks=np.stack(masks) if masks else np.zeros((0, *seg.shape), bool),
                categories=cats, colours=cols, instances=ids)
    finally:
        env.close()
