"""Importers: demonstrations recorded elsewhere turned into langcompo's HDF5 dataset.

- :mod:`.maniskill`: ManiSkill's own ``trajectory.h5`` + ``.json`` files (its motion-planning
  solutions, ``RecordEpisode``), replayed in the task's environment.

May import :mod:`langcompo.sim` and the shared types; nothing above the simulation stage.
"""

from langcompo.importers.maniskill import ImportReport, import_maniskill

__all__ = ["ImportReport", "import_maniskill"]
