"""Building blocks of the paper: SA, TA, SAIN, TAIN, SADA, TADA, AdaIN and instance normalisation.

Every block maps features [B, T, J, D] (batch, frames, joints, channels) to
the same shape; ``mask`` [B, T] marks the valid frames of each clip.
"""

from jaxstyle.nn.adain import adain  # noqa: F401
from jaxstyle.nn.attention import MultiHeadAttention  # noqa: F401
from jaxstyle.nn.embedding import JointEmbedding, TemporalEmbedding  # noqa: F401
from jaxstyle.nn.instance_norm import instance_norm  # noqa: F401
from jaxstyle.nn.instance_norm import moments as instance_norm_moments  # noqa: F401
from jaxstyle.nn.dynamic_adain import DynamicAdaIN  # noqa: F401
from jaxstyle.nn.mlp import MLP  # noqa: F401
from jaxstyle.nn.sa import SA  # noqa: F401
from jaxstyle.nn.sada import SADA  # noqa: F401
from jaxstyle.nn.sain import SAIN  # noqa: F401
from jaxstyle.nn.ta import TA  # noqa: F401
from jaxstyle.nn.tada import TADA  # noqa: F401
from jaxstyle.nn.tain import TAIN  # noqa: F401
