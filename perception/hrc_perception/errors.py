"""Errors raised by the perception core on bad input."""

from hrc_common.errors import HrcError


class PerceptionInputError(HrcError, ValueError):
    """An image, camera matrix or camera-info file the detector refuses; the message names the problem."""
