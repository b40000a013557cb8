"""The temporal mixture-of-experts motion model (Sec. IV-D, IV-E).

Per-object MLPs map each latent z_i to FiLM parameters h_i(z_i) = {gamma_i^(l), beta_i^(l)} (Eq. (7))
and to relevance scores s_i(t). The gating weights w_i(t) = softmax_i s_i(t) pool them into
gamma^(l)(t), beta^(l)(t) (Eq. (4), Eq. (9)), which modulate the generator f(t | c(t)), an MLP on t
whose every hidden layer is FiLM-modulated as in Eq. (8)::

    h^(l) = act(gamma^(l)(t) * (W^(l) h^(l-1) + b^(l)) + beta^(l)(t))

i.e. gamma scales the weights and the bias and beta shifts the bias. The generator outputs mu(t) and
sigma(t) = softplus(.) + floor (Eq. (5), Eq. (6)), trained by the Gaussian NLL of Eq. (7).

The state is D = 7: TCP position (3), orientation as axis-angle in the tangent space of the
reference quaternion (3, see :mod:`langcompo.motion.rotations`), gripper command (1). The states
are z-scored per dimension inside the model, each object's latent is centred and scaled by one
scalar (keeping the scene model's latent geometry); the statistics live in buffers and so in the
checkpoint. With ``MotionConfig.read_from`` (and ``read_to``) the model conditions on object i's
state from index r_i on (an anchored scene model's anchors a_i for r_i = d_z), up to e_i: a buffered
0/1 mask zeroes the rest after normalisation, and callers still pass whole states.

:class:`TemporalMoE` is the torch module; :class:`MotionModel` is the numpy-facing artefact that the
pipeline generates from and saves/loads.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from langcompo import io
from langcompo.errors import CheckpointError
from langcompo.motion.configuration import MotionConfig
from langcompo.types import Trajectory

STATE_DIM = 7  # 3 position + 3 tangent axis-angle + 1 gripper
CHECKPOINT_KIND = "motion"


def time_grid(num_steps: int) -> torch.Tensor:
    """Normalised time t in [0, 1] for T time-aligned steps, [T]."""
    return torch.linspace(0.0, 1.0, num_steps)


def fourier_features(t: torch.Tensor, num_frequencies: int) -> torch.Tensor:
    """[t, sin(pi k t), cos(pi k t)] for k = 1..F; t [T] -> [T, 1 + 2F] (generator input)."""
    k = torch.arange(1, num_frequencies + 1, dtype=t.dtype)  # [F]
    angles = math.pi * t[:, None] * k[None]  # [T, F]
    return torch.cat([t[:, None], torch.sin(angles), torch.cos(angles)], dim=-1)


def score_basis(t: torch.Tensor, num_basis: int) -> torch.Tensor:
    """Gaussian bumps over t with centres on [0, 1] and width one spacing, t [T] -> [T, R]."""
    centres = torch.linspace(0.0, 1.0, num_basis)  # [R]
    width = 1.0 / max(num_basis - 1, 1)
    return torch.exp(-0.5 * ((t[:, None] - centres[None]) / width) ** 2)


class SlotMLP(nn.Module):
    """One two-layer MLP per object slot, evaluated for all slots at once.

    Each object i has its own weights (the paper's per-object MLPs); x [B, N, in] -> [B, N, out].
    """

    def __init__(self, num_slots: int, in_dim: int, hidden: int, out_dim: int) -> None:
        super().__init__()
        self.w1 = nn.Parameter(torch.empty(num_slots, in_dim, hidden))
        self.b1 = nn.Parameter(torch.empty(num_slots, hidden))
        self.w2 = nn.Parameter(torch.empty(num_slots, hidden, out_dim))
        self.b2 = nn.Parameter(torch.empty(num_slots, out_dim))

    def reset_parameters(self, generator: torch.Generator) -> None:
        """Uniform fan-in init (as ``nn.Linear``); the output layer starts small so FiLM starts near
        identity."""
        for w, b, gain in ((self.w1, self.b1, 1.0), (self.w2, self.b2, 0.1)):
            bound = gain / math.sqrt(w.shape[1])
            with torch.no_grad():
                w.uniform_(-bound, bound, generator=generator)
                b.uniform_(-bound, bound, generator=generator)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = F.silu(torch.einsum("bni,nih->bnh", x, self.w1) + self.b1)  # [B, N, hidden]
        return torch.einsum("bnh,nho->bno", h, self.w2) + self.b2  # [B, N, out]


class TemporalMoE(nn.Module):
    """mu(t), sigma(t) = f(t | c(t)) with c(t) pooled from per-object FiLM parameters (Eq. (4)-(9)).

    Works in normalised units; :meth:`normalize_latents`, :meth:`normalize_state` and
    :meth:`denormalize` convert with the buffered statistics; ``read_mask`` [N, d_z] is 1 on the
    numbers of each object's state the networks read (``config.read_from`` .. ``config.read_to``),
    0 elsewhere.
    """

    def __init__(self, config: MotionConfig, num_objects: int, latent_dim: int, num_steps: int) -> None:
        super().__init__()
        self.config = config
        self.num_objects, self.latent_dim, self.num_steps = num_objects, latent_dim, num_steps
        starts = read_starts(config.read_from, num_objects)
        ends = read_ends(config.read_to, num_objects, latent_dim)
        if max(starts) >= latent_dim or max(ends) > latent_dim or any(e <= s for s, e in zip(starts, ends)):
            raise ValueError(f"read_from {list(config.read_from)}, read_to {list(config.read_to)} leave "
                             f"nothing of a {latent_dim}-number state, or reach past it")
        H, n_layers = config.hidden, config.num_layers
        self.film_dim = 2 * n_layers * H  # {gamma^(l), beta^(l)}_{l=1..n_layers}
        in_dim = 1 + 2 * config.num_frequencies
        if config.gating:
            # Per-object MLPs: z_i -> h_i(z_i) (Eq. (7)) and z_i -> basis coefficients of s_i(t).
            self.film_net = SlotMLP(num_objects, latent_dim, config.cond_hidden, self.film_dim)
            if config.latent_scores:
                self.score_net = SlotMLP(num_objects, latent_dim, config.cond_hidden, config.num_score_basis)
            else:  # s_i(t) a learned function of time per object, the same in every scene
                self.score_coeffs = nn.Parameter(torch.zeros(num_objects, config.num_score_basis))
        else:
            # "w/o gating": one MLP over the concatenated latents, FiLM constant over time.
            self.film_net = SlotMLP(1, num_objects * latent_dim, config.cond_hidden, self.film_dim)
        self.layers = nn.ModuleList([nn.Linear(in_dim if i == 0 else H, H) for i in range(n_layers)])
        self.head = nn.Linear(H, 2 * STATE_DIM)
        t = time_grid(num_steps)
        self.register_buffer("features", fourier_features(t, config.num_frequencies))  # [T, 1 + 2F]
        self.register_buffer("basis", score_basis(t, config.num_score_basis))  # [T, R]
        self.register_buffer("state_mean", torch.zeros(STATE_DIM))
        self.register_buffer("state_std", torch.ones(STATE_DIM))
        self.register_buffer("latent_mean", torch.zeros(num_objects, latent_dim))
        self.register_buffer("latent_std", torch.ones(num_objects, latent_dim))
        index = torch.arange(latent_dim)[None]  # [1, d_z]
        read = (index >= torch.tensor(starts)[:, None]) & (index < torch.tensor(ends)[:, None])  # [N, d_z]
        # registered only when some number is skipped, so the paper's checkpoints keep their tensors
        if bool(read.all()):
            self.read_mask = None
        else:
            self.register_buffer("read_mask", read.float())
        self.register_buffer("quat0", torch.tensor([1.0, 0.0, 0.0, 0.0]))

    def reset_parameters(self, generator: torch.Generator) -> None:
        """Initialise every weight from ``generator`` (no global RNG)."""
        self.film_net.reset_parameters(generator)
        if self.config.gating and self.config.latent_scores:
            self.score_net.reset_parameters(generator)
        for layer in [*self.layers, self.head]:
            bound = 1.0 / math.sqrt(layer.in_features)
            with torch.no_grad():
                layer.weight.uniform_(-bound, bound, generator=generator)
                layer.bias.uniform_(-bound, bound, generator=generator)

    def set_statistics(self, state: np.ndarray, latents: np.ndarray, quat0: np.ndarray) -> None:
        """Fit the z-score statistics: state [M, D] samples, latents [M', N, d_z] samples, quat0 [4]."""
        floor = self.config.std_floor
        self.state_mean.copy_(torch.as_tensor(state.mean(0), dtype=torch.float32))
        self.state_std.copy_(torch.as_tensor(np.maximum(state.std(0), floor), dtype=torch.float32))
        self.latent_mean.copy_(torch.as_tensor(latents.mean(0), dtype=torch.float32))
        # One scale per object, not per dimension: a latent direction the relabeled candidates barely
        # move along (e.g. refinement jitter) must not be blown up to the weight of the real factors.
        # Taken over the numbers each object's networks read.
        read = np.ones(latents.shape[1:]) if self.read_mask is None else self.read_mask.numpy()  # [N, d_z]
        variance = (latents.var(0) * read).sum(-1, keepdims=True) / read.sum(-1, keepdims=True)  # [N, 1]
        scale = np.sqrt(variance)
        self.latent_std.copy_(torch.as_tensor(np.maximum(scale, floor),
                                              dtype=torch.float32).expand_as(self.latent_std))
        self.quat0.copy_(torch.as_tensor(quat0, dtype=torch.float32))

    def init_scores(self, scores: np.ndarray) -> None:
        """Start the time-only relevance scores s_i(t) at ``scores`` [T, N] (least squares in the basis)."""
        if not self.config.gating or self.config.latent_scores:
            raise ValueError("initial relevance scores need the temporal MoE with time-only scores (gating, "
                             "not latent_scores)")
        if scores.shape != (self.num_steps, self.num_objects):
            raise ValueError(f"initial scores must be [{self.num_steps}, {self.num_objects}], got "
                             f"{list(scores.shape)}")
        basis = self.basis.double().numpy()  # [T, R]
        coeffs, *_ = np.linalg.lstsq(basis, scores - scores.mean(axis=1, keepdims=True), rcond=None)  # [R, N]
        with torch.no_grad():
            self.score_coeffs.copy_(torch.as_tensor(coeffs.T, dtype=torch.float32))

    def normalize_latents(self, z: torch.Tensor) -> torch.Tensor:
        """States [B, N, d_z] -> normalised, the numbers the networks do not read zeroed, [B, N, d_z]."""
        z = (z - self.latent_mean) / self.latent_std
        return z if self.read_mask is None else z * self.read_mask

    def normalize_state(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.state_mean) / self.state_std  # [..., D]

    def denormalize(self, mu: torch.Tensor, sigma: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return mu * self.state_std + self.state_mean, sigma * self.state_std

    def conditioning(
        self, z: torch.Tensor, keep: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The FiLM parameters of every source and their weights over time (Eq. (9)), and the gating
        weights (Eq. (4)).

        z: normalised latents [B, N, d_z]; keep: optional bool [B, N], False masks an object before
        pooling (latent dropout, Sec. IV-D). Returns film [B, S, 2, n_layers, H] (the {gamma, beta}
        outputs of S sources), pool [B, T, S] (their weights at each step) and w [B, T, N]. With
        gating the sources are the objects and pool = w; without it, one source over the concatenated
        latents, pooled with weight 1 at every step (FiLM constant over time) while w reports 1/N.
        :meth:`film_at` pools a layer's gamma(t), beta(t).
        """
        B, N = z.shape[:2]
        T, H, n_layers = self.num_steps, self.config.hidden, self.config.num_layers
        if self.config.gating:
            film = self.film_net(z)  # [B, N, 2 * n_layers * H]
            # [B, N, R]
            coeffs = self.score_net(z) if self.config.latent_scores else self.score_coeffs.expand(B, -1, -1)
            scores = torch.einsum("tr,bnr->btn", self.basis, coeffs)  # s_i(t), [B, T, N]
            if keep is not None:
                scores = scores.masked_fill(~keep[:, None, :], float("-inf"))
            w = torch.softmax(scores, dim=-1)  # w_i(t), [B, T, N]
            pool = w
        else:
            if keep is not None:
                z = z * keep[..., None]  # a masked latent reads as its training mean
            film = self.film_net(z.reshape(B, 1, N * self.latent_dim))  # [B, 1, 2 * n_layers * H]
            pool = torch.ones((B, T, 1), dtype=z.dtype)
            w = torch.full((B, T, N), 1.0 / N, dtype=z.dtype)
        return film.reshape(B, film.shape[1], 2, n_layers, H), pool, w

    @staticmethod
    def film_at(film: torch.Tensor, pool: torch.Tensor, layer: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Layer ``layer``'s pooled gamma(t) = 1 + sum_s pool_s(t) gamma_s and beta(t) [B, T, H] (Eq. (9);
        gamma is the identity at zero output), from :meth:`conditioning`'s film and pool. Pooled per
        layer from the sources' own slices: pooling all layers at once and slicing the [B, T, 2,
        n_layers, H] result makes a training step about 1.4x slower on the CPU (the slices' backward
        fills it)."""
        gamma = 1.0 + torch.einsum("bts,bsh->bth", pool, film[:, :, 0, layer])
        beta = torch.einsum("bts,bsh->bth", pool, film[:, :, 1, layer])
        return gamma, beta

    def forward(
        self, z: torch.Tensor, keep: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Normalised latents [B, N, d_z] -> mu, sigma [B, T, D] (normalised) and w [B, T, N]."""
        film, pool, w = self.conditioning(z, keep)
        h = self.features.expand(z.shape[0], *self.features.shape)  # [B, T, 1 + 2F]
        for l, layer in enumerate(self.layers):
            gamma, beta = self.film_at(film, pool, l)  # [B, T, H]
            # Eq. (8): gamma * (W h + b) + beta == (gamma * W) h + (gamma * b + beta).
            h = F.silu(gamma * layer(h) + beta)  # [B, T, H]
        out = self.head(h)  # [B, T, 2D]
        mu = out[..., :STATE_DIM]
        sigma = F.softplus(out[..., STATE_DIM:]) + self.config.sigma_floor
        return mu, sigma, w


def per_object(values: tuple[int, ...], num_objects: int, name: str, default: int) -> list[int]:
    """One index per object from ``values``' 0 (``default`` for every object), 1 (the same for
    every object) or N entries; another count is a ValueError naming ``name``."""
    if len(values) not in (0, 1, num_objects):
        raise ValueError(f"{name} needs 1 or {num_objects} entries (one per object), got {list(values)}")
    return list(values) * num_objects if len(values) == 1 else list(values) or [default] * num_objects


def read_starts(read_from: tuple[int, ...], num_objects: int, name: str = "read_from") -> list[int]:
    """Per object the index its state is read from (the same form serves
    ``MotionTrainConfig.noise_from``, named ``name`` in the error)."""
    return per_object(read_from, num_objects, name, 0)


def read_ends(read_to: tuple[int, ...], num_objects: int, state_dim: int) -> list[int]:
    """Per object the index its state is read up to (exclusive; empty: the whole state)."""
    return per_object(read_to, num_objects, "read_to", state_dim)


def gaussian_nll(x: torch.Tensor, mu: torch.Tensor, sigma: torch.Tensor) -> torch.Tensor:
    """Mean of -log N(x; mu, diag(sigma^2)) over every demonstration, step and dimension (Eq. (7))."""
    return (0.5 * ((x - mu) / sigma) ** 2 + torch.log(sigma) + 0.5 * math.log(2 * math.pi)).mean()


class MotionModel:
    """A trained motion model: latents in, a :class:`~langcompo.types.Trajectory` out.

    It holds one or more members (``MotionTrainConfig.members``): temporal MoEs of one configuration
    and shape trained on the same latents from different seeds. Several members give the moments of
    their equal-weight mixture: mu(t) = mean_m mu_m(t), sigma(t)^2 = mean_m (sigma_m(t)^2 + mu_m(t)^2)
    - mu(t)^2, and the mean gating weights. One member is exactly the paper's model.
    """

    def __init__(self, members: TemporalMoE | list[TemporalMoE], metrics: dict | None = None) -> None:
        self.members = [m.eval() for m in (members if isinstance(members, list) else [members])]
        if not self.members:
            raise ValueError("a motion model needs at least one member")
        first = self.members[0]
        for m in self.members[1:]:
            if (m.config, m.num_objects, m.latent_dim, m.num_steps) != (
                    first.config, first.num_objects, first.latent_dim, first.num_steps):
                raise ValueError("the members of a motion model must share configuration and shapes")
        self.metrics = dict(metrics or {})

    @property
    def module(self) -> TemporalMoE:
        """The first member; every member has its configuration, shapes and reference quaternion."""
        return self.members[0]

    @property
    def config(self) -> MotionConfig:
        return self.module.config

    @property
    def num_objects(self) -> int:
        return self.module.num_objects

    @property
    def latent_dim(self) -> int:
        return self.module.latent_dim

    @property
    def num_steps(self) -> int:
        return self.module.num_steps

    @torch.no_grad()
    def generate_batch(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """z [B, N, d_z] -> mu, sigma [B, T, D] in world units, w [B, T, N]."""
        z = np.asarray(z, dtype=np.float32)
        if z.ndim != 3 or z.shape[1:] != (self.num_objects, self.latent_dim):
            raise ValueError(f"latents must be [B, {self.num_objects}, {self.latent_dim}], got {z.shape}")
        mus, sigmas, ws = [], [], []
        for m in self.members:
            mu, sigma, w = m(m.normalize_latents(torch.from_numpy(z)))
            mu, sigma = m.denormalize(mu, sigma)
            mus.append(mu)
            sigmas.append(sigma)
            ws.append(w)
        if len(self.members) == 1:
            return mus[0].numpy(), sigmas[0].numpy(), ws[0].numpy()
        mu_m, sigma_m = torch.stack(mus).double(), torch.stack(sigmas).double()  # [M, B, T, D]
        mu = mu_m.mean(0)  # [B, T, D]
        second = (sigma_m**2 + mu_m**2).mean(0)  # the mixture's second moment
        sigma = (second - mu**2).clamp_min(0).sqrt()
        w = torch.stack(ws).mean(0)  # [B, T, N]
        return mu.float().numpy(), sigma.float().numpy(), w.float().numpy()

    def generate(self, z: np.ndarray) -> Trajectory:
        """Latents of one scene, z [N, d_z] -> the trajectory distribution (mu, sigma per step)."""
        z = np.asarray(z)
        if z.ndim != 2:
            raise ValueError(f"latents must be [N, d_z], got {z.shape}")
        mu, sigma, w = self.generate_batch(z[None])
        return Trajectory(
            t=time_grid(self.num_steps).numpy(),
            mu=mu[0],
            sigma=sigma[0],
            gating=w[0],
            quat0=self.module.quat0.numpy().astype(np.float64),
        )

    def save(self, folder: str | Path) -> None:
        """Checkpoint folder: ``config.json`` + ``weights.safetensors`` (+ ``metrics.json``).

        One member's tensors are saved under their module names; several members' under
        ``member<m>.<name>``, with ``num_members`` in the metadata."""
        folder = Path(folder)
        meta = {"num_objects": self.num_objects, "latent_dim": self.latent_dim, "num_steps": self.num_steps}
        if len(self.members) == 1:
            state = self.module.state_dict()
        else:
            meta["num_members"] = len(self.members)
            state = {f"member{i}.{k}": v for i, m in enumerate(self.members)
                     for k, v in m.state_dict().items()}
        io.save_checkpoint(folder, CHECKPOINT_KIND, MotionConfig.VERSION, self.config.to_dict(), state, meta)
        if self.metrics:
            io.write_json(folder / "metrics.json", self.metrics)

    @classmethod
    def load(cls, folder: str | Path) -> MotionModel:
        """Load a folder written by :meth:`save`; raises :class:`CheckpointError` naming what is wrong."""
        folder = Path(folder)
        config_dict, state, meta = io.load_checkpoint(folder, CHECKPOINT_KIND, MotionConfig.VERSION)
        try:
            config = MotionConfig.from_dict(config_dict)
            count = int(meta.get("num_members", 1))
            members = []
            for i in range(count):
                module = TemporalMoE(config, int(meta["num_objects"]), int(meta["latent_dim"]),
                                     int(meta["num_steps"]))
                prefix = f"member{i}."
                member_state = state if count == 1 else {k[len(prefix):]: v for k, v in state.items()
                                                          if k.startswith(prefix)}
                module.load_state_dict(member_state)
                members.append(module)
            if count > 1 and sum(len(m.state_dict()) for m in members) != len(state):
                raise ValueError(f"weights hold tensors of no member {list(range(count))}")
        except (KeyError, ValueError, RuntimeError) as exc:
            raise CheckpointError(f"motion checkpoint {folder} does not match this model: {exc}") from exc
        metrics_file = folder / "metrics.json"
        metrics = io.read_json(metrics_file) if metrics_file.is_file() else {}
        return cls(members, metrics)
