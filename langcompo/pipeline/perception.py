"""Perception: images (and their prompts) turned into the scene model's inputs.

``segmenter`` perception (the language-conditioned setting of the paper's tasks 2-3): prompts ->
masks -> colorized image, which makes unseen instances of a category look like the demonstrated
ones. ``rgb``: raw images with the dataset's coarse rectangle masks (the paper's simulation
setting). The 3-D path's inputs are occupancy grids and slot boxes of the demonstrations' scans.
A task with several scene cameras is perceived view by view, with the same prompts: each view's
image gets its own masks (:attr:`SceneInputs.views`, :attr:`Observation.views`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from langcompo.data.dataset import Dataset, dataset_instances
from langcompo.errors import LangcompoError
from langcompo.pipeline.config import PipelineConfig
from langcompo.scene.data import mask_features
from langcompo.segment.base import PromptNotFoundError, Segmenter
from langcompo.segment.colorize import colorize, slot_colors
from langcompo.segment.instances import one_per_prompt
from langcompo.sim.masks import coarse_mask
from langcompo.sim.objects import load_instances
from langcompo.sim.spec import TaskSpec
from langcompo.types import Demo, SceneInputs, View

if TYPE_CHECKING:
    from langcompo.scene.volume import VolumeInputs
    from langcompo.sim.scan import Scan

Resolver = Callable[[str], list[int]]  # prompt -> actor ids in a segmentation image


@dataclass
class Perceived:
    """What the scene model sees of one image: colorized (or RGB) float image and slot masks."""

    image: np.ndarray  # float32 [H, W, 3] in [0, 1]
    masks: np.ndarray  # bool [N, H, W], the masks the segmenter found (or coarse ones)
    colorized: np.ndarray  # uint8 [H, W, 3]


@dataclass
class ViewImage:
    """A further view of a scene to generate from: image uint8 [H, W, 3]; its segmenter (None: view
    0's, e.g. the embedded one; the oracle's is per view); coarse bool [N, H, W] (rgb perception)."""

    image: np.ndarray
    segmenter: Segmenter | None = None
    coarse: np.ndarray | None = None


def perceive(
    image: np.ndarray,
    prompts: list[str],
    perception: str,
    segmenter: Segmenter | None = None,
    coarse: np.ndarray | None = None,
) -> Perceived:
    """Turn an RGB image into the scene model's input.

    ``segmenter``: one mask per prompt, one object each (:func:`one_per_prompt`), colorized with the
    slot colours (a prompt that matches nothing is a one-line error naming it). ``rgb``: the image
    itself with the ``coarse`` masks.
    """
    if perception == "rgb":
        if coarse is None:
            raise LangcompoError("the rgb perception needs coarse masks (from a dataset)")
        return Perceived(image.astype(np.float32) / 255.0, coarse, image)
    result = one_per_prompt(segmenter).segment(image, prompts).require_found(prompts)
    col = colorize(image, result.masks, slot_colors(len(prompts)))
    return Perceived(col.astype(np.float32) / 255.0, result.masks, col)


def segmented_scan(scan: Scan, prompts: list[str], segmenter: Segmenter, spec: TaskSpec) -> Scan:
    """``scan`` with its slot boxes from ``segmenter``'s masks of the prompts in its views' colour
    images (:attr:`~langcompo.sim.scan.Scan.views`: the scan cameras and the task's scene camera;
    :func:`~langcompo.sim.scan.segmented_slot_boxes`) instead of the simulator's labels.

    Each view is segmented one object per prompt; a prompt found in some views and not others takes
    the views it is found in, and where the scene camera finds it the others' masks must agree with
    its mask. A prompt found in no view, or a scan without its camera images (one
    read from a dataset or a file), is a one-line error.
    """
    from langcompo.sim.scan import scene_view, segmented_slot_boxes

    if not scan.views or any(v.rgb is None for v in scan.views):
        raise LangcompoError("segmenting a scan needs its cameras' colour images (a live scene's scan); "
                             "this one has only depth")
    results = [one_per_prompt(segmenter).segment(v.rgb, prompts) for v in scan.views]
    found = np.stack([r.found for r in results]).any(axis=0)  # [N]
    if not found.all():
        missing = ", ".join(repr(p) for p, ok in zip(prompts, found) if not ok)
        raise PromptNotFoundError(f"no object found for prompt {missing} in any of the scan's camera images")
    # the scene camera is the view the segmenter's extension trained on: the others must agree with it
    boxes = segmented_slot_boxes(scan.views, [r.masks for r in results], spec.scan,
                                 scene_view(scan.views, spec.scan))
    return replace(scan, slot_boxes=boxes, views=scan.views)


def slot_prompts(spec: TaskSpec, categories: list[str]) -> list[str]:
    """The default prompt of each slot for a scene whose slot objects have ``categories``.

    A slot of one category uses the spec's prompt ("ball"); a slot that admits several (the
    pick_to_bowl target: cube, ball or cylinder) is named by its object's category, as the paper's
    multi-object task names the target in the prompt.
    """
    return [slot.prompt if len(slot.categories) == 1 else cat for slot, cat in zip(spec.slots, categories)]


def demo_prompts(spec: TaskSpec, dataset: Dataset) -> list[list[str]]:
    """Each demonstration's slot prompts (a multi-category slot is named by its object).

    The instances are the ones the dataset was recorded with (a user's own file included), else the task's.
    """
    instances = dataset_instances(dataset) or load_instances(spec.instances_path())
    return [slot_prompts(spec, [instances[i].category for i in d.instances]) for d in dataset.demos]


def slot_resolver(prompts: list[str], ids: np.ndarray) -> Resolver:
    """prompt i -> slot i's actor id ``ids[i]``; any other prompt names nothing."""
    lookup = dict(zip(prompts, np.asarray(ids).tolist()))
    return lambda p: [lookup[p]] if p in lookup else []


def demo_oracle(demo: Demo, prompts: list[str], view: int = 0) -> Segmenter:
    """An oracle segmenter over a demonstration's ground truth in ``view``: prompt i names slot i's
    actor."""
    from langcompo.segment import build_segmenter

    ids = dict(zip(prompts, demo.slot_ids.tolist()))
    return build_segmenter("oracle", segmentation=demo.view(view).segmentation, resolve=lambda p: [ids[p]])


def oracle_resolver(env: Any) -> Resolver:
    """prompt -> actor ids of the env's visible objects that the prompt names.

    An instance's own name ("tennis ball" for ``tennis_ball``) names just it; otherwise the prompt
    is parsed with the segmentation vocabulary into a category and an optional colour; a prompt the
    vocabulary does not know that is a slot's own prompt in the task spec ("grey wall", "platform")
    names that slot's object. ``env`` is one of the task envs that list their objects (``objects()``).
    """
    from langcompo.segment.vocabulary import load_vocabulary

    vocab = load_vocabulary()
    base = env.unwrapped
    objects = base.objects()
    by_slot_prompt = {" ".join(s.prompt.lower().split()): int(a.per_scene_id[0])
                      for s, a in zip(base.task_spec.slots, base.slot_actors)}

    def resolve(prompt: str) -> list[int]:
        text = " ".join(prompt.lower().split())
        exact = [int(a.per_scene_id[0]) for inst, a in objects if inst.id.replace("_", " ") == text]
        if exact:
            return exact
        parsed = vocab.parse(prompt)
        if parsed is None:
            return [by_slot_prompt[text]] if text in by_slot_prompt else []
        return [int(a.per_scene_id[0]) for inst, a in objects if parsed.matches(inst.category,
                                                                                inst.color_name)]

    return resolve


def observable_demos(dataset: Dataset) -> tuple[Dataset, list[int]]:
    """The demonstrations whose images (every view) show every slot object, and the seeds of those
    that do not.

    An object outside the camera's view (PickCube's goal drawn high and far) leaves nothing for any
    perception to find: such a demonstration cannot teach the image-to-motion mapping.
    """
    keep = [k for k, d in enumerate(dataset.demos)
            if all(d.true_masks(v).any(axis=(1, 2)).all() for v in range(d.num_views))]
    if len(keep) < 2:
        raise LangcompoError(
            f"only {len(keep)} of {len(dataset)} demonstrations show every slot object; at least 2 are needed"
        )
    hidden = [int(d.seed) for k, d in enumerate(dataset.demos) if k not in keep]
    if not hidden:
        return dataset, []
    return dataset.select(keep), hidden


def scene_inputs(
    dataset: Dataset, spec: TaskSpec, config: PipelineConfig, prompts: list[list[str]] | None = None
) -> tuple[SceneInputs, list[Perceived]]:
    """The scene model's training inputs from a dataset's demonstration images (every view), and what
    was perceived of view 0 (the scene figure shows it)."""
    from langcompo.segment import build_segmenter

    per_demo = prompts or demo_prompts(spec, dataset)
    segmenting = config.perception == "segmenter"
    seg = build_segmenter(config.segmenter) if segmenting and config.segmenter != "oracle" else None
    views: list[SceneInputs] = []
    for v in range(dataset.num_views):
        perceived = []
        for k, (demo, ps) in enumerate(zip(dataset.demos, per_demo)):
            s = demo_oracle(demo, ps, v) if config.segmenter == "oracle" and segmenting else seg
            view = demo.view(v)
            try:
                perceived.append(perceive(view.image, ps, config.perception, s, view.coarse_masks))
            except PromptNotFoundError as exc:  # the segmenter does not know the task's objects
                raise PromptNotFoundError(
                    f"demonstration {k}{f', view {v}' if v else ''}: {exc} (segment the demonstrations "
                    f"with --segmenter oracle, or teach the segmenter the task first: langcompo segmenter "
                    f"extend --task {spec.name})") from None
        masks = np.stack([training_masks(p.masks) for p in perceived])
        features = None  # [K, N, F] of the perceived masks, not the coarse ones
        if config.scene_model.feature_dim:
            features = np.stack([mask_features(p.masks, config.scene_model) for p in perceived])
        views.append(SceneInputs(np.stack([p.image for p in perceived]), masks, features))
        if v == 0:
            shown = perceived
    return replace(views[0], views=tuple(views[1:])), shown


def training_masks(masks: np.ndarray) -> np.ndarray:
    """Perceived masks bool [N, H, W] -> the coarse masks [N, H, W] the scene model trains with (and an
    anchored one takes its anchors from, at inference too)."""
    return np.stack([coarse_mask(m) for m in masks])


def volume_inputs(dataset: Dataset) -> VolumeInputs:
    """The 3-D scene model's inputs: each demo's occupancy (distance < epsilon) and slot box masks."""
    from langcompo.scene.volume import VolumeInputs

    if not dataset.scans or any(s is None for s in dataset.scans):
        raise LangcompoError("the dataset has no 3-D scans (collect it with a task that has a scan spec)")
    if any(np.isnan(s.slot_boxes).any() for s in dataset.scans):
        raise LangcompoError("a demonstration's scan misses a slot object: every slot must be seen in every "
                             "scan")
    return VolumeInputs(np.stack([s.occupancy() for s in dataset.scans]),
                        np.stack([s.box_masks() for s in dataset.scans]))


@dataclass
class Observation:
    """One scene as a method sees it.

    image uint8 [H, W, 3]; segmentation int32 [H, W] (ground truth, for the oracle); prompts, one
    per slot; resolve: prompt -> actor ids in ``segmentation``; coarse: bool [N, H, W] rectangle
    masks of the slots (the rgb perception's); capture_scan: takes the 3-D scan of the scene (a
    :class:`~langcompo.sim.scan.Scan`) when a 3-D method asks for it; views: the task's further
    scene cameras (views 1 .. V-1; actor ids are the scene's, so ``resolve`` serves them too).
    """

    image: np.ndarray
    segmentation: np.ndarray
    prompts: list[str]
    resolve: Resolver
    coarse: np.ndarray | None = None
    capture_scan: Callable[[], Any] | None = None
    views: list[View] = field(default_factory=list)

    @classmethod
    def of_demo(cls, demo: Demo, prompts: list[str], scan: Any = None) -> Observation:
        """A demonstration's first frame (every view), its prompts resolved to the demonstrated slot
        actors; ``scan``: its 3-D scan, where the dataset holds one."""
        return cls(demo.image, demo.segmentation, prompts, slot_resolver(prompts, demo.slot_ids),
                   capture_scan=None if scan is None else (lambda: scan), views=list(demo.views))

    @property
    def num_views(self) -> int:
        return 1 + len(self.views)

    @property
    def images(self) -> list[np.ndarray]:
        """Every view's image, view 0 first."""
        return [self.image, *(v.image for v in self.views)]

    def view(self, v: int) -> Observation:
        """The observation of view ``v`` alone (view 0: this one without its views)."""
        if v == 0:
            return replace(self, views=[])
        view = self.views[v - 1]
        return replace(self, image=view.image, segmentation=view.segmentation, coarse=view.coarse_masks,
                       views=[])

    def scan(self) -> Any:
        """The scene's 3-D scan; a one-line error where the observation has none (an image)."""
        if self.capture_scan is None:
            raise LangcompoError("this observation has no 3-D scan (a 3-D model needs a scanned scene)")
        return self.capture_scan()


def load_image(path: str | Path, size: tuple[int, int]) -> tuple[np.ndarray, str | None]:
    """uint8 RGB [H, W, 3] from an image file, resized to ``size`` (H, W) if needed.

    Returns the image and a warning when it was resized. An unreadable file or an image that is not
    RGB (grayscale, two channels) is a one-line :class:`LangcompoError`; an alpha channel is dropped.
    """
    import cv2

    path = Path(path)
    if not path.is_file():
        raise LangcompoError(f"no image at {path}")
    data = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if data is None:
        raise LangcompoError(f"cannot read an image from {path}")
    if data.ndim != 3 or data.shape[2] not in (3, 4):
        channels = 1 if data.ndim == 2 else data.shape[2]
        raise LangcompoError(f"{path} is not an RGB image ({channels} channel{'s' if channels != 1 else ''})")
    if data.dtype != np.uint8:
        data = (data.astype(np.float64) / np.iinfo(data.dtype).max * 255).round().astype(np.uint8)
    rgb = np.ascontiguousarray(data[..., 2::-1])
    warning = None
    if rgb.shape[:2] != tuple(size):
        warning = (f"{path} is {rgb.shape[1]}x{rgb.shape[0]}, the model's camera is {size[1]}x{size[0]}: "
                   "resized")
        rgb = cv2.resize(rgb, (size[1], size[0]), interpolation=cv2.INTER_AREA)
    return rgb, warning


def load_scan_file(path: str | Path, spec: TaskSpec) -> Scan:
    """A :class:`~langcompo.sim.scan.Scan` on the task's grid from a fused point cloud file.

    ``.npz`` with ``points`` [P, 3] (world frame, metres), or ``.ply`` (its vertices). The signed
    distance is rebuilt from the points with the task's scan cameras (:func:`scan_from_points`).
    An ``.npz`` may also hold ``boxes`` [N, 2, 3]: each slot's coarse 3-D box, its (min, max)
    corners in metres, in slot order; an anchored model needs them (its anchors are their centres).
    """
    from langcompo.sim.scan import scan_from_points

    path = Path(path)
    if not path.is_file():
        raise LangcompoError(f"no scan at {path}")
    if spec.scan is None:
        raise LangcompoError(f"task {spec.name} has no scan spec: it is generated from images")
    if path.suffix.lower() == ".npz":
        with np.load(path) as data:
            if "points" not in data:
                raise LangcompoError(f"{path} holds no 'points' array (expected a fused point cloud [P, 3])")
            points = np.asarray(data["points"], np.float32)
            boxes = np.asarray(data["boxes"], np.float32) if "boxes" in data else None
    elif path.suffix.lower() == ".ply":
        import trimesh

        try:
            points = np.asarray(trimesh.load(path, process=False).vertices, np.float32)
        except Exception as exc:  # trimesh raises many kinds on a broken file
            raise LangcompoError(f"cannot read a point cloud from {path}: {exc}") from exc
        boxes = None
    else:
        raise LangcompoError(f"{path}: a scan is a .npz (with 'points') or a .ply point cloud")
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise LangcompoError(f"{path}: points must be [P, 3], got {list(points.shape)}")
    n = len(spec.slots)
    if boxes is not None and (boxes.shape != (n, 2, 3) or not np.isfinite(boxes).all()
                              or (boxes[:, 0] > boxes[:, 1]).any()):
        raise LangcompoError(f"{path}: boxes must be [{n}, 2, 3], each slot's (min, max) corners, got "
                             f"{list(boxes.shape)}")
    try:
        scan = scan_from_points(points, spec.scan)
    except ValueError as exc:
        raise LangcompoError(f"{path}: {exc}") from exc
    return scan if boxes is None else replace(scan, slot_boxes=boxes)
