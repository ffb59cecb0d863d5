"""The two networks of the learned perception: a segmenting detector and a crop verifier.

:class:`SegNet` is the detector, a small fully-convolutional encoder-decoder (a U-Net with
four stride-2 stages and two skip connections). It reads the RGB frame at half the camera's
resolution (160x120 for the 320x240 camera) and gives per-pixel class logits at a quarter
of the camera's resolution (80x60): class 0 is background (walls, floor, ceiling), class
``k + 1`` is :data:`~consistnav_bt.task.CATEGORIES` ``[k]``. Instances are the connected
regions of each class (:mod:`consistnav_bt.stack.perception.learned.detector`). Its
receptive field (about 100 input pixels, most of the image) lets it use the context that
tells a sofa from an armchair, when the pixels allow it at all.

:class:`CropNet` is the verifier, the ITM analogue: a small classifier of a square crop
(40x40, the detection's box padded to a square so the object's aspect ratio survives) over
the same classes. ``P(target | crop)`` is the verifier's "this crop is a <target>" score.

Both normalise their input themselves (``uint8`` RGB as float in [0, 255], channels
first), so a caller hands them pixels. Both are small: about 0.2 M and 0.07 M parameters.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

from consistnav_bt.task import CATEGORIES

#: Classes of both networks: background, then the categories in :data:`CATEGORIES` order.
CLASSES: tuple[str, ...] = ("background",) + tuple(CATEGORIES)
NUM_CLASSES = len(CLASSES)
#: The detector's input is the camera frame downsampled by this factor.
INPUT_DOWNSAMPLE = 2
#: The detector's output is its input downsampled by this factor.
OUTPUT_STRIDE = 2
#: The verifier's crop side, pixels.
CROP = 40


def _block(cin: int, cout: int, stride: int = 1, dilation: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, 3, stride=stride, padding=dilation, dilation=dilation, bias=False),
        nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class _Normalise(nn.Module):
    """uint8-range RGB (as float) to roughly zero mean, unit variance."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x * (1.0 / 64.0) - 2.0


def _project(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class SegNet(nn.Module):
    """The detector (module docstring). ``forward(x (N, 3, H, W)) -> logits (N, C, H/2, W/2)``.

    The decoder is cheap on purpose: one 3x3 block at 1/8, a 1x1 projection and one 3x3 block
    at 1/4, a 1x1 projection at 1/2 (the output), so a frame costs about 60 M multiply-adds.
    """

    def __init__(self, width: int = 12, num_classes: int = NUM_CLASSES):
        super().__init__()
        w = width
        self.norm = _Normalise()
        self.enc1 = _block(3, w, 2)                                                   # /2
        self.enc2 = nn.Sequential(_block(w, 2 * w, 2), _block(2 * w, 2 * w))         # /4
        self.enc3 = nn.Sequential(_block(2 * w, 4 * w, 2), _block(4 * w, 4 * w))     # /8
        self.enc4 = nn.Sequential(_block(4 * w, 6 * w, 2), _block(6 * w, 6 * w, dilation=2),
                                  _block(6 * w, 6 * w, dilation=4))                  # /16
        self.dec3 = _block(6 * w + 4 * w, 4 * w)
        self.dec2 = nn.Sequential(_project(4 * w + 2 * w, 2 * w), _block(2 * w, 2 * w))
        self.dec1 = _project(2 * w + w, 2 * w)
        self.head = nn.Conv2d(2 * w, num_classes, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.norm(x)
        e1 = self.enc1(x)
        e2 = self.enc2(e1)
        e3 = self.enc3(e2)
        e4 = self.enc4(e3)
        d3 = self.dec3(torch.cat([F.interpolate(e4, size=e3.shape[-2:], mode="nearest"), e3], 1))
        d2 = self.dec2(torch.cat([F.interpolate(d3, size=e2.shape[-2:], mode="nearest"), e2], 1))
        d1 = self.dec1(torch.cat([F.interpolate(d2, size=e1.shape[-2:], mode="nearest"), e1], 1))
        return self.head(d1)


class CropNet(nn.Module):
    """The verifier (module docstring). ``forward(x (N, 3, 40, 40)) -> logits (N, C)``."""

    def __init__(self, width: int = 12, num_classes: int = NUM_CLASSES):
        super().__init__()
        w = width
        self.norm = _Normalise()
        self.features = nn.Sequential(
            _block(3, w, 2), _block(w, 2 * w),             # 20
            _block(2 * w, 2 * w, 2), _block(2 * w, 4 * w),  # 10
            _block(4 * w, 4 * w, 2), _block(4 * w, 6 * w),  # 5
        )
        self.head = nn.Linear(6 * w, num_classes)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        f = self.features(self.norm(x))
        return self.head(f.mean(dim=(2, 3)))


def fold_batch_norms(net: nn.Module) -> nn.Module:
    """``net`` (in eval mode) with every convolution followed by a batch norm folded into one
    convolution with a bias, the norm replaced by an identity: the same function (to float
    rounding, about 1e-5 of the logits), fewer passes over memory at inference."""
    for mod in net.modules():
        if not isinstance(mod, nn.Sequential):
            continue
        for i in range(len(mod) - 1):
            conv, bn = mod[i], mod[i + 1]
            if not (isinstance(conv, nn.Conv2d) and isinstance(bn, nn.BatchNorm2d)):
                continue
            scale = bn.weight / torch.sqrt(bn.running_var + bn.eps)
            bias = conv.bias if conv.bias is not None else torch.zeros_like(bn.running_mean)
            fused = nn.Conv2d(conv.in_channels, conv.out_channels, conv.kernel_size, conv.stride,
                              conv.padding, conv.dilation, bias=True)
            fused.weight.data = (conv.weight * scale.reshape(-1, 1, 1, 1)).detach()
            fused.bias.data = ((bias - bn.running_mean) * scale + bn.bias).detach()
            mod[i], mod[i + 1] = fused, nn.Identity()
    return net


def build(kind: str) -> nn.Module:
    """A fresh network by name: ``detector`` (:class:`SegNet`) or ``verifier`` (:class:`CropNet`)."""
    return {"detector": SegNet, "verifier": CropNet}[kind]()
