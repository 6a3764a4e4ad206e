import json

import numpy as np
import pytest
import torch

from perception.errors import CheckpointError
from perception.gan_models import (
    DiscResidualCell,
    FactorisedGenerator,
    GanSpec,
    GenResidualCell,
    MaskNet,
    SelfAttention,
    TIGenerator,
    build,
    build_generator,
    luminance,
    relative_shading,
)
from perception.gan_training import export_generator, load_generator, read_checkpoint_info


def _count(module, kind):
    return sum(isinstance(m, kind) for m in module.modules())


def test_tigan_topology_matches_the_paper():
    g, d = build(GanSpec("tigan", width=0.25))
    assert _count(g, GenResidualCell) == 4 and _count(d, DiscResidualCell) == 4
    assert _count(g, SelfAttention) == 4 and _count(d, SelfAttention) == 4
    ups = [m for m in g.up if isinstance(m, torch.nn.ConvTranspose2d)]
    assert [u.stride[0] for u in ups] == [2, 2, 2, 1]
    assert [u.out_channels for u in ups] == [128, 64, 32, 16]  # 512/256/128/64 at width 0.25
    cells = [m for m in d.modules() if isinstance(m, DiscResidualCell)]
    assert [c.body[0].out_channels for c in cells] == [16, 16, 32, 64, 128][1:]
    assert all(c.shortcut.stride == (2, 2) for c in cells)
    # Self-attention uses C/8 query/key channels.
    att = next(m for m in g.modules() if isinstance(m, SelfAttention))
    assert att.query.out_channels == max(1, att.value.out_channels // 8)


@pytest.mark.parametrize("model", ["tigan", "gancls"])
def test_shapes_and_ranges(model):
    g, d = build(GanSpec(model, width=0.125))
    g.eval()
    d.eval()
    with torch.inference_mode():
        images, _, _ = g(torch.randn(3, 100), torch.randn(3, 384))
        logits = d(images, torch.randn(3, 384))
    assert images.shape == (3, 3, 64, 64)
    assert images.min() >= -1 and images.max() <= 1
    assert logits.shape == (3,)


def test_first_cell_input_is_added_to_the_fourth_cell_output():
    g = TIGenerator(GanSpec("tigan", width=0.125)).eval()
    seen = {}
    g.stem.register_forward_hook(lambda m, i, o: seen.__setitem__("stem", o))
    g.cells[3].register_forward_hook(lambda m, i, o: seen.__setitem__("cell4", o))
    g.up.register_forward_pre_hook(lambda m, i: seen.__setitem__("up_in", i[0]))
    with torch.inference_mode():
        g(torch.randn(2, 100), torch.randn(2, 384), sample_ca=False)
    torch.testing.assert_close(seen["up_in"], seen["stem"] + seen["cell4"])


def test_changing_only_the_text_changes_the_image():
    torch.manual_seed(0)
    g, _ = build(GanSpec("tigan", width=0.125))
    for p in g.modules():  # make the gates non-zero so attention matters too
        if isinstance(p, SelfAttention):
            p.gamma.data.fill_(0.5)
    g.eval()
    noise = torch.randn(1, 100)
    with torch.inference_mode():
        a, _, _ = g(noise, torch.randn(1, 384), sample_ca=False)
        b, _, _ = g(noise, torch.randn(1, 384), sample_ca=False)
        a2, _, _ = g(noise.clone(), torch.zeros(1, 384) + 0, sample_ca=False)
        b2, _, _ = g(noise.clone(), torch.zeros(1, 384) + 0, sample_ca=False)
    assert (a - b).abs().max() > 1e-4  # another text, another picture
    torch.testing.assert_close(a2, b2)  # same noise and text: same picture


def test_checkpoints_round_trip_without_pickle(tmp_path):
    spec = GanSpec("tigan", width=0.125)
    g, _ = build(spec)
    g.eval()
    path = tmp_path / "g.safetensors"
    sidecar = export_generator(path, g, {"spec": spec.__dict__, "steps": 7})
    assert json.loads(sidecar.read_text())["steps"] == 7
    assert path.read_bytes()[8:9] == b"{"  # a safetensors header, not a pickle
    loaded, info = load_generator(path, expect=spec)
    assert info["steps"] == 7
    z, t = torch.randn(2, 100), torch.randn(2, 384)
    with torch.inference_mode():
        torch.testing.assert_close(loaded(z, t, sample_ca=False)[0], g(z, t, sample_ca=False)[0])


def test_bad_checkpoints_are_one_line_errors(tmp_path):
    spec = GanSpec("tigan", width=0.125)
    g, _ = build(spec)
    path = tmp_path / "g.safetensors"
    export_generator(path, g, {"spec": spec.__dict__, "steps": 1})
    corrupt = tmp_path / "corrupt.safetensors"
    corrupt.write_bytes(b"\x00" * 64)
    pickle = tmp_path / "model.safetensors"
    torch.save(g.state_dict(), pickle)
    # Right format, wrong weights for the declared width.
    wrong = tmp_path / "wrong.safetensors"
    other, _ = build(GanSpec("tigan", width=0.25))
    export_generator(wrong, other, {"spec": spec.__dict__, "steps": 1})
    cases = [
        (lambda: load_generator(path, expect=GanSpec("tigan", width=0.25)),
         r"expected a tigan of width 0\.25"),
        (lambda: load_generator(tmp_path / "missing.safetensors"), "no such checkpoint"),
        (lambda: read_checkpoint_info(corrupt), "not a readable safetensors checkpoint"),
        (lambda: load_generator(pickle), "not a readable safetensors checkpoint"),
        (lambda: load_generator(wrong), r"weights do not fit a tigan of width 0\.125"),
    ]
    for call, pattern in cases:
        with pytest.raises(CheckpointError, match=pattern) as caught:
            call()
        assert "\n" not in str(caught.value)


def test_the_auxiliary_class_head_is_not_gancls_s():
    _, d = build(GanSpec("tigan", width=0.125), aux_classes=5)
    logit, classes = d.score(torch.randn(2, 3, 64, 64), torch.randn(2, 384))
    assert logit.shape == (2,) and classes.shape == (2, 5)
    _, plain = build(GanSpec("tigan", width=0.125))
    assert plain.score(torch.randn(1, 3, 64, 64), torch.randn(1, 384))[1] is None
    with pytest.raises(ValueError, match="tigan only"):
        build(GanSpec("gancls", width=0.125), aux_classes=5)


def test_spec_is_checked():
    with pytest.raises(ValueError, match="unknown model 'vae'"):
        GanSpec("vae")
    with pytest.raises(ValueError, match="width 5"):
        GanSpec("tigan", width=5)


def test_image_values_are_finite_under_bf16_autocast():
    g, _ = build(GanSpec("tigan", width=0.125))
    with torch.autocast("cpu", dtype=torch.bfloat16):
        images, mu, _ = g(torch.randn(2, 100), torch.randn(2, 384))
    assert torch.isfinite(images.float()).all()
    assert np.isfinite(mu.detach().float().numpy()).all()


def _factorised(width=0.125):
    from perception.text_encoder import text_dim

    torch.manual_seed(0)
    shape = GanSpec("tigan", width=width, text_code="sentence+colour",
                    text_dim=text_dim("sentence+colour"))
    g = build_generator(FactorisedGenerator.spec_for(shape))
    for m in g.modules():
        if isinstance(m, SelfAttention):  # non-zero gates, so that attention takes part
            m.gamma.data.fill_(0.5)
        elif isinstance(m, torch.nn.Conv2d | torch.nn.ConvTranspose2d | torch.nn.Linear):
            m.reset_parameters()  # PyTorch's scale, not DCGAN's tiny one: visible differences
    return g.eval()


def test_the_factorised_generator_composes_its_stages():
    g = _factorised()
    assert _count(g.shape, GenResidualCell) == 4 and _count(g.appearance, SelfAttention) == 1
    assert isinstance(g.shape, TIGenerator) and isinstance(g.mask, MaskNet)
    with torch.inference_mode():
        s = g.stages(torch.randn(3, 124), torch.randn(3, 768), sample_ca=False)
    assert s.image.shape == s.scene.shape == s.object.shape == (3, 3, 64, 64)
    assert s.mask.shape == s.shading.shape == (3, 1, 64, 64)
    assert 0 <= s.mask.min() and s.mask.max() <= 1 and -1 <= s.image.min() <= s.image.max() <= 1
    torch.testing.assert_close(s.image, s.mask * s.object + (1 - s.mask) * s.scene)
    assert 0 <= s.shading.min() and s.shading.max() <= 1


def test_the_shape_stage_is_a_tigan_of_the_same_width():
    from perception.text_encoder import text_dim

    shape = GanSpec("tigan", width=0.125, text_code="sentence+colour",
                    text_dim=text_dim("sentence+colour"))
    spec = FactorisedGenerator.spec_for(shape)
    assert spec.model == "factorised" and spec.text_code == "kind+colour"
    assert FactorisedGenerator.shape_spec(spec) == shape
    with pytest.raises(ValueError, match="sentence\\+colour"):
        FactorisedGenerator.spec_for(GanSpec("tigan", width=0.125))
    with pytest.raises(ValueError, match="no discriminator"):
        build(spec)


def test_no_layer_ties_a_colour_to_a_kind():
    g = _factorised()
    noise, kind, colour = torch.randn(2, 124), torch.randn(2, 384), torch.randn(2, 384)
    with torch.inference_mode():
        base = g.stages(noise, torch.cat([kind, colour], 1), sample_ca=False)
        recoloured = g.stages(noise, torch.cat([kind, colour.flip(0)], 1), sample_ca=False)
        other_kind = g.stages(noise, torch.cat([kind.flip(0), colour], 1), sample_ca=False)
        unsaid = g.stages(noise, torch.cat([kind, torch.zeros(2, 384)], 1), sample_ca=False)
        unsaid_other = g.stages(noise, torch.cat([kind.flip(0), torch.zeros(2, 384)], 1),
                                sample_ca=False)
    # The colour words move neither the scene, nor the outline, nor the shading: the colours.
    assert torch.equal(recoloured.scene, base.scene) and torch.equal(recoloured.mask, base.mask)
    assert torch.equal(recoloured.shading, base.shading)
    assert (recoloured.object - base.object).abs().max() > 1e-4
    # The kind words do not reach the colours once a colour is said: on the same outline and
    # shading another kind's words paint alike ...
    with torch.inference_mode():
        z_look = noise[:, -g.APPEARANCE_NOISE:]
        a = g.paint(torch.cat([kind, colour], 1), z_look, base.shading, base.mask)
        b = g.paint(torch.cat([kind.flip(0), colour], 1), z_look, base.shading, base.mask)
        # ... while with no colour said the kind gives the colour.
        c = g.paint(torch.cat([kind, torch.zeros(2, 384)], 1), z_look, base.shading,
                    base.mask)
        e = g.paint(torch.cat([kind.flip(0), torch.zeros(2, 384)], 1), z_look, base.shading,
                    base.mask)
    assert torch.equal(a, b)
    assert (c - e).abs().max() > 1e-4
    assert (other_kind.scene - base.scene).abs().max() > 1e-4  # the kind draws the shape
    assert (unsaid.object - unsaid_other.object).abs().max() > 1e-4


def test_the_appearance_stage_paints_pixel_by_pixel():
    g = _factorised()
    text, z_look = torch.randn(1, 768), torch.randn(1, g.APPEARANCE_NOISE)
    shading, mask = torch.rand(1, 1, 64, 64), torch.rand(1, 1, 64, 64)
    moved = shading.clone()
    moved[..., 40:, 40:] = torch.rand(1, 1, 24, 24)  # other shading in one corner
    with torch.inference_mode():
        a = g.appearance(text, z_look, shading, mask)
        b = g.appearance(text, z_look, moved, mask)
        # The generator's painting reads the shading relative to the object's mean.
        brighter = g.paint(text, z_look, (shading * 1.5).clamp(0, 1), torch.ones(1, 1, 64, 64))
        plain = g.paint(text, z_look, (shading * 1.5).clamp(0, 1) / 1.5, torch.ones(1, 1, 64, 64))
    # A pixel's colour depends on the shading there, never on the shape elsewhere.
    assert torch.equal(a[..., :40, :], b[..., :40, :])
    assert (a[..., 40:, 40:] - b[..., 40:, 40:]).abs().max() > 1e-4
    torch.testing.assert_close(brighter, plain, atol=3e-3, rtol=0)


def test_relative_shading_is_the_shading_over_the_object_s_mean():
    shading = torch.tensor([[[[0.2, 0.4], [0.9, 0.9]]]])
    mask = torch.tensor([[[[1.0, 1.0], [0.0, 0.0]]]])
    out = relative_shading(shading, mask)
    torch.testing.assert_close(out[0, 0, 0], torch.tensor([1 / 3, 2 / 3]), atol=2e-3, rtol=0)
    assert out.max() <= 1
    grey = luminance(torch.zeros(1, 3, 2, 2))
    torch.testing.assert_close(grey, torch.full((1, 1, 2, 2), 0.5))


def test_the_factorised_generator_needs_its_text_code():
    with pytest.raises(ValueError, match="kind\\+colour text code"):
        build_generator(GanSpec("factorised", text_code="sentence+colour", text_dim=768))
