"""The spatial mixture-of-experts scene model (Sec. IV-A to IV-C, Algorithm 1).

Public API::

    model = train_scene_model(inputs, SceneModelConfig(), SceneTrainConfig(), out_dir, seed)
    corners = find_corner_sets(model, inputs, SearchConfig())     # per object [C_i, d_z]
    latents = relabel(model, inputs, corners, SearchConfig())     # Latents [K, L, N, state_dim]
    latents = trained_latents(model, inputs, SearchConfig())      # the same shape, without the search
    result = search(model, image, corners, SearchConfig(), masks_hint)  # SearchResult
    image, masks = render(model, z, (H, W))
    write_scene_figure(path, image, result.reconstruction, result.masks)
    search_and_write_figure(path, model, image, corners)           # both, for the CLI

Modules: ``config``, ``data``, ``fields``, ``model`` (the networks), ``train`` (the three stages),
``targets`` (search targets and their scorers), ``search`` (Algorithm 1, corner sets, relabeling),
``volume`` (the 3-D occupancy path), ``figure``, ``synthetic`` (the 2-D test scenes).

Latents leave this package as object states: z_i, or [z_i, a_i] (d_z + 2) for an anchored model
(``SceneModelConfig.anchored``, whose experts work in frames anchored at their masks' box centres a_i),
[z_i, a_i, f_i] (d_z + 2 + F) with mask features f_i for the motion (``anchor_extent``: the object's
extent in the image; ``anchor_shape``: its mask's four shape moments).

May import: the shared modules (``config``, ``errors``, ``io``, ``progress``, ``types``) only.
"""

from langcompo.scene.config import SceneModelConfig, SceneTrainConfig, SearchConfig, StageConfig
from langcompo.scene.figure import search_and_write_figure, write_scene_figure
from langcompo.scene.model import SceneModel, build_scene_model, render
from langcompo.scene.search import (
    SearchResult,
    find_corner_sets,
    latent_search,
    psnr,
    relabel,
    search,
    trained_latents,
)
from langcompo.scene.train import train_scene_model, training_anchors, training_psnr

__all__ = [
    "SceneModel",
    "SceneModelConfig",
    "SceneTrainConfig",
    "SearchConfig",
    "SearchResult",
    "StageConfig",
    "build_scene_model",
    "find_corner_sets",
    "latent_search",
    "psnr",
    "relabel",
    "render",
    "search",
    "search_and_write_figure",
    "train_scene_model",
    "training_anchors",
    "trained_latents",
    "training_psnr",
    "write_scene_figure",
]
