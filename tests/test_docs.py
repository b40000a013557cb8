"""The reference docs under docs/: every config and spec field documented, the generated files current,
and the hand-written layouts naming what the writers write."""

from __future__ import annotations

import ast
import dataclasses
import re
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from langcompo import reference
from langcompo.config import Config

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "langcompo"

@pytest.fixture(scope="module")
def texts() -> dict[str, str]:
    return reference.documents()


# -- field docs -------------------------------------------------------------------------------------------


@dataclass
class _Base(Config):
    steps: int = 10  # Adam steps
    # Learning rate, from the block of comment lines
    # directly above the field.
    lr: float = 1e-3
    bare: int = 0
    pragma_only: str = "x"  # noqa: E501
    spanning: tuple[int, ...] = field(  # a doc on the statement's first line
        default_factory=tuple
    )


@dataclass
class _Derived(_Base):
    steps: int = 20
    extra: bool = False


def test_the_checker_reports_a_field_without_a_doc():
    assert reference.undocumented(_Base) == ["bare", "pragma_only"]
    assert reference.undocumented(_Derived) == ["bare", "pragma_only", "extra"]


def test_field_docs_come_from_the_line_the_block_above_and_the_base_class():
    docs = reference.field_docs(_Derived)
    assert docs == {
        "steps": "Adam steps",  # redeclared without a comment: the base class's doc
        "lr": "Learning rate, from the block of comment lines directly above the field.",
        "spanning": "a doc on the statement's first line",
    }
    rows = {r.key: r for r in reference.config_rows(_Derived())}
    assert rows["steps"].default == "`20`" and rows["spanning"].default == "`[]`"


def test_every_config_and_spec_field_has_a_doc():
    classes = reference.documented_classes()
    missing = {f"{c.__module__}:{c.__name__}": reference.undocumented(c) for c in classes}
    assert {k: v for k, v in missing.items() if v} == {}


def test_every_config_class_of_the_package_is_in_the_docs():
    documented = reference.documented_classes()
    covered = {f"{c.__module__}:{c.__name__}" for cls in documented for c in cls.__mro__}
    assert sorted(set(reference.package_configs()) - covered) == []


def test_package_configs_finds_subclasses_of_subclasses():
    found = reference.package_configs()
    assert "langcompo.evaluate.baselines.config:NFMPConfig" in found  # NFMP <- CNNFiLM <- Baseline <- Config
    assert "langcompo.sim.spec:TaskSpec" not in found


# -- generated files --------------------------------------------------------------------------------------


def test_the_committed_docs_are_what_the_code_generates(texts):
    assert reference.stale(reference.DOCS_DIR, texts) == [], "run: python -m langcompo.reference"


def test_check_fails_on_a_missing_or_edited_file(tmp_path, texts):
    assert reference.stale(tmp_path, texts) == list(texts)
    for name, text in texts.items():
        (tmp_path / name).write_text(text)
    assert reference.stale(tmp_path, texts) == []
    (tmp_path / "config.md").write_text(texts["config.md"].replace("| `seed` |", "| `sead` |", 1))
    assert reference.stale(tmp_path, texts) == ["config.md"]


def test_the_docs_show_nested_keys_defaults_and_commands(texts):
    assert "| `scene_model.image_size` | `tuple[int, int]` | `[96, 96]` |" in texts["config.md"]
    assert "| `relabel_candidates` |" not in texts["config.md"]  # nested keys are dotted
    assert "| `search.relabel_candidates` | `int` or `None` | `8` |" in texts["config.md"]
    assert "| `slots` | `tuple[SlotSpec, ...]` | required |" in texts["task-spec.md"]
    cli = texts["cli.md"]
    assert "## `langcompo train`" in cli and "### `langcompo segmenter train`" in cli
    assert "| `--out` | path | required |" in cli


# -- hand-written layouts ---------------------------------------------------------------------------------


def _tree(module: str) -> ast.Module:
    return ast.parse((PACKAGE / module).read_text())


def _function(tree: ast.Module, name: str) -> ast.Module:
    """Every function ``name`` of ``tree`` (methods of several classes too), as one module."""
    return ast.Module([n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name == name], [])


def _strings(nodes) -> set[str]:
    return {n.value for n in nodes if isinstance(n, ast.Constant) and isinstance(n.value, str)}


def _dict_keys(node: ast.AST) -> set[str]:
    """Every string key of the dict literals under ``node`` and of its ``x["key"] = ...`` assignments."""
    keys = {k for d in ast.walk(node) if isinstance(d, ast.Dict) for k in _strings(d.keys)}
    targets = [t for a in ast.walk(node) if isinstance(a, ast.Assign) for t in a.targets]
    return keys | {t.slice.value for t in targets if isinstance(t, ast.Subscript)
                   and isinstance(t.slice, ast.Constant) and isinstance(t.slice.value, str)}


def _names_missing(doc: str, names: set[str]) -> list[str]:
    text = (ROOT / "docs" / doc).read_text()
    return sorted(n for n in names if not re.search(rf"(?<![\w.]){re.escape(n)}(?!\w)", text))


def test_the_dataset_doc_names_every_dataset_and_attribute_the_writers_write():
    from langcompo.data import dataset

    writer = _tree("data/dataset.py")
    names = {*dataset._ARRAYS, *dataset._VIEW_ARRAYS, *dataset._SCAN_ARRAYS}
    for func in ("open_for_writing", "append_demo", "finish"):
        node = _function(writer, func)
        names |= _dict_keys(node)  # attrs["..."] = ...
        names |= {s for c in ast.walk(node) if isinstance(c, ast.Call) and getattr(c.func, "attr", "") ==
                  "create_group" for s in _strings(c.args)}  # groups
    names |= _dict_keys(_function(_tree("sim/collect.py"), "dataset_header"))  # root attributes
    names |= _dict_keys(_function(_tree("sim/collect.py"), "camera_record"))
    for importer in ("importers/maniskill.py", "importers/folder.py"):
        names |= {k for k in _dict_keys(_tree(importer)) if k == "imported_from"}
        names |= {k for d in ast.walk(_tree(importer)) if isinstance(d, ast.Dict) and "imported_from" in
                  _strings(d.keys) for v in d.values if isinstance(v, ast.Dict) for k in _strings(v.keys)}
    assert {"image", "demos", "views", "scan", "uniform", "imported_from", "control_mode"} <= names
    assert _names_missing("dataset.md", names) == []


def test_the_run_folder_doc_names_every_run_json_key_and_file():
    from langcompo.pipeline import run

    keys = _dict_keys(_function(_tree("pipeline/train.py"), "_run_header"))
    keys |= _dict_keys(_function(_tree("pipeline/representation.py"), "header"))  # the 3-D run's
    keys |= _dict_keys(_function(_tree("io.py"), "save_checkpoint"))  # a checkpoint's config.json
    files = {run.USER_SPEC, "relabel.safetensors", "metrics.json", "training.json", "train_state"}
    assert {"spec_digest", "complete", "representation", "grid", "meta"} <= keys
    assert _names_missing("run-folder.md", keys | files) == []


def test_documented_classes_are_dataclasses_with_fields():
    for cls in reference.documented_classes():
        assert dataclasses.is_dataclass(cls) and dataclasses.fields(cls), cls
