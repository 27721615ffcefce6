"""Errors raised by the cores on bad input; nodes log them and hold the robot still."""


class InputError(ValueError):
    """An input that the cores refuse (NaN, wrong length, unknown code, ...).

    The message names the input and what is wrong with it, so that a node can log it verbatim.
    """
