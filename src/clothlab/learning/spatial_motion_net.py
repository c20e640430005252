"""The image-to-motion ResNet-18 of seed ``000_d62a6d0bedc103ee.txt`` with a spatial head: the
same encoder, a feature-pyramid decoder back to stride 4, a spatial soft-argmax for the grab
point and an attention-pooled dense head for the other 78 motion parameters.

Why not the seed's global average pool and linear layer (``--head pool``, the first shipped
network): the grab point is a position in the image, and a global average pool throws position
away; the pooled network missed the kp-far teacher's grab point by 14 cm on its own training
views. Here every cell of a 1/4-resolution map (24 x 24 for a 96 px input) scores itself as the
grab point (a softmax over cells, Levine et al. 2016's spatial soft-argmax gives the expected
cell centre, so the point is sub-cell) and predicts the rest of the motion as if grabbed there
(drop point, duration, forcing weights); the rest is the softmax-weighted mean of those
predictions. The head sees the cells' normalized coordinates (CoordConv) beside the features:
"the corner whose mark is farthest from its colour's template place" is then a rule each cell
can apply to itself. The output is still the 80-value encoding of :mod:`clothlab.dmp.grab_drop`.

The decoder is a feature pyramid (Lin et al. 2017): a 1 x 1 lateral convolution of each stage
to ``decoder`` channels, added top-down after a nearest-neighbour 2x upsampling, so the grab
map sees the 3 x 3 stage's context at the 24 x 24 stage's resolution. Inputs must be a multiple
of 32 px (exact 2x steps). Numpy inference: :class:`clothlab.policies.motion_net.MotionNet`.
"""

from __future__ import annotations

import torch
from torch import nn

from clothlab.learning.resnet import STAGES, ResNet18
from clothlab.policies.motion_net import cell_centres


class SpatialMotionNet(nn.Module):
    """ResNet-18 encoder + pyramid decoder + soft-argmax grab head.

    Args:
        outputs: Length of the encoding; the first two values are the grab point (u, v).
        in_channels: Input channels (3: RGB; 5: RGB with CoordConv channels).
        width: Channels of the encoder's first stage (as :class:`ResNet18`).
        decoder: Channels of the decoder and of the head's hidden layer.
    """

    def __init__(
        self, outputs: int, in_channels: int = 3, width: int = 16, decoder: int = 32
    ) -> None:
        super().__init__()
        if outputs < 3 or decoder < 1:
            raise ValueError(f"outputs must be >= 3 and decoder >= 1, got {outputs}, {decoder}")
        encoder = ResNet18(1, in_channels, width)  # its stem and stages; the 1-output head unused
        self.stem, self.stages = encoder.stem, encoder.stages
        stages = tuple(width * s // STAGES[0] for s in STAGES)
        self.lateral = nn.ModuleList(nn.Conv2d(c, decoder, 1) for c in stages)
        self.head_conv = nn.Conv2d(decoder + 2, decoder, 3, 1, 1, bias=False)
        self.head_bn = nn.BatchNorm2d(decoder)
        self.head_out = nn.Conv2d(decoder, 1 + outputs - 2, 1)
        nn.init.kaiming_normal_(self.head_conv.weight, mode="fan_out", nonlinearity="relu")
        nn.init.ones_(self.head_bn.weight)
        nn.init.zeros_(self.head_bn.bias)

    def forward(
        self, images: torch.Tensor, with_logits: bool = False
    ) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor]:
        """Encodings (B, outputs) of images (B, C, S, S); with ``with_logits`` also the grab
        map's logits (B, G * G), cells in row-major order (row v, column u)."""
        x = self.stem(images)
        features = []
        for k, block in enumerate(self.stages):
            x = block(x)
            if k % 2 == 1:
                features.append(x)
        top = self.lateral[3](features[3])
        for k in (2, 1, 0):
            top = self.lateral[k](features[k]) + nn.functional.interpolate(
                top, scale_factor=2, mode="nearest"
            )
        size = top.shape[-1]
        ramp = torch.linspace(-1.0, 1.0, size, dtype=top.dtype)
        grid = torch.stack(torch.broadcast_tensors(ramp[None, :], ramp[:, None]))
        top = torch.cat([top, grid.expand(len(top), 2, size, size)], dim=1)
        out = self.head_out(torch.relu(self.head_bn(self.head_conv(top)))).flatten(2)
        logits, dense = out[:, 0], out[:, 1:]
        attention = torch.softmax(logits, dim=1)
        grab = attention @ torch.from_numpy(cell_centres(size)).to(top.dtype)
        rest = torch.einsum("bn,bkn->bk", attention, dense)
        encoding = torch.cat([grab, rest], dim=1)
        return (encoding, logits) if with_logits else encoding


def grab_cells(grab: torch.Tensor, size: int) -> torch.Tensor:
    """Index (B,) of the grab map's cell (row-major, size x size) holding each grab point
    (B, 2) in normalized image coordinates: the target of the map's cross-entropy term."""
    cells = ((grab + 1.0) * 0.5 * size).floor().long().clamp(0, size - 1)
    return cells[:, 1] * size + cells[:, 0]


__all__ = ["SpatialMotionNet", "grab_cells"]
