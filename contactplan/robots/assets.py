"""Locate the robot model files (URDF) that installed packages ship, without importing those packages."""

from __future__ import annotations

import importlib.metadata
import importlib.util
import sys
from pathlib import Path

_FINGERS_PACKAGE = "robot_properties_fingers"
_FINGERS_PIP = "robot_properties_fingers"
_ERD_DIST = "example-robot-data"
_ERD_PIP = "example-robot-data"


def robot_properties_fingers_root() -> Path:
    """The directory of the installed ``robot_properties_fingers`` package.

    Found through ``importlib.util.find_spec``, which locates the package without executing it.

    Returns:
        Absolute path of the package directory (holds ``urdf/`` and ``meshes/``).

    Raises:
        FileNotFoundError: the package is not installed.
    """
    spec = importlib.util.find_spec(_FINGERS_PACKAGE)
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError(
            f"the Python package '{_FINGERS_PACKAGE}' is not installed; "
            f"install it with `pip install {_FINGERS_PIP}` (it ships the FingerPro URDF)"
        )
    return Path(next(iter(spec.submodule_search_locations))).resolve()


def fingerpro_urdf() -> Path:
    """The URDF of one FingerPro finger (``robot_properties_fingers/urdf/pro/fingerpro.urdf``).

    Its mesh URIs are ``package://robot_properties_fingers/meshes/...``: the package directory for them is
    ``robot_properties_fingers_root().parent``.

    Returns:
        Absolute path of the URDF file.

    Raises:
        FileNotFoundError: the package is not installed or does not contain the file.
    """
    path = robot_properties_fingers_root() / "urdf" / "pro" / "fingerpro.urdf"
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} does not exist: the installed '{_FINGERS_PACKAGE}' has no FingerPro model; "
            f"reinstall it with `pip install --force-reinstall {_FINGERS_PIP}`"
        )
    return path


def example_robot_data_share() -> Path:
    """The ``cmeel.prefix/share`` directory that holds ``example-robot-data`` (the ``package://`` root).

    Found through the installed distribution's metadata, falling back to a scan of ``sys.path``.

    Returns:
        Absolute path of ``.../site-packages/cmeel.prefix/share`` (contains ``example-robot-data/``).

    Raises:
        FileNotFoundError: ``example-robot-data`` is not installed.
    """
    candidates: list[Path] = []
    try:
        dist = importlib.metadata.distribution(_ERD_DIST)
        candidates.append(Path(str(dist.locate_file("cmeel.prefix/share"))))
    except importlib.metadata.PackageNotFoundError:
        pass
    candidates += [Path(entry) / "cmeel.prefix" / "share" for entry in sys.path if entry]
    for share in candidates:
        if (share / "example-robot-data").is_dir():
            return share.resolve()
    raise FileNotFoundError(
        f"no 'cmeel.prefix/share/example-robot-data' directory found in site-packages; "
        f"install the models with `pip install {_ERD_PIP}`"
    )


def solo12_urdf() -> Path:
    """The Solo12 URDF (``example-robot-data/robots/solo_description/robots/solo12.urdf``).

    Returns:
        Absolute path of the URDF file; its mesh URIs resolve against ``example_robot_data_share()``.

    Raises:
        FileNotFoundError: ``example-robot-data`` is not installed or has no Solo12 model.
    """
    path = example_robot_data_share() / "example-robot-data" / "robots" / "solo_description" / "robots"
    path = path / "solo12.urdf"
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} does not exist: the installed '{_ERD_DIST}' has no Solo12 model; "
            f"install `pip install {_ERD_PIP}==5.0.0`"
        )
    return path
