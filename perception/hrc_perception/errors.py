"""Errors raised by the perception core on bad input."""


class PerceptionInputError(ValueError):
    """An image, camera matrix or camera-info file the detector refuses; the message names the problem."""
