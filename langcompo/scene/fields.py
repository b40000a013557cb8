"""Neural-field building blocks of the spatial MoE (Sec. IV-A, IV-E).

- :class:`FourierEncoding`: sin/cos features of the coordinates; the lowest period is longer than
  the [-1, 1] domain so a field can represent a single smooth blob without aliasing.
- :class:`LipschitzLinear`: a linear layer whose rows are normalised to a learnable bound
  ``softplus(c)`` (Liu et al. 2022, "Learning Smooth Neural Functions via Lipschitz
  Regularization"); the product of the bounds over a network is its Lipschitz regulariser.
- :class:`CoordinateMLP`: the plain field, used for F_i / l_i and F_bg.
- :class:`FiLMDeformation`: Delta_i(x | z_i), an MLP over x whose layers are FiLM-modulated by z_i,
  w~ = gamma * w, b~ = gamma * b + beta (Sec. IV-E), built from Lipschitz layers.

The coordinate dimension is a constructor argument everywhere: 2 for images, 3 for occupancy
fields. Parameters are initialised from an explicit ``torch.Generator`` (no global RNG).
"""

from __future__ import annotations

import math
from itertools import pairwise

import torch
import torch.nn.functional as F
from torch import nn


class FourierEncoding(nn.Module):
    """gamma(x) = [x, sin(pi f_k x), cos(pi f_k x)] with f_k = 2^k / 2, k = 0 .. num_frequencies-1.

    The lowest frequency has period 4, twice the [-1, 1] domain; the highest has period
    ``4 / 2^(F-1)`` (2 px at 64 px for F = 6), enough for sharp object edges.
    """

    def __init__(self, coord_dim: int, num_frequencies: int) -> None:
        super().__init__()
        self.coord_dim = coord_dim
        self.register_buffer(
            "freqs", math.pi * 0.5 * 2.0 ** torch.arange(num_frequencies, dtype=torch.float32)
        )
        self.out_dim = coord_dim * (1 + 2 * num_frequencies)

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # x [..., D] -> [..., D (1 + 2F)]
        angles = (x[..., :, None] * self.freqs).flatten(-2)  # [..., D F]
        return torch.cat([x, torch.sin(angles), torch.cos(angles)], dim=-1)


def _silu(h: torch.Tensor) -> torch.Tensor:
    """SiLU, in place when no gradient is recorded. The search scores [P, G, width] activations
    (71 states x 1024 pixels x 64 for ball_in_box); a new tensor per layer made SiLU twice as slow
    there, its pages faulted in fresh on every call."""
    return F.silu(h) if torch.is_grad_enabled() else F.silu(h, inplace=True)


def _uniform_(tensor: torch.Tensor, bound: float, generator: torch.Generator | None) -> None:
    with torch.no_grad():
        tensor.uniform_(-bound, bound, generator=generator)


class LipschitzLinear(nn.Module):
    """y = W' x + b with W'_r = W_r * min(1, softplus(c) / ||W_r||_1) (Liu et al. 2022, Alg. 1).

    ``c`` starts at the largest absolute row sum of W, so the layer begins unconstrained;
    :meth:`bound` (softplus(c)) enters the regulariser ``prod_l bound_l``.
    """

    def __init__(
        self, in_dim: int, out_dim: int, generator: torch.Generator | None, zero_init: bool = False
    ) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.empty(out_dim, in_dim))
        self.bias = nn.Parameter(torch.zeros(out_dim))
        if zero_init:
            nn.init.zeros_(self.weight)
        else:
            _uniform_(self.weight, math.sqrt(6.0 / in_dim) / 2.0, generator)
        # A zero-initialised layer gets the bound a random one would have, so it can grow freely.
        init_bound = (
            self.weight.detach().abs().sum(dim=1).max() if not zero_init else torch.tensor(in_dim * 0.25)
        )
        row_sum = init_bound.clamp_min(1e-3)
        self.c = nn.Parameter(torch.log(torch.expm1(row_sum)).reshape(1))  # softplus^-1
        # W' while the weights are fixed (:meth:`freeze`): the search evaluates a frozen model hundreds
        # of times, and W' would be the same every time
        self._fixed: torch.Tensor | None = None

    def bound(self) -> torch.Tensor:
        return F.softplus(self.c)

    def normalized_weight(self) -> torch.Tensor:
        row_sum = self.weight.abs().sum(dim=1, keepdim=True)  # [out, 1]
        scale = torch.clamp(self.bound() / row_sum.clamp_min(1e-12), max=1.0)
        return self.weight * scale

    def freeze(self, fixed: bool) -> None:
        """Keep W' computed once (``fixed``), or compute it from the weights at every call again."""
        with torch.no_grad():
            self._fixed = self.normalized_weight() if fixed else None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.linear(x, self.normalized_weight() if self._fixed is None else self._fixed, self.bias)


class CoordinateMLP(nn.Module):
    """A neural field x -> R^out: Fourier features, ``depth`` hidden SiLU layers of ``width``."""

    def __init__(
        self,
        coord_dim: int,
        out_dim: int,
        width: int,
        depth: int,
        num_frequencies: int,
        generator: torch.Generator | None,
    ) -> None:
        super().__init__()
        self.encoding = FourierEncoding(coord_dim, num_frequencies)
        dims = [self.encoding.out_dim] + [width] * depth
        self.hidden = nn.ModuleList(nn.Linear(a, b) for a, b in pairwise(dims))
        self.head = nn.Linear(width, out_dim)
        for layer in [*self.hidden, self.head]:
            _uniform_(layer.weight, math.sqrt(6.0 / layer.in_features) / 2.0, generator)
            nn.init.zeros_(layer.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # [..., D] -> [..., out]
        h = self.encoding(x)
        for layer in self.hidden:
            h = _silu(layer(h))
        return self.head(h)


class FiLMDeformation(nn.Module):
    """Delta(x | z): offsets [..., D] of a base MLP over x, FiLM-modulated by z (Sec. IV-E).

    A mapping network z -> {gamma_l, beta_l} (gamma = 1 + output, so z = 0 is the identity
    modulation) conditions each hidden layer: h_l = silu(gamma_l * (W_l h + b_l) + beta_l), which is
    exactly w~ = gamma * w, b~ = gamma * b + beta. The output layer is zero-initialised, so every
    object starts undeformed. All layers are :class:`LipschitzLinear`; :meth:`lipschitz_bound`
    returns the product of their bounds (the regulariser of Sec. IV-B).
    """

    def __init__(
        self,
        coord_dim: int,
        latent_dim: int,
        width: int,
        depth: int,
        num_frequencies: int,
        generator: torch.Generator | None,
    ) -> None:
        super().__init__()
        self.width, self.depth = width, depth
        self.encoding = FourierEncoding(coord_dim, num_frequencies)
        dims = [self.encoding.out_dim] + [width] * depth
        self.hidden = nn.ModuleList(LipschitzLinear(a, b, generator) for a, b in pairwise(dims))
        self.head = LipschitzLinear(width, coord_dim, generator, zero_init=True)
        self.film = nn.ModuleList(
            [
                LipschitzLinear(latent_dim, width, generator),
                LipschitzLinear(width, 2 * width * depth, generator),
            ]
        )

    def modulation(self, z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """z [..., d_z] -> gamma, beta [..., depth, width]."""
        out = self.film[1](F.silu(self.film[0](z)))  # [..., 2 depth width]
        gamma, beta = out.unflatten(-1, (2, self.depth, self.width)).unbind(-3)
        return 1.0 + gamma, beta

    def forward(self, x: torch.Tensor, z: torch.Tensor, rows: torch.Tensor | None = None) -> torch.Tensor:
        """x [..., P, D], z [..., d_z] (broadcast over P) -> Delta [..., P, D].

        ``rows`` [B]: z is a table [R, d_z] and x [B, P, D] reads its row ``rows[b]``. The modulation is
        then computed once per row, not once per point: training draws 2048-4096 points of 20-30
        images a step, and z -> {gamma, beta} (d_z -> W -> 2 depth W) costs more than the base MLP.
        """
        gamma, beta = self.modulation(z)  # [..., depth, W]
        # per layer [..., W]; a table's rows are gathered layer by layer, so the backward accumulates
        # into [R, W] tables instead of zero-filling a [B, depth, W] gradient per layer
        gammas, betas = gamma.unbind(-2), beta.unbind(-2)
        if rows is not None:
            gammas, betas = [g[rows] for g in gammas], [b[rows] for b in betas]  # [B, W] each
        h = self.encoding(x)
        for layer, g, b in zip(self.hidden, gammas, betas):
            g, b = g[..., None, :], b[..., None, :]
            y = layer(h)  # [..., P, W], or [1, P, W] for a grid shared by every state
            if torch.is_grad_enabled():
                h = F.silu(g * y + b)
            else:  # the same numbers, written into one tensor (see _silu)
                y = y.mul_(g) if torch.broadcast_shapes(y.shape, g.shape) == y.shape else g * y
                h = _silu(y.add_(b))
        return self.head(h)

    def lipschitz_bound(self) -> torch.Tensor:
        """prod_l softplus(c_l) over every layer (Liu et al. 2022, Eq. 9)."""
        bound = torch.ones(())
        for layer in [*self.hidden, self.head, *self.film]:
            bound = bound * layer.bound().squeeze()
        return bound
