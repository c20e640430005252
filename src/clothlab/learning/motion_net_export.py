"""Export of the image-to-motion networks (:class:`~clothlab.learning.resnet.ResNet18` with
the global-pool head, :class:`~clothlab.learning.spatial_motion_net.SpatialMotionNet`) to the
plain arrays that :class:`clothlab.policies.motion_net.MotionNet` runs in numpy."""

from __future__ import annotations

import numpy as np

from clothlab.policies.motion_net import block_names


def export_arrays(network) -> dict[str, np.ndarray]:
    """The torch network's weights (a :class:`ResNet18` or a
    :class:`~clothlab.learning.spatial_motion_net.SpatialMotionNet`) with each batch norm
    folded into its convolution."""

    def fold(conv, norm) -> tuple[np.ndarray, np.ndarray]:
        scale = (norm.weight / (norm.running_var + norm.eps).sqrt()).detach().numpy()
        weight = conv.weight.detach().numpy() * scale[:, None, None, None]
        bias = norm.bias.detach().numpy() - norm.running_mean.detach().numpy() * scale
        return weight.astype(np.float32), bias.astype(np.float32)

    pairs = [(network.stem[0], network.stem[1])]
    for block in network.stages:
        pairs += [(block.conv1, block.bn1), (block.conv2, block.bn2)]
        if not hasattr(block.shortcut, "weight") and len(list(block.shortcut.children())):
            pairs.append((block.shortcut[0], block.shortcut[1]))
    arrays = {}
    for name, (conv, norm) in zip(block_names(), pairs, strict=True):
        arrays[f"{name}.weight"], arrays[f"{name}.bias"] = fold(conv, norm)
    plain = {"head": network.head} if hasattr(network, "head") else {}
    if hasattr(network, "lateral"):  # the spatial head (SpatialMotionNet)
        plain = {f"lateral{k}": conv for k, conv in enumerate(network.lateral)}
        plain["head_out"] = network.head_out
        arrays["head_conv.weight"], arrays["head_conv.bias"] = fold(
            network.head_conv, network.head_bn
        )
    for name, layer in plain.items():
        arrays[f"{name}.weight"] = layer.weight.detach().numpy().astype(np.float32)
        arrays[f"{name}.bias"] = layer.bias.detach().numpy().astype(np.float32)
    return arrays
