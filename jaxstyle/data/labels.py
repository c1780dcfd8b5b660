"""Style and action labels, in the orders the whole project uses."""

STYLES: tuple[str, ...] = (
    "angry", "childlike", "depressed", "neutral", "old", "proud", "sexy", "strutting")
ACTIONS: tuple[str, ...] = ("walk", "run", "jump", "kick", "punch", "trans")
