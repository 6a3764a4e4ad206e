"""MiniLM (all-MiniLM-L6-v2) in plain torch: the same sentence vectors, without the stack.

sentence-transformers takes seconds to import (it pulls in transformers and its model zoo)
before it builds the model. The model is a six-layer BERT (hidden size 384, twelve heads)
followed by a mean over the tokens and an L2 normalisation; written out here on the
package's own weights (``model.safetensors``) and WordPiece tokenizer (``tokenizer.json``,
read by the Rust ``tokenizers``), it gives the same vectors (checked in the tests against
sentence-transformers) in a fraction of the start-up time.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import torch
import torch.nn.functional as F

MAX_TOKENS = 256
"""sentence-transformers' ``max_seq_length`` for this model: longer texts are cut."""


class MiniLM:
    """The encoder on a model folder: ``encode`` texts to unit vectors.

    Args:
        folder: The sentence-transformers folder (``config.json``, ``model.safetensors``,
            ``tokenizer.json``).
    """

    def __init__(self, folder: Path) -> None:
        from safetensors.torch import load_file
        from tokenizers import Tokenizer

        config = json.loads((folder / "config.json").read_text())
        self.layers = int(config["num_hidden_layers"])
        self.heads = int(config["num_attention_heads"])
        self.eps = float(config["layer_norm_eps"])
        self.w = load_file(str(folder / "model.safetensors"))
        self.tokenizer = Tokenizer.from_file(str(folder / "tokenizer.json"))
        self.tokenizer.enable_truncation(MAX_TOKENS)
        self.tokenizer.enable_padding(pad_id=0, pad_token="[PAD]")

    def _linear(self, x: torch.Tensor, name: str) -> torch.Tensor:
        return F.linear(x, self.w[f"{name}.weight"], self.w[f"{name}.bias"])

    def _norm(self, x: torch.Tensor, name: str) -> torch.Tensor:
        return F.layer_norm(x, x.shape[-1:], self.w[f"{name}.weight"], self.w[f"{name}.bias"],
                            self.eps)

    def _layer(self, x: torch.Tensor, blocked: torch.Tensor, i: int) -> torch.Tensor:
        """One encoder layer: self-attention, then the feed-forward block, each residual."""
        p = f"encoder.layer.{i}"
        n, length, width = x.shape
        size = width // self.heads

        def heads(t: torch.Tensor) -> torch.Tensor:
            return t.view(n, length, self.heads, size).transpose(1, 2)

        q, k, v = (heads(self._linear(x, f"{p}.attention.self.{m}"))
                   for m in ("query", "key", "value"))
        scores = q @ k.transpose(-1, -2) / math.sqrt(size) + blocked
        context = (scores.softmax(-1) @ v).transpose(1, 2).reshape(n, length, width)
        x = self._norm(x + self._linear(context, f"{p}.attention.output.dense"),
                       f"{p}.attention.output.LayerNorm")
        inner = F.gelu(self._linear(x, f"{p}.intermediate.dense"))
        return self._norm(x + self._linear(inner, f"{p}.output.dense"), f"{p}.output.LayerNorm")

    @torch.inference_mode()
    def encode(self, texts: list[str]) -> torch.Tensor:
        """(N, 384) float32 unit vectors, the mean of the last layer over each text's tokens."""
        batch = self.tokenizer.encode_batch(texts)
        ids = torch.tensor([b.ids for b in batch], dtype=torch.long)
        mask = torch.tensor([b.attention_mask for b in batch], dtype=torch.float32)
        positions = torch.arange(ids.shape[1]).unsqueeze(0)
        x = (self.w["embeddings.word_embeddings.weight"][ids]
             + self.w["embeddings.position_embeddings.weight"][positions]
             + self.w["embeddings.token_type_embeddings.weight"][torch.zeros_like(ids)])
        x = self._norm(x, "embeddings.LayerNorm")
        blocked = ((1.0 - mask) * torch.finfo(torch.float32).min)[:, None, None, :]
        for i in range(self.layers):
            x = self._layer(x, blocked, i)
        pooled = (x * mask[..., None]).sum(1) / mask.sum(1, keepdim=True).clamp(min=1e-9)
        return F.normalize(pooled, dim=1)
