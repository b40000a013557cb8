"""One training step of the temporal MoE at PickCube's size, FiLM pooled per layer or all at once.

    .venv/bin/python -m bench.motion_step [--steps 300] [--rounds 3]

B 16 pairs, T 68 steps, N 2 objects, H 128, 3 layers, one torch thread. ``per layer`` is
:meth:`TemporalMoE.forward` (:meth:`TemporalMoE.film_at`); ``all at once`` pools every layer's
gamma, beta with one einsum and slices the [B, T, 2, layers, H] result, as the model did before.
Both give the same forward outputs; prints milliseconds per step, alternating the two per round.
"""

from __future__ import annotations

import argparse
import time

import torch
from torch.nn import functional as F

from langcompo.motion import MotionConfig
from langcompo.motion.modeling import STATE_DIM, TemporalMoE, gaussian_nll
from langcompo.motion.training import gating_entropy

B, T, N, D_Z = 16, 68, 2, 15


def pooled_at_once(m: TemporalMoE, z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    film, _, w = m.conditioning(z)  # film [B, N, 2, L, H]
    b, layers, hidden = z.shape[0], m.config.num_layers, m.config.hidden
    pooled = torch.einsum("btn,bnf->btf", w, film.reshape(b, N, -1)).reshape(b, T, 2, layers, hidden)
    gamma, beta = 1 + pooled[:, :, 0], pooled[:, :, 1]
    h = m.features.expand(b, *m.features.shape)
    for l, layer in enumerate(m.layers):
        h = F.silu(gamma[:, :, l] * layer(h) + beta[:, :, l])
    out = m.head(h)
    return out[..., :STATE_DIM], F.softplus(out[..., STATE_DIM:]) + m.config.sigma_floor, w


def ms_per_step(m: TemporalMoE, forward, steps: int) -> float:
    z, x = torch.randn(160, N, D_Z), torch.randn(160, T, STATE_DIM)
    opt = torch.optim.Adam(m.parameters(), lr=1e-3)
    for i in range(steps + 20):  # 20 warm-up steps
        if i == 20:
            start = time.perf_counter()
        pick = torch.randperm(160)[:B]
        mu, sigma, w = forward(z[pick])
        loss = gaussian_nll(x[pick], mu, sigma) + 0.1 * gating_entropy(w)
        opt.zero_grad()
        loss.backward()
        opt.step()
    return 1000 * (time.perf_counter() - start) / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    m = TemporalMoE(MotionConfig(read_from=(8, 8)), N, D_Z, T)
    m.reset_parameters(torch.Generator().manual_seed(0))
    with torch.no_grad():
        z = torch.randn(4, N, D_Z)
        assert torch.equal(m(z)[0], pooled_at_once(m, z)[0])
    for _ in range(args.rounds):
        old = ms_per_step(m, lambda z: pooled_at_once(m, z), args.steps)
        new = ms_per_step(m, m, args.steps)
        print(f"all at once {old:.1f} ms/step, per layer {new:.1f} ms/step")


if __name__ == "__main__":
    main()
