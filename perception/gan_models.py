"""Text-to-image GANs: the paper's TI-GAN and the GAN-CLS baseline (64 x 64 RGB, tanh range).

TI-GAN (the paper's topology, with a width multiplier that scales every channel count):

- Generator: noise and (conditioning-augmented) text are each mapped to 8x8x128 and
  concatenated; conv(64, 3x3) + PReLU; four residual cells (conv-BN-PReLU-conv-BN plus the
  identity, then SAGAN self-attention with C/8 query/key channels); the first cell's input
  is added to the fourth cell's output; four up-sampling cells (ConvTranspose to 512, 256,
  128, 64 channels, strides 2, 2, 2, 1, each + BN + PReLU); conv(3, 3x3) and tanh.
- Discriminator: the image concatenated with the text (projected, replicated over the
  image); conv(64) + BN + LeakyReLU; four residual cells (64, 128, 256, 512 channels, a
  stride-2 main branch conv-BN-PReLU-conv-BN with a parallel stride-2 1x1 shortcut conv,
  PReLU, self-attention); flatten; dense to one logit.
- Optionally (TAC-GAN, Dash et al. 2017), a second dense head on the same flattened features
  predicts the image's class; training asks the generator's pictures to be classified as
  their caption's class. The paper's single logit says only "real and matching or not",
  which teaches fruit kinds far better than colour or freshness; the class head asks for
  those directly.

GAN-CLS (Reed et al., "Generative Adversarial Text to Image Synthesis", 2016): a DCGAN whose
generator takes the noise and a compressed text embedding, and whose discriminator joins
the replicated compressed text at 4x4.

Conditioning augmentation (Zhang et al., StackGAN, 2017) samples the text code from a
Gaussian predicted from the embedding; :func:`kl_loss` regularises it.

The factorised generator (:class:`FactorisedGenerator`; after FineGAN, Singh et al. 2019, and
MixNMatch, Li et al. 2020) draws a picture in stages with separate codes: a TI-GAN generator
reads the words without their colours and draws the object and its scene, a mask stage
(:class:`MaskNet`) finds the object in it, and the appearance stage
(:class:`AppearanceStage`) paints the object's colours from the colour words alone onto the
object's grey shading. No layer sees both a kind and a colour word, so kinds and colours
that training never paired compose.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from itertools import pairwise

import torch
from torch import nn

from perception.text_encoder import text_dim

NOISE_DIM = 100
TEXT_DIM = text_dim("sentence")


@dataclass(frozen=True)
class GanSpec:
    """What a checkpoint must match.

    Attributes:
        model: ``tigan``, ``gancls`` or ``factorised``.
        width: Channel multiplier (1.0 is the paper's width).
        noise_dim: Noise vector size.
        text_dim: Text input size (384 per embedding of ``text_code``).
        text_code: How a description becomes the text input
            (:data:`perception.text_encoder.TEXT_CODES`; a checkpoint that records none
            is ``sentence``).
        ca_dim: Conditioning-augmentation code size (TI-GAN).
        spectral_norm: Spectrally normalise the discriminator's layers (SAGAN's
            stabiliser), so that the discriminator does not overpower the generator early
            in training.
        generator_norm: ``batch`` (the paper's BN) or ``group`` (GroupNorm, 4 groups) in the
            TI-GAN generator. With BN the generator comes to depend on batch statistics and
            its eval-mode pictures collapse, so the default normalises each image on its own.
    """

    model: str = "tigan"
    width: float = 0.25
    noise_dim: int = NOISE_DIM
    text_dim: int = TEXT_DIM
    ca_dim: int = 128
    spectral_norm: bool = True
    generator_norm: str = "group"
    text_code: str = "sentence"

    def __post_init__(self) -> None:
        if self.text_dim != text_dim(self.text_code):
            raise ValueError(f"text_dim {self.text_dim} does not fit text code "
                             f"{self.text_code!r} ({text_dim(self.text_code)})")
        if self.model not in MODELS:
            raise ValueError(f"unknown model {self.model!r}; allowed: {', '.join(MODELS)}")
        if not 0.0625 <= self.width <= 2.0:
            raise ValueError(f"width {self.width}: allowed 0.0625..2")
        if self.generator_norm not in ("batch", "group"):
            raise ValueError(f"generator_norm {self.generator_norm!r}: allowed batch, group")

    def norm2d(self, channels: int) -> nn.Module:
        """The generator's 2D normalisation layer."""
        if self.generator_norm == "batch":
            return nn.BatchNorm2d(channels)
        return nn.GroupNorm(min(4, channels), channels)

    def channels(self, n: int) -> int:
        """A channel count scaled by the width (at least 8)."""
        return max(8, round(n * self.width))


class SelfAttention(nn.Module):
    """SAGAN self-attention (Zhang et al. 2019): query/key with C/8 channels, learned gate.

    On maps larger than ``pool_above`` positions the keys and values are max-pooled 2x2, as
    BigGAN's attention does: every position still attends to the whole map, at a quarter of
    the cost.
    """

    def __init__(self, channels: int, pool_above: int = 256) -> None:
        super().__init__()
        inner = max(1, channels // 8)
        self.query = nn.Conv2d(channels, inner, 1)
        self.key = nn.Conv2d(channels, inner, 1)
        self.value = nn.Conv2d(channels, channels, 1)
        self.gamma = nn.Parameter(torch.zeros(1))
        self.pool_above = pool_above

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """The input plus the gated attention output, same shape."""
        b, c, h, w = x.shape
        q = self.query(x).flatten(2).transpose(1, 2)  # (B, N, C')
        k, v = self.key(x), self.value(x)
        if h * w > self.pool_above:
            k, v = nn.functional.max_pool2d(k, 2), nn.functional.max_pool2d(v, 2)
        attn = torch.softmax(torch.bmm(q, k.flatten(2)), dim=-1)  # (B, N, M)
        out = torch.bmm(v.flatten(2), attn.transpose(1, 2)).view(b, c, h, w)
        return x + self.gamma * out


class GenResidualCell(nn.Module):
    """conv-norm-PReLU-conv-norm plus the identity, then self-attention."""

    def __init__(self, channels: int, spec: GanSpec) -> None:
        super().__init__()
        self.body = nn.Sequential(
            nn.Conv2d(channels, channels, 3, 1, 1, bias=False), spec.norm2d(channels),
            nn.PReLU(channels),
            nn.Conv2d(channels, channels, 3, 1, 1, bias=False), spec.norm2d(channels),
        )
        self.attention = SelfAttention(channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Same shape as x."""
        return self.attention(x + self.body(x))


class DiscResidualCell(nn.Module):
    """Stride-2 residual cell with a parallel stride-2 shortcut conv, PReLU, self-attention."""

    def __init__(self, c_in: int, c_out: int) -> None:
        super().__init__()
        self.body = nn.Sequential(
            nn.Conv2d(c_in, c_out, 3, 2, 1, bias=False), nn.BatchNorm2d(c_out), nn.PReLU(c_out),
            nn.Conv2d(c_out, c_out, 3, 1, 1, bias=False), nn.BatchNorm2d(c_out),
        )
        self.shortcut = nn.Conv2d(c_in, c_out, 1, 2, 0, bias=False)
        self.act = nn.PReLU(c_out)
        self.attention = SelfAttention(c_out)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Half the spatial size, ``c_out`` channels."""
        return self.attention(self.act(self.body(x) + self.shortcut(x)))


class ConditioningAugmentation(nn.Module):
    """Text embedding -> Gaussian (mu, log-variance) -> a sampled code (StackGAN)."""

    def __init__(self, text_dim: int, ca_dim: int) -> None:
        super().__init__()
        self.fc = nn.Linear(text_dim, 2 * ca_dim)

    def forward(self, text: torch.Tensor, sample: bool = True, scale: float = 1.0
                ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(code, mu, logvar); the code is mu itself when not sampling.

        ``scale`` multiplies the sampled deviation (1: StackGAN's draw; smaller keeps the
        code nearer the caption's mean, a truncation of the text's noise).
        """
        mu, logvar = self.fc(text).chunk(2, dim=1)
        if not sample or scale == 0.0:
            return mu, mu, logvar
        eps = torch.randn_like(mu)
        return mu + scale * eps * torch.exp(0.5 * logvar), mu, logvar


def kl_loss(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """KL(N(mu, sigma) || N(0, 1)), mean over the batch."""
    return -0.5 * torch.mean(torch.sum(1 + logvar - mu.pow(2) - logvar.exp(), dim=1))


class TIGenerator(nn.Module):
    """The TI-GAN generator (see the module docstring)."""

    def __init__(self, spec: GanSpec, noise_dim: int | None = None) -> None:
        """The paper's generator, or a stage of a larger one (``noise_dim``: the spec's)."""
        super().__init__()
        c = spec.channels
        self.spec = spec
        self.ca = ConditioningAugmentation(spec.text_dim, spec.ca_dim)
        # No BatchNorm on these two: over a batch of similar captions the text features
        # barely vary, and dividing by that spread makes the generator feed on batch
        # statistics (varied pictures in training mode, one picture in eval mode).
        self.noise_fc = nn.Sequential(nn.Linear(noise_dim or spec.noise_dim, 8 * 8 * c(128)),
                                      nn.LeakyReLU(0.2))
        self.text_fc = nn.Sequential(nn.Linear(spec.ca_dim, 8 * 8 * c(128)), nn.LeakyReLU(0.2))
        self.stem = nn.Sequential(nn.Conv2d(2 * c(128), c(64), 3, 1, 1), nn.PReLU(c(64)))
        self.cells = nn.ModuleList(GenResidualCell(c(64), spec) for _ in range(4))
        ups: list[nn.Module] = []
        c_in = c(64)
        for c_out, stride in ((c(512), 2), (c(256), 2), (c(128), 2), (c(64), 1)):
            kernel, pad = (4, 1) if stride == 2 else (3, 1)
            ups += [nn.ConvTranspose2d(c_in, c_out, kernel, stride, pad, bias=False),
                    spec.norm2d(c_out), nn.PReLU(c_out)]
            c_in = c_out
        self.up = nn.Sequential(*ups)
        self.out = nn.Sequential(nn.Conv2d(c_in, 3, 3, 1, 1), nn.Tanh())

    def forward(self, noise: torch.Tensor, text: torch.Tensor, sample_ca: bool = True,
                ca_scale: float = 1.0) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Images (B, 3, 64, 64) in [-1, 1], and the CA mean and log-variance."""
        code, mu, logvar = self.ca(text, sample_ca, ca_scale)
        b = noise.shape[0]
        c128 = self.spec.channels(128)
        x = torch.cat([self.noise_fc(noise).view(b, c128, 8, 8),
                       self.text_fc(code).view(b, c128, 8, 8)], dim=1)
        x = self.stem(x)
        first_input = x
        for cell in self.cells:
            x = cell(x)
        x = x + first_input  # the skip from the first cell's input to the fourth's output
        return self.out(self.up(x)), mu, logvar


class TIDiscriminator(nn.Module):
    """The TI-GAN discriminator (see the module docstring)."""

    def __init__(self, spec: GanSpec, aux_classes: int = 0) -> None:
        super().__init__()
        c = spec.channels
        self.text_channels = c(16)
        self.text_proj = nn.Sequential(nn.Linear(spec.text_dim, self.text_channels),
                                       nn.LeakyReLU(0.2))
        self.stem = nn.Sequential(nn.Conv2d(3 + self.text_channels, c(64), 3, 1, 1, bias=False),
                                  nn.BatchNorm2d(c(64)), nn.LeakyReLU(0.2))
        widths = [c(64), c(64), c(128), c(256), c(512)]
        self.cells = nn.ModuleList(DiscResidualCell(a, b) for a, b in pairwise(widths))
        self.fc = nn.Linear(4 * 4 * c(512), 1)
        self.classifier = nn.Linear(4 * 4 * c(512), aux_classes) if aux_classes else None

    def forward(self, image: torch.Tensor, text: torch.Tensor) -> torch.Tensor:
        """One logit per (image, text) pair: real and matching, or not."""
        return self.score(image, text)[0]

    def score(self, image: torch.Tensor, text: torch.Tensor
              ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """The logit and, with an auxiliary head, the class logits (B, classes)."""
        b, _, h, w = image.shape
        t = self.text_proj(text).view(b, self.text_channels, 1, 1).expand(-1, -1, h, w)
        x = self.stem(torch.cat([image, t], dim=1))
        for cell in self.cells:
            x = cell(x)
        features = x.flatten(1)
        classes = None if self.classifier is None else self.classifier(features)
        return self.fc(features).squeeze(1), classes


class ClsGenerator(nn.Module):
    """GAN-CLS generator: DCGAN from noise plus a compressed text embedding."""

    def __init__(self, spec: GanSpec) -> None:
        super().__init__()
        c = spec.channels
        self.spec = spec
        self.compress = nn.Sequential(nn.Linear(spec.text_dim, 128), nn.LeakyReLU(0.2))
        self.fc = nn.Sequential(nn.Linear(spec.noise_dim + 128, 4 * 4 * c(512)),
                                nn.BatchNorm1d(4 * 4 * c(512)), nn.ReLU())
        layers: list[nn.Module] = []
        c_in = c(512)
        for c_out in (c(256), c(128), c(64)):
            layers += [nn.ConvTranspose2d(c_in, c_out, 4, 2, 1, bias=False),
                       nn.BatchNorm2d(c_out), nn.ReLU()]
            c_in = c_out
        layers += [nn.ConvTranspose2d(c_in, 3, 4, 2, 1), nn.Tanh()]
        self.net = nn.Sequential(*layers)

    def forward(self, noise: torch.Tensor, text: torch.Tensor, sample_ca: bool = True,
                ca_scale: float = 1.0) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Images (B, 3, 64, 64); no conditioning augmentation (mu, logvar are zeros)."""
        b = noise.shape[0]
        x = self.fc(torch.cat([noise, self.compress(text)], dim=1))
        x = x.view(b, self.spec.channels(512), 4, 4)
        zeros = torch.zeros(b, 1, device=noise.device)
        return self.net(x), zeros, zeros


class ClsDiscriminator(nn.Module):
    """GAN-CLS discriminator: DCGAN features, text replicated and joined at 4x4."""

    def __init__(self, spec: GanSpec) -> None:
        super().__init__()
        c = spec.channels
        layers: list[nn.Module] = [nn.Conv2d(3, c(64), 4, 2, 1), nn.LeakyReLU(0.2)]
        c_in = c(64)
        for c_out in (c(128), c(256), c(512)):
            layers += [nn.Conv2d(c_in, c_out, 4, 2, 1, bias=False), nn.BatchNorm2d(c_out),
                       nn.LeakyReLU(0.2)]
            c_in = c_out
        self.features = nn.Sequential(*layers)
        self.compress = nn.Sequential(nn.Linear(spec.text_dim, 128), nn.LeakyReLU(0.2))
        self.joint = nn.Sequential(nn.Conv2d(c_in + 128, c_in, 1, bias=False),
                                   nn.BatchNorm2d(c_in), nn.LeakyReLU(0.2),
                                   nn.Conv2d(c_in, 1, 4))

    def forward(self, image: torch.Tensor, text: torch.Tensor) -> torch.Tensor:
        """One logit per (image, text) pair."""
        x = self.features(image)
        t = self.compress(text)[:, :, None, None].expand(-1, -1, 4, 4)
        return self.joint(torch.cat([x, t], dim=1)).flatten()


def relative_shading(shading: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Shading over its mean on the object, halved and clipped to [0, 1] (B, 1, H, W).

    How much lighter or darker each pixel is than the object as a whole, not how light the
    object is: a yellow banana's shading is much lighter than a red apple's, and a painting
    fed the raw luma could not make a red banana without making it pink.
    """
    mean = (shading * mask).sum(dim=(2, 3), keepdim=True) / (
        mask.sum(dim=(2, 3), keepdim=True) + 1e-3)
    return (0.5 * shading / (mean + 1e-3)).clamp(0, 1)


def luminance(images: torch.Tensor) -> torch.Tensor:
    """(B, 1, H, W) luma in [0, 1] of (B, 3, H, W) RGB images in [-1, 1] (BT.601)."""
    weights = images.new_tensor([0.299, 0.587, 0.114]).view(1, 3, 1, 1)
    return ((images + 1) / 2 * weights).sum(dim=1, keepdim=True)


@dataclass
class Stages:
    """One factorised draw, stage by stage; pictures (B, C, 64, 64).

    Attributes:
        mask: The object's mask in [0, 1] (mask stage).
        shading: The object's grey shading in [0, 1] (the luma of ``scene`` where the mask
            stage found the object, its mean elsewhere).
        scene: The shape stage's picture, RGB in [-1, 1].
        object: The object's colours, RGB in [-1, 1] (appearance stage).
        image: ``mask * object + (1 - mask) * scene``.
        mu, logvar: The shape stage's conditioning-augmentation Gaussian.
    """

    mask: torch.Tensor
    shading: torch.Tensor
    scene: torch.Tensor
    object: torch.Tensor
    image: torch.Tensor
    mu: torch.Tensor
    logvar: torch.Tensor


class AppearanceStage(nn.Module):
    """The object's colours from the appearance words, laid on the shape stage's shading.

    A colour field is drawn from the appearance code and noise at 8x8, through a TI-GAN
    residual cell with self-attention, and up-sampled; then each pixel's albedo is a 1x1-conv
    function of the field there, the shading and the mask, whose hidden layers the code
    scales and shifts (FiLM, Perez et al. 2018), and its colour that albedo times the shading
    (a Lambertian picture), so that stems, dimples and spots keep their light and dark
    whatever the colour. The field never sees the shape, and the
    painting sees it only one pixel at a time, so that a colour word paints any kind's shape
    alike. The code is the words' embedding itself, not a conditioning-augmentation draw,
    whose noise drowns the words (docs/experiment-log.md, the factorised generator).
    """

    def __init__(self, spec: GanSpec, noise_dim: int, text_dim: int) -> None:
        super().__init__()
        c = spec.channels
        self.code = nn.Sequential(nn.Linear(text_dim, spec.ca_dim), nn.LeakyReLU(0.2))
        self.fc = nn.Sequential(nn.Linear(spec.ca_dim + noise_dim, 8 * 8 * c(64)),
                                nn.LeakyReLU(0.2))
        self.cell = GenResidualCell(c(64), spec)
        self.field = nn.Sequential(nn.Upsample(scale_factor=8, mode="bilinear"),
                                   nn.Conv2d(c(64), c(32), 3, 1, 1), nn.PReLU(c(32)))
        hidden = c(64)
        self.paint_in = nn.Conv2d(c(32) + 2, hidden, 1)
        self.paint_mid = nn.Conv2d(hidden, hidden, 1)
        self.film = nn.Linear(spec.ca_dim, 4 * hidden)
        self.paint_out = nn.Sequential(nn.Conv2d(hidden, 3, 1), nn.Sigmoid())
        self.width, self.hidden = spec.channels(64), hidden

    def reset_parameters(self) -> None:
        """PyTorch's default initialisation of its layers (DCGAN's tiny one starves FiLM)."""
        for m in self.modules():
            if isinstance(m, nn.Conv2d | nn.Linear):
                m.reset_parameters()

    def forward(self, text: torch.Tensor, noise: torch.Tensor, shading: torch.Tensor,
                mask: torch.Tensor) -> torch.Tensor:
        """RGB (B, 3, 64, 64) in [-1, 1]; ``shading`` is relative (:func:`relative_shading`)."""
        code = self.code(text)
        x = self.fc(torch.cat([code, noise], dim=1)).view(noise.shape[0], self.width, 8, 8)
        field = self.field(self.cell(x))
        g1, b1, g2, b2 = self.film(code)[:, :, None, None].chunk(4, dim=1)
        h = nn.functional.leaky_relu(self.paint_in(torch.cat([field, shading, mask], dim=1))
                                     * (1 + g1) + b1, 0.2)
        h = nn.functional.leaky_relu(self.paint_mid(h) * (1 + g2) + b2, 0.2)
        albedo = self.paint_out(h)
        return (2 * albedo * shading).clamp(0, 1) * 2 - 1


class MaskNet(nn.Module):
    """A picture (B, 3, 64, 64) in [-1, 1] to its object's mask logits (B, 1, 64, 64).

    A small U-Net (Ronneberger et al. 2015): three stride-2 convolutions down to 8x8, three
    up-sampling steps back, each joined by the features of its size on the way down.
    """

    def __init__(self, spec: GanSpec) -> None:
        super().__init__()
        c = spec.channels
        widths = (c(32), c(64), c(128), c(256))
        self.down = nn.ModuleList([_conv_block(3, widths[0], 1)] + [
            _conv_block(a, b, 2) for a, b in pairwise(widths)])
        self.up = nn.ModuleList(_conv_block(a + b, b, 1) for a, b in
                                zip(widths[:0:-1], widths[-2::-1], strict=True))
        self.out = nn.Conv2d(widths[0], 1, 1)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        """Mask logits, one per pixel."""
        skips = []
        x = image
        for block in self.down:
            x = block(x)
            skips.append(x)
        for block, skip in zip(self.up, skips[-2::-1], strict=True):
            x = nn.functional.interpolate(x, size=skip.shape[-2:], mode="nearest")
            x = block(torch.cat([x, skip], dim=1))
        return self.out(x)


def _conv_block(c_in: int, c_out: int, stride: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride, 1), nn.GroupNorm(4, c_out),
                         nn.LeakyReLU(0.2), nn.Conv2d(c_out, c_out, 3, 1, 1), nn.LeakyReLU(0.2))


class FactorisedGenerator(nn.Module):
    """Shape, mask and appearance stages with separate codes (FineGAN, MixNMatch).

    The text input is the ``kind+colour`` code: the description without its colour words,
    then its colour words (:func:`perception.text_encoder.text_codes`). The shape stage is a
    TI-GAN generator (``sentence+colour`` code) fed the first half and no colour: it draws
    the object as its kind and freshness words say, in the scene around it. The mask stage
    finds the object in that picture; the appearance stage paints the object from the
    colour words, or, where the description names no colour, from the first half (a plain
    "fresh orange" is its kind's colour), onto the shape stage's grey shading. The shape
    stage's own pixels stay off the object. The last :data:`APPEARANCE_NOISE` noise values
    are the appearance stage's.
    """

    APPEARANCE_NOISE = 24

    def __init__(self, spec: GanSpec) -> None:
        super().__init__()
        if spec.text_code != "kind+colour":
            raise ValueError(f"the factorised generator reads the kind+colour text code, not "
                             f"{spec.text_code!r}")
        self.spec = spec
        self.noise_split = (spec.noise_dim - self.APPEARANCE_NOISE, self.APPEARANCE_NOISE)
        self.shape = TIGenerator(self.shape_spec(spec))
        self.mask = MaskNet(spec)
        self.appearance = AppearanceStage(spec, self.APPEARANCE_NOISE, spec.text_dim)

    @classmethod
    def shape_spec(cls, spec: GanSpec) -> GanSpec:
        """The spec of the TI-GAN generator that is the shape stage of ``spec``'s."""
        return replace(spec, model="tigan", text_code="sentence+colour",
                       noise_dim=spec.noise_dim - cls.APPEARANCE_NOISE)

    @classmethod
    def spec_for(cls, shape: GanSpec) -> GanSpec:
        """The factorised spec whose shape stage is a TI-GAN of spec ``shape``."""
        if shape.model != "tigan" or shape.text_code != "sentence+colour":
            raise ValueError(f"the shape stage is a TI-GAN with the sentence+colour text code, "
                             f"not a {shape.model} with {shape.text_code!r}")
        return replace(shape, model="factorised", text_code="kind+colour",
                       noise_dim=shape.noise_dim + cls.APPEARANCE_NOISE)

    def appearance_text(self, text: torch.Tensor) -> torch.Tensor:
        """The appearance stage's input: the colour words' code, the kind's where none."""
        kind, colour = text.chunk(2, dim=1)
        unsaid = (colour.abs().sum(dim=1, keepdim=True) == 0).to(text.dtype)
        return torch.cat([colour, kind * unsaid], dim=1)

    def paint(self, text: torch.Tensor, noise: torch.Tensor, shading: torch.Tensor,
              mask: torch.Tensor) -> torch.Tensor:
        """The appearance stage alone on a given shading and mask.

        Training rebuilds real pictures with it; ``noise`` is the appearance stage's share.
        The painting reads the shading relative to its mean (:func:`relative_shading`).
        """
        return self.appearance(self.appearance_text(text), noise,
                               relative_shading(shading, mask), mask)

    def stages(self, noise: torch.Tensor, text: torch.Tensor, sample_ca: bool = True,
               ca_scale: float = 1.0) -> Stages:
        """Every stage's output for one batch."""
        z_shape, z_look = noise.split(self.noise_split, dim=1)
        kind = text[:, : self.spec.text_dim // 2]
        scene, mu, logvar = self.shape(z_shape, torch.cat([kind, torch.zeros_like(kind)], 1),
                                       sample_ca, ca_scale)
        found = torch.sigmoid(self.mask(scene))
        # Grown by a pixel, so that no rim of the shape stage's own colours shows round the
        # object; on that rim the shading is the object's mean, not the background's light.
        mask = nn.functional.max_pool2d(found, 3, 1, 1)
        luma = luminance(scene)
        mean = (luma * found).sum(dim=(2, 3), keepdim=True) / (
            found.sum(dim=(2, 3), keepdim=True) + 1e-3)
        shading = found * luma + (1 - found) * mean
        colours = self.paint(text, z_look, shading, mask)
        image = mask * colours + (1 - mask) * scene
        return Stages(mask, shading, scene, colours, image, mu, logvar)

    def forward(self, noise: torch.Tensor, text: torch.Tensor, sample_ca: bool = True,
                ca_scale: float = 1.0) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Images (B, 3, 64, 64) in [-1, 1], and the CA means and log-variances."""
        s = self.stages(noise, text, sample_ca, ca_scale)
        return s.image, s.mu, s.logvar


MODELS: dict[str, tuple[type[nn.Module], type[nn.Module] | None]] = {
    "tigan": (TIGenerator, TIDiscriminator),
    "gancls": (ClsGenerator, ClsDiscriminator),
    "factorised": (FactorisedGenerator, None),
}
"""Each model's generator and discriminator (the factorised generator trains without one:
its shape stage is a trained TI-GAN, its other stages learn from the renders' masks)."""


def spec_of(generator: nn.Module) -> GanSpec:
    """The spec a generator was built from."""
    spec = getattr(generator, "spec", None)
    if not isinstance(spec, GanSpec):
        raise TypeError(f"{type(generator).__name__} is not a generator built by this module")
    return spec


def build_generator(spec: GanSpec) -> nn.Module:
    """A fresh generator for the spec, DCGAN-initialised (the appearance stage PyTorch's)."""
    generator = MODELS[spec.model][0](spec)
    generator.apply(_init)
    if isinstance(generator, FactorisedGenerator):
        generator.appearance.reset_parameters()
    return generator


def build(spec: GanSpec, aux_classes: int = 0) -> tuple[nn.Module, nn.Module]:
    """A fresh (generator, discriminator) pair for the spec, DCGAN-initialised.

    Args:
        spec: Architecture and width (a model with a discriminator).
        aux_classes: Classes of the TI-GAN discriminator's auxiliary head (0: none). The
            generator does not depend on it, so exported generators do not record it.
    """
    d_cls = MODELS[spec.model][1]
    if d_cls is None:
        raise ValueError(f"{spec.model} has no discriminator; build_generator builds it")
    if aux_classes and d_cls is not TIDiscriminator:
        raise ValueError(f"an auxiliary class head exists for tigan only, not {spec.model}")
    generator = MODELS[spec.model][0](spec)
    discriminator = d_cls(spec, aux_classes) if aux_classes else d_cls(spec)
    for net in (generator, discriminator):  # both built, then both initialised: seeds hold
        net.apply(_init)
    if spec.spectral_norm:
        _spectral_norm(discriminator)
    return generator, discriminator


def _spectral_norm(module: nn.Module) -> None:
    """Wrap every conv and linear layer below ``module`` in spectral normalisation."""
    for name, child in module.named_children():
        if isinstance(child, nn.Conv2d | nn.Linear):
            setattr(module, name, nn.utils.parametrizations.spectral_norm(child))
        else:
            _spectral_norm(child)


def _init(m: nn.Module) -> None:
    if isinstance(m, nn.Conv2d | nn.ConvTranspose2d | nn.Linear):
        nn.init.normal_(m.weight, 0.0, 0.02)
        if m.bias is not None:
            nn.init.zeros_(m.bias)
    elif isinstance(m, nn.BatchNorm2d | nn.BatchNorm1d | nn.GroupNorm):
        nn.init.normal_(m.weight, 1.0, 0.02)
        nn.init.zeros_(m.bias)
