"""Training is a function of its data, config and seed: two trainings of the same task's recipe on the
same demonstrations and seed write the same weights, bit for bit (one torch thread, as ``langcompo
train`` runs)."""

from pathlib import Path

import torch
from safetensors.torch import load_file

from langcompo.pipeline import train, with_recipe
from langcompo.sim.spec import load_task
from tests.tiny_run import TINY, tiny_run


def _weights(folder: Path) -> dict[str, torch.Tensor]:
    tensors: dict[str, torch.Tensor] = {}
    for path in sorted(folder.rglob("*.safetensors")):
        tensors |= {f"{path.relative_to(folder)}:{k}": v for k, v in load_file(path).items()}
    return tensors


def test_training_twice_on_the_same_data_and_seed_gives_identical_weights(tmp_path_factory):
    first = tiny_run(tmp_path_factory.getbasetemp() / "tiny_ball_in_box")  # shared with the shell's tests
    data = Path(first.header["dataset"])
    again = train("ball_in_box", data, tmp_path_factory.mktemp("again") / "run",
                  with_recipe(TINY, load_task("ball_in_box")))
    a, b = _weights(first.folder), _weights(again.folder)
    assert len(a) > 10 and a.keys() == b.keys()
    different = [k for k in a if not torch.equal(a[k], b[k])]
    assert different == [], f"{len(different)} tensors differ, first {different[:3]}"
    reseeded = train("ball_in_box", data, tmp_path_factory.mktemp("reseeded") / "run",
                     with_recipe(TINY, load_task("ball_in_box")).with_overrides({"seed": 1}))
    assert any(not torch.equal(a[k], v) for k, v in _weights(reseeded.folder).items())
