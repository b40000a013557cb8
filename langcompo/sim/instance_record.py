"""The instance definitions a dataset was recorded with, stored in the dataset itself.

A dataset collected with ``--instances FILE`` names instance ids that the task's own instance file
does not hold; training, relabelling and rebuilding scenes from it would need the same file again.
So ``collect`` stores every definition of the instance set it used (root attribute ``instances``
of the HDF5 file, JSON; see :mod:`langcompo.data.dataset`), and :func:`instances_from_record`
rebuilds the set from it. A mesh is stored by its resolved path plus the SHA256 of its bytes: the
mesh itself stays where the user keeps it, and a moved or changed file is a one-line error.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import yaml

from langcompo.errors import TaskError
from langcompo.sim.objects import InstanceSet, ObjectInstance

RECORD_VERSION = 1


def file_sha256(path: str | Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for chunk in iter(lambda: handle.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def instance_record(instances: InstanceSet) -> dict[str, Any]:
    """The JSON-able definitions of every instance of ``instances`` (meshes by path and SHA256)."""
    definitions = []
    for inst in instances.instances.values():
        entry: dict[str, Any] = {
            "id": inst.id,
            "category": inst.category,
            "split": inst.split,
            "color": [float(c) for c in inst.color],
            "color_name": inst.color_name,
            "params": {k: _plain(v) for k, v in inst.params.items()},
        }
        if inst.is_mesh:
            entry["mesh_sha256"] = file_sha256(inst.params["mesh"])
        definitions.append(entry)
    return {
        "version": RECORD_VERSION,
        "source": instances.source,
        "digest": instances.digest,
        "definitions": definitions,
    }


def instances_from_record(record: dict[str, Any], where: str) -> InstanceSet:
    """Rebuild the :class:`InstanceSet` of :func:`instance_record`; ``where`` names the dataset in errors.

    Each mesh must still be at its recorded path with its recorded content.
    """
    if not isinstance(record, dict) or record.get("version") != RECORD_VERSION:
        raise TaskError(
            f"{where}: unreadable instance record (version "
            f"{record.get('version') if isinstance(record, dict) else None!r})"
        )
    instances: dict[str, ObjectInstance] = {}
    for entry in record["definitions"]:
        params = dict(entry["params"])
        if "mesh" in params:
            _check_mesh(where, entry["id"], Path(params["mesh"]), entry.get("mesh_sha256"))
        instances[entry["id"]] = ObjectInstance(
            id=entry["id"],
            category=entry["category"],
            split=entry["split"],
            color=tuple(entry["color"]),
            color_name=entry["color_name"],
            params=params,
        )
    return InstanceSet(instances, f"{where} (recorded from {record['source']})", str(record["digest"]))


def _check_mesh(where: str, iid: str, path: Path, sha256: str | None) -> None:
    if not path.is_file():
        raise TaskError(
            f"{where}: the mesh of instance {iid!r} moved: {path} not found "
            f"(put it back, or pass --instances FILE naming its new place)"
        )
    if sha256 is not None and file_sha256(path) != sha256:
        raise TaskError(
            f"{where}: the mesh of instance {iid!r} ({path}) changed since the dataset was collected "
            f"(SHA256 {sha256[:12]}... recorded); restore it or recollect"
        )


def write_instance_file(instances: InstanceSet, path: str | Path) -> Path:
    """``instances`` as an instance YAML (``--instances`` format), e.g. for a command that takes a file.

    Mesh entries keep their absolute path and the shape parameters derived at collection.
    """
    rows = []
    for inst in instances.instances.values():
        params = {k: _plain(v) for k, v in inst.params.items() if k != "mesh_offset"}
        rows.append(
            {
                "id": inst.id,
                "category": inst.category,
                "split": inst.split,
                "color": [float(c) for c in inst.color],
                "color_name": inst.color_name,
                **params,
            }
        )
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump({"instances": rows}, sort_keys=False))
    return path


def _plain(value: Any) -> Any:
    """JSON/YAML-safe copies of parameter values (tuples and numpy scalars to lists and floats)."""
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "item"):
        return value.item()
    return value


# A run trained on a dataset that carries its instances keeps a copy as an instance file, so the
# commands that rebuild its scenes (execute --split train, trial, shell) need no --instances.
RUN_INSTANCES = "instances.yaml"


def save_run_instances(
    recorded: InstanceSet | None,
    run_dir: str | Path,
    instances_file: str | Path | None = None,
    task_instances: InstanceSet | None = None,
) -> Path | None:
    """Write ``<run_dir>/instances.yaml`` from ``instances_file`` or the dataset's ``recorded`` set
    (:func:`langcompo.data.dataset.dataset_instances`).

    Nothing is written (None) when there is neither, or when the record is the task's own instance
    file unchanged (``task_instances``' digest): such a run keeps following the task's file.
    """
    from langcompo.sim.objects import load_instances

    instances = load_instances(instances_file) if instances_file is not None else recorded
    if instances is None or (
        instances_file is None and task_instances is not None and instances.digest == task_instances.digest
    ):
        return None
    return write_instance_file(instances, Path(run_dir) / RUN_INSTANCES)


def run_instances_file(run_dir: str | Path) -> Path | None:
    """The run's own instance file written by :func:`save_run_instances`, if it has one."""
    path = Path(run_dir) / RUN_INSTANCES
    return path if path.is_file() else None
