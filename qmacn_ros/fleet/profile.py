"""Where the nodes' profile comes from: the ``profile`` parameter, else the embedded default."""

from __future__ import annotations

from pathlib import Path

SOURCE_PROFILE = Path(__file__).resolve().parents[2] / "config" / "default.yaml"


def resolve_profile(path: str) -> Path:
    """``path`` if given, else the installed share/qmacn_ros/config/default.yaml (else the source tree's)."""
    if path:
        return Path(path).expanduser()
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:  # no ROS prefix on the path: the source tree's profile
        return SOURCE_PROFILE
    try:
        installed = Path(get_package_share_directory("qmacn_ros")) / "config" / "default.yaml"
    except PackageNotFoundError:
        return SOURCE_PROFILE
    return installed if installed.is_file() else SOURCE_PROFILE
