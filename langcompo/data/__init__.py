"""Demonstration datasets: the HDF5 layout, its validation, loading and writing.

Everything that reads demonstrations (training, the importers, evaluation, the benchmarks) uses
this package; none of it needs the simulator: importing it loads neither ManiSkill nor SAPIEN nor
torch. The collector in ``sim`` writes through it.

May import: the shared modules (``errors``, ``types``) and the simulator-free data modules of
``sim`` (``spec``, ``objects``, ``scan``, ``instance_record``). Never a stage's model code, nor the glue.
"""
