"""A small CNN that tells the training classes apart (64 x 64 RGB).

It measures the GAN (does an imagined "green apple" look like one?) and is the closed-set
detector of the evaluation: trained on the fixed classes alone, without imagination. Four
conv-BN-ReLU-pool stages (16, 32, 64, 128 channels), global average pooling, dropout and a
linear layer; Adam, random flips and small shifts. Saved as safetensors with a JSON sidecar.

A **kind classifier** (``train_classifier(..., kinds=True)``, ``imagine classifier --kinds``)
is the same network trained on apple / banana / orange from grey pictures: blind to colour by
construction, it judges the kind of a fruit drawn in a colour no training picture of its kind
had (a red banana), which a classifier of the coloured classes takes for another fruit.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch
import torch.nn.functional as F
from numpy.typing import NDArray
from safetensors.torch import load_file, save_file
from torch import nn

from perception.errors import CheckpointError
from perception.gan_models import luminance
from perception.gan_training import CaptionedImages

FORMAT = "robot-can-imagine/classifier/v1"


class SmallCNN(nn.Module):
    """The classifier network."""

    def __init__(self, classes: int) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        c_in = 3
        for c_out in (16, 32, 64, 128):
            layers += [nn.Conv2d(c_in, c_out, 3, 1, 1, bias=False), nn.BatchNorm2d(c_out),
                       nn.ReLU(), nn.MaxPool2d(2)]
            c_in = c_out
        self.features = nn.Sequential(*layers)
        self.head = nn.Sequential(nn.Dropout(0.3), nn.Linear(c_in, classes))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits (B, classes) for images (B, 3, 64, 64) in [-1, 1]."""
        return self.head(self.features(x).mean(dim=(2, 3)))


def grey(x: torch.Tensor) -> torch.Tensor:
    """RGB batches (B, 3, H, W) in [-1, 1] as their luma in all three channels, in [-1, 1]."""
    return (2 * luminance(x) - 1).expand(-1, 3, -1, -1).contiguous()


def kind_of(name: str) -> str:
    """The kind a class name ends with ("green apple" -> "apple")."""
    return name.split()[-1]


def _to_tensor(images: NDArray[np.uint8] | list[NDArray[np.uint8]]) -> torch.Tensor:
    """A batch in [-1, 1]; a list may hold images of any sizes (each is resized to 64 x 64)."""
    if isinstance(images, list):
        side = 64
        images = [im if im.shape[:2] == (side, side) else np.asarray(cv2.resize(
            np.ascontiguousarray(im), (side, side),
            interpolation=cv2.INTER_AREA if min(im.shape[:2]) > side else cv2.INTER_LINEAR),
            dtype=np.uint8) for im in images]
    arr = np.stack(list(images)) if isinstance(images, list) else np.asarray(images)
    if arr.ndim == 3:
        arr = arr[None]
    return torch.from_numpy(np.ascontiguousarray(arr)).permute(0, 3, 1, 2).float() / 127.5 - 1


@dataclass
class FruitClassifier:
    """A trained classifier and its class names."""

    net: SmallCNN
    classes: list[str]
    info: dict[str, Any]

    def probabilities(self, images: NDArray[np.uint8] | list[NDArray[np.uint8]]
                      ) -> NDArray[np.float32]:
        """(N, classes) softmax over uint8 RGB images (resized to 64 x 64 if needed).

        Args:
            images: An (N, H, W, 3) array, or a list of (H, W, 3) images of any sizes.
        """
        x = _to_tensor(images)
        if x.shape[-2:] != (64, 64):
            x = F.interpolate(x, size=(64, 64), mode="bilinear", antialias=True,
                              align_corners=False)
        if self.info.get("input") == "grey":
            x = grey(x)
        with torch.inference_mode():
            return torch.softmax(self.net(x), dim=1).numpy()

    def predict(self, images: NDArray[np.uint8] | list[NDArray[np.uint8]]) -> list[str]:
        """Most likely class name per image."""
        return [self.classes[i] for i in self.probabilities(images).argmax(1)]

    def save(self, path: Path) -> Path:
        """Write safetensors plus a JSON sidecar; returns the sidecar's path."""
        meta = {"format": FORMAT, "info": json.dumps({**self.info, "classes": self.classes})}
        save_file({k: v.contiguous() for k, v in self.net.state_dict().items()}, str(path),
                  metadata=meta)
        sidecar = path.with_suffix(".json")
        sidecar.write_text(json.dumps({**self.info, "classes": self.classes}, indent=2) + "\n")
        return sidecar

    @staticmethod
    def load(path: Path) -> FruitClassifier:
        """Read a saved classifier (raises CheckpointError on anything wrong)."""
        from safetensors import SafetensorError, safe_open

        if not path.is_file():
            raise CheckpointError(f"{path}: no such classifier checkpoint")
        try:
            with safe_open(str(path), framework="pt") as f:
                meta = f.metadata() or {}
            if meta.get("format") != FORMAT:
                raise CheckpointError(f"{path}: not a fruit classifier checkpoint")
            info = json.loads(meta["info"])
            net = SmallCNN(len(info["classes"]))
            net.load_state_dict(load_file(str(path)))
        except (SafetensorError, OSError, KeyError, json.JSONDecodeError, RuntimeError) as e:
            raise CheckpointError(f"{path}: unreadable classifier checkpoint ({e})") from e
        net.eval()
        return FruitClassifier(net, list(info["classes"]), info)


def split(data: CaptionedImages, held_out_share: float, seed: int
          ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Stratified (train, held-out) index split."""
    rng = np.random.default_rng([seed, 505])
    train, test = [], []
    classes = np.array(data.classes)
    for name in data.class_names:
        idx = rng.permutation(np.flatnonzero(classes == name))
        cut = max(1, round(len(idx) * held_out_share))
        test += idx[:cut].tolist()
        train += idx[cut:].tolist()
    return np.array(train), np.array(test)


def train_classifier(data: CaptionedImages, epochs: int = 30, seed: int = 0,
                     held_out_share: float = 0.2,
                     report: Callable[[int, int, float], None] | None = None,
                     kinds: bool = False) -> FruitClassifier:
    """Train on a stratified split; the held-out accuracy goes into ``info``.

    ``kinds``: a kind classifier (see the module), on grey pictures.
    """
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    targets = [kind_of(c) for c in data.classes] if kinds else data.classes
    names = list(dict.fromkeys(targets))
    labels = torch.tensor([names.index(c) for c in targets])
    images = data.images.float() / 127.5 - 1
    if kinds:
        images = grey(images)
    train_idx, test_idx = split(data, held_out_share, seed)
    net = SmallCNN(len(names))
    opt = torch.optim.Adam(net.parameters(), 2e-3, weight_decay=1e-4)
    batches = max(1, len(train_idx) // 64)
    schedule = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=3e-3, epochs=epochs,
                                                   steps_per_epoch=batches)
    for epoch in range(epochs):
        net.train()
        order = rng.permutation(train_idx)
        for b in range(batches):
            idx = order[b * 64 : (b + 1) * 64]
            x = images[idx]
            if rng.random() < 0.5:
                x = x.flip(3)
            shift = tuple(int(s) for s in rng.integers(-4, 5, size=2))
            x = torch.roll(x, shifts=shift, dims=(2, 3))
            loss = F.cross_entropy(net(x), labels[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
            schedule.step()
        if report is not None:
            report(epoch + 1, epochs, float(loss))
    net.eval()
    with torch.inference_mode():
        predicted = net(images[test_idx]).argmax(1)
    accuracy = float((predicted == labels[test_idx]).float().mean())
    info = {"dataset": str(data.source), "epochs": epochs, "seed": seed,
            "train_images": len(train_idx), "held_out_images": len(test_idx),
            "held_out_accuracy": round(accuracy, 4),
            **({"input": "grey", "labels": "kind"} if kinds else {})}
    return FruitClassifier(net, names, info)
