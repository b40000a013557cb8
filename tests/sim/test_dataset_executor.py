"""Dataset files (layout, validation, resume) and the executor's trajectory cutting."""

import h5py
import numpy as np
import pytest

from langcompo.data.dataset import append_demo, finish, load_dataset, open_for_writing, partial_path
from langcompo.errors import DatasetError
from langcompo.sim.executor import split_at_gripper_edges
from langcompo.types import Demo


def _demo(seed: int, T: int = 12) -> Demo:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(T, 4))
    return Demo(
        image=rng.integers(0, 255, (16, 16, 3), dtype=np.uint8),
        segmentation=rng.integers(0, 3, (16, 16)).astype(np.int32),
        coarse_masks=rng.random((2, 16, 16)) > 0.5,
        tcp_pos=rng.normal(size=(T, 3)).astype(np.float32),
        tcp_quat=(q / np.linalg.norm(q, axis=1, keepdims=True)).astype(np.float32),
        gripper=np.where(np.arange(T) < 6, 1.0, -1.0).astype(np.float32),
        phases=np.array([0, 6], np.int32),
        seed=seed,
        instances=["a", "b"],
        slot_ids=np.array([1, 2], np.int32),
        object_pos=rng.normal(size=(2, 3)).astype(np.float32),
    )


HEADER = {"task": "ball_in_box", "spec_digest": "abc", "split": "train", "seed": 0, "requested": 3}


def test_round_trip_and_provenance_checks(tmp_path):
    path = tmp_path / "d.h5"
    f, done = open_for_writing(path, HEADER, overwrite=False)
    assert done == 0
    for k in range(3):
        append_demo(f, k, _demo(k), f'{{"k": {k}}}')
    finish(f, path, {"failed": 1})
    ds = load_dataset(path, task="ball_in_box", spec_digest="abc")
    assert len(ds) == 3 and ds.meta["dropped"] == {"failed": 1}
    np.testing.assert_array_equal(ds.demos[2].tcp_pos, _demo(2).tcp_pos)
    assert ds.stack("tcp_pos").shape == (3, 12, 3)
    with pytest.raises(DatasetError, match="holds ball_in_box demonstrations, not cup_on_paper"):
        load_dataset(path, task="cup_on_paper")
    with pytest.raises(DatasetError, match="another version"):
        load_dataset(path, task="ball_in_box", spec_digest="zzz")
    with pytest.raises(DatasetError, match="exists; pass --overwrite"):
        open_for_writing(path, HEADER, overwrite=False)


def test_partial_file_resumes_and_is_not_loadable(tmp_path):
    path = tmp_path / "d.h5"
    f, _ = open_for_writing(path, HEADER, overwrite=False)
    append_demo(f, 0, _demo(0), "{}")
    f.close()  # interrupted
    with pytest.raises(DatasetError, match="unfinished: rerun collect to resume"):
        load_dataset(path)
    f, done = open_for_writing(path, HEADER, overwrite=False)
    assert done == 1
    f.close()
    f, done = open_for_writing(path, {**HEADER, "seed": 5}, overwrite=False)  # other request: restart
    assert done == 0
    f.close()
    assert partial_path(path).exists() and not path.exists()


def test_corrupted_and_foreign_files_are_rejected(tmp_path):
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not hdf5 at all")
    with pytest.raises(DatasetError, match="not a readable HDF5"):
        load_dataset(junk)
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f.attrs["format"] = "something-else"
    with pytest.raises(DatasetError, match="not a langcompo demonstration dataset"):
        load_dataset(other)
    path = tmp_path / "d.h5"
    f, _ = open_for_writing(path, HEADER, overwrite=False)
    append_demo(f, 0, _demo(0), "{}")
    finish(f, path, {})
    with h5py.File(path, "a") as f:
        del f["demos/demo_00000/tcp_quat"]
    with pytest.raises(DatasetError, match="corrupted"):
        load_dataset(path)


def test_trajectory_is_cut_at_gripper_edges():
    T = 10
    pos = np.arange(T * 3, dtype=float).reshape(T, 3)
    quat = np.tile([1.0, 0, 0, 0], (T, 1))
    grip = np.array([0.9, 0.8, 0.1, -0.2, -0.9, -1.0, -0.5, 0.3, 0.7, 1.0])  # a predicted, continuous channel
    segs = split_at_gripper_edges(pos, quat, grip)
    assert [len(s.pos) for s in segs] == [3, 4, 3]
    assert [s.gripper for s in segs] == [1.0, -1.0, 1.0]
    assert [s.then_gripper for s in segs] == [-1.0, 1.0, None]
    np.testing.assert_array_equal(np.concatenate([s.pos for s in segs]), pos)
