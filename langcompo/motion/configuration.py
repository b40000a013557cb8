"""Configurations of the temporal mixture-of-experts motion model (Sec. IV-D, IV-E) and its training.

``MotionConfig`` fixes the architecture (stored with every checkpoint); ``MotionTrainConfig`` holds
it together with the optimisation settings, so one object describes a whole training run. Sizes are
such that 20 demonstrations x 8 candidates train in well under two minutes on a 2-core CPU
(``bench/motion.py``, BENCHMARKS.md "Motion model").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

from langcompo.config import Config, check


@dataclass
class MotionConfig(Config):
    """Architecture of the temporal MoE.

    hidden: width H of the generator f(t | c(t)) and of the FiLM parameters gamma, beta in R^H.
    num_layers: FiLM-modulated hidden layers of the generator (Sec. IV-E, one {gamma, beta} each).
    num_frequencies: Fourier features sin/cos(pi k t), k = 1..F, fed to the generator with t itself.
    cond_hidden: hidden width of the per-object MLPs z_i -> {gamma_i, beta_i} (and z_i -> s_i(t)).
    gating: True for the temporal MoE; False for the paper's "w/o gating" ablation, where one MLP
        over the concatenated latents gives FiLM parameters that are constant over time.
    num_score_basis: Gaussian basis functions over t; the relevance score s_i(t) of Eq. (4) is a
        coefficient vector dotted with this basis (a movement-primitive-like form).
    latent_scores: where the coefficients of s_i(t) come from. False (default): learned per object,
        the same in every scene, as Eq. (4) writes s_i(t); the demonstrations are time-aligned, so
        which object matters when is a property of the task. True: a per-object MLP of z_i (Fig. 4),
        so the gating may shift with the scene. Scene-dependent scores generalise worse: with few
        training scenes they let the gating itself memorise scenes and leak the irrelevant object
        (BENCHMARKS.md, "Motion model").
    sigma_floor: added to softplus(.) so sigma(t) > 0 (Eq. (6)), in normalised units.
    std_floor: lower bound on the normalisation scales (per state dimension, per object latent), so a
        dimension that never varies (e.g. a fixed orientation axis) is not blown up.
    read_from: where the model starts reading each object's state, per slot (one entry: every
        slot; empty, the paper: all of every state). The pipeline derives it, with ``read_to``, from
        the state parts a run names (``inputs.read``: latent, centre, extent, shape;
        :mod:`langcompo.pipeline.inputs`). An anchored scene model's states are [z_i, a_i]; reading
        the anchors a_i alone (the box centres of the objects' masks) leaves z_i to the search and
        the masks: with 20 demonstrations a latent read whole acts as its demonstration's identity,
        and a held-out scene's z_i moves the grasp (BENCHMARKS.md, Design evidence, "Stock tasks:
        what the motion model reads" and "PickCube").
    read_to: where the model stops reading each object's state (exclusive), in read_from's form;
        empty: the state's end. Objects may read different spans: pick_to_bowl's ball reads its anchor
        with its mask features, the bowl its box centre alone, as unseen bowls change the bowl's extent
        (BENCHMARKS.md, Design evidence, "ball_in_box, PlaceSphere, pick_to_bowl").
    """

    VERSION = 1
    ADDED: ClassVar[dict[str, Any]] = {"read_from": (), "read_to": ()}

    hidden: int = 128  # width H of the generator and of its FiLM parameters
    num_layers: int = 3  # FiLM-modulated hidden layers of the generator
    num_frequencies: int = 12  # Fourier features sin/cos(pi k t), k = 1..F, of the time input
    cond_hidden: int = 64  # hidden width of the per-object MLPs of z_i
    num_score_basis: int = 16  # Gaussian basis functions over t of the scores s_i(t)
    gating: bool = True  # true: the temporal MoE; false: one MLP over all latents, FiLM constant in time
    latent_scores: bool = False  # s_i(t)'s coefficients from an MLP of z_i, not learned per object
    sigma_floor: float = 1e-3  # added to softplus so sigma(t) > 0, normalised units
    std_floor: float = 1e-3  # lower bound on the state and latent normalisation scales
    read_from: tuple[int, ...] = ()  # state index each slot's reading starts at (one entry: all; empty: 0)
    read_to: tuple[int, ...] = ()  # state index each slot's reading ends at, exclusive (empty: the end)

    def validate(self) -> None:
        check(self.hidden >= 1, f"hidden must be >= 1, got {self.hidden}")
        check(self.num_layers >= 1, f"num_layers must be >= 1, got {self.num_layers}")
        check(self.num_frequencies >= 0, f"num_frequencies must be >= 0, got {self.num_frequencies}")
        check(self.cond_hidden >= 1, f"cond_hidden must be >= 1, got {self.cond_hidden}")
        check(self.num_score_basis >= 1, f"num_score_basis must be >= 1, got {self.num_score_basis}")
        check(self.sigma_floor > 0, f"sigma_floor must be > 0, got {self.sigma_floor}")
        check(self.std_floor > 0, f"std_floor must be > 0, got {self.std_floor}")
        check(all(r >= 0 for r in self.read_from), f"read_from must be >= 0, got {self.read_from}")
        check(all(r >= 1 for r in self.read_to), f"read_to must be >= 1, got {self.read_to}")
        pairs = zip(self.read_from * len(self.read_to) if len(self.read_from) == 1 else self.read_from,
                    self.read_to * len(self.read_from) if len(self.read_to) == 1 else self.read_to)
        check(all(e > s for s, e in pairs), f"read_to must end after read_from, got {self.read_from} .. "
                                            f"{self.read_to}")


@dataclass
class MotionTrainConfig(Config):
    """One training run of the motion model on the K x L relabeled latents (Sec. IV-C, IV-D).

    max_steps: Adam steps (cosine-decayed from ``lr`` to ``lr * final_lr_ratio``).
    batch_size: (demonstration, candidate) pairs per step; each pair is one trajectory of T steps.
    latent_dropout: probability of masking each object's latent before pooling during warm-up
        (Sec. IV-D); at least one object is always kept.
    gating_entropy: weight of the mean entropy of w(t) added to the NLL (not in the paper). Without
        it the gating stays soft and the minor weight lets the irrelevant object's latent fit
        scene-specific detail that does not generalise; 0.1 sharpens w(t), and too large a weight
        (1.0) collapses the gating onto one object (BENCHMARKS.md, "Motion model").
    dropout_warmup: fraction of ``max_steps`` during which latent dropout is applied.
    input_noise, noise_from: Gaussian noise of ``input_noise`` times each number's spread over the
        training pairs, drawn anew every step, on the state numbers from index ``noise_from`` on (per
        slot, as ``read_from``; empty: none; the pipeline derives it from ``inputs.noise``). A
        regulariser for numbers that should move the trajectory a little, not fit the
        demonstrations' noise: read without it, PickCube's mask shape moments
        (``SceneModelConfig.anchor_shape``) let the motion model fit its 20 trajectories' noise; with
        0.5 the held-out ends stay close and the grasp yaw follows the cube (BENCHMARKS.md, Design
        evidence, "PickCube: extent, shape moments, input noise").
    val_fraction: fraction of demonstrations (not candidates) held out for early stopping.
    eval_every: steps between validation NLL evaluations; patience: evaluations without improvement
        (after warm-up) before stopping early.
    num_threads: torch CPU threads used while training (restored afterwards).
    members: motion models trained on the same latents, each from its own seed (member 0 from the
        run's seed, so one member is the paper's single model), whose mean trajectory is generated
        (:class:`~langcompo.motion.MotionModel`). On 20 PickCube demonstrations the motion model's
        own seed moves the held-out ends more than any training setting, and two members bring the
        weak seed's in line (BENCHMARKS.md, Design evidence, "PickCube: a lighter search, two
        motion models"). Members train concurrently, one per core.
    """

    VERSION = 1
    ADDED: ClassVar[dict[str, Any]] = {"input_noise": 0.0, "noise_from": (), "members": 1}

    model: MotionConfig = field(default_factory=MotionConfig)  # the motion model's architecture
    max_steps: int = 2000  # Adam steps, cosine-decayed from lr to lr * final_lr_ratio
    batch_size: int = 16  # (demonstration, candidate) pairs per step
    lr: float = 3e-3  # initial learning rate
    gating_entropy: float = 0.1  # weight of the gating w(t)'s mean entropy added to the NLL
    final_lr_ratio: float = 0.05  # final learning rate over lr
    grad_clip: float = 1.0  # gradient norm clip
    latent_dropout: float = 0.3  # probability of masking each object's latent during warm-up
    dropout_warmup: float = 0.3  # fraction of max_steps with latent dropout
    input_noise: float = 0.0  # noise on the states from noise_from on, times each number's spread
    noise_from: tuple[int, ...] = ()  # state index input_noise starts at, per slot as read_from (empty: none)
    val_fraction: float = 0.15  # fraction of demonstrations held out for early stopping
    eval_every: int = 50  # steps between validation NLL evaluations
    patience: int = 10  # evaluations without improvement, after warm-up, before stopping
    num_threads: int = 1  # torch CPU threads while training
    members: int = 1  # models trained from their own seeds whose mean trajectory is generated

    def validate(self) -> None:
        check(self.max_steps >= 1, f"max_steps must be >= 1, got {self.max_steps}")
        check(self.batch_size >= 1, f"batch_size must be >= 1, got {self.batch_size}")
        check(self.lr > 0, f"lr must be > 0, got {self.lr}")
        check(self.gating_entropy >= 0, f"gating_entropy must be >= 0, got {self.gating_entropy}")
        check(0 < self.final_lr_ratio <= 1, f"final_lr_ratio must be in (0, 1], got {self.final_lr_ratio}")
        check(self.grad_clip > 0, f"grad_clip must be > 0, got {self.grad_clip}")
        check(0 <= self.latent_dropout < 1, f"latent_dropout must be in [0, 1), got {self.latent_dropout}")
        check(0 <= self.dropout_warmup <= 1, f"dropout_warmup must be in [0, 1], got {self.dropout_warmup}")
        check(self.input_noise >= 0, f"input_noise must be >= 0, got {self.input_noise}")
        check(all(r >= 0 for r in self.noise_from), f"noise_from must be >= 0, got {self.noise_from}")
        check(self.input_noise == 0 or self.noise_from,
              "input_noise needs noise_from: the state numbers it is added to")
        check(0 <= self.val_fraction < 1, f"val_fraction must be in [0, 1), got {self.val_fraction}")
        check(self.eval_every >= 1, f"eval_every must be >= 1, got {self.eval_every}")
        check(self.patience >= 1, f"patience must be >= 1, got {self.patience}")
        check(self.num_threads >= 1, f"num_threads must be >= 1, got {self.num_threads}")
        check(self.members >= 1, f"members must be >= 1, got {self.members}")
