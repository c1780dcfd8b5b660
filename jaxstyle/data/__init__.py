"""Data: the Xia dataset, labelled folders, the embedded synthetic dataset, preprocessing, split, cache, batching."""

from jaxstyle.data.dataset import DataSpec, MotionDataset, load  # noqa: F401
from jaxstyle.data.labels import ACTIONS, STYLES  # noqa: F401
from jaxstyle.data.files import DataError  # noqa: F401
