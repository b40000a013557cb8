"""A user's own recordings: a folder written from a recorded dataset, read back, trained on."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from langcompo.data.dataset import Dataset, load_dataset
from langcompo.errors import DatasetError
from langcompo.importers.folder import CSV_COLUMNS, edge_phase_starts, import_folder
from langcompo.sim.spec import load_task


def write_folder(dataset: Dataset, root: Path, masks: bool = True, phases: bool = True) -> None:
    """Write ``dataset`` in the folder layout of :mod:`langcompo.importers.folder`."""
    spec = load_task(dataset.task)
    for k, d in enumerate(dataset.demos):
        folder = root / f"rec_{k:03d}"
        (folder / "masks").mkdir(parents=True)
        cv2.imwrite(str(folder / "image.png"), d.image[..., ::-1])
        if masks:
            for slot, m in zip(spec.slots, d.true_masks()):
                cv2.imwrite(str(folder / "masks" / f"{slot.name}.png"), m.astype(np.uint8) * 255)
        else:
            (folder / "masks").rmdir()
        rows = np.c_[np.arange(d.T) * 0.05, d.tcp_pos, d.tcp_quat, d.gripper]
        header = ",".join(CSV_COLUMNS)
        np.savetxt(folder / "trajectory.csv", rows, delimiter=",", header=header, comments="", fmt="%.9g")
        if phases:
            (folder / "phases.json").write_text(json.dumps({"starts": d.phases.tolist()}))
        (folder / "meta.json").write_text(json.dumps({"instances": d.instances, "seed": d.seed}))


@pytest.fixture(scope="module")
def recorded_path(tmp_path_factory) -> Path:
    from langcompo.sim.collect import collect

    path = tmp_path_factory.mktemp("rec") / "bib.h5"
    collect("ball_in_box", 3, "train", 0, path)
    return path


@pytest.fixture()
def recorded(recorded_path: Path) -> Dataset:
    return load_dataset(recorded_path)


@pytest.mark.sim
def test_round_trip_keeps_every_array(recorded: Dataset, tmp_path: Path) -> None:
    write_folder(recorded, tmp_path / "recs")
    assert import_folder(tmp_path / "recs", "ball_in_box", tmp_path / "out.h5") == 3
    back = load_dataset(tmp_path / "out.h5", task="ball_in_box")
    for a, b in zip(recorded.demos, back.demos):
        assert np.array_equal(a.image, b.image)
        assert np.array_equal(a.true_masks(), b.true_masks())
        assert np.array_equal(a.coarse_masks, b.coarse_masks)
        assert np.array_equal(a.phases, b.phases) and np.array_equal(a.gripper, b.gripper)
        np.testing.assert_allclose(b.tcp_pos, a.tcp_pos, atol=1e-7)
        np.testing.assert_allclose(b.tcp_quat, a.tcp_quat, atol=1e-7)
        assert b.instances == a.instances and b.seed == a.seed


@pytest.mark.sim
def test_gripper_edge_rule_matches_the_recorded_phases(recorded: Dataset, tmp_path: Path) -> None:
    spec = load_task("ball_in_box")
    for d in recorded.demos:  # the scripted demonstrations are already aligned: the rule must find them
        starts = edge_phase_starts(d.gripper, spec, tmp_path)
        assert np.abs(np.asarray(starts) - d.phases).max() <= 1
    write_folder(recorded, tmp_path / "recs", phases=False)
    import_folder(tmp_path / "recs", "ball_in_box", tmp_path / "out.h5")
    back = load_dataset(tmp_path / "out.h5")
    assert all(len(d.tcp_pos) == spec.T for d in back.demos)


@pytest.mark.sim
def test_bad_folders_name_the_first_bad_file(recorded: Dataset, tmp_path: Path) -> None:
    write_folder(recorded, tmp_path / "recs")
    (tmp_path / "recs" / "rec_001" / "image.png").unlink()
    with pytest.raises(DatasetError, match=r"rec_001/image.png"):
        import_folder(tmp_path / "recs", "ball_in_box", tmp_path / "out.h5")
    write_folder(recorded, tmp_path / "recs2")
    csv = tmp_path / "recs2" / "rec_002" / "trajectory.csv"
    lines = csv.read_text().splitlines()
    lines[3], lines[4] = lines[4], lines[3]  # time goes back
    csv.write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetError, match=r"rec_002/trajectory.csv: time is not strictly increasing"):
        import_folder(tmp_path / "recs2", "ball_in_box", tmp_path / "out.h5")
    write_folder(recorded, tmp_path / "recs3")
    (tmp_path / "recs3" / "rec_000" / "phases.json").write_text(json.dumps({"starts": [0, 5]}))
    with pytest.raises(DatasetError, match=r"rec_000/phases.json"):
        import_folder(tmp_path / "recs3", "ball_in_box", tmp_path / "out.h5")
    assert not (tmp_path / "out.h5").exists() and not list(tmp_path.glob("*.partial"))


@pytest.mark.sim
@pytest.mark.slow
def test_training_on_the_folder_gives_the_same_med(
    recorded_path: Path, recorded: Dataset, tmp_path: Path
) -> None:
    from langcompo.evaluate.metrics import heldout_med
    from langcompo.evaluate.policies import OursPolicy
    from langcompo.pipeline import train
    from tests.tiny_run import TINY

    write_folder(recorded, tmp_path / "recs")
    import_folder(tmp_path / "recs", "ball_in_box", tmp_path / "folder.h5")
    spec = load_task("ball_in_box")
    meds = []
    for name, data in (("orig", recorded_path), ("folder", tmp_path / "folder.h5")):
        run = train("ball_in_box", data, tmp_path / name, TINY)
        meds.append(heldout_med(OursPolicy(run, "ours", "oracle"), spec, recorded)["mean"])
    assert np.isfinite(meds[0]) and meds[0] > 0
    assert meds[0] == pytest.approx(meds[1], abs=1e-6)
