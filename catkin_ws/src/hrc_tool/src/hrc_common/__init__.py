"""Shared layer of hrc_tool, hrc_perception and hrc_calibration: geometry, errors, validation, YAML, scene."""
