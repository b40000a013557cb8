"""The one registry of the baselines: a method is declared once, by its config class's ``METHOD``.

Each :class:`BaselineSpec` pairs a config class with the builder of its network and the label the
tables print; the config (``config_class``, ``baseline_config``), the network
(:func:`build_net`), the checkpoint kind and the evaluation's method list
(:mod:`langcompo.evaluate.methods`) are all looked up here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from langcompo.evaluate.baselines.base import BaselineNet
from langcompo.evaluate.baselines.cnmp import CNMPNet
from langcompo.evaluate.baselines.cnn_film import CNNFiLMNet
from langcompo.evaluate.baselines.config import (
    BaselineConfig,
    CNMPConfig,
    CNNFiLMConfig,
    DiffusionConfig,
    DINOFiLMConfig,
    NFMPConfig,
)
from langcompo.evaluate.baselines.diffusion import DiffusionNet
from langcompo.evaluate.baselines.dino_film import DINOFiLMNet, FrozenBackbone


@dataclass(frozen=True)
class BaselineSpec:
    """A baseline: its config class (whose ``METHOD`` is its name), network builder and table label.

    grid: trained on the 3^n grid over the task parameters (one training size, the grid's)
    instead of the first n demonstrations of the corners-first training pool.
    """

    config: type[BaselineConfig]
    build: Callable[[BaselineConfig, int], BaselineNet]  # (config, T) -> the untrained network
    label: str
    grid: bool = False

    @property
    def name(self) -> str:
        return self.config.METHOD


def _dino_film(config: DINOFiLMConfig, num_steps: int) -> DINOFiLMNet:
    """DINO-FiLM with its frozen backbone loaded from ``config.dino_path``."""
    return DINOFiLMNet(config, num_steps, FrozenBackbone.load(config))


REGISTRY: dict[str, BaselineSpec] = {}


def register(spec: BaselineSpec) -> BaselineSpec:
    """Add ``spec``; a second baseline of the same name is a ``ValueError``."""
    if spec.name in REGISTRY:
        raise ValueError(f"baseline {spec.name!r} is registered twice")
    REGISTRY[spec.name] = spec
    return spec


for _spec in (
    BaselineSpec(CNNFiLMConfig, CNNFiLMNet, "CNN-FiLM"),
    BaselineSpec(CNMPConfig, CNMPNet, "CNN-CNMP"),
    BaselineSpec(DiffusionConfig, DiffusionNet, "Diffusion Policy"),
    BaselineSpec(NFMPConfig, CNNFiLMNet, "NFMP (Grid)", grid=True),  # CNN-FiLM's network on raw t
    BaselineSpec(DINOFiLMConfig, _dino_film, "DINO-FiLM"),
):
    register(_spec)

BASELINES: tuple[str, ...] = tuple(REGISTRY)  # Table I's order


def baseline_spec(method: str) -> BaselineSpec:
    """The spec of ``method``; ``ValueError`` naming the known baselines otherwise."""
    if method not in REGISTRY:
        raise ValueError(f"unknown baseline {method!r}; expected one of {list(REGISTRY)}")
    return REGISTRY[method]


def config_class(method: str) -> type[BaselineConfig]:
    """The config class of ``method``; ``ValueError`` naming the known methods otherwise."""
    return baseline_spec(method).config


def baseline_config(method: str, **overrides: object) -> BaselineConfig:
    """The default config of ``method`` with ``overrides`` applied (validated)."""
    cls = config_class(method)
    known = set(cls.__dataclass_fields__)
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ValueError(f"{method}: unknown config fields {unknown}")
    return cls(**overrides)


def build_net(config: BaselineConfig, num_steps: int) -> BaselineNet:
    """The untrained network of ``config.METHOD`` for T = ``num_steps`` (loads DINO for dino_film)."""
    return baseline_spec(config.METHOD).build(config, num_steps)
