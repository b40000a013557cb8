"""Neural-field blocks: encoding, Lipschitz layers, FiLM deformation, the Eq. (1) composition in 2-D and
3-D."""

import torch

from langcompo.scene import SceneModelConfig, build_scene_model
from langcompo.scene.fields import FiLMDeformation, FourierEncoding, LipschitzLinear


def test_fourier_lowest_period_exceeds_domain():
    enc = FourierEncoding(2, 4)
    assert enc.out_dim == 2 * 9
    assert 2 * torch.pi / float(enc.freqs[0]) > 2.0  # period longer than the [-1, 1] domain
    assert float(enc.freqs[0]) <= torch.pi / 2 + 1e-6  # sin(f x) is monotone over [-1, 1]


def test_lipschitz_layer_respects_its_bound():
    g = torch.Generator().manual_seed(0)
    layer = LipschitzLinear(16, 8, g)
    with torch.no_grad():
        layer.c.fill_(-2.0)  # softplus(-2) ~ 0.127
    w = layer.normalized_weight()
    assert torch.all(w.abs().sum(dim=1) <= layer.bound() + 1e-6)
    x, y = torch.randn(100, 16, generator=g), torch.randn(100, 16, generator=g)
    ratio = (layer(x) - layer(y)).abs().max(dim=1).values / (x - y).abs().max(dim=1).values
    assert torch.all(ratio <= layer.bound() + 1e-5)


def test_deformation_starts_at_zero_and_depends_on_z():
    g = torch.Generator().manual_seed(0)
    net = FiLMDeformation(3, 4, 16, 2, 2, g)
    x = torch.rand(5, 7, 3)
    z = torch.randn(5, 4, generator=g)
    assert torch.all(net(x, z) == 0)
    with torch.no_grad():
        net.head.weight.normal_(generator=g)
    out = net(x, z)
    assert out.shape == (5, 7, 3)
    assert not torch.allclose(out[0], net(x[:1], z[1:2])[0])
    assert net.lipschitz_bound() > 0


def test_three_d_occupancy_model_composes():
    config = SceneModelConfig(coord_dim=3, out_channels=1)
    model = build_scene_model(config, num_objects=3, num_demos=4, seed=0)
    x = torch.rand(4, 50, 3) * 2 - 1
    occ, masks = model.compose(x, model.latents)
    assert occ.shape == (4, 50, 1) and masks.shape == (4, 50, 3)
    assert torch.all(masks.sum(dim=-1) < 1)  # the constant background logit keeps a share
    _, two = model.compose(x, model.latents, objects=[0, 2])
    assert two.shape == (4, 50, 2)


def test_builder_is_deterministic_for_a_seed():
    a = build_scene_model(SceneModelConfig(), 2, 3, seed=5).state_dict()
    b = build_scene_model(SceneModelConfig(), 2, 3, seed=5).state_dict()
    c = build_scene_model(SceneModelConfig(), 2, 3, seed=6).state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not torch.equal(a["latents"], c["latents"])


def test_composing_from_a_state_table_by_rows_matches_per_point_states():
    """Training composes points of a few images from the latent table and each point's image index;
    values and the latents' gradients must be those of the per-point states it stands for."""
    config = SceneModelConfig(anchored=True)
    model = build_scene_model(config, num_objects=2, num_demos=5, seed=0)
    with torch.no_grad():
        for expert in model.experts:
            expert.deformation.head.weight.normal_(std=0.1, generator=torch.Generator().manual_seed(1))
        model.train_anchors.uniform_(-0.5, 0.5, generator=torch.Generator().manual_seed(2))
    rows = torch.tensor([0, 3, 3, 1, 4, 0, 2])
    x = torch.rand(len(rows), 1, 2) * 2 - 1
    by_rows, masks = model.compose(x, model.training_states(), rows=rows)
    (g_rows,) = torch.autograd.grad(by_rows.square().sum() + masks.sum(), model.latents)
    per_point, masks_p = model.compose(x, model.training_states()[rows])
    (g_point,) = torch.autograd.grad(per_point.square().sum() + masks_p.sum(), model.latents)
    torch.testing.assert_close(by_rows, per_point, rtol=1e-6, atol=1e-6)
    torch.testing.assert_close(masks, masks_p, rtol=1e-6, atol=1e-6)
    torch.testing.assert_close(g_rows, g_point, rtol=1e-5, atol=1e-6)
    assert g_rows[3].abs().sum() > 0  # a row read twice gets both points' gradients
