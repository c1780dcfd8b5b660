"""The paper's blocks. Every block maps features [B, T, J, D] (batch, frames, joints, channels) to the same
shape; ``mask`` [B, T] marks the valid frames of each clip."""

from jaxstyle.nn.blocks import SA, SADA, SAIN, TA, TADA, TAIN
from jaxstyle.nn.layers import MLP, DynamicAdaIN, JointEmbedding, MultiHeadAttention, TemporalEmbedding
from jaxstyle.nn.layers import adain, instance_norm
from jaxstyle.nn.layers import moments as instance_norm_moments

__all__ = ["SA", "SADA", "SAIN", "TA", "TADA", "TAIN", "MLP", "DynamicAdaIN", "JointEmbedding",
           "MultiHeadAttention", "TemporalEmbedding", "adain", "instance_norm", "instance_norm_moments"]
