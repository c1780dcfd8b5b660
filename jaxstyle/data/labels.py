"""Style and action labels, in the orders the whole project uses."""

STYLES: tuple[str, ...] = (
    "angry", "childlike", "depressed", "neutral", "old", "proud", "sexy", "strutting")
ACTIONS: tuple[str, ...] = ("walk", "run", "jump", "kick", "punch", "trans")


def style_index(name: str) -> int:
    """Index of a style name; ValueError listing the valid ones otherwise."""
    if name not in STYLES:
        raise ValueError(f"unknown style {name!r}; expected one of {', '.join(STYLES)}")
    return STYLES.index(name)


def action_index(name: str) -> int:
    """Index of an action name; ValueError listing the valid ones otherwise."""
    if name not in ACTIONS:
        raise ValueError(f"unknown action {name!r}; expected one of {', '.join(ACTIONS)}")
    return ACTIONS.index(name)
