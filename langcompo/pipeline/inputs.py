"""What the motion model reads of each object's state, and where its input noise goes, by name.

An object's state is what the scene model gives per object (:attr:`SceneModelConfig.state_dim`): its
latent z_i; for an anchored model then the box centre of its mask in every view; then, per view, the
mask features the anchors hold (the extent with ``anchor_extent``, the four shape moments with
``anchor_shape``). :meth:`SceneModelConfig.state_parts` names those numbers:

    latent   z_i (d_z numbers)
    centre   the mask's box centre, every view (anchored models)
    extent   the mask's extent, every view (anchor_extent)
    shape    the mask's shape moments, every view (anchor_shape)

``inputs:`` in a recipe (:mod:`langcompo.pipeline.recipes`), a ``--config`` file or a sweep's ``ours:`` names,
per slot (or per role, ``pick`` or ``place``, for the slots of that role without their own entry, or
``"*"`` for every slot without either), the parts the motion model reads and the parts that take
``motion.input_noise``:

    inputs:
      read: {ball: [centre, extent, shape], bowl: [centre]}
      noise: {"*": [shape]}

A slot without a ``read`` entry reads its whole state (the paper); no ``noise`` entry, no noise. A
later layer's ``read`` (or ``noise``) replaces an earlier one's whole: a sweep's ``noise: {}`` takes
a spec's noise away. The motion model (:mod:`langcompo.motion`) reads spans of numbers,
``motion.model.read_from`` / ``read_to`` and ``motion.noise_from``, which :func:`resolve_inputs`
derives from the names and which are not written by hand. A read is one run of consecutive
numbers of the state, and noise goes on its last numbers; other choices are one-line errors.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from langcompo.config import Config, check
from langcompo.scene.config import SceneModelConfig

PARTS = ("latent", "centre", "extent", "shape")
EVERY_SLOT = "*"
ROLES = ("pick", "place")  # a slot's role (SlotSpec.role): an entry for the slots of that role
# the motion fields the names resolve to: (path in a config's dict form, MotionConfig/MotionTrainConfig field)
DERIVED = (("motion.model.read_from", "read_from"), ("motion.model.read_to", "read_to"),
           ("motion.noise_from", "noise_from"))


@dataclass
class MotionInputs(Config):
    """The state parts (:data:`PARTS`) the motion model reads, and those input noise goes on, per slot
    name, role (:data:`ROLES`) or ``"*"``: a slot's own entry first, then its role's, then ``"*"``'s."""

    # slot name, role or "*" -> the parts the motion model reads; a slot without an entry reads its
    # whole state
    read: dict[str, list[str]] = field(default_factory=dict)
    # slot name, role or "*" -> the parts that take motion.input_noise (an empty list: none)
    noise: dict[str, list[str]] = field(default_factory=dict)

    def validate(self) -> None:
        for name, where in (("read", self.read), ("noise", self.noise)):
            for slot, parts in where.items() if isinstance(where, dict) else ():  # (types: check_fields)
                for part in parts if isinstance(parts, list) else ():
                    check(part in PARTS, f"inputs.{name}.{slot}: unknown state part {part!r} (the parts: "
                                         f"{', '.join(PARTS)})")
                check(name == "noise" or bool(parts), f"inputs.read.{slot} names no part (leave the slot "
                                                      f"out to read its whole state)")


def _indices(parts: list[str], held: dict[str, list[int]], slot: str, what: str) -> list[int]:
    missing = [p for p in parts if p not in held]
    if missing:
        raise ValueError(f"inputs.{what}.{slot} names {missing[0]!r}, which this scene model's states do not "
                         f"hold (they hold {', '.join(held)})")
    return sorted({i for p in parts for i in held[p]})


def _compact(values: list[int], default: int) -> tuple[int, ...]:
    """Per-slot values in the motion configs' form: () when every slot has ``default``, one entry when
    all agree, else one per slot."""
    if all(v == default for v in values):
        return ()
    return (values[0],) if len(set(values)) == 1 else tuple(values)


def _entry(where: dict[str, list[str]], slot: str, role: str | None) -> list[str] | None:
    for key in (slot, role, EVERY_SLOT):
        if key in where:
            return where[key]
    return None


def resolve_inputs(inputs: MotionInputs, scene_model: SceneModelConfig, slots: list[str],
                   roles: list[str] | None = None) -> dict[str, Any]:
    """``read_from``, ``read_to`` and ``noise_from`` (in the motion configs' form) for ``inputs`` on the
    states of ``scene_model``, per slot of ``slots`` (their names; ``roles``: theirs, for entries by
    role). ValueError names what cannot be."""
    unknown = sorted((set(inputs.read) | set(inputs.noise)) - {EVERY_SLOT, *ROLES, *slots})
    if unknown:
        raise ValueError(f"inputs name slot {unknown[0]!r}; the task's slots are {', '.join(slots)} (or a "
                         f"role, {' or '.join(ROLES)}, or {EVERY_SLOT!r} for every slot)")
    roles = roles if roles is not None else [None] * len(slots)
    held, size = scene_model.state_parts(), scene_model.state_dim
    starts, ends, noise = [], [], []
    for slot, role in zip(slots, roles):
        parts = _entry(inputs.read, slot, role)
        index = list(range(size)) if parts is None else _indices(parts, held, slot, "read")
        if index != list(range(index[0], index[-1] + 1)):
            raise ValueError(f"inputs.read.{slot}: {', '.join(parts or [])} are not consecutive numbers of "
                             f"the state ({', '.join(held)} in this order): read consecutive parts")
        starts.append(index[0])
        ends.append(index[-1] + 1)
        noised = _entry(inputs.noise, slot, role) or []
        where = _indices(noised, held, slot, "noise") if noised else []
        if where and where != list(range(where[0], size)):
            raise ValueError(f"inputs.noise.{slot}: input noise goes on the last parts of a state "
                             f"({', '.join(held)} in this order), not on {', '.join(noised)}")
        noise.append(where[0] if where else size)
    return {"read_from": _compact(starts, 0), "read_to": _compact(ends, size),
            "noise_from": _compact(noise, size)}


def inputs_layer(layer: dict[str, Any], where: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """A config layer (a recipe, a ``--config`` file, a sweep's ``ours:``) split into
    its ``inputs`` and the rest; ValueError where the layer sets the derived numbers by hand."""
    rest = dict(layer)
    inputs = rest.pop("inputs", None) or {}
    if not isinstance(inputs, dict):
        raise ValueError(f"{where}: inputs must be a mapping with read and noise, got "
                         f"{type(inputs).__name__}")
    motion = rest.get("motion") if isinstance(rest.get("motion"), dict) else {}
    model = motion.get("model") if isinstance(motion.get("model"), dict) else {}
    given = [path for path, name in DERIVED if name in (model if path.startswith("motion.model") else motion)]
    if given:
        raise ValueError(f"{where}: {given[0]} is derived from inputs (name the state parts the motion model "
                         f"reads: inputs.read, inputs.noise; the parts: {', '.join(PARTS)})")
    return inputs, rest


def one_span_form(config: dict[str, Any]) -> dict[str, Any]:
    """A pipeline config's dict form with the motion model's per-slot spans (``read_from``, ``read_to``,
    ``noise_from``) in one form: equal entries for every slot as the one entry they are read as
    (:func:`langcompo.motion.modeling.per_object`). Sweep jobs finished before the spans were derived
    from names list pick_cube's as [8, 8] where the names now resolve to [8]: the same model."""
    motion = config.get("motion") if isinstance(config, dict) else None
    if not isinstance(motion, dict):
        return config
    motion = {**motion, "model": dict(motion.get("model", {}))}
    for holder, key in ((motion["model"], "read_from"), (motion["model"], "read_to"), (motion, "noise_from")):
        values = holder.get(key)
        if isinstance(values, (list, tuple)) and len(values) > 1 and len(set(values)) == 1:
            holder[key] = list(values[:1])
    return {**config, "motion": motion}
