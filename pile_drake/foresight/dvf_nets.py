"""The deep visual-foresight networks of the paper's baselines (torch).

``DVFNet`` is a convolutional autoencoder with skip connections between matching encoder
and decoder levels (and from the input image to the output: it predicts the image's change)
and an MLP on the latent vector. With ``action_dim > 0`` the action is
appended to the latent before the MLP (DVF-Original); with 0 it is an image-to-image
network applied in the push frame (DVF-Affine, one per push-length bin).

At 32 x 32 with the default widths DVF-Original (a 5-number action: x/half, y/half,
cos theta, sin theta, l/0.2) has 2,383,927 parameters (the paper: 2,382,721) and one
DVF-Affine network 2,381,552 (the paper: 2,317,185).

This module holds the architectures only: the foresight models that score with them are
:mod:`pile_drake.foresight.dvf`, their training :mod:`pile_drake.foresight.dvf_training`.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def _conv(cin, cout, stride=1):
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride=stride, padding=1), nn.ReLU(inplace=True))


class DVFNet(nn.Module):
    def __init__(self, resolution: int = 32, action_dim: int = 0, widths=(32, 64, 96, 96), hidden: int = 475):
        super().__init__()
        if resolution % 8:
            raise ValueError(f"DVF networks need a resolution divisible by 8, got {resolution}")
        w0, w1, w2, w3 = widths
        self.resolution = resolution
        self.action_dim = action_dim
        self.enc1 = _conv(1, w0)  # N
        self.enc2 = _conv(w0, w1, 2)  # N/2
        self.enc3 = _conv(w1, w2, 2)  # N/4
        self.enc4 = _conv(w2, w3, 2)  # N/8
        self.latent_shape = (w3, resolution // 8, resolution // 8)
        latent = w3 * (resolution // 8) ** 2
        self.mlp = nn.Sequential(
            nn.Linear(latent + action_dim, hidden),
            nn.ReLU(inplace=True),
            nn.Linear(hidden, hidden),
            nn.ReLU(inplace=True),
            nn.Linear(hidden, latent),
            nn.ReLU(inplace=True),
        )
        self.up3 = nn.ConvTranspose2d(w3, w2, 4, stride=2, padding=1)
        self.dec3 = _conv(2 * w2, w2)
        self.up2 = nn.ConvTranspose2d(w2, w1, 4, stride=2, padding=1)
        self.dec2 = _conv(2 * w1, w1)
        self.up1 = nn.ConvTranspose2d(w1, w0, 4, stride=2, padding=1)
        self.dec1 = _conv(2 * w0, w0)
        self.out = nn.Conv2d(w0, 1, 1)
        # Start as the identity map (the output layer adds nothing to the input image):
        # trained from scratch through a non-negative output, the networks otherwise
        # collapse to predicting an empty image, whose gradient vanishes.
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def encode(self, images: torch.Tensor):
        s1 = self.enc1(images[:, None])
        s2 = self.enc2(s1)
        s3 = self.enc3(s2)
        return self.enc4(s3), (s1, s2, s3)

    def decode(self, z: torch.Tensor, skips, actions: torch.Tensor | None = None, images=None) -> torch.Tensor:
        s1, s2, s3 = skips
        flat = z.flatten(1)
        if self.action_dim:
            flat = torch.cat([flat, actions], dim=1)
        h = self.mlp(flat).view(-1, *self.latent_shape)
        h = _skip_level(self.dec3, self.up3(h), s3)
        h = _skip_level(self.dec2, self.up2(h), s2)
        h = _skip_level(self.dec1, self.up1(h), s1)
        # The top-level skip: the network predicts the change to the input image, and
        # coverage stays non-negative.
        return torch.relu(images.expand(len(h), -1, -1) + self.out(h)[:, 0])

    def forward(self, images: torch.Tensor, actions: torch.Tensor | None = None) -> torch.Tensor:
        z, skips = self.encode(images)
        return self.decode(z, skips, actions, images)


def _skip_level(dec: nn.Sequential, up: torch.Tensor, skip: torch.Tensor) -> torch.Tensor:
    """A decoder level: ``dec`` (a 3 x 3 convolution and ReLU) of the upsampled features
    ``up`` beside the encoder's ``skip``. The convolution is linear in its input channels,
    so for one image scored under many actions (``skip`` of batch 1, DVF-Original's
    control step) the skip's half is convolved once, not once an action: a third of the
    step's multiply-adds. The sum is the same convolution to rounding."""
    if len(skip) == len(up):
        return dec(torch.cat([up, skip], 1))
    conv, c = dec[0], up.shape[1]
    pad = conv.padding
    shared = F.conv2d(skip, conv.weight[:, c:], None, conv.stride, pad)
    return F.relu(F.conv2d(up, conv.weight[:, :c], conv.bias, conv.stride, pad) + shared)


def parameter_count(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())
