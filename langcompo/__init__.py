"""langcompo: compositional motion generation from a few demonstrations.

Implements Tekden & Bekiroglu, "Compositional Motion Generation from Demonstration with
Object-Centric Neural Fields": a spatial mixture-of-experts of neural fields (``scene/``), latent
relabeling and search (``scene/search.py``), a temporal mixture-of-experts motion model
(``motion/``), text-grounded segmentation (``segment/``) and ManiSkill tasks (``sim/``).

Packages: ``sim``, ``segment``, ``scene``, ``motion`` (the stages, which never import the glue),
``pipeline`` (the glue: training, runs, the one episode runner), ``evaluate``, ``trial`` and
``shell`` (on top of the pipeline); ``cli.py`` beside the package is the command line.
"""

__version__ = "0.1.0"
