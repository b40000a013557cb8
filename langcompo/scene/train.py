"""Training the spatial MoE in the paper's three stages (Sec. IV-B), resumable and deterministic.

1. Background: F_bg on the pixels outside every coarse mask, of all images.
2. Object-centric: each expert i composed with the (frozen) background, M_i = sigmoid(l_i - l_bg).
   Half of the points are importance-sampled in a window around mask i (position-aware zoom
   curriculum: the window grows from ``zoom_start`` to ``zoom_end`` box half-extents, so small
   objects first get many sub-pixel samples); points inside *other* objects' masks take the
   background model's colour as target, so no expert learns another object. During the first
   ``offset_warmup`` of the stage, the offsets inside mask i are pulled towards the box centre
   minus the mean centre: without it the template smears over all positions (prototype note 1).
   An anchored model's experts already see their object at its mean centre (the frame is shifted
   by the box centre), so there the warm-up pulls those offsets towards 0.
3. Joint: the full composition, Eq. (1), all parts trained together.
Every deformation network carries the Lipschitz regulariser prod_l softplus(c_l). A multi-view
model (``SceneModelConfig.num_views`` V) trains every view's experts and background on that view's
images, each stage's batch split evenly over the views; the latent table they share gets the
gradients of every view.

Points are continuous coordinates with bilinear image targets (masks: nearest). All sampling
draws from one ``torch.Generator`` seeded by ``seed``; its state is checkpointed with the model
and Adam state, so a resumed run continues exactly where the interrupted one stopped.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from langcompo.errors import CheckpointError, LangcompoError
from langcompo.io import load_checkpoint, read_json, save_checkpoint, write_json
from langcompo.progress import progress_bar
from langcompo.scene.config import SceneModelConfig, SceneTrainConfig, StageConfig
from langcompo.scene.data import PreparedScenes, SceneInputs, prepare
from langcompo.scene.model import SceneModel, build_scene_model, coordinate_grid, pixel_grid
from langcompo.scene.volume import VolumeInputs, prepare_volume, training_iou

STATE_KIND = "scene_train_state"
STATE_VERSION = 1
STAGES = ("background", "objects", "joint")


def inputs_digest(inputs: SceneInputs | VolumeInputs) -> str:
    """A short hash of the training inputs, so a resume never continues on different data."""
    h = hashlib.sha1()
    if isinstance(inputs, VolumeInputs):
        h.update(np.ascontiguousarray(inputs.occupancy, dtype=bool).tobytes())
        h.update(np.ascontiguousarray(inputs.masks, dtype=bool).tobytes())
        return h.hexdigest()[:16]
    for view in [inputs, *inputs.views]:
        h.update(np.ascontiguousarray(view.images, dtype=np.float32).tobytes())
        h.update(np.ascontiguousarray(view.masks, dtype=bool).tobytes())
    return h.hexdigest()[:16]


def sample_bilinear(images: torch.Tensor, k: torch.Tensor, pts: torch.Tensor) -> torch.Tensor:
    """Bilinear lookup: images [K, C, H, W], image index k [B], points [B, 2] in [-1, 1] -> [B, C]."""
    _, c, h, w = images.shape
    px = ((pts[:, 0] + 1) * w / 2 - 0.5).clamp(0, w - 1)  # [B]
    py = ((pts[:, 1] + 1) * h / 2 - 0.5).clamp(0, h - 1)
    x0, y0 = px.floor().long().clamp(max=w - 2), py.floor().long().clamp(max=h - 2)
    fx, fy = (px - x0)[:, None], (py - y0)[:, None]  # [B, 1]
    flat = images.permute(0, 2, 3, 1).reshape(-1, c)  # [K H W, C]
    base = k * (h * w)

    def at(yy: torch.Tensor, xx: torch.Tensor) -> torch.Tensor:
        return flat[base + yy * w + xx]

    top = at(y0, x0) * (1 - fx) + at(y0, x0 + 1) * fx
    bottom = at(y0 + 1, x0) * (1 - fx) + at(y0 + 1, x0 + 1) * fx
    return top * (1 - fy) + bottom * fy


def sample_nearest(masks: torch.Tensor, k: torch.Tensor, pts: torch.Tensor) -> torch.Tensor:
    """Nearest lookup: masks bool [K, N, H, W], k [B], points [B, 2] -> bool [B, N].

    Volumes [K, N, Z, Y, X] with points [B, 3] (x, y, z) work the same way (coordinate d indexes
    the d-th spatial axis from the end, as in 2-D where x indexes W).
    """
    if masks.dim() == 5:
        d, h, w = masks.shape[-3:]
        col = ((pts[:, 0] + 1) * w / 2).long().clamp(0, w - 1)
        row = ((pts[:, 1] + 1) * h / 2).long().clamp(0, h - 1)
        dep = ((pts[:, 2] + 1) * d / 2).long().clamp(0, d - 1)
        return masks[k, :, dep, row, col]
    h, w = masks.shape[-2:]
    col = ((pts[:, 0] + 1) * w / 2).long().clamp(0, w - 1)
    row = ((pts[:, 1] + 1) * h / 2).long().clamp(0, h - 1)
    return masks[k, :, row, col]


def sample_trilinear(volumes: torch.Tensor, k: torch.Tensor, pts: torch.Tensor) -> torch.Tensor:
    """Trilinear lookup: volumes [K, C, Z, Y, X], k [B], points [B, 3] (x, y, z) in [-1, 1] -> [B, C]."""
    _, c, d, h, w = volumes.shape
    flat = volumes.permute(0, 2, 3, 4, 1).reshape(-1, c)  # [K Z Y X, C]
    idx, frac = [], []
    for coord, size in zip(pts.unbind(1), (w, h, d)):
        p = ((coord + 1) * size / 2 - 0.5).clamp(0, size - 1)
        i0 = p.floor().long().clamp(max=max(size - 2, 0))
        idx.append(i0)
        frac.append((p - i0).clamp(0, 1)[:, None])
    (x0, y0, z0), (fx, fy, fz) = idx, frac
    base = k * (d * h * w)
    out = torch.zeros(len(k), c)
    for dz in (0, 1):
        for dy in (0, 1):
            for dx in (0, 1):
                weight = (fz if dz else 1 - fz) * (fy if dy else 1 - fy) * (fx if dx else 1 - fx)
                zz = (z0 + dz).clamp(max=d - 1)
                yy = (y0 + dy).clamp(max=h - 1)
                xx = (x0 + dx).clamp(max=w - 1)
                out = out + weight * flat[base + (zz * h + yy) * w + xx]
    return out


def sample_linear(images: torch.Tensor, k: torch.Tensor, pts: torch.Tensor) -> torch.Tensor:
    """Bilinear (images [K, C, H, W]) or trilinear (volumes [K, C, Z, Y, X]) lookup -> [B, C]."""
    return sample_trilinear(images, k, pts) if images.dim() == 5 else sample_bilinear(images, k, pts)


def reconstruction_loss(pred: torch.Tensor, target: torch.Tensor, output: str) -> torch.Tensor:
    """MSE for colours; binary cross-entropy for occupancy probabilities (targets in [0, 1])."""
    if output == "occupancy":
        # interpolation may overshoot 1 by an ulp
        return F.binary_cross_entropy(pred.clamp(1e-5, 1 - 1e-5), target.clamp(0, 1))
    return F.mse_loss(pred, target)


def _cosine(base_lr: float, step: int, total: int) -> float:
    return base_lr * 0.5 * (1 + math.cos(math.pi * step / max(total, 1)))


class _Trainer:
    """Holds the model, one view's data and the sampling state of one training run."""

    def __init__(
        self, model: SceneModel, data: PreparedScenes, config: SceneTrainConfig, generator: torch.Generator,
        view: int = 0,
    ):
        self.model, self.data, self.config, self.gen, self.view = model, data, config, generator, view
        k = data.images.shape[0]
        shape = tuple(data.images.shape[2:])
        self.grid = pixel_grid(*shape) if len(shape) == 2 else coordinate_grid(shape)  # [H W, D]
        self.dim = len(shape)
        self.output = model.config.output
        outside = ~data.masks.any(dim=1).reshape(k, -1)  # [K, H W]
        self.background_pixels = outside.reshape(-1).nonzero().squeeze(1)  # flat (k, p) indices
        self.mean_centre = data.centres.mean(dim=0)  # [N, D], the canonical position of each template
        # [K, N, D] where the offset warm-up puts each object's box centre: the mean centre, or for an
        # anchored model the anchor itself (the box centre), which its frame shift already moves there
        self.reference = data.centres if model.config.anchored else self.mean_centre.expand_as(data.centres)
        # Volumes: the voxels near occupied surfaces (flat (k, p) indices), overall and in the background.
        self.surface = data.surface if data.surface is not None and config.surface_fraction > 0 else None
        if self.surface is not None:
            self.background_surface = self.surface[outside.reshape(-1)[self.surface]]
            self.half_voxel = 1.0 / torch.tensor(shape[::-1], dtype=torch.float32)  # per coordinate

    # -- point sampling ------------------------------------------------------------------------
    def _uniform(self, count: int) -> tuple[torch.Tensor, torch.Tensor]:
        n_surface = round(count * self.config.surface_fraction) if self.surface is not None else 0
        k = torch.randint(self.data.num_demos, (count - n_surface,), generator=self.gen)
        pts = torch.rand(count - n_surface, self.dim, generator=self.gen) * 2 - 1
        if n_surface:
            k_s, p_s = self._near_surface(self.surface, n_surface)
            k, pts = torch.cat([k, k_s]), torch.cat([pts, p_s])
        return k, pts

    def _near_surface(self, indices: torch.Tensor, count: int) -> tuple[torch.Tensor, torch.Tensor]:
        """``count`` points jittered within the voxels of ``indices`` (flat (k, p) voxel indices)."""
        flat = indices[torch.randint(indices.numel(), (count,), generator=self.gen)]
        v = self.grid.shape[0]
        jitter = (torch.rand(count, self.dim, generator=self.gen) * 2 - 1) * self.half_voxel
        return flat // v, (self.grid[flat % v] + jitter).clamp(-1, 1)

    def _around(self, count: int, objects: torch.Tensor, zoom: float) -> tuple[torch.Tensor, torch.Tensor]:
        """Points in a window of ``zoom`` box half-extents around object ``objects[b]`` of image k[b]."""
        k = torch.randint(self.data.num_demos, (count,), generator=self.gen)
        u = torch.rand(count, self.dim, generator=self.gen) * 2 - 1
        centre, half = self.data.centres[k, objects], self.data.half[k, objects]  # [B, D]
        return k, (centre + u * half * zoom).clamp(-1, 1)

    def _mixed(self, count: int, objects: torch.Tensor, zoom: float) -> tuple[torch.Tensor, torch.Tensor]:
        n_obj = round(count * self.config.object_fraction)
        k_a, p_a = self._around(n_obj, objects[:n_obj], zoom)
        k_u, p_u = self._uniform(count - n_obj)
        return torch.cat([k_a, k_u]), torch.cat([p_a, p_u])

    # -- the three losses ----------------------------------------------------------------------
    def background_loss(self, stage: StageConfig, step: int) -> torch.Tensor:
        if self.dim != 2:
            return self._background_volume_loss(stage)
        h_w = self.grid.shape[0]
        pick = torch.randint(self.background_pixels.numel(), (stage.batch_size,), generator=self.gen)
        flat = self.background_pixels[pick]
        k, p = flat // h_w, flat % h_w
        pts = self.grid[p]  # [B, 2]
        target = self.data.images[
            k, :, p // self.data.images.shape[-1], p % self.data.images.shape[-1]
        ]  # [B, C]
        return F.mse_loss(self.model.background_colour(pts, self.view), target)

    def _background_volume_loss(self, stage: StageConfig) -> torch.Tensor:
        """Voxels outside every box; ``surface_fraction`` of them near occupied surfaces."""
        v = self.grid.shape[0]
        n_surface = round(stage.batch_size * self.config.surface_fraction) if self.surface is not None else 0
        if n_surface and self.background_surface.numel() == 0:
            n_surface = 0
        pick = torch.randint(self.background_pixels.numel(), (stage.batch_size - n_surface,),
                             generator=self.gen)
        flat = self.background_pixels[pick]
        if n_surface:
            flat = torch.cat([flat,
                              self.background_surface[torch.randint(self.background_surface.numel(),
                                                                    (n_surface,), generator=self.gen)]])
        k, p = flat // v, flat % v
        target = self.data.images.flatten(2)[k, :, p]  # [B, C]
        return reconstruction_loss(self.model.background_colour(self.grid[p]), target, self.output)

    def object_loss(self, stage: StageConfig, step: int) -> torch.Tensor:
        c, m = self.config, self.model
        ramp = min(1.0, step / max(c.zoom_fraction * stage.steps, 1.0))
        zoom = c.zoom_start + (c.zoom_end - c.zoom_start) * ramp
        warmup = step < c.offset_warmup * stage.steps
        total = torch.zeros(())
        states = m.training_states()  # [K, N, state_dim]
        for i, expert in enumerate(m.view_experts(self.view)):
            k, pts = self._mixed(stage.batch_size, torch.full((stage.batch_size,), i), zoom)
            inside = sample_nearest(self.data.masks, k, pts)  # [B, N]
            own = inside[:, i]
            other = inside.clone()
            other[:, i] = False
            with torch.no_grad():
                background = m.background_colour(pts, self.view)  # [B, C]
            target = torch.where(
                (other.any(dim=1) & ~own)[:, None], background, sample_linear(self.data.images, k, pts)
            )
            # [B, 1, C], [B, 1], [B, 1, D]
            colour, logit, offset = m.expert(i, pts[:, None], states[:, i], self.view, rows=k)
            mask = torch.sigmoid(logit - m.background_logit)[..., None]  # [B, 1, 1]
            pred = (mask * colour + (1 - mask) * background[:, None])[:, 0]  # [B, C]
            total = (
                total
                + reconstruction_loss(pred, target, self.output)
                + c.lipschitz_weight * expert.deformation.lipschitz_bound()
            )
            if warmup and own.any():
                goal = self.data.centres[k[own], i] - self.reference[k[own], i]  # [B_own, D]
                total = total + c.offset_weight * F.mse_loss(offset[own, 0], goal)
        return total

    def joint_loss(self, stage: StageConfig, step: int) -> torch.Tensor:
        c, m = self.config, self.model
        objects = torch.randint(m.num_objects, (stage.batch_size,), generator=self.gen)
        k, pts = self._mixed(stage.batch_size, objects, c.zoom_end)
        image, _ = m.compose(pts[:, None], m.training_states(), view=self.view, rows=k)  # [B, 1, C]
        loss = reconstruction_loss(image[:, 0], sample_linear(self.data.images, k, pts), self.output)
        bound = sum(e.deformation.lipschitz_bound() for e in m.view_experts(self.view))
        return loss + c.lipschitz_weight * bound


def stage_optimizer(model: SceneModel, config: SceneTrainConfig, stage: str) -> torch.optim.Adam:
    """The Adam of a training stage over every view's parameters: the background fields alone, then
    the experts with the latents, then all of them (the background at its own learning-rate scale)."""
    experts, background = model.view_parameters("experts"), model.view_parameters("background")
    c = config
    if stage == "background":
        groups = [{"params": background, "lr": c.background.lr, "base_lr": c.background.lr}]
    elif stage == "objects":
        groups = [{"params": [*experts, model.latents], "lr": c.objects.lr, "base_lr": c.objects.lr}]
    else:
        bg_lr = c.joint.lr * c.joint_background_lr_scale
        groups = [
            {"params": [*experts, model.latents], "lr": c.joint.lr, "base_lr": c.joint.lr},
            {"params": background, "lr": bg_lr, "base_lr": bg_lr},
        ]
    return torch.optim.Adam(groups)


class _ViewTrainers:
    """The trainers of every view of a model; a stage's loss is theirs summed, its batch split over them."""

    def __init__(
        self, model: SceneModel, data: PreparedScenes, config: SceneTrainConfig, generator: torch.Generator
    ):
        self.model, self.config = model, config
        self.trainers = [_Trainer(model, data.view(v), config, generator, v) for v in range(model.num_views)]

    def optimizer(self, stage: str) -> torch.optim.Adam:
        """The stage's Adam over every view's parameters (:func:`stage_optimizer`)."""
        return stage_optimizer(self.model, self.config, stage)

    def loss(self, stage_index: int, stage: StageConfig, step: int) -> torch.Tensor:
        """Stage ``stage_index``'s loss at ``step``, summed over the views."""
        part = dataclasses.replace(stage, batch_size=max(1, stage.batch_size // len(self.trainers)))
        name = ("background_loss", "object_loss", "joint_loss")[stage_index]
        return sum(getattr(t, name)(part, step) for t in self.trainers)


@torch.no_grad()
def training_psnr(model: SceneModel, data: PreparedScenes) -> np.ndarray:
    """PSNR [K] of each training scene rendered from its own latents, at the working resolution (of
    the mean squared error over every view)."""
    mse = torch.zeros(data.num_demos)
    for v in range(model.num_views):
        view = data.view(v)
        k, _, h, w = view.images.shape
        grid = pixel_grid(h, w).expand(k, -1, -1)
        image, _ = model.compose(grid, model.training_states(), view=v)  # [K, H W, C]
        target = view.images.permute(0, 2, 3, 1).reshape(k, h * w, -1)
        mse += ((image - target) ** 2).mean(dim=(1, 2)) / model.num_views
    return (-10 * torch.log10(mse.clamp_min(1e-10))).numpy()


def _save_state(
    folder: Path, run: dict[str, Any], model: SceneModel, opt, gen: torch.Generator, stage: int, step: int
):
    """Checkpoint before (stage, step); the Adam state is kept only mid-stage (a new stage starts afresh)."""
    state = {f"model.{k}": v for k, v in model.state_dict().items()}
    for pid, entries in opt.state_dict()["state"].items() if step > 0 else ():
        for name, value in entries.items():
            state[f"optim.{pid}.{name}"] = (
                torch.as_tensor(value, dtype=torch.float32).reshape(-1) if name == "step" else value
            )
    state["generator"] = gen.get_state()
    meta = {"stage": stage, "step": step}
    save_checkpoint(folder, STATE_KIND, STATE_VERSION, run, state, meta)


def _load_state(
    folder: Path, run: dict[str, Any], model: SceneModel, gen: torch.Generator, trainer: _ViewTrainers
):
    """Restore model, generator, and the optimiser of the interrupted stage; returns (stage, step, opt)."""
    config, state, meta = load_checkpoint(folder, STATE_KIND, STATE_VERSION)
    if config != run:
        raise CheckpointError(
            f"{folder} was written for other inputs or configs than this run; pass resume=False or another "
            f"out_dir"
        )
    model.load_state_dict({k[6:]: v for k, v in state.items() if k.startswith("model.")})
    gen.set_state(state["generator"])
    stage, step = int(meta["stage"]), int(meta["step"])
    opt = trainer.optimizer(STAGES[stage])
    opt_state: dict[int, dict[str, torch.Tensor]] = {}
    for key, value in state.items():
        if key.startswith("optim."):
            _, pid, name = key.split(".")
            opt_state.setdefault(int(pid), {})[name] = value.reshape(()) if name == "step" else value
    if opt_state:
        saved = opt.state_dict()
        saved["state"] = opt_state
        opt.load_state_dict(saved)
    return stage, step, opt


def training_anchors(inputs: SceneInputs | VolumeInputs, config: SceneModelConfig) -> torch.Tensor:
    """The anchors [K, N, anchor_dim] an anchored model trains with (its ``train_anchors``): every view's
    box centres of the inputs' masks, then their mask features. They follow from the masks alone, so
    they are known before the model is trained."""
    data = prepare_volume(inputs) if isinstance(inputs, VolumeInputs) else prepare(inputs, config.image_size)
    return data.anchors(config)


def train_scene_model(
    inputs: SceneInputs | VolumeInputs,
    model_config: SceneModelConfig | None = None,
    train_config: SceneTrainConfig | None = None,
    out_dir: str | Path | None = None,
    seed: int = 0,
    resume: bool = True,
) -> SceneModel:
    """Train the spatial MoE on ``inputs`` through the three stages; deterministic for ``seed``.

    ``inputs`` is a :class:`SceneInputs` (images) or a :class:`~langcompo.scene.volume.VolumeInputs`
    (occupancy grids, for a ``coord_dim`` 3 ``output`` occupancy model).

    With ``out_dir``, training state is checkpointed every ``checkpoint_every`` steps to
    ``out_dir/train_state`` and the finished model is saved to ``out_dir`` (config.json,
    weights.safetensors, metrics.json with per-stage seconds and the training PSNR). With
    ``resume``, a finished model in ``out_dir`` is loaded and returned, and an interrupted run
    continues from its last checkpoint; either must have been made from the same inputs, configs
    and seed, else ``CheckpointError``.
    """
    model_config = model_config or SceneModelConfig()
    train_config = train_config or SceneTrainConfig()
    run = json.loads(
        json.dumps(  # the JSON form, so it compares equal to what a file holds
            {
                "model": model_config.to_dict(),
                "train": train_config.to_dict(),
                "seed": seed,
                "inputs": inputs_digest(inputs),
            }
        )
    )
    out = Path(out_dir) if out_dir is not None else None
    if out is not None and resume and (out / "training.json").is_file():
        if read_json(out / "training.json") != run:
            raise CheckpointError(
                f"{out} holds a model trained on other inputs or configs; pass resume=False"
            )
        return SceneModel.load(out)

    volume = isinstance(inputs, VolumeInputs)  # the occupancy model of Sec. IV-B's 3-D extension
    data = prepare_volume(inputs) if volume else prepare(inputs, model_config.image_size)
    model = build_scene_model(model_config, data.num_objects, data.num_demos, seed)
    model.object_area.copy_(data.masks.float().mean(dim=(0, *range(2, data.masks.dim()))))
    if len(data.views) + 1 != model_config.num_views:
        raise LangcompoError(f"the scene model is configured for {model_config.num_views} view(s), its "
                             f"inputs hold {len(data.views) + 1}")
    if model_config.anchored:
        model.train_anchors.copy_(data.anchors(model_config))
        means = [data.view(v).centres.mean(dim=0) for v in range(model.num_views)]  # per view [N, D]
        model.anchor_mean.copy_(torch.cat(means, dim=-1))
    gen = torch.Generator().manual_seed(seed)
    trainer = _ViewTrainers(model, data, train_config, gen)
    state_dir = out / "train_state" if out is not None else None

    start_stage, start_step, opt = 0, 0, None
    if state_dir is not None and resume and state_dir.is_dir():
        start_stage, start_step, opt = _load_state(state_dir, run, model, gen, trainer)

    seconds: dict[str, float] = {}
    model.train()
    for stage_index in range(start_stage, len(STAGES)):
        name, stage = STAGES[stage_index], getattr(train_config, STAGES[stage_index])
        first = start_step if stage_index == start_stage else 0
        if opt is None or stage_index != start_stage:
            opt = trainer.optimizer(name)
        began = time.perf_counter()
        with progress_bar(f"scene: {name}", stage.steps) as advance:
            advance(first)
            for step in range(first, stage.steps):
                for group in opt.param_groups:
                    group["lr"] = _cosine(group["base_lr"], step, stage.steps)
                loss = trainer.loss(stage_index, stage, step)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                advance(loss=float(loss.detach()))
                done = step + 1
                if state_dir is not None and (
                    done % train_config.checkpoint_every == 0 or done == stage.steps
                ):
                    next_stage, next_step = (
                        (stage_index, done) if done < stage.steps else (stage_index + 1, 0)
                    )
                    if next_stage < len(STAGES):
                        _save_state(state_dir, run, model, opt, gen, next_stage, next_step)
        seconds[name] = time.perf_counter() - began
        opt = None
    model.eval()
    if out is not None:
        if volume:
            iou = training_iou(model, data)
            quality = {"train_iou_mean": float(iou.mean()), "train_iou": iou.tolist()}
        else:
            psnr = training_psnr(model, data)
            quality = {"train_psnr_mean": float(psnr.mean()), "train_psnr": psnr.tolist()}
        model.save(out, {"seconds": seconds, **quality})
        write_json(out / "training.json", run)
        shutil.rmtree(state_dir, ignore_errors=True)
    return model
