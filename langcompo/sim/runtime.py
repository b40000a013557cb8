"""Making environments, and saying clearly what is wrong when rendering cannot work.

SAPIEN renders through Vulkan. On a CPU-only machine that means Mesa's lavapipe >= 24.3 (it needs
``VK_KHR_external_semaphore_fd``); Debian 12 ships 22.3, so ``scripts/setup_system.sh`` installs
25.x from bookworm-backports. :func:`make_env` turns SAPIEN's "failed to find a rendering device"
into a one-line error with that fix.
"""

from __future__ import annotations

import gc
import os
import subprocess
import tempfile
from pathlib import Path

from langcompo.errors import LangcompoError

RENDER_FIX = (
    "no usable Vulkan device: install Mesa lavapipe >= 24.3 "
    "(run `bash scripts/setup_system.sh`, which takes mesa-vulkan-drivers from bookworm-backports) "
    "or an NVIDIA driver, and set XDG_RUNTIME_DIR"
)


def prepare_environment() -> None:
    """Set the variables SAPIEN and the hub libraries need, without overriding the user's."""
    if not os.environ.get("XDG_RUNTIME_DIR"):
        runtime = Path(tempfile.gettempdir()) / f"langcompo-xdg-{os.getuid()}"
        runtime.mkdir(mode=0o700, exist_ok=True)
        os.environ["XDG_RUNTIME_DIR"] = str(runtime)
    os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")
    os.environ.setdefault("HF_HUB_OFFLINE", "1")


def freeze_imports() -> None:
    """Move every object alive now (the imported modules, once per process) out of the cyclic garbage
    collector's reach.

    ManiSkill runs a full ``gc.collect()`` at every reconfiguring reset (to release render resources),
    and with torch, transformers and ManiSkill imported that traversal took 0.3 s of a 0.4 s reset on
    this project's 2-core host; the objects frozen here are modules that live as long as the process.
    Only the first call freezes: objects made later (envs among them) stay collectable.
    """
    global _FROZEN
    if not _FROZEN:
        gc.collect()
        gc.freeze()
        _FROZEN = True


_FROZEN = False


def make_env(env_id: str, control_mode: str = "pd_ee_pose", **kwargs):
    """``gym.make`` a ManiSkill env in state observation mode (the scene camera is captured on demand)."""
    prepare_environment()
    import logging

    import gymnasium as gym
    from mani_skill.utils.logging_utils import logger

    from langcompo.sim import drawer, envs, paper_envs  # noqa: F401 - registers the environments
    from langcompo.sim.controllers import use_cached_controller

    # "Requested render device sapien_cuda ... falling back to cpu" is expected on CPU machines.
    logger.setLevel(logging.ERROR)
    freeze_imports()
    use_cached_controller()

    try:
        env = gym.make(
            env_id, obs_mode="state", control_mode=control_mode, render_mode="rgb_array", **kwargs
        )
    except RuntimeError as exc:
        if "render" in str(exc).lower() or "vulkan" in str(exc).lower() or "device" in str(exc).lower():
            raise LangcompoError(f"{RENDER_FIX} ({exc})") from exc
        raise
    keep_renderer(env)
    return env


def keep_renderer(env) -> None:
    """Hold one idle render system on ``env``'s render device for the rest of the process.

    SAPIEN drops its renderer's caches (the compiled shaders, the BRDF lookup table) when the process's
    last render system goes, and on lavapipe rebuilding them made the first picture of every env made
    after the previous one was closed take 6-16 s instead of 0.01 s (one per sweep job, trial or test).
    """
    if _KEPT:
        return
    import sapien

    device = getattr(env.unwrapped, "_render_device", None)
    if device is not None:
        _KEPT.append(sapien.render.RenderSystem(device))


_KEPT: list = []  # the render system keep_renderer holds


def make_task_env(
    spec, split: str = "train", instances_file: str | Path | None = None, control_mode: str = "pd_ee_pose",
    render_size: int | None = None,
):
    """The env of a task spec. Our tasks take the instance split (and a user's instance file);
    ManiSkill's stock tasks build their own objects; a task given by its spec alone names it.
    ``render_size``: the square video camera's pixels (default: the env's own); the scene cameras
    that perception sees are the spec's either way."""
    from langcompo.sim.spec import TABLETOP_ENV

    kwargs: dict = {}
    if render_size is not None:
        kwargs["human_render_camera_configs"] = {"width": render_size, "height": render_size}
    if spec.demonstrator != "mplib":
        kwargs.update(split=split, **({"instances_file": str(instances_file)} if instances_file else {}))
    if spec.env_id == TABLETOP_ENV:
        kwargs["task"] = spec.name
    # the spec's scene cameras and scan, which a variant of a task (a user's copy of its spec, a
    # stock task scanned in 3-D) may change
    kwargs.update(camera=spec.camera, views=spec.views)
    if spec.scan is not None:
        kwargs["scan"] = spec.scan
    return make_env(spec.env_id, control_mode, **kwargs)


def lavapipe_version() -> str | None:
    """The installed Debian ``mesa-vulkan-drivers`` version, if any."""
    try:
        out = subprocess.run(
            ["dpkg-query", "-W", "-f=${Version}", "mesa-vulkan-drivers"],
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() or None
