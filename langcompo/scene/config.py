"""Configs of the scene model: architecture, the three training stages, and latent search.

Defaults are measured on the synthetic 2-D scenes on a 2-core CPU (``bench/scene.py``, BENCHMARKS.md
"Scene model"): width 64 x 3 layers suffices, 1500 background steps lift the PSNR ceiling, and the
search needs full-image, blurred-then-sharpened scoring.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, ClassVar

from langcompo.config import Config, check

OUTPUTS = ("rgb", "occupancy")
SHAPE_DIM = 4  # a mask's second-order (2) and fourth-order (2) angular moments


@dataclass
class SceneModelConfig(Config):
    """Architecture of the spatial MoE, Eq. (1)-(2).

    ``coord_dim`` 2 / ``out_channels`` 3 / ``output`` rgb is an RGB image model (MSE loss);
    3 / 1 / occupancy an occupancy-field model over xyz (BCE loss, :mod:`langcompo.scene.volume`).
    ``image_size`` (H, W) is the working resolution images and masks are resized to (area
    interpolation / any-pixel) for training and search; renders may use any size. A volume model
    works on its inputs' voxel grid and ignores it.

    ``anchored``: each expert works in a frame anchored at its object's coarse-mask box centre in
    the image (:mod:`langcompo.scene.model`), or at its coarse 3-D box's centre in a volume; the
    search then needs the objects' masks (a volume's: its slot boxes). The anchor of an anchored
    image model may also hold numbers of the object's perceived (fine) mask, its *mask features*
    (:func:`langcompo.scene.data.mask_features`), which the
    experts' frames do not use: they are for the motion model. ``anchor_extent``: the object's extent
    (log sqrt of the mask's share of the image, :func:`langcompo.scene.data.mask_extents`), which
    says how far along the camera ray the object is (PickCube's goal in the air). ``anchor_shape``:
    the mask's second- and fourth-order angular moments (:func:`langcompo.scene.data.mask_shapes`),
    which turn with the object in the image (a cube's yaw).

    ``num_views``: the scene cameras the model reconstructs (a task's ``camera`` and its ``views``).
    Each view has its own object experts and background, and every view's experts read the same
    object latent z_i: one latent per object per scene, which the search scores against every view
    (:mod:`langcompo.scene.model`). An anchored multi-view model anchors each view's expert at the
    object's box centre in that view.
    """

    ADDED: ClassVar[dict[str, Any]] = {"output": "rgb", "anchored": False, "anchor_extent": False,
                                       "anchor_shape": False, "num_views": 1}

    coord_dim: int = 2  # input coordinates: 2 (image x, y) or 3 (volume x, y, z)
    out_channels: int = 3  # output channels: 3 (RGB) or 1 (occupancy)
    latent_dim: int = 8  # d_z, numbers of each object's latent z_i
    object_width: int = 64  # hidden width of each object expert's field F_i
    object_depth: int = 3  # hidden layers of F_i
    object_frequencies: int = 6  # octaves of F_i's Fourier input encoding
    background_width: int = 64  # hidden width of the background field F_bg
    background_depth: int = 3  # hidden layers of F_bg
    background_frequencies: int = 7  # octaves of F_bg's Fourier input encoding
    deform_width: int = 64  # hidden width of each expert's FiLM deformation Delta_i(x | z_i)
    deform_depth: int = 2  # hidden layers of Delta_i
    deform_frequencies: int = 2  # octaves of Delta_i's Fourier input encoding
    background_logit: float = 0.0  # l_bg, the background's fixed mask logit in the composition
    latent_init_std: float = 0.1  # standard deviation of the latent table's random start
    image_size: tuple[int, int] = (64, 64)  # (H, W) working resolution, px; a volume model ignores it
    output: str = "rgb"  # "rgb" (MSE loss) or "occupancy" (BCE loss)
    anchored: bool = False  # each expert works in a frame at its object's coarse box centre
    anchor_extent: bool = False  # anchors also hold the object's mask extent (anchored image models)
    anchor_shape: bool = False  # anchors also hold the mask's angular shape moments (anchored image models)
    num_views: int = 1  # scene cameras reconstructed: the task's camera, then its views

    @property
    def feature_dim(self) -> int:
        """Numbers of an object's mask features in one view: the extent (1) and the shape moments (4)."""
        return int(self.anchor_extent) + SHAPE_DIM * int(self.anchor_shape)

    @property
    def anchor_dim(self) -> int:
        """Numbers of an object's anchor: per view the box centre's D, then per view the mask features
        (:func:`langcompo.scene.data.compose_anchors`); 0 unanchored."""
        return self.num_views * (self.coord_dim + self.feature_dim) if self.anchored else 0

    def state_parts(self) -> dict[str, list[int]]:
        """The indices of each named part of an object's state [state_dim]: ``latent`` z_i, then for an
        anchored model ``centre`` (the box centre, every view), ``extent`` and ``shape`` (the mask
        features, every view), in the order of :func:`langcompo.scene.data.compose_anchors`; the parts
        this model's states hold only."""
        d_z, d, views, f = self.latent_dim, self.coord_dim, self.num_views, self.feature_dim
        parts = {"latent": list(range(d_z))}
        if not self.anchored:
            return parts
        parts["centre"] = list(range(d_z, d_z + views * d))
        features = d_z + views * d  # where view 0's mask features start
        if self.anchor_extent:
            parts["extent"] = [features + v * f for v in range(views)]
        if self.anchor_shape:
            first = int(self.anchor_extent)
            parts["shape"] = [features + v * f + first + k for v in range(views) for k in range(SHAPE_DIM)]
        return parts

    @property
    def state_dim(self) -> int:
        """Numbers per object state: d_z, plus the anchor's for an anchored model."""
        return self.latent_dim + self.anchor_dim

    def validate(self) -> None:
        check(self.coord_dim >= 1, "coord_dim must be >= 1")
        check(self.num_views >= 1, "num_views must be >= 1")
        check(self.num_views == 1 or (self.coord_dim == 2 and self.output == "rgb"),
              "num_views > 1 needs an image model (coord_dim 2, output rgb): views are camera images")
        image = self.coord_dim == 2 and self.output == "rgb"
        check(not self.anchored or image or (self.coord_dim == 3 and self.output == "occupancy"),
              "anchored needs an image model (coord_dim 2, output rgb) or an occupancy model (coord_dim 3)")
        check(image or not (self.anchor_extent or self.anchor_shape),
              "anchor_extent and anchor_shape are image mask features: a volume's anchors are box centres")
        check(self.anchored or not self.anchor_extent,
              "anchor_extent needs anchored: the extent is part of an anchor")
        check(self.anchored or not self.anchor_shape,
              "anchor_shape needs anchored: the shape moments are part of an anchor")
        check(self.output in OUTPUTS, f"output must be one of {OUTPUTS}")
        check(self.output != "occupancy" or self.out_channels == 1, "an occupancy model has out_channels 1")
        check(self.out_channels >= 1, "out_channels must be >= 1")
        check(self.latent_dim >= 1, "latent_dim must be >= 1")
        for name in ("object", "background", "deform"):
            check(getattr(self, f"{name}_width") >= 1, f"{name}_width must be >= 1")
            check(getattr(self, f"{name}_depth") >= 1, f"{name}_depth must be >= 1")
            check(getattr(self, f"{name}_frequencies") >= 0, f"{name}_frequencies must be >= 0")
        check(self.latent_init_std > 0, "latent_init_std must be > 0")
        check(len(self.image_size) == 2 and min(self.image_size) >= 4, "image_size must be (H, W), both >= 4")


@dataclass
class StageConfig(Config):
    """One training stage: Adam with cosine decay from ``lr`` over ``steps``, ``batch_size`` points."""

    steps: int = 1000  # Adam steps of the stage
    lr: float = 2e-3  # initial learning rate, cosine-decayed over the steps
    batch_size: int = 4096  # sampled points per step

    def validate(self) -> None:
        check(self.steps >= 0, "steps must be >= 0")
        check(self.lr > 0, "lr must be > 0")
        check(self.batch_size >= 1, "batch_size must be >= 1")


@dataclass
class SceneTrainConfig(Config):
    """The paper's three stages (Sec. IV-B) and their sampling and regularisation.

    background: F_bg on pixels outside every mask. objects: each (F_i, l_i, Delta_i) against the
    background with box-importance sampling, a zoom curriculum and an offset warm-up. joint: the
    full composition, Eq. (1), all parts trained (the background at ``joint_background_lr_scale``).
    ``surface_fraction`` (volumes only): the share of the uniform points drawn near the inputs'
    occupied surfaces instead (the rest sample free space and interiors).
    """

    ADDED: ClassVar[dict[str, Any]] = {"surface_fraction": 0.0}

    # Stage 1: F_bg on the pixels outside every mask.
    background: StageConfig = field(default_factory=lambda: StageConfig(steps=1500, lr=2e-3, batch_size=4096))
    # Stage 2: each object expert composed with the frozen background.
    objects: StageConfig = field(default_factory=lambda: StageConfig(steps=900, lr=2e-3, batch_size=2048))
    # Stage 3: the full composition, Eq. (1), every part trained.
    joint: StageConfig = field(default_factory=lambda: StageConfig(steps=500, lr=1e-3, batch_size=4096))
    # Share of an object or joint stage batch drawn around an object's box; the rest is uniform.
    object_fraction: float = 0.5
    zoom_start: float = 1.25  # object stage: sampling window around an object at first, in box half-extents
    zoom_end: float = 3.0  # object stage: the window at the curriculum's end, in box half-extents
    zoom_fraction: float = 0.6  # fraction of the object stage's steps over which the window grows
    offset_warmup: float = 0.4  # fraction of the object stage's steps that pull the offsets to the box centre
    offset_weight: float = 1.0  # weight of that offset warm-up loss
    lipschitz_weight: float = 1e-9  # weight of the deformations' Lipschitz regulariser
    joint_background_lr_scale: float = 0.1  # joint stage: the background's learning rate over joint.lr
    checkpoint_every: int = 300  # steps between training checkpoints (a run resumes from the last)
    surface_fraction: float = 0.0  # volumes: share of the uniform points drawn near occupied surfaces

    def validate(self) -> None:
        check(0.0 <= self.object_fraction <= 1.0, "object_fraction must be in [0, 1]")
        check(0.0 <= self.surface_fraction <= 1.0, "surface_fraction must be in [0, 1]")
        check(0.0 < self.zoom_start <= self.zoom_end, "need 0 < zoom_start <= zoom_end")
        check(0.0 <= self.zoom_fraction <= 1.0, "zoom_fraction must be in [0, 1]")
        check(0.0 <= self.offset_warmup <= 1.0, "offset_warmup must be in [0, 1]")
        check(self.offset_weight >= 0 and self.lipschitz_weight >= 0, "loss weights must be >= 0")
        check(self.joint_background_lr_scale >= 0, "joint_background_lr_scale must be >= 0")
        check(self.checkpoint_every >= 1, "checkpoint_every must be >= 1")


@dataclass
class SearchConfig(Config):
    """Algorithm 1 and the corner-set growth of Sec. IV-C.

    num_samples P Dirichlet(``concentration``) weight vectors are scored on a ``score_stride``-
    subsampled, ``blur_sigma``-blurred full image; the best ``preselect`` L' are refined for
    ``refine_steps`` Adam steps on their latents while the blur anneals to 0; the
    final errors (MSE on the sharp full image) keep candidates with E < ``threshold`` * E_min, at
    most ``max_candidates`` L. A training instance counts as reconstructed by a corner set when the
    search's PSNR is within ``corner_tolerance_db`` of its trained latent's; sets start at
    ``min_corners`` (two only span a line; the prototype needed three or more for 2-D positions).

    The defaults (P=64, L'=2, 20 steps at lr 0.02, blur 3 px) against their neighbours on held-out
    synthetic scenes: ``bench/scene.py``, BENCHMARKS.md "Scene model" (P=128, L'=4 doubles the time
    for no gain; fewer steps, a larger lr or no blur lose PSNR).

    Volumes (occupancy models) are scored on sparse points instead of a strided grid:
    ``surface_points`` voxel centres within ``surface_band`` voxels of the target's occupied
    surfaces plus ``free_points`` uniform ones; there is no blur.

    ``refine_space``: what line 6 refines, the ``latents`` themselves (Algorithm 1) or the
    ``weights`` of their convex combination of the corner set (softmax-parametrised, so the latent
    stays inside the hull the motion model was trained on).

    Latent relabeling (Sec. IV-C) runs the same search on every training image but keeps the top
    ``relabel_candidates`` L per image within ``relabel_threshold`` * E_min (None: the inference
    values ``max_candidates`` and ``threshold``), refining at least that many; the motion model
    then trains on K x L pairs. Inference uses only the best candidate, so a large relabeling L
    costs training time only (:meth:`for_relabel`).
    """

    ADDED: ClassVar[dict[str, Any]] = {
        "surface_points": 4096, "free_points": 1024, "surface_band": 2, "refine_space": "latents",
        "relabel_candidates": None, "relabel_threshold": None, "window_margin": None, "point_stride": 1,
    }

    num_samples: int = 64  # P, Dirichlet weight vectors over the corner set scored per object
    preselect: int = 2  # L', best-scored samples refined
    max_candidates: int = 2  # L, candidates kept at most
    threshold: float = 1.5  # lambda: candidates with error below lambda * E_min are kept
    refine_steps: int = 20  # Adam steps of the refinement
    refine_lr: float = 0.02  # learning rate of the refinement
    concentration: float = 0.5  # concentration of the Dirichlet the weight vectors are drawn from
    blur_sigma: float = 3.0  # Gaussian blur of the scored image, px, annealed to 0 while refining
    score_stride: int = 2  # pixel stride of the image the samples are scored on
    refine_stride: int = 2  # pixel stride of the image the refinement fits
    # dB: a training instance counts as reconstructed when the search's PSNR is this near its own.
    corner_tolerance_db: float = 1.0
    min_corners: int = 3  # corners a corner set starts with
    max_corners: int = 12  # corners a corner set grows to at most
    surface_points: int = 4096  # volumes: scored voxel centres near the target's occupied surfaces
    free_points: int = 1024  # volumes: scored uniform voxel centres
    surface_band: int = 2  # volumes: how near a surface point is, in voxels
    # volumes: the samples are scored and refined on every point_stride-th of those points (a random
    # subset), the final errors taken on all (1: every point)
    point_stride: int = 1
    refine_space: str = "latents"  # "latents" (Algorithm 1) or "weights" (convex weights of the corner set)
    relabel_candidates: int | None = None  # L kept per training image by relabeling (null: max_candidates)
    relabel_threshold: float | None = None  # relabeling's lambda (null: threshold)
    # images: object i is evaluated only inside its mask's box grown on each side by this fraction of the
    # box's larger side, the composition without it elsewhere (null: at every pixel)
    window_margin: float | None = None

    def validate(self) -> None:
        check(self.num_samples >= 1, "num_samples must be >= 1")
        check(self.window_margin is None or self.window_margin >= 0.0, "window_margin must be >= 0 (or None)")
        check(self.relabel_candidates is None or self.relabel_candidates >= 1,
              "relabel_candidates must be >= 1 (or None)")
        check(self.relabel_threshold is None or self.relabel_threshold >= 1.0,
              "relabel_threshold must be >= 1 (or None)")
        check(self.refine_space in ("latents", "weights"),
              f"refine_space must be latents or weights, got {self.refine_space!r}")
        check(1 <= self.preselect <= self.num_samples, "need 1 <= preselect <= num_samples")
        check(1 <= self.max_candidates, "max_candidates must be >= 1")
        check(self.threshold >= 1.0, "threshold (lambda) must be >= 1")
        check(self.refine_steps >= 0 and self.refine_lr > 0, "refine_steps >= 0 and refine_lr > 0")
        check(self.concentration > 0, "concentration must be > 0")
        check(self.blur_sigma >= 0, "blur_sigma must be >= 0")
        check(self.score_stride >= 1 and self.refine_stride >= 1, "strides must be >= 1")
        check(self.corner_tolerance_db >= 0, "corner_tolerance_db must be >= 0")
        check(2 <= self.min_corners <= self.max_corners, "need 2 <= min_corners <= max_corners")
        check(self.surface_points >= 1 and self.free_points >= 0, "surface_points >= 1 and free_points >= 0")
        check(self.point_stride >= 1, f"point_stride must be >= 1, got {self.point_stride}")
        check(self.surface_band >= 1, "surface_band must be >= 1")

    def for_relabel(self) -> SearchConfig:
        """The search latent relabeling runs: L = ``relabel_candidates`` kept within
        ``relabel_threshold`` * E_min, and at least L of the scored samples refined (at most all)."""
        keep = self.relabel_candidates or self.max_candidates
        threshold = self.threshold if self.relabel_threshold is None else self.relabel_threshold
        refined = min(self.num_samples, max(self.preselect, keep))
        return dataclasses.replace(self, max_candidates=keep, preselect=refined, threshold=threshold)
