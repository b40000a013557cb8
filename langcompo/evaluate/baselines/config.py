"""Configurations of the five image-conditioned baselines of Sec. V-A (Table I).

One dataclass per method, all deriving :class:`BaselineConfig` (the optimisation settings they
share); ``METHOD`` names the method a config belongs to, so a checkpoint's config is rebuilt as the
right class. The CNN methods nest a :class:`CNNEncoderConfig`; the FiLM methods nest the motion
model's :class:`~langcompo.motion.MotionConfig` with ``gating=False`` (one conditioning vector,
constant over time), so CNN-FiLM and DINO-FiLM use the very trajectory generator of the proposed
method and differ from it only in the representation (the paper's ablation).

Defaults are sized so each method trains on 50 demonstrations (T = 100, 128 x 128 images) in
about a minute on one CPU thread of the 2-core benchmark machine (BENCHMARKS.md, "Table I": the
jobs' training times). A sweep's ``baseline_passes`` raises the step count for larger training sets
(:class:`~langcompo.evaluate.jobs.SweepConfig`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from langcompo.config import Config, check
from langcompo.motion.configuration import MotionConfig


def _film_motion() -> MotionConfig:
    return MotionConfig(gating=False)


def _nfmp_motion() -> MotionConfig:
    return MotionConfig(gating=False, num_frequencies=0)


@dataclass
class CNNEncoderConfig(Config):
    """The small CNN image encoder trained end-to-end by cnn_film, cnn_cnmp and diffusion_policy.

    image_size: input images are resized (antialiased) to image_size x image_size.
    shift: random-shift augmentation during training: replicate-pad by ``shift`` pixels and crop
        back at a random offset (+-shift px); 0 disables it.
    channels: output channels of the conv blocks (3 x 3, GroupNorm, SiLU); every block but the
        last halves the resolution, so the final map is image_size / 2^(len - 1) wide.
    groups: GroupNorm groups (capped at the channel count).
    feature_dim: size of the image feature (spatial-softmax keypoints and mean pooling -> linear).
    """

    image_size: int = 64  # side, px, images are resized to
    shift: int = 4  # random-shift augmentation, px (0: none)
    # Output channels per conv block; each block but the last halves the resolution.
    channels: tuple[int, ...] = (32, 32, 64, 64)
    groups: int = 8  # GroupNorm groups (at most the channels)
    feature_dim: int = 64  # size of the image feature

    def validate(self) -> None:
        check(self.image_size >= 8, f"image_size must be >= 8, got {self.image_size}")
        check(0 <= self.shift < self.image_size // 2,
              f"shift must be in [0, image_size / 2), got {self.shift}")
        check(len(self.channels) >= 1, "channels must name at least one conv block")
        check(all(c >= 1 for c in self.channels), f"channels must be >= 1, got {self.channels}")
        check(
            self.image_size >> (len(self.channels) - 1) >= 2,
            f"image_size {self.image_size} is too small for {len(self.channels)} conv blocks",
        )
        check(self.groups >= 1, f"groups must be >= 1, got {self.groups}")
        check(self.feature_dim >= 1, f"feature_dim must be >= 1, got {self.feature_dim}")


@dataclass
class BaselineConfig(Config):
    """Optimisation settings shared by every baseline.

    max_steps: Adam steps, cosine-decayed from ``lr`` to ``lr * final_lr_ratio``; no early
        stopping (every demonstration is trained on, none held out).
    batch_size: demonstrations (image + whole trajectory) per step.
    std_floor: lower bound on the per-dimension state scales used to z-score the trajectories.
    num_threads: torch CPU threads while training (restored afterwards).
    """

    METHOD: ClassVar[str] = ""
    VERSION = 1

    max_steps: int = 1000  # Adam steps, cosine-decayed from lr to lr * final_lr_ratio
    batch_size: int = 16  # demonstrations per step
    lr: float = 1e-3  # initial learning rate
    final_lr_ratio: float = 0.05  # final learning rate over lr
    grad_clip: float = 1.0  # gradient norm clip
    std_floor: float = 1e-3  # lower bound on the state scales that z-score the trajectories
    num_threads: int = 1  # torch CPU threads while training

    def validate(self) -> None:
        check(self.max_steps >= 1, f"max_steps must be >= 1, got {self.max_steps}")
        check(self.batch_size >= 1, f"batch_size must be >= 1, got {self.batch_size}")
        check(self.lr > 0, f"lr must be > 0, got {self.lr}")
        check(0 < self.final_lr_ratio <= 1, f"final_lr_ratio must be in (0, 1], got {self.final_lr_ratio}")
        check(self.grad_clip > 0, f"grad_clip must be > 0, got {self.grad_clip}")
        check(self.std_floor > 0, f"std_floor must be > 0, got {self.std_floor}")
        check(self.num_threads >= 1, f"num_threads must be >= 1, got {self.num_threads}")


def _check_beta(beta: float) -> None:
    check(0 <= beta <= 1, f"nll_beta must be in [0, 1], got {beta}")


def _check_film_motion(motion: MotionConfig) -> None:
    check(not motion.gating, "the FiLM baselines use one global feature: motion.gating must be False")


@dataclass
class CNNFiLMConfig(BaselineConfig):
    """CNN-FiLM: CNN feature -> FiLM parameters of the proposed trajectory generator (w/o gating).

    nll_beta: the loss is the beta-NLL, the Gaussian NLL of Eq. (7) with each term weighted by the
        (undifferentiated) sigma^(2 beta); 0 is the plain NLL, which often learned to ignore the
        image (see :func:`~langcompo.evaluate.baselines.base.beta_nll`).
    """

    METHOD: ClassVar[str] = "cnn_film"

    encoder: CNNEncoderConfig = field(default_factory=CNNEncoderConfig)  # the CNN image encoder
    motion: MotionConfig = field(default_factory=_film_motion)  # the FiLM trajectory generator (gating false)
    nll_beta: float = 0.5  # beta of the beta-NLL loss (0: the Gaussian NLL)
    max_steps: int = 1500

    def validate(self) -> None:
        super().validate()
        _check_film_motion(self.motion)
        _check_beta(self.nll_beta)


@dataclass
class NFMPConfig(CNNFiLMConfig):
    """NFMP (Grid): the paper's modified Neural Field Movement Primitive (Tekden et al. 2023).

    A neural field over normalised time, t -> (TCP pose, gripper), whose hidden layers are
    FiLM-modulated by the scene; the paper replaces NFMP's hypernetwork by FiLM layers and omits
    the positional encoding of t. That is CNN-FiLM's network (the same CNN encoder and FiLM
    generator, so the comparison stays one of image-conditioned baselines) with the raw scalar t
    as the generator's only input (``motion.num_frequencies = 0``); what sets it apart in the
    table is its training data, the 3^n grid over the task parameters
    (:func:`~langcompo.sim.layout.grid_layouts`) instead of the corners-first pool.

    max_steps: 4000, not CNN-FiLM's 1500 (sized for 50 demonstrations): at 1500 steps it does not fit
    its own 81 grid demonstrations of Wall Avoidance, and most episodes touch a wall (BENCHMARKS.md,
    Design evidence, "The baselines' training budget").
    """

    METHOD: ClassVar[str] = "nfmp"

    motion: MotionConfig = field(default_factory=_nfmp_motion)
    max_steps: int = 4000

    def validate(self) -> None:
        super().validate()
        check(self.motion.num_frequencies == 0,
              "NFMP omits the positional encoding of t: motion.num_frequencies must be 0")


@dataclass
class CNMPConfig(BaselineConfig):
    """CNN-CNMP (Seker et al. 2019): conditional neural movement primitives with a CNN feature.

    hidden, num_layers: width and hidden layers of the context encoder and of the decoder MLPs.
    rep_dim: size of the mean-pooled context representation r.
    max_context: observations per context, drawn per batch from 1..max_context; the first is
        always the start state (t = 0), the one observation available at generation.
    num_targets: random target time steps per demonstration whose NLL is the loss.
    num_frequencies: Fourier features of t fed to both MLPs (as the FiLM generator's input); 0
        gives the original CNMP's raw scalar t.
    sigma_floor: added to softplus(.) so sigma > 0 (normalised units).
    nll_beta: the loss is the beta-NLL, the Gaussian NLL of Eq. (7) with each term weighted by the
        (undifferentiated) sigma^(2 beta); 0 is the plain NLL, which often learned to ignore the
        image (see :func:`~langcompo.evaluate.baselines.base.beta_nll`).
    """

    METHOD: ClassVar[str] = "cnn_cnmp"

    encoder: CNNEncoderConfig = field(default_factory=CNNEncoderConfig)  # the CNN image encoder
    hidden: int = 128  # width of the context encoder and decoder MLPs
    num_layers: int = 3  # hidden layers of those MLPs
    rep_dim: int = 128  # size of the mean-pooled context representation r
    max_context: int = 5  # observations per context, drawn from 1..max_context
    num_targets: int = 32  # target time steps per demonstration in the loss
    num_frequencies: int = 12  # Fourier features of t (0: the raw scalar t)
    sigma_floor: float = 1e-3  # added to softplus so sigma > 0, normalised units
    nll_beta: float = 0.5  # beta of the beta-NLL loss (0: the Gaussian NLL)
    max_steps: int = 2000

    def validate(self) -> None:
        super().validate()
        check(self.hidden >= 1, f"hidden must be >= 1, got {self.hidden}")
        check(self.num_layers >= 1, f"num_layers must be >= 1, got {self.num_layers}")
        check(self.rep_dim >= 1, f"rep_dim must be >= 1, got {self.rep_dim}")
        check(self.max_context >= 1, f"max_context must be >= 1, got {self.max_context}")
        check(self.num_targets >= 1, f"num_targets must be >= 1, got {self.num_targets}")
        check(self.num_frequencies >= 0, f"num_frequencies must be >= 0, got {self.num_frequencies}")
        check(self.sigma_floor > 0, f"sigma_floor must be > 0, got {self.sigma_floor}")
        _check_beta(self.nll_beta)


@dataclass
class DiffusionConfig(BaselineConfig):
    """Diffusion Policy (Chi et al. 2023): a conditional 1-D temporal U-Net over the whole trajectory.

    unet_channels: channels per U-Net level; the trajectory is halved len - 1 times (and padded to
        a multiple of 2^(len - 1) first). kernel_size: Conv1d kernel of the residual blocks.
    groups: GroupNorm groups. step_embed_dim: sinusoidal embedding size of the diffusion step.
    num_train_timesteps, beta_schedule: the DDPM noise schedule (diffusers ``DDPMScheduler``);
    num_inference_steps: DDIM steps at generation (``DDIMScheduler`` from the same config).
    prediction_type: what the U-Net predicts, diffusers' ``sample`` (the clean trajectory x_0) or
        ``epsilon`` (the noise, as Chi et al.). On ball_in_box epsilon-prediction leaves the image
        nearly unused, its samples missing even its own training trajectories by several cm, where
        sample-prediction fits them.
    num_samples: trajectories drawn per image at generation; mu is their mean and sigma their
        standard deviation plus ``sigma_floor`` (normalised units).
    """

    METHOD: ClassVar[str] = "diffusion_policy"

    encoder: CNNEncoderConfig = field(default_factory=CNNEncoderConfig)  # the CNN image encoder
    unet_channels: tuple[int, ...] = (32, 64, 128)  # channels per U-Net level
    kernel_size: int = 5  # Conv1d kernel of the residual blocks (odd)
    groups: int = 8  # GroupNorm groups
    step_embed_dim: int = 64  # size of the diffusion step's sinusoidal embedding
    num_train_timesteps: int = 100  # steps of the DDPM noise schedule
    beta_schedule: str = "squaredcos_cap_v2"  # DDPM beta schedule: linear, scaled_linear, squaredcos_cap_v2
    prediction_type: str = "sample"  # "sample" (the clean trajectory) or "epsilon" (the noise)
    num_inference_steps: int = 10  # DDIM steps at generation
    num_samples: int = 4  # trajectories drawn per image; their mean and spread give mu, sigma
    sigma_floor: float = 1e-3  # added to the samples' spread, normalised units
    max_steps: int = 1000

    def validate(self) -> None:
        super().validate()
        check(len(self.unet_channels) >= 1, "unet_channels must name at least one level")
        check(all(c >= 1 for c in self.unet_channels),
              f"unet_channels must be >= 1, got {self.unet_channels}")
        check(self.kernel_size >= 1 and self.kernel_size % 2 == 1,
              f"kernel_size must be odd, got {self.kernel_size}")
        check(self.groups >= 1, f"groups must be >= 1, got {self.groups}")
        check(self.step_embed_dim >= 2 and self.step_embed_dim % 2 == 0,
              f"step_embed_dim must be even, got {self.step_embed_dim}")
        check(self.num_train_timesteps >= 2,
              f"num_train_timesteps must be >= 2, got {self.num_train_timesteps}")
        check(
            self.beta_schedule in ("linear", "scaled_linear", "squaredcos_cap_v2"),
            f"beta_schedule must be linear, scaled_linear or squaredcos_cap_v2, got {self.beta_schedule!r}",
        )
        check(
            1 <= self.num_inference_steps <= self.num_train_timesteps,
            f"num_inference_steps must be in [1, num_train_timesteps], got {self.num_inference_steps}",
        )
        check(self.prediction_type in ("sample", "epsilon"),
              f"prediction_type must be sample or epsilon, got {self.prediction_type!r}")
        check(self.num_samples >= 2,
              f"num_samples must be >= 2 (sigma is their spread), got {self.num_samples}")
        check(self.sigma_floor > 0, f"sigma_floor must be > 0, got {self.sigma_floor}")


@dataclass
class DINOFiLMConfig(BaselineConfig):
    """DINO-FiLM: frozen pretrained DINO features -> MLP -> the FiLM trajectory generator.

    dino_path: a local folder holding a transformers DINO checkpoint (``config.json`` and weights,
        e.g. ``facebook/dinov2-small`` saved with ``save_pretrained``); never downloaded. Empty is
        allowed here and refused when the backbone is loaded, naming how to provide it.
    dino_image_size: images are resized to this size and ImageNet-normalised for the backbone.
    dino_batch: images per backbone forward when extracting features.
    head_hidden, feature_dim: the MLP from [CLS, mean patch token] to the FiLM feature.
    nll_beta: the loss is the beta-NLL, the Gaussian NLL of Eq. (7) with each term weighted by the
        (undifferentiated) sigma^(2 beta); 0 is the plain NLL, which often learned to ignore the
        image (see :func:`~langcompo.evaluate.baselines.base.beta_nll`).
    """

    METHOD: ClassVar[str] = "dino_film"

    dino_path: str = ""  # local folder of a transformers DINO checkpoint, never downloaded
    dino_image_size: int = 224  # side, px, the backbone's images are resized to
    dino_batch: int = 16  # images per backbone forward
    head_hidden: int = 256  # hidden width of the MLP head
    feature_dim: int = 64  # size of the FiLM feature the head gives
    motion: MotionConfig = field(default_factory=_film_motion)  # the FiLM trajectory generator (gating false)
    nll_beta: float = 0.5  # beta of the beta-NLL loss (0: the Gaussian NLL)
    max_steps: int = 1500

    def validate(self) -> None:
        super().validate()
        check(self.dino_image_size >= 8, f"dino_image_size must be >= 8, got {self.dino_image_size}")
        check(self.dino_batch >= 1, f"dino_batch must be >= 1, got {self.dino_batch}")
        check(self.head_hidden >= 1, f"head_hidden must be >= 1, got {self.head_hidden}")
        check(self.feature_dim >= 1, f"feature_dim must be >= 1, got {self.feature_dim}")
        _check_film_motion(self.motion)
        _check_beta(self.nll_beta)
