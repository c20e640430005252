"""ResNet-18 (He et al., "Deep Residual Learning for Image Recognition", CVPR 2016), in plain
torch: the image-to-motion network of seed ``000_d62a6d0bedc103ee.txt`` ("ResNET", L598).

Written here because torchvision does not install beside this project's pinned torch; the
layout is torchvision's ``resnet18`` (a 7 x 7 stride-2 stem, a 3 x 3 max pool, four stages of
two basic blocks with 64, 128, 256 and 512 channels, the last three starting with stride 2 and
a 1 x 1 projection shortcut, global average pooling, one linear layer), so that its parameter
count can be checked against torchvision's 11,689,512 (1000 outputs, RGB in). The input may
carry extra channels (e.g. depth) and the head any number of outputs (80 DMP values for
``FlattenMotion-v0``). No pretrained weights are reachable offline: trained from scratch.
"""

from __future__ import annotations

import torch
from torch import nn

#: Channels of the four stages.
STAGES = (64, 128, 256, 512)


class BasicBlock(nn.Module):
    """Two 3 x 3 convolutions with batch norm and an identity (or 1 x 1 projection) shortcut."""

    def __init__(self, inputs: int, outputs: int, stride: int) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(inputs, outputs, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(outputs)
        self.conv2 = nn.Conv2d(outputs, outputs, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(outputs)
        self.shortcut = nn.Identity()
        if stride != 1 or inputs != outputs:
            self.shortcut = nn.Sequential(
                nn.Conv2d(inputs, outputs, 1, stride, bias=False), nn.BatchNorm2d(outputs)
            )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = torch.relu(self.bn1(self.conv1(x)))
        return torch.relu(self.bn2(self.conv2(out)) + self.shortcut(x))


class ResNet18(nn.Module):
    """ResNet-18: images (B, C, H, W) float -> (B, outputs).

    Args:
        outputs: Size of the head.
        in_channels: Input channels (3: RGB; 4: RGB-D).
        width: Channels of the first stage (the others are 2, 4 and 8 times it); 64 is
            torchvision's ResNet-18, a smaller width keeps the depth and layout at a fraction
            of the cost (the CPU-trained image-to-motion network uses 16).
    """

    def __init__(self, outputs: int, in_channels: int = 3, width: int = STAGES[0]) -> None:
        super().__init__()
        if outputs < 1 or in_channels < 1 or width < 1:
            raise ValueError(
                f"outputs, in_channels and width must be >= 1, got {outputs}, {in_channels}, "
                f"{width}"
            )
        stages = tuple(width * s // STAGES[0] for s in STAGES)
        self.stem = nn.Sequential(
            nn.Conv2d(in_channels, stages[0], 7, 2, 3, bias=False),
            nn.BatchNorm2d(stages[0]),
            nn.ReLU(inplace=True),
            nn.MaxPool2d(3, 2, 1),
        )
        layers, channels = [], stages[0]
        for k, width in enumerate(stages):
            stride = 1 if k == 0 else 2
            layers += [BasicBlock(channels, width, stride), BasicBlock(width, width, 1)]
            channels = width
        self.stages = nn.Sequential(*layers)
        self.head = nn.Linear(channels, outputs)
        for module in self.modules():  # torchvision's initialization
            if isinstance(module, nn.Conv2d):
                nn.init.kaiming_normal_(module.weight, mode="fan_out", nonlinearity="relu")
            elif isinstance(module, nn.BatchNorm2d):
                nn.init.ones_(module.weight)
                nn.init.zeros_(module.bias)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        features = self.stages(self.stem(images))
        return self.head(torch.flatten(nn.functional.adaptive_avg_pool2d(features, 1), 1))


__all__ = ["BasicBlock", "ResNet18"]
