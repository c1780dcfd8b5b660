"""Command-line flag parsing for train.py and eval.py that ends bad overrides in one clear message."""

from __future__ import annotations

import sys

from absl import flags


def parse(argv: list[str]) -> list[str]:
    """Parses absl flags; a misspelt or mistyped --config.* override exits with a one-line error."""
    try:
        return flags.FLAGS(argv)
    except flags.Error as e:
        sys.exit(f"error: {e}\nPass --helpshort to see the flags.")
    except (AttributeError, KeyError, TypeError, ValueError) as e:
        overrides = [a.split("=")[0] for a in argv[1:] if a.startswith("--config.")]
        detail = str(e).strip("'\"").replace("\\n", " ").replace("\n", " ").replace("\\'", "'")
        sys.exit(f"error: a config override could not be applied ({', '.join(overrides) or 'none'}): "
                 f"{detail}")


def config_value(holder) -> "object":
    """The config of a DEFINE_config_file flag; a file that cannot be loaded exits with one message."""
    try:
        config = holder.value
        config.keys()  # loading is lazy: force it here
        return config
    except OSError as e:
        lines = [line.strip() for line in str(e).splitlines() if line.strip()]
        detail = " ".join(line for line in lines if "Attempted" not in line and "Configuration is not" not in line)
        sys.exit(f"error: the config file could not be loaded: {detail}")
