"""Gradient reversal (Ganin & Lempitsky 2015): the identity forward, the negated gradient backward."""

from __future__ import annotations

import jax


@jax.custom_vjp
def gradient_reversal(x: jax.Array) -> jax.Array:
    """x unchanged; the gradient that flows back through it is multiplied by -1.

    A classifier placed after it learns to predict its label from x while
    whatever produced x learns to make that prediction fail.
    """
    return x


def _forward(x):
    return x, None


def _backward(_, g):
    return (-g,)


gradient_reversal.defvjp(_forward, _backward)
