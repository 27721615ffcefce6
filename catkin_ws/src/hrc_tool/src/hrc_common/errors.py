"""The project's error hierarchy: one root, so that a caller can catch everything the project raises.

    HrcError                        root of every error the project's packages raise on purpose
    ├── InputError (ValueError)     an input the cores refuse: NaN, wrong length, unknown code, bad field
    │   ├── CalibrationError, IntrinsicsError, TrackerCalibrationError   (hrc_calibration)
    │   └── SessionFileError        a skeleton session file (hrc_tool.human.session_file)
    ├── SceneError (ValueError)     a scene file (hrc_common.scene)
    ├── ExtrinsicsError (ValueError)  an extrinsics file or transform (hrc_calibration.extrinsics)
    ├── PerceptionInputError (ValueError)  an image, camera matrix or camera-info file (hrc_perception)
    ├── FaultConfigError (ValueError)  config/faults.yaml or the timeouts it reads (hrc_tool.experiment.faults)
    └── BagError                    a bag that cannot be used (hrc_tool.experiment.bag_io)

SceneError, ExtrinsicsError, PerceptionInputError and FaultConfigError are not InputErrors: a node that catches InputError for a
bad message must not swallow a bad configuration file, which stops the node at start-up instead.

Nodes log these verbatim and hold the robot still; scripts print them and exit with status 2.
"""


class HrcError(Exception):
    """Root of the project's errors; the message names the input or file and what is wrong with it."""


class InputError(HrcError, ValueError):
    """An input that the cores refuse (NaN, wrong length, unknown code, ...).

    The message names the input and what is wrong with it, so that a node can log it verbatim. A subclass of
    ValueError too, so that code written against the standard library's convention still catches it.
    """
