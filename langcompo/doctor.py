"""``langcompo doctor``: what this machine has, and the fix for what does not work."""

from __future__ import annotations

import platform
import time
from dataclasses import dataclass


@dataclass
class Check:
    name: str
    ok: bool
    detail: str
    fix: str = ""


def run_checks(render: bool = True) -> list[Check]:
    """Python, torch, ManiSkill, the Vulkan device and (with ``render``) a test render."""
    from langcompo.sim.runtime import RENDER_FIX, lavapipe_version, prepare_environment

    prepare_environment()
    checks = [Check("python", True, platform.python_version())]
    try:
        import torch

        checks.append(Check("torch", True,
                            f"{torch.__version__}, {torch.get_num_threads()} threads, "
                            f"cuda={torch.cuda.is_available()}"))
    except ImportError as exc:
        checks.append(Check("torch", False, str(exc), "pip install torch==2.13.0"))
    try:
        import numpy

        ok = numpy.__version__.startswith("1.")
        checks.append(Check("numpy", ok, numpy.__version__,
                            "" if ok else "mplib 0.1.1 segfaults under numpy 2: pip install numpy==1.26.4"))
    except ImportError as exc:
        checks.append(Check("numpy", False, str(exc), "pip install numpy==1.26.4"))
    try:
        import mani_skill
        import sapien

        checks.append(Check("mani-skill", True, f"{mani_skill.__version__} (sapien {sapien.__version__})"))
    except ImportError as exc:
        checks.append(Check("mani-skill", False, str(exc), "pip install -e . (mani-skill==3.0.1)"))
        return checks
    mesa = lavapipe_version()
    try:
        import sapien

        summary = sapien.render.get_device_summary()
        devices = [line.strip() for line in summary.splitlines() if line.strip()]
        found = "Supported: 1" in summary or "supported: 1" in summary.lower()
        detail = "; ".join(devices[:4]) or "none"
        checks.append(Check("vulkan", found, f"{detail} (mesa-vulkan-drivers {mesa or 'not installed'})",
                            "" if found else RENDER_FIX))
    except Exception as exc:  # noqa: BLE001 - any failure here means no device
        checks.append(Check("vulkan", False, f"{exc} (mesa-vulkan-drivers {mesa or 'not installed'})",
                            RENDER_FIX))
    if render:
        try:
            from langcompo.sim.envs import capture_scene
            from langcompo.sim.runtime import make_env

            t = time.perf_counter()
            env = make_env("LangcompoBallInBox-v1")
            env.reset(seed=0)
            rgb, _ = capture_scene(env)
            env.close()
            lit = float(rgb.mean())
            ok = rgb.shape[-1] == 3 and lit > 5.0
            checks.append(Check("test render", ok,
                                f"{rgb.shape[1]}x{rgb.shape[0]} scene camera, mean {lit:.0f}, "
                                f"{time.perf_counter() - t:.1f} s", "" if ok else RENDER_FIX))
        except Exception as exc:  # noqa: BLE001
            checks.append(Check("test render", False, str(exc).splitlines()[0][:200], RENDER_FIX))
    return checks
