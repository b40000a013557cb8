"""Every command given corrupted or hostile input ends in exit code 2 with one ``error:`` line (or Typer's
short usage message for a bad option), never a traceback, and writes nothing.

Inputs are the real ones (the shipped run folder, a task spec, a sweep manifest, a trial script, the
instance file, an image, a dataset file) truncated, replaced by random bytes or text, or parsed and
given a wrong value; plus paths that are folders or missing, and option values out of range. Where a
mutated file may still be valid (a key deleted that has a default), the command may instead reach the
point where it would train, simulate, segment or generate: that entry point is replaced by a sentinel
(:class:`StartedWork`) so no example does real work, and reaching it counts as accepting the input.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest
import yaml
from cli_data import fake_dataset
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from langcompo.app import main

ROOT = Path(__file__).resolve().parents[2]
MODEL = ROOT / "tasks" / "models" / "ball_in_box"
IMAGE = ROOT / "tasks" / "examples" / "ball_in_box" / "scene.png"
FUZZ = settings(deadline=None,  # examples and randomness: tests/conftest.py's hypothesis profile
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


class StartedWork(Exception):  # noqa: N818 - a sentinel, not an error
    """Raised where a command would start training, simulating, segmenting or generating."""


def _stop(*args: Any, **kwargs: Any) -> None:
    raise StartedWork


@pytest.fixture
def no_work(monkeypatch) -> None:
    """Replace each command's expensive entry points (reached only by input the checks accepted)."""
    from importlib import import_module

    m = {name: import_module(f"langcompo.{name}") for name in [
        "evaluate.data", "evaluate.metrics", "evaluate.sweep", "importers.maniskill", "pipeline",
        "pipeline.run", "pipeline.train", "segment.command", "sim.collect", "sim.spec", "shell",
        "trial.command"]}
    for module, name in [
        (m["pipeline.train"], "train_scene_model"), (m["sim.collect"], "_envs"),
        (m["sim.collect"], "make_task_env"), (m["importers.maniskill"], "make_task_env"),
        (m["evaluate.metrics"], "heldout_med"), (m["pipeline.run"].Run, "generate"),
        (m["pipeline"], "execute_many"), (m["pipeline"], "generate_from_scan"),
        (m["segment.command"], "build_segmenter"), (m["evaluate.sweep"], "ensure_task_data"),
        (m["evaluate.data"], "ensure_task_data"), (m["trial.command"], "run_trial"),
        (m["shell"], "shell_command"),
    ]:
        monkeypatch.setattr(module, name, _stop)
    # specs loaded by path register their task names; keep this test's out of the other tests
    spec = m["sim.spec"]
    monkeypatch.setattr(spec, "_LOADED_BY_PATH", dict(spec._LOADED_BY_PATH))


def _snapshot(folder: Path) -> dict[str, str]:
    """Every file and folder under ``folder`` with a digest of its content (lock files aside)."""
    return {
        str(p.relative_to(folder)): hashlib.sha1(p.read_bytes()).hexdigest() if p.is_file() else "dir"
        for p in sorted(folder.rglob("*"))
    }


def _refused(args: list[str], capsys, work: Path, valid_possible: bool = False,
             ok_codes: tuple[int, ...] = (2,)) -> str:
    """Run ``langcompo ARGS`` in-process; assert one error line (or a short usage message) and exit 2,
    no traceback, and nothing changed under ``work``. With ``valid_possible`` the input may be
    accepted: reaching a :class:`StartedWork` sentinel then passes too."""
    before = _snapshot(work)
    try:
        with pytest.raises(SystemExit) as info:
            main([str(a) for a in args])
    except StartedWork:
        assert valid_possible, f"{args}: accepted the input and started work"
        capsys.readouterr()
        return ""
    captured = capsys.readouterr()
    output = captured.out + captured.err
    assert "Traceback" not in output, (args, output)
    assert info.value.code in ok_codes, (args, info.value.code, output)
    if info.value.code == 2:
        lines = [line for line in output.strip().splitlines() if not line.startswith("warning:")]
        usage = "Usage: langcompo" in output and len(lines) <= 12
        assert usage or (len(lines) == 1 and lines[0].startswith("error: ")), (args, output)
    assert _snapshot(work) == before, (args, output)
    return output


# ---- the corruptions -----------------------------------------------------------------------------------

def corrupted_bytes(original: bytes) -> st.SearchStrategy[bytes]:
    """``original`` cut short, or random bytes (empty included)."""
    return st.one_of(
        st.integers(0, len(original) - 1).map(lambda n: original[:n]),
        st.binary(max_size=600),
    )


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=True) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=8,
)


def _paths(tree: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path into a parsed JSON/YAML document (mapping keys and list indices)."""
    items = tree.items() if isinstance(tree, dict) else enumerate(tree) if isinstance(tree, list) else []
    out = []
    for key, value in items:
        out.append((*prefix, key))
        out.extend(_paths(value, (*prefix, key)))
    return out


@st.composite
def mutated(draw: Callable, tree: Any) -> Any:
    """``tree`` (a parsed document) with one entry deleted or given a random value."""
    tree = json.loads(json.dumps(tree))
    path = draw(st.sampled_from(_paths(tree)))
    parent = tree
    for key in path[:-1]:
        parent = parent[key]
    if draw(st.booleans()):
        del parent[path[-1]]
    else:
        parent[path[-1]] = draw(JSON_VALUES)
    return tree


def text_variants(original: str, dump: Callable[[Any], str]) -> st.SearchStrategy[tuple[bytes, bool]]:
    """A text file's corruptions as ``(content, may_be_valid)``: cut short, random bytes or text, or
    parsed with one value deleted or changed (those may still be valid)."""
    tree = yaml.safe_load(original)
    return st.one_of(
        st.integers(0, len(original) - 1).map(lambda n: (original[:n].encode(), True)),
        st.binary(max_size=300).map(lambda b: (b, True)),
        st.text(max_size=200).map(lambda t: (t.encode(), True)),
        mutated(tree).map(lambda t: (dump(t).encode(), True)),
    )


def _yaml(tree: Any) -> str:
    return yaml.safe_dump(tree, sort_keys=False)


# ---- images ------------------------------------------------------------------------------------------

@FUZZ
@given(content=corrupted_bytes(IMAGE.read_bytes()), command=st.sampled_from(["generate", "segment"]))
def test_a_corrupted_image_is_one_line(content: bytes, command: str, tmp_path, capsys, no_work) -> None:
    image = tmp_path / "scene.png"
    image.write_bytes(content)
    args = {"generate": ["generate", image, "--model", MODEL, "--out", tmp_path / "o"],
            "segment": ["segment", image, "-p", "ball", "--out", tmp_path / "o"]}[command]
    _refused(args, capsys, tmp_path)


# ---- datasets ----------------------------------------------------------------------------------------

def _set_attr(name: str, value: Any) -> Callable[[h5py.File], None]:
    def change(f: h5py.File) -> None:
        f.attrs[name] = value
    return change


def _replace_array(name: str, value: np.ndarray) -> Callable[[h5py.File], None]:
    def change(f: h5py.File) -> None:
        group = f["demos"]["demo_00001"]
        del group[name]
        group[name] = value
    return change


def _delete(path: str) -> Callable[[h5py.File], None]:
    def change(f: h5py.File) -> None:
        del f[path]
    return change


def _set_demo_attr(name: str, value: Any) -> Callable[[h5py.File], None]:
    def change(f: h5py.File) -> None:
        f["demos"]["demo_00000"].attrs[name] = value
    return change


def _empty_demos(f: h5py.File) -> None:
    for name in list(f["demos"]):
        del f["demos"][name]


def _demos_not_a_group(f: h5py.File) -> None:
    del f["demos"]
    f["demos"] = np.zeros(3)


# Each of these makes a dataset that langcompo must refuse.
DATASET_DAMAGE: dict[str, Callable[[h5py.File], None]] = {
    "format": _set_attr("format", "something-else"),
    "version": _set_attr("version", 99),
    "incomplete": _set_attr("complete", False),
    "other task": _set_attr("task", "cup_on_paper"),
    "other digest": _set_attr("spec_digest", "0000"),
    "instances attr not JSON": _set_attr("instances", "{not json"),
    "views attr a number": _set_attr("views", "[1, 2]"),
    "no demos": _empty_demos,
    "demos not a group": _demos_not_a_group,
    "no tcp_pos": _delete("demos/demo_00001/tcp_pos"),
    "no image": _delete("demos/demo_00000/image"),
    "nan tcp_pos": _replace_array("tcp_pos", np.full((100, 3), np.nan, np.float32)),
    "short tcp_pos": _replace_array("tcp_pos", np.zeros((7, 3), np.float32)),
    "zero quaternions": _replace_array("tcp_quat", np.zeros((100, 4), np.float32)),
    "image of another size": _replace_array("image", np.zeros((64, 64, 3), np.uint8)),
    "image of floats": _replace_array("image", np.zeros((128, 128, 3), np.float32)),
    "masks of another count": _replace_array("coarse_masks", np.zeros((3, 128, 128), bool)),
    "string segmentation": _replace_array("segmentation", np.array([b"x"] * 4)),
    "instances attr not JSON (demo)": _set_demo_attr("instances", "[tennis"),
    "unknown instance": _set_demo_attr("instances", '["tennis_ball", "no_such_box"]'),
    "seed a string": _set_demo_attr("seed", "zero"),
    "no layout": lambda f: f["demos"]["demo_00000"].attrs.__delitem__("layout"),
}


def _loads(path: Path) -> bool:
    """Whether the dataset at ``path`` still loads whole."""
    from langcompo.data.dataset import load_dataset
    from langcompo.errors import LangcompoError

    try:
        load_dataset(path)
    except LangcompoError:
        return False
    return True


@pytest.fixture(scope="module")
def dataset_bytes(tmp_path_factory) -> bytes:
    return fake_dataset(tmp_path_factory.mktemp("data") / "d.h5").read_bytes()


def _dataset_commands(data: Path, work: Path) -> dict[str, list]:
    return {
        "train": ["train", "ball_in_box", "--data", data, "--out", work / "run", "--segmenter", "oracle"],
        "replay": ["replay", data],
        "med": ["med", "--model", MODEL, "--data", data],
        "import maniskill": ["import", "maniskill", data, "--task", "pick_cube", "--out", work / "o.h5"],
    }


@FUZZ
@given(data=st.data(), command=st.sampled_from(["train", "replay", "med", "import maniskill"]))
def test_a_corrupted_dataset_is_one_line(data, command: str, dataset_bytes: bytes, tmp_path, capsys,
                                         no_work) -> None:
    path = tmp_path / "d.h5"
    kind = data.draw(st.sampled_from(["bytes", "damage"]))
    if kind == "bytes":
        path.write_bytes(data.draw(corrupted_bytes(dataset_bytes)))
        assume(not _loads(path))  # a cut inside the file's trailing free space leaves it whole
    else:
        path.write_bytes(dataset_bytes)
        with h5py.File(path, "a") as f:
            DATASET_DAMAGE[data.draw(st.sampled_from(sorted(DATASET_DAMAGE)))](f)
    if command == "import maniskill":  # ManiSkill's metadata beside it: corrupted too, or plausible
        plausible = (b'{"env_info": {"env_id": "PickCube-v1", "env_kwargs": {}}, "episodes": '
                     b'[{"episode_id": 0, "control_mode": "pd_ee_delta_pos", "episode_seed": 0}]}')
        meta = data.draw(st.one_of(st.binary(max_size=200), JSON_VALUES.map(lambda v: json.dumps(v).encode()),
                                   st.just(plausible)))
        path.with_suffix(".json").write_bytes(meta)
    _refused(_dataset_commands(path, tmp_path)[command], capsys, tmp_path)


# ---- run folders -------------------------------------------------------------------------------------

def _safetensors(tensors: dict[str, tuple[int, ...]]) -> bytes:
    from safetensors.numpy import save

    return save({k: np.zeros(shape, np.float32) for k, shape in tensors.items()})


SAFETENSORS = st.dictionaries(
    st.sampled_from(["corner_0", "corner_1", "z", "errors", "weight", "x"]),
    st.lists(st.integers(0, 3), max_size=4).map(tuple), max_size=4,
).map(_safetensors)

RUN_FILES = ["run.json", "scene/config.json", "scene/weights.safetensors", "motion/weights.safetensors",
             "relabel.safetensors", "motion/config.json"]


def run_file_variants(name: str) -> st.SearchStrategy[tuple[bytes, bool]]:
    """Corruptions of the shipped run's file ``name`` as ``(content, may_be_valid)``."""
    original = (MODEL / name).read_bytes()
    if name.endswith(".safetensors"):
        return st.one_of(corrupted_bytes(original).map(lambda b: (b, False)),
                         SAFETENSORS.map(lambda b: (b, True)))
    document = json.loads(original)
    end = original.rindex(b"}")
    return st.one_of(
        st.integers(0, end).map(lambda n: (original[:n], False)),  # a strict prefix of an object
        st.binary(max_size=300).map(lambda b: (b, True)),
        JSON_VALUES.map(lambda v: (json.dumps(v).encode(), True)),
        mutated(document).map(lambda d: (json.dumps(d).encode(), True)),
    )


@pytest.fixture(scope="module")
def fuzz_dataset(tmp_path_factory) -> Path:
    return fake_dataset(tmp_path_factory.mktemp("heldout") / "heldout.h5")


@FUZZ
@given(data=st.data(), name=st.sampled_from(RUN_FILES),
       command=st.sampled_from(["generate", "execute", "med", "trial", "shell"]))
def test_a_corrupted_run_folder_file_is_one_line(data, name: str, command: str, fuzz_dataset: Path, tmp_path,
                                                 capsys, no_work) -> None:
    run = tmp_path / "run"
    if not run.exists():
        shutil.copytree(MODEL, run)
    content, valid_possible = data.draw(run_file_variants(name))
    (run / name).write_bytes(content)
    args = {
        "generate": ["generate", IMAGE, "--model", run, "--out", tmp_path / "o"],
        "execute": ["execute", "--model", run],
        "med": ["med", "--model", run, "--data", fuzz_dataset],
        "trial": ["trial", "ball_in_box", "--model", run],
        "shell": ["shell", "--model", run],
    }[command]
    try:
        _refused(args, capsys, tmp_path, valid_possible=valid_possible)
    finally:
        shutil.copy(MODEL / name, run / name)


@pytest.fixture
def unfinished_run(tmp_path, capsys, no_work) -> tuple[Path, list]:
    """A run folder whose training stopped after it wrote run.json, and the command resuming it."""
    args = ["train", "ball_in_box", "--data", fake_dataset(tmp_path / "d.h5"), "--out", tmp_path / "run",
            "--segmenter", "oracle"]
    with pytest.raises(StartedWork):
        main([str(a) for a in args])
    capsys.readouterr()
    assert (tmp_path / "run" / "run.json").is_file() and not (tmp_path / "run" / "metrics.json").exists()
    return tmp_path / "run", args


@FUZZ
@given(data=st.data())
def test_a_corrupted_metrics_file_of_a_resumed_run_is_one_line(data, unfinished_run, tmp_path,
                                                               capsys) -> None:
    """metrics.json is read when an unfinished run resumes (generate and execute do not read it)."""
    run, args = unfinished_run
    original = (MODEL / "metrics.json").read_bytes()
    content = data.draw(st.one_of(
        st.integers(0, original.rindex(b"}")).map(lambda n: original[:n]),
        st.binary(max_size=300),
        JSON_VALUES.filter(lambda v: not isinstance(v, dict)).map(lambda v: json.dumps(v).encode()),
    ))
    try:
        assume(not isinstance(json.loads(content), dict))
    except ValueError:
        pass
    (run / "metrics.json").write_bytes(content)
    output = _refused(args, capsys, tmp_path)
    assert "metrics.json" in output, output


# ---- task specs, instance files, sweep manifests, trial scripts ------------------------------------------

SPEC = (ROOT / "tasks" / "ball_in_box.yaml").read_text().replace("name: ball_in_box", "name: fuzz_task")


@FUZZ
@given(variant=text_variants(SPEC, _yaml), command=st.sampled_from(["collect", "tasks", "train"]))
def test_a_corrupted_task_spec_is_one_line(variant: tuple[bytes, bool], command: str, fuzz_dataset: Path,
                                           tmp_path, capsys, no_work) -> None:
    content, _ = variant
    folder = tmp_path / "specs"
    folder.mkdir(exist_ok=True)
    spec = folder / "fuzz_task.yaml"
    spec.write_bytes(content)
    if command == "tasks":  # a valid spec is listed (exit 0)
        _refused(["tasks", "--dir", folder], capsys, tmp_path, ok_codes=(0, 2))
    elif command == "collect":  # --grid with --split unseen: refused after the spec loaded, if it does
        _refused(["collect", spec, "--out", tmp_path / "o.h5", "--demos", "1", "--grid", "--split", "unseen"],
                 capsys, tmp_path)
    else:  # the dataset is of ball_in_box: a spec that loads is refused for it
        _refused(["train", spec, "--data", fuzz_dataset, "--out", tmp_path / "run"], capsys, tmp_path)


INSTANCES = (ROOT / "tasks" / "instances.yaml").read_text()


@FUZZ
@given(variant=text_variants(INSTANCES, _yaml), command=st.sampled_from(["collect", "execute"]))
def test_a_corrupted_instance_file_is_one_line(variant: tuple[bytes, bool], command: str, tmp_path, capsys,
                                               no_work) -> None:
    content, valid_possible = variant
    instances = tmp_path / "mine.yaml"
    instances.write_bytes(content)
    if command == "collect":
        _refused(["collect", "ball_in_box", "--out", tmp_path / "o.h5", "--instances", instances, "--grid",
                  "--split", "unseen", "--demos", "1"], capsys, tmp_path)
    else:
        _refused(["execute", "--model", MODEL, "--instances", instances], capsys, tmp_path,
                 valid_possible=valid_possible)


SWEEP = (ROOT / "tasks" / "sweeps" / "ci.yaml").read_text()


@FUZZ
@given(variant=text_variants(SWEEP, _yaml))
def test_a_corrupted_sweep_manifest_is_one_line(variant: tuple[bytes, bool], tmp_path, capsys,
                                                no_work) -> None:
    content, _ = variant
    manifest = tmp_path / "sweep.yaml"
    manifest.write_bytes(content)
    # --task names a task no manifest lists: refused once the manifest loaded, if it does
    _refused(["sweep", manifest, "--out", tmp_path / "s", "--task", "no_such_task"], capsys, tmp_path)


TRIAL = (ROOT / "prompts" / "trials" / "ball_in_box.yaml").read_text()


@FUZZ
@given(variant=text_variants(TRIAL, _yaml))
def test_a_corrupted_trial_script_is_one_line(variant: tuple[bytes, bool], tmp_path, capsys, no_work) -> None:
    content, valid_possible = variant
    script = tmp_path / "trial.yaml"
    script.write_bytes(content)
    _refused(["trial", script, "--model", MODEL], capsys, tmp_path, valid_possible=valid_possible)


# ---- paths that are folders or missing; option values out of range ----------------------------------------

def _path_cases(p: Path, work: Path) -> list[tuple[list, bool]]:
    """Each command with its input ``p`` (a folder or a missing path), and whether a folder is wanted
    there (an empty file is then the wrong kind of path too)."""
    out, data = work / "out", work / "d.h5"
    return [
        (["generate", p, "--model", MODEL, "--out", out], False),
        (["generate", IMAGE, "--model", p, "--out", out], True),
        (["generate", "--scan", p, "--model", MODEL, "--out", out], False),
        (["segment", p, "-p", "ball", "--out", out], False),
        (["train", "ball_in_box", "--data", p, "--out", out], False),
        (["train", "ball_in_box", "--data", data, "--out", out, "--config", p], False),
        (["train", "ball_in_box", "--data", data, "--out", out, "--instances", p], False),
        (["replay", p], False),
        (["med", "--model", MODEL, "--data", p], False),
        (["med", "--model", p, "--data", data], True),
        (["execute", "--model", p], True),
        (["shell", "--model", p], True),
        (["trial", p], False),
        (["trial", "ball_in_box", "--model", p], True),
        (["import", "maniskill", p, "--task", "pick_cube", "--out", out], False),
        (["import", "folder", p, "--task-spec", "cup_on_paper", "--out", work / "o.h5"], True),
        (["collect", p, "--out", work / "o.h5"], False),
        (["collect", "ball_in_box", "--out", out, "--instances", p], False),
        (["tasks", "--dir", p], True),
        (["sweep", p, "--out", out], False),
    ]


@pytest.mark.parametrize("kind", ["folder", "missing", "file"])
def test_a_path_that_is_a_folder_or_missing_is_one_line(kind: str, tmp_path, capsys, no_work,
                                                        monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    fake_dataset(tmp_path / "d.h5")
    p = tmp_path / "thing.yaml"
    if kind == "folder":
        p.mkdir()
    elif kind == "file":  # an empty file where a folder (a run, a recordings folder) is expected
        p.write_bytes(b"")
    for args, wants_folder in _path_cases(p, tmp_path):
        if kind == "file" and not wants_folder or kind == "folder" and wants_folder:
            continue
        _refused(args, capsys, tmp_path)


OUT_OF_RANGE = [
    ["collect", "ball_in_box", "--out", "o.h5", "--demos", "0"],
    ["collect", "ball_in_box", "--out", "o.h5", "--demos", "-5"],
    ["collect", "ball_in_box", "--out", "o.h5", "--split", "test"],
    ["collect", "ball_in_box", "--out", "o.h5", "--grid", "--demos", "5"],
    ["replay", "d.h5", "--limit", "0"], ["replay", "d.h5", "--limit", "-2"],
    ["execute", "--model", MODEL, "--episodes", "0"], ["execute", "--model", MODEL, "--split", "test"],
    ["execute", "--model", MODEL, "--segmenter", "nosuch"],
    ["execute", "--model", MODEL, "--episodes", "2", "--video", "v.mp4"],
    ["generate", IMAGE, "--model", MODEL, "--out", "o", "--segmenter", "oracle"],
    ["generate", IMAGE, "--model", MODEL, "--out", "o", "-p", "ball"],
    ["segment", IMAGE, "-p", "ball", "--out", "o", "--segmenter", "nosuch"],
    ["train", "ball_in_box", "--data", "d.h5", "--out", "r", "--perception", "eyes"],
    ["train", "ball_in_box", "--data", "d.h5", "--out", "r", "--segmenter", "nosuch"],
    ["med", "--model", MODEL, "--data", "d.h5", "--segmenter", "nosuch"],
    ["import", "maniskill", "d.h5", "--task", "pick_cube", "--out", "o.h5", "--limit", "0"],
    ["import", "folder", ".", "--task-spec", "cup_on_paper", "--out", "o.h5", "--segmenter", "nosuch"],
    ["sweep", ROOT / "tasks" / "sweeps" / "ci.yaml", "--out", "s", "--workers", "0"],
    ["sweep", ROOT / "tasks" / "sweeps" / "ci.yaml", "--out", "s", "--backend", "slurm"],
    ["sweep", ROOT / "tasks" / "sweeps" / "ci.yaml", "--out", "s", "--seed", "7"],
    ["evaluate", "ball_in_box", "--out", "e", "--episodes", "-1"],
    ["evaluate", "ball_in_box", "--out", "e", "--heldout", "0"],
    ["evaluate", "ball_in_box", "--out", "e", "--demos", "0"],
    ["evaluate", "ball_in_box", "--out", "e", "--method", "magic"],
    ["evaluate", "ball_in_box", "--out", "e", "--segmenter", "nosuch"],
    ["evaluate", "no_such_task", "--out", "e"],
    ["trial", "ball_in_box", "--model", MODEL, "--segmenter", "nosuch"],
    ["segmenter", "evaluate", "--per-task", "0"],
    ["segmenter", "extend", "--task", "ball_in_box", "--out", "o", "--scenes", "0"],
]


@pytest.mark.parametrize("args", OUT_OF_RANGE, ids=lambda a: " ".join(map(str, a[:1] + a[-2:])))
def test_an_option_value_out_of_range_is_refused(args: list, tmp_path, capsys, no_work, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    fake_dataset(tmp_path / "d.h5")
    _refused(args, capsys, tmp_path)


@FUZZ
@given(value=st.integers(max_value=0), option=st.sampled_from(
    [("collect", "--demos"), ("replay", "--limit"), ("execute", "--episodes"), ("sweep", "--workers")]))
def test_any_count_below_one_is_refused(value: int, option: tuple[str, str], fuzz_dataset: Path, tmp_path,
                                        capsys, no_work) -> None:
    command, name = option
    base = {"collect": ["collect", "ball_in_box", "--out", tmp_path / "o.h5"],
            "replay": ["replay", fuzz_dataset],
            "execute": ["execute", "--model", MODEL],
            "sweep": ["sweep", ROOT / "tasks" / "sweeps" / "ci.yaml", "--out", tmp_path / "s"]}[command]
    _refused([*base, name, str(value)], capsys, tmp_path)


@pytest.mark.parametrize("command", ["train", "med"])
def test_a_dataset_of_another_spec_version_is_refused(command: str, dataset_bytes: bytes, tmp_path, capsys,
                                                      no_work) -> None:
    """A dataset whose spec digest is not the task's (collected before its spec changed): ``med``
    used to measure the run on it."""
    path = tmp_path / "d.h5"
    path.write_bytes(dataset_bytes)
    with h5py.File(path, "a") as f:
        DATASET_DAMAGE["other digest"](f)
    output = _refused(_dataset_commands(path, tmp_path)[command], capsys, tmp_path)
    assert "another version of the ball_in_box task spec" in output
