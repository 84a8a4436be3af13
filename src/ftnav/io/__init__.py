"""Files other tools open: MCAP run logs with ROS 2 schemas (:mod:`ftnav.io.mcap_log`)."""

from __future__ import annotations

from ftnav.errors import FtnavError

__all__ = ["MissingExtraError"]


class MissingExtraError(FtnavError, ImportError):
    """An optional dependency is not installed; the message says which ``pip install`` fixes it.

    >>> str(MissingExtraError("writing MCAP files", "mcap-ros2-support", "mcap"))
    'writing MCAP files needs the optional dependency mcap-ros2-support: pip install ftnav[mcap]'
    """

    def __init__(self, feature: str, package: str, extra: str) -> None:
        self.package = package
        self.extra = extra
        super().__init__(
            f"{feature} needs the optional dependency {package}: pip install ftnav[{extra}]"
        )
