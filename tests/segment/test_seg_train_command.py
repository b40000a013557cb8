"""`langcompo segmenter train` at toy size: renders, the from-scratch stage, the fine-tuning stage
from its weights, the colour model and the evaluation, each reused when finished."""

from __future__ import annotations

import hashlib
import json

import pytest

from langcompo.pipeline import train_segmenter
from langcompo.segment.embedded import load_embedded


@pytest.mark.slow  # minutes: `make test-slow` (CI runs both passes)
def test_two_stage_training_fine_tunes_the_first_stage(tmp_path):
    out, work = tmp_path / "weights", tmp_path / "work"
    metrics = train_segmenter(out, work_dir=work, scenes=3, steps=2, seed=0, eval_per_task=1,
                              finetune_steps=1)
    first = work / "embedded_2_s0_r2"
    meta = json.loads((out / "config.json").read_text())["meta"]
    assert meta["init_sha256"] == hashlib.sha256((first / "weights.safetensors").read_bytes()).hexdigest()
    assert meta["train_config"]["hard_negative_prob"] > 0 and meta["train_config"]["steps"] == 1
    assert (first / "weights.safetensors").read_bytes() != (out / "weights.safetensors").read_bytes()
    assert metrics["finetune_steps"] == 1 and metrics["num_scenes"] == 3 and 0 <= metrics["miou_default"] <= 1
    per = metrics["per_category"]
    assert set(per) == {"ball", "box", "cup", "paper", "bowl", "cube", "cylinder"}
    assert all(v is None or 0 <= v <= 1 for d in per.values() for v in d.values())
    assert per["ball"]["iou"] is not None  # ball_in_box and pick_to_bowl layouts hold one
    assert load_embedded(out).colours is not None  # the colour model ships beside the weights
    stamp = (out / "weights.safetensors").stat().st_mtime_ns
    train_segmenter(out, work_dir=work, scenes=3, steps=2, seed=0, eval_per_task=1, finetune_steps=1)
    assert (out / "weights.safetensors").stat().st_mtime_ns == stamp  # finished stages are reused
