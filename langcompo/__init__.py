"""langcompo: compositional motion generation from a few demonstrations.

Implements Tekden & Bekiroglu, "Compositional Motion Generation from Demonstration with
Object-Centric Neural Fields": a spatial mixture-of-experts of neural fields (``scene/``), latent
relabeling and search (``scene/search.py``), a temporal mixture-of-experts motion model
(``motion/``), text-grounded segmentation (``segment/``) and ManiSkill tasks (``sim/``).

Packages: ``sim``, ``segment``, ``scene``, ``motion`` (the stages, which never import the glue),
``pipeline`` (the glue: training, runs, the one episode runner), ``evaluate``, ``trial`` and
``shell`` (on top of the pipeline); ``cli.py`` beside the package is the command line.

The Python API (README, "Python API"), imported on first use so that ``import langcompo`` stays
cheap: :func:`load_run`, :func:`generate` and :func:`execute` (:mod:`langcompo.api`);
:class:`Run`, :class:`Result`, :func:`train` and :func:`execute_many` (:mod:`langcompo.pipeline`);
:func:`instruction_prompts` (:mod:`langcompo.segment.instruction`).
"""

import importlib

__version__ = "0.1.0"

# name -> the module it is imported from on first use
_EXPORTS = {
    "load_run": "langcompo.api",
    "generate": "langcompo.api",
    "execute": "langcompo.api",
    "Run": "langcompo.pipeline",
    "Result": "langcompo.pipeline",
    "train": "langcompo.pipeline",
    "execute_many": "langcompo.pipeline",
    "instruction_prompts": "langcompo.segment.instruction",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> object:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'langcompo' has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
