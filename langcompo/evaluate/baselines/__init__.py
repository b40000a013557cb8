"""The paper's image-conditioned baselines (Sec. V-A, Table I) as trainable policies.

``cnn_film`` (CNN feature -> FiLM trajectory generator of the proposed method, w/o gating),
``cnn_cnmp`` (Conditional Neural Movement Primitives with a CNN), ``diffusion_policy`` (a 1-D
temporal U-Net diffusion model over the trajectory, DDPM training / DDIM sampling), ``nfmp``
(NFMP (Grid): CNN-FiLM's network over the raw scalar t, trained on the 3^n grid of task
parameters) and ``dino_film`` (frozen DINO features -> the same FiLM generator). Each trains end-to-end from
images and demonstrations with :func:`train_baseline` and generates
:class:`~langcompo.types.Trajectory` objects like the motion model::

    cfg = baseline_config("cnn_film", max_steps=500)
    policy = train_baseline("cnn_film", images, tcp_pos, tcp_quat, gripper, cfg, out_dir=folder, seed=0)
    trajectory = policy.generate(image, seed=0)
    policy = BaselinePolicy.load(folder)

Each baseline is declared once, in :mod:`~langcompo.evaluate.baselines.registry` (its config
class, network builder and table label). May import: ``motion`` (the FiLM trajectory generator),
the shared modules; never ``pipeline`` or the rest of ``evaluate``.
"""

from langcompo.evaluate.baselines.config import (
    BaselineConfig,
    CNMPConfig,
    CNNEncoderConfig,
    CNNFiLMConfig,
    DiffusionConfig,
    DINOFiLMConfig,
    NFMPConfig,
)
from langcompo.evaluate.baselines.policy import BaselinePolicy
from langcompo.evaluate.baselines.registry import (
    BASELINES,
    REGISTRY,
    BaselineSpec,
    baseline_config,
    build_net,
)
from langcompo.evaluate.baselines.train import train_baseline

__all__ = [
    "BASELINES",
    "BaselineConfig",
    "BaselinePolicy",
    "BaselineSpec",
    "REGISTRY",
    "build_net",
    "CNMPConfig",
    "CNNEncoderConfig",
    "CNNFiLMConfig",
    "DINOFiLMConfig",
    "DiffusionConfig",
    "NFMPConfig",
    "baseline_config",
    "train_baseline",
]
