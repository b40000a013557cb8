"""Shared fixtures: tiny random Grounding DINO + SAM saved locally, a tiny embedded config."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from langcompo.segment.embedded import EmbeddedConfig

WORDS = ["[PAD]", "[UNK]", "[CLS]", "[SEP]", "[MASK]", ".", "ball", "box", "cup", "red", "paper", "a", "the"]


def build_tiny_grounded_sam(root: Path) -> tuple[Path, Path]:
    """Save a random tiny GroundingDINO (+ BERT WordPiece tokenizer) and SAM under ``root``."""
    from transformers import (
        BertConfig,
        BertTokenizer,
        GroundingDinoConfig,
        GroundingDinoForObjectDetection,
        GroundingDinoImageProcessor,
        GroundingDinoProcessor,
        SamConfig,
        SamImageProcessor,
        SamMaskDecoderConfig,
        SamModel,
        SamProcessor,
        SamPromptEncoderConfig,
        SamVisionConfig,
        SwinConfig,
    )

    root.mkdir(parents=True, exist_ok=True)
    (root / "vocab.txt").write_text("\n".join(WORDS) + "\n")
    with torch.random.fork_rng():
        torch.manual_seed(0)
        detector = GroundingDinoForObjectDetection(GroundingDinoConfig(
            backbone_config=SwinConfig(embed_dim=16, depths=[1, 1, 1, 1], num_heads=[1, 1, 1, 1],
                                       window_size=4,
                                       image_size=128, out_features=["stage2", "stage3", "stage4"],
                                       out_indices=[2, 3, 4]),
            text_config=BertConfig(vocab_size=len(WORDS), hidden_size=32, num_hidden_layers=1,
                                   num_attention_heads=2,
                                   intermediate_size=37, max_position_embeddings=64),
            d_model=32, encoder_layers=1, decoder_layers=2, encoder_ffn_dim=32, decoder_ffn_dim=32,
            encoder_attention_heads=2, decoder_attention_heads=2, num_queries=10, max_text_len=32,
        )).eval()
        sam = SamModel(SamConfig(
            vision_config=SamVisionConfig(hidden_size=32, output_channels=16, num_hidden_layers=2,
                                          num_attention_heads=2, image_size=64, patch_size=8, window_size=4,
                                          global_attn_indexes=[1], mlp_dim=64, num_pos_feats=8),
            prompt_encoder_config=SamPromptEncoderConfig(hidden_size=16, image_size=64, patch_size=8,
                                                         image_embedding_size=8, mask_input_channels=4),
            mask_decoder_config=SamMaskDecoderConfig(hidden_size=16, mlp_dim=32, num_attention_heads=2,
                                                     iou_head_hidden_dim=16),
        )).eval()
    detector_dir, sam_dir = root / "grounding-dino", root / "sam"
    detector.save_pretrained(detector_dir)
    GroundingDinoProcessor(
        image_processor=GroundingDinoImageProcessor(size={"shortest_edge": 128, "longest_edge": 160}),
        tokenizer=BertTokenizer(vocab_file=str(root / "vocab.txt")),
    ).save_pretrained(detector_dir)
    sam.save_pretrained(sam_dir)
    SamProcessor(image_processor=SamImageProcessor(size={"longest_edge": 64},
                                                   pad_size={"height": 64, "width": 64})
                 ).save_pretrained(sam_dir)
    return detector_dir, sam_dir


@pytest.fixture(scope="session")
def tiny_grounded_sam(tmp_path_factory) -> tuple[Path, Path]:
    return build_tiny_grounded_sam(tmp_path_factory.mktemp("tiny_gsam"))


@pytest.fixture
def tiny_config() -> EmbeddedConfig:
    return EmbeddedConfig(input_size=64, widths=(8, 16, 32), head_channels=16, film_hidden=32)
