"""`langcompo segmenter train` at toy size: renders, the from-scratch stage, the fine-tuning stage
from its weights, the extension to a task's env from those, the refinement from that, the colour
model and the evaluation, each reused when finished."""

from __future__ import annotations

import hashlib
import json

import pytest

from langcompo.pipeline import train_segmenter
from langcompo.segment.embedded import load_embedded


def _sha(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.slow  # minutes: `make test-slow` (CI runs both passes)
def test_four_stages_fine_tune_extend_then_refine(tmp_path):
    out, work = tmp_path / "weights", tmp_path / "work"
    toy = {"scenes_per_task": 2, "replay_scenes": 3, "steps": 1}
    refine = {**toy, "tasks": ["stack_cube"], "replay_per_task": 0}

    def run() -> dict:
        return train_segmenter(out, work_dir=work, scenes=3, steps=2, seed=0, eval_per_task=1,
                               finetune_steps=1, extend_tasks=["pick_cube"], extend=toy, refine=refine)

    metrics = run()
    first, second = work / "embedded_2_s0_r2", work / "finetuned_1_from_2_s0_r2"
    meta2 = json.loads((second / "config.json").read_text())["meta"]
    assert meta2["init_sha256"] == _sha(first / "weights.safetensors")
    assert meta2["train_config"]["hard_negative_prob"] > 0 and meta2["train_config"]["steps"] == 1
    third = work / "extended_1_from_finetuned_1_from_2_s0_r2"
    meta3 = json.loads((third / "config.json").read_text())["meta"]
    assert meta3["init_sha256"] == _sha(second / "weights.safetensors")  # the extension starts from stage 2
    meta = json.loads((out / "config.json").read_text())["meta"]
    assert meta["init_sha256"] == _sha(third / "weights.safetensors")  # the refinement from stage 3
    assert _sha(third / "weights.safetensors") != _sha(out / "weights.safetensors")
    assert metrics["finetune_steps"] == 1 and metrics["tasks"] == ["stack_cube"]
    assert metrics["extension"] == third.name
    assert metrics["base_steps"] == 2 and metrics["steps"] == 1
    base = metrics["base_categories"]["after"]
    assert 0 <= base["miou_default"] <= 1 and set(base["per_category"]) <= {
        "ball", "box", "cup", "paper", "bowl", "cube", "cylinder"}
    assert set(metrics["tasks_unseen"]) == {"stack_cube"}
    assert load_embedded(out).colours is not None  # the colour model ships beside the weights
    stamp = (out / "weights.safetensors").stat().st_mtime_ns
    run()
    assert (out / "weights.safetensors").stat().st_mtime_ns == stamp  # finished stages are reused
