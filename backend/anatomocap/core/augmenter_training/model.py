"""The lab augmenter's networks: sequences of input features → sequences of marker positions.

Both see the whole sequence (non-causal): a frame's markers depend on the frames before and after it, which
OpenCap's unidirectional LSTM cannot use (ALGORITHMS.md §8). Inputs are standardised with the training set's
mean and standard deviation, which the network holds as buffers so that a checkpoint is self-contained.
"""

from __future__ import annotations

import torch
from torch import nn

from anatomocap.core.augmenter_training.config import NetworkConfig


class _TemporalBlock(nn.Module):
    def __init__(self, channels: int, kernel: int, dilation: int, dropout: float) -> None:
        super().__init__()
        padding = dilation * (kernel - 1) // 2
        self.conv = nn.Conv1d(channels, channels, kernel, padding=padding, dilation=dilation)
        self.act = nn.GELU()
        self.drop = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.drop(self.act(self.conv(x)))


class SequenceAugmenterNet(nn.Module):
    """(B, T, F_in) features (standardised on the fly) → (B, T, 3M) marker positions in heights (heading frame).

    Each marker is predicted as an offset from its anchor, the input keypoint nearest to it in the training
    data (``anchors``, e.g. the knee keypoint for the femoral epicondyles): what the network learns is where a
    lab puts a marker relative to the joint, which holds in poses the training recordings do not show.

    Args:
        n_inputs: 3K + 2 (keypoints, height, mass).
        n_markers: M.
        config: the architecture.
        anchors: (M,) keypoint index per marker (loaded with the weights when omitted).
    """

    def __init__(self, n_inputs: int, n_markers: int, config: NetworkConfig,
                 anchors: torch.Tensor | None = None) -> None:
        super().__init__()
        self.config = config
        self.register_buffer("input_mean", torch.zeros(n_inputs))
        self.register_buffer("input_std", torch.ones(n_inputs))
        self.register_buffer("anchors", torch.zeros(n_markers, dtype=torch.long) if anchors is None
                             else torch.as_tensor(anchors, dtype=torch.long))
        if config.architecture == "bigru":
            self.body = nn.GRU(n_inputs, config.hidden, config.layers, batch_first=True, bidirectional=True,
                               dropout=config.dropout if config.layers > 1 else 0.0)
            width = 2 * config.hidden
        else:
            self.body = nn.Sequential(
                nn.Conv1d(n_inputs, config.hidden, 1),
                *[_TemporalBlock(config.hidden, config.kernel, 2**i, config.dropout) for i in range(config.layers)])
            width = config.hidden
        self.head = nn.Linear(width, 3 * n_markers)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        x = (features - self.input_mean) / self.input_std
        if self.config.architecture == "bigru":
            x, _ = self.body(x)
        else:
            x = self.body(x.transpose(1, 2)).transpose(1, 2)
        batch, frames, _ = features.shape
        keypoints = features[..., :-2].reshape(batch, frames, -1, 3)
        offsets = self.head(x).reshape(batch, frames, -1, 3)
        return (keypoints[:, :, self.anchors] + offsets).reshape(batch, frames, -1)
