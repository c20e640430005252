"""The image-to-motion ResNet-18 of seed ``000_d62a6d0bedc103ee.txt`` with a spatial head: the
same encoder, a feature-pyramid decoder back to stride 4, a grab map over its cells and, in
every cell, the whole motion as if the cloth were grabbed there.

Why not the seed's global average pool and linear layer (``--head pool``, the first shipped
network): the grab point is a position in the image, and a global average pool throws position
away; the pooled network missed the kp-far teacher's grab point by 14 cm on its own training
views. Here every cell of a 1/4-resolution map (24 x 24 for a 96 px input) scores itself as the
grab point and predicts a motion: the grab point's offset from the cell's centre (in half
cells) and the other 78 values (drop point, duration, forcing weights). The network's motion is
the one of the highest-scoring cell, as CenterNet (Zhou et al. 2019) reads an object at its
peak. Training is that too: a cross-entropy between the map and the demonstrated grab point's
cell, and the mean squared error of the motion read at that cell (so a drop point is learned as
"what to do with what is here", never averaged between two candidate corners; a soft-argmax
pooled over the map was tried first and averaged exactly so: 24.7 cm of drop error). The head
sees the cells' normalized coordinates (CoordConv) beside the features: "the corner whose mark
is farthest from its colour's template place" is then a rule each cell can apply to itself. The
output is still the 80-value encoding of :mod:`clothlab.dmp.grab_drop`.

The drop point is chosen, not averaged, too: each cell predicts ``drop_modes`` candidate drop
points and a score for each, and its motion drops at the best-scoring one (multiple-choice
learning, Guzman-Rivera et al. 2012: the candidate nearest the demonstrated drop is trained
toward it and the scores by a cross-entropy toward that candidate). A regressed drop point
hedged between the template's corners on views whose colour it could not read yet (a median 7
cm off at the demonstrated cell after 3000 steps); candidates do not.

The decoder is a feature pyramid (Lin et al. 2017): a 1 x 1 lateral convolution of each stage
to ``decoder`` channels, added top-down after a nearest-neighbour 2x upsampling, so the grab
map sees the 3 x 3 stage's context at the 24 x 24 stage's resolution. Inputs must be a multiple
of 32 px (exact 2x steps). Numpy inference: :class:`clothlab.policies.motion_net.MotionNet`.
"""

from __future__ import annotations

import torch
from torch import nn

from clothlab.learning.resnet import STAGES, ResNet18
from clothlab.policies.motion_net import cell_centres, cell_channels


class SpatialMotionNet(nn.Module):
    """ResNet-18 encoder + pyramid decoder + a grab map and a motion per cell.

    Args:
        outputs: Length of the encoding: grab point (u, v), drop point (u, v), then the rest.
        in_channels: Input channels (3: RGB; 5: RGB with CoordConv channels).
        width: Channels of the encoder's first stage (as :class:`ResNet18`).
        decoder: Channels of the decoder and of the head's hidden layer.
        drop_modes: Candidate drop points per cell.
    """

    def __init__(
        self,
        outputs: int,
        in_channels: int = 3,
        width: int = 16,
        decoder: int = 32,
        drop_modes: int = 4,
    ) -> None:
        super().__init__()
        if outputs < 5 or decoder < 1 or drop_modes < 1:
            raise ValueError(
                f"outputs must be >= 5, decoder and drop_modes >= 1, got {outputs}, {decoder}, "
                f"{drop_modes}"
            )
        encoder = ResNet18(1, in_channels, width)  # its stem and stages; the 1-output head unused
        self.stem, self.stages = encoder.stem, encoder.stages
        self.drop_modes = drop_modes
        stages = tuple(width * s // STAGES[0] for s in STAGES)
        self.lateral = nn.ModuleList(nn.Conv2d(c, decoder, 1) for c in stages)
        self.head_conv = nn.Conv2d(decoder + 2, decoder, 3, 1, 1, bias=False)
        self.head_bn = nn.BatchNorm2d(decoder)
        self.head_out = nn.Conv2d(decoder, 1 + cell_channels(outputs, drop_modes), 1)
        nn.init.kaiming_normal_(self.head_conv.weight, mode="fan_out", nonlinearity="relu")
        nn.init.ones_(self.head_bn.weight)
        nn.init.zeros_(self.head_bn.bias)

    def maps(self, images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The grab map's logits (B, G * G) and each cell's motion (B, M, G * G) of images
        (B, C, S, S), cells in row-major order (row v, column u), G = S / 4. A cell's motion
        (:func:`~clothlab.policies.motion_net.cell_channels`) is its grab point's offset from
        the cell's centre in half cells (2), the candidate drop points (2 per mode), their
        scores (1 per mode), then the encoding's other values."""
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
        return out[:, 0], out[:, 1:]

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """Encodings (B, outputs) of images (B, C, S, S): the motion of the map's peak cell,
        dropped at its best-scoring candidate."""
        logits, motions = self.maps(images)
        peaks = logits.argmax(dim=1)
        return encode(cell_motions(motions, peaks), logits.shape[1], self.drop_modes, peaks)


def cell_motions(motions: torch.Tensor, cells: torch.Tensor) -> torch.Tensor:
    """The motion channels (B, M) of the given cells (B,) of maps (B, M, G * G)."""
    return motions.gather(2, cells[:, None, None].expand(-1, motions.shape[1], 1))[..., 0]


def encode(
    picked: torch.Tensor, cells_count: int, drop_modes: int, cells: torch.Tensor,
    mode: torch.Tensor | None = None,
) -> torch.Tensor:  # fmt: skip
    """Encodings (B, outputs) of cell motions (B, M) read at ``cells`` (B,) of a map of
    ``cells_count`` cells: the cell's centre plus its offset as the grab point, the candidate
    ``mode`` (B,) (default: the best-scoring) as the drop point, the rest as it is."""
    size = int(round(cells_count**0.5))
    centres = torch.from_numpy(cell_centres(size)).to(picked.dtype)[cells]
    drops = picked[:, 2 : 2 + 2 * drop_modes].reshape(len(picked), drop_modes, 2)
    scores = picked[:, 2 + 2 * drop_modes : 2 + 3 * drop_modes]
    mode = scores.argmax(dim=1) if mode is None else mode
    drop = drops[torch.arange(len(picked)), mode]
    return torch.cat([centres + picked[:, :2] / size, drop, picked[:, 2 + 3 * drop_modes :]], 1)


def grab_cells(grab: torch.Tensor, size: int) -> torch.Tensor:
    """Index (B,) of the grab map's cell (row-major, size x size) holding each grab point
    (B, 2) in normalized image coordinates: the target of the map's cross-entropy term."""
    cells = ((grab + 1.0) * 0.5 * size).floor().long().clamp(0, size - 1)
    return cells[:, 1] * size + cells[:, 0]


def spatial_loss(
    network: SpatialMotionNet,
    images: torch.Tensor,
    goal: torch.Tensor,
    groups,
    choice_weight: float,
) -> torch.Tensor:
    """The training loss of a batch: the mean squared error of each group of the encoding
    (``groups``: slices) read at the demonstrated grab point's cell with the candidate drop
    point nearest the demonstrated one, plus ``choice_weight`` times the cross-entropies of the
    grab map against that cell and of the cell's drop scores against that candidate."""
    logits, motions = network.maps(images)
    cells = grab_cells(goal[:, :2], int(round(logits.shape[1] ** 0.5)))
    picked = cell_motions(motions, cells)
    k = network.drop_modes
    drops = picked[:, 2 : 2 + 2 * k].reshape(len(picked), k, 2)
    nearest = ((drops - goal[:, None, 2:4]) ** 2).sum(dim=2).argmin(dim=1).detach()
    out = encode(picked, logits.shape[1], k, cells, nearest)
    mse = sum(torch.mean((out[:, g] - goal[:, g]) ** 2) for g in groups)
    choices = nn.functional.cross_entropy(logits, cells)
    choices = choices + nn.functional.cross_entropy(picked[:, 2 + 2 * k : 2 + 3 * k], nearest)
    return mse + choice_weight * choices


__all__ = ["SpatialMotionNet", "cell_motions", "encode", "grab_cells", "spatial_loss"]
