"""The objects that cross stage boundaries: plain dataclasses of numpy arrays.

torch stays inside a stage; these are what ``sim/``, ``segment/``, ``scene/``, ``motion/`` and
``pipeline.py`` hand each other. Shapes: K demonstrations, N object slots (in task-spec order),
H x W images, T time steps, L relabeled candidates, d_z latent size, D = 7 trajectory dims.
Beside them, the few measurements of these arrays that every stage and the evaluation share:
:func:`gripper_edges`, :func:`first_closed_step`, :func:`mask_iou`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

GRIPPER_OPEN = 1.0
GRIPPER_CLOSED = -1.0


def gripper_edges(gripper: np.ndarray, threshold: float = 0.0) -> np.ndarray:
    """int [E]: the steps i where a gripper channel [T] crosses ``threshold`` between i-1 and i.

    A falling edge (open -> closed) or a rising edge (closed -> open). The one definition the
    executor and the motion model both cut trajectories with (the paper's Sec. V-B protocol).
    """
    state = np.asarray(gripper) > threshold  # [T], True = open
    return np.flatnonzero(state[1:] != state[:-1]) + 1


def first_closed_step(gripper: np.ndarray, threshold: float = 0.0) -> int | None:
    """The first step at which a gripper channel [T] is closed (at or below ``threshold``), or None.

    Where a demonstrated or generated trajectory grasps: step 0 if it starts closed, else its first
    :func:`gripper_edges` edge (from open, necessarily a closing one); None when it never closes.
    """
    gripper = np.asarray(gripper)  # [T]
    if gripper.size == 0:
        return None
    if not gripper[0] > threshold:
        return 0
    edges = gripper_edges(gripper, threshold)
    return int(edges[0]) if edges.size else None


def mask_iou(pred: np.ndarray, truth: np.ndarray) -> float:
    """Intersection over union of two bool masks of one shape (images [H, W], volumes [X, Y, Z]).

    1 when both are empty (nothing to find, nothing found). The one IoU the segmenter's evaluation,
    the scene model's training and search checks and ``langcompo diagnose`` report, so their
    numbers compare.
    """
    pred, truth = np.asarray(pred, dtype=bool), np.asarray(truth, dtype=bool)
    if pred.shape != truth.shape:
        raise ValueError(f"mask_iou of masks of different shapes: {pred.shape} and {truth.shape}")
    union = np.logical_or(pred, truth).sum()
    return 1.0 if union == 0 else float(np.logical_and(pred, truth).sum() / union)


@dataclass
class View:
    """One scene camera's picture of a scene: what view ``v`` of a multi-view task shows.

    image: uint8 [H, W, 3] (robot hidden); segmentation: int32 [H, W], ManiSkill per-actor ids;
    coarse_masks: bool [N, H, W], the slots' rectangles in this view.
    """

    image: np.ndarray
    segmentation: np.ndarray
    coarse_masks: np.ndarray


@dataclass
class Demo:
    """One time-aligned demonstration.

    image: uint8 [H, W, 3], the scene camera before the robot moves (robot hidden).
    segmentation: int32 [H, W], ManiSkill per-actor ids; ``slot_ids`` gives each slot's id.
    coarse_masks: bool [N, H, W], one or two rectangles per object slot (as the paper annotates).
    tcp_pos: float [T, 3], world frame, metres. tcp_quat: float [T, 4] (w, x, y, z).
    gripper: float [T], +1 open, -1 closed. phases: int [P], the step where each phase starts.
    views: the task's further scene cameras (``TaskSpec.views``), views 1 .. V-1, each a
    :class:`View` of the same moment; image/segmentation/coarse_masks are view 0. Empty for a
    single-view task.
    """

    image: np.ndarray
    segmentation: np.ndarray
    coarse_masks: np.ndarray
    tcp_pos: np.ndarray
    tcp_quat: np.ndarray
    gripper: np.ndarray
    phases: np.ndarray
    seed: int
    instances: list[str]
    slot_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32))
    object_pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    views: list[View] = field(default_factory=list)

    @property
    def T(self) -> int:
        return int(self.tcp_pos.shape[0])

    @property
    def num_views(self) -> int:
        """Scene cameras this demonstration was recorded with: 1 + len(views)."""
        return 1 + len(self.views)

    def view(self, v: int) -> View:
        """View ``v`` (0: image, segmentation and coarse_masks; v >= 1: ``views[v - 1]``)."""
        if not 0 <= v < self.num_views:
            raise IndexError(f"view {v} of a demonstration with {self.num_views} view(s)")
        return View(self.image, self.segmentation, self.coarse_masks) if v == 0 else self.views[v - 1]

    def true_masks(self, view: int = 0) -> np.ndarray:
        """bool [N, H, W]: exact per-slot masks of ``view`` from its ground-truth segmentation."""
        return self.view(view).segmentation[None] == self.slot_ids[:, None, None]


@dataclass
class SceneInputs:
    """What the scene model learns from and searches with; it never sees where they came from.

    images: float32 [K, H, W, 3] in [0, 1] (RGB or colorized). masks: bool [K, N, H, W].
    features: optional float32 [K, N, F], each object's mask features, numbers of its perceived
    (fine) mask (:func:`langcompo.scene.data.mask_features`: its extent, its shape moments); an
    anchored scene model whose anchors hold them needs them, as the masks given here are coarse
    rectangles. views: the further scene cameras' inputs (views 1 .. V-1), each a SceneInputs of the
    same K scenes and N objects without views of its own; these arrays are view 0.
    """

    images: np.ndarray
    masks: np.ndarray
    features: np.ndarray | None = None
    views: tuple[SceneInputs, ...] = ()

    def __post_init__(self) -> None:
        if self.images.ndim != 4 or self.images.shape[-1] != 3:
            raise ValueError(f"images must be [K, H, W, 3], got {self.images.shape}")
        shape = self.images.shape
        if self.masks.ndim != 4 or self.masks.shape[0] != shape[0] or self.masks.shape[2:] != shape[1:3]:
            raise ValueError(f"masks must be [K, N, H, W] matching images {self.images.shape}, got "
                             f"{self.masks.shape}")
        if self.features is not None and (self.features.ndim != 3
                                          or self.features.shape[:2] != self.masks.shape[:2]):
            raise ValueError(f"features must be [K, N, F] with [K, N] = {list(self.masks.shape[:2])}, got "
                             f"{list(self.features.shape)}")
        for v, view in enumerate(self.views, start=1):
            if view.views or view.masks.shape[:2] != self.masks.shape[:2]:
                raise ValueError(f"view {v} must hold the same [K, N] = {list(self.masks.shape[:2])} scenes "
                                 f"and objects and no views of its own, got {list(view.masks.shape[:2])}")
            if (view.features is None) != (self.features is None):
                raise ValueError(f"view {v} must have mask features where view 0 has them")

    @property
    def num_objects(self) -> int:
        return int(self.masks.shape[1])

    @property
    def num_views(self) -> int:
        """Scene cameras: 1 + len(views)."""
        return 1 + len(self.views)

    def view(self, v: int) -> SceneInputs:
        """View ``v``'s inputs alone (view 0: these arrays without the views)."""
        return SceneInputs(self.images, self.masks, self.features) if v == 0 else self.views[v - 1]


@dataclass
class Latents:
    """Relabeled latents: float32 [K, L, N, d_z] candidates with reconstruction errors [K, L].

    They are the scene model's object states, what the motion model reads: for an anchored scene
    model (``SceneModelConfig.anchored``) each is [z_i, a_i], d_z + 2 numbers, z_i the scene latent
    and a_i the (x, y) box centre of the object's coarse mask in [-1, 1] image coordinates; with
    mask features [z_i, a_i, f_i], f_i the numbers of the object's perceived mask (its extent with
    ``anchor_extent``, log sqrt of its share of the image; then its four shape moments with
    ``anchor_shape``).
    """

    z: np.ndarray
    errors: np.ndarray


@dataclass
class Trajectory:
    """A generated trajectory distribution.

    t: float [T] in [0, 1]; mu, sigma: float [T, D] with D = 3 position + 3 tangent-space axis-angle
    + 1 gripper; gating: float [T, N], the temporal MoE weights w_i(t); quat0: float [4], the
    reference quaternion (w, x, y, z) whose tangent space holds the orientation.
    """

    t: np.ndarray
    mu: np.ndarray
    sigma: np.ndarray
    gating: np.ndarray
    quat0: np.ndarray
