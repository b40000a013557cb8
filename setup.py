"""setuptools' package list, which pyproject.toml cannot state declaratively here: every langcompo*
package under the repository (namespace ones too: langcompo/sim has no __init__.py), plus
langcompo.tasks and langcompo.prompts, the data-only packages that pyproject.toml's package-dir maps
to the top-level tasks/ and prompts/ folders."""

from setuptools import find_namespace_packages, setup

packages = find_namespace_packages(
    include=["langcompo*"], exclude=["*__pycache__", "langcompo.segment.weights*"]
)
setup(packages=[*packages, "langcompo.tasks", "langcompo.prompts"])
