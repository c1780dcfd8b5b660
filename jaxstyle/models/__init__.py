"""The networks: style extractor, content extractor, style injector, stylizer, motion generator."""

from jaxstyle.models.config import ModelConfig  # noqa: F401
from jaxstyle.models.extractors import ContentExtractor, StyleExtractor  # noqa: F401
from jaxstyle.models.motion_generator import MotionGenerator  # noqa: F401
from jaxstyle.models.style_injector import StyleInjector  # noqa: F401
from jaxstyle.models.stylizer import Stylizer  # noqa: F401
